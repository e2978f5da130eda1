"""Where a race-car evaluation's time goes: the preparation of the race line against the rollout.

Run: ``python benchmarks/bench_racecar_eval.py [--repeats 7] [--evaluations 5] [--seed 0]``.

For the default set-up and ``system.profile=paper2021`` (pure pursuit on Spielberg, composed
by Hydra as the CLI composes a run), a worker's evaluator evaluates one candidate: the
initial values with the race-line offsets drawn uniformly within their bounds (seeded).
The stages of ``RacecarEvaluator.evaluate`` are timed in place, each function wrapped by
a stopwatch while the evaluator runs as usual: the line's geometry (the construction's
``geometry``), the speed profile, the packing of the path for the kernels (the
``RacePath`` checks and rows, made once when ``RaceLine.build`` makes the line, which is
a ``RacePath``), the rest of ``RaceLine.build``, ``RaceLine.validate``, the rollout kernel
(the one ``rollout.kernel_for`` gives),
and what remains of ``evaluate`` (the controller, the car, the outcome). The preparation
is everything but the rollout kernel; the target is at most 0.15 of the kernel's time.

Times are the CPU time of this thread (``time.thread_time``), which leaves out the time
the thread waits for a core on a shared machine; each figure is the median over the
repeats of the mean over ``--evaluations`` evaluations, and the ratio is the median of
the per-repeat ratios.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from mdopt import Candidate, compose_config
from mdopt.space import Params
from mdopt_racecar import raceline, rollout
from mdopt_racecar.controllers import RacePath
from mdopt_racecar.raceline import RaceLine
from mdopt_racecar.system import RacecarEvaluator, setup

PROFILES = ("current", "paper2021")
TARGET = 0.15
#: Rows of the table: stage, and how its exclusive time follows from the stopwatches.
ROWS = ("line geometry", "speed profile", "rest of RaceLine.build", "RaceLine.validate", "path packing",
        "rest of evaluate", "preparation", "rollout kernel")


class Stopwatch:
    """Accumulated thread CPU time per name, of functions wrapped in place while it is on."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, name: str, function: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.thread_time()
            try:
                return function(*args, **kwargs)
            finally:
                self.seconds[name] += time.thread_time() - start

        return timed

    @contextmanager
    def on(self, evaluator: RacecarEvaluator) -> Iterator[None]:
        """Wrap the evaluation's stages; put the originals back afterwards."""
        construction = type(evaluator.construction)
        patches = [
            (construction, "geometry", self.wrap("geometry", construction.geometry)),
            (raceline, "speed_profile", self.wrap("speed", raceline.speed_profile)),
            (RaceLine, "build", classmethod(self.wrap("build", RaceLine.build.__func__))),
            (RaceLine, "validate", self.wrap("validate", RaceLine.validate)),
            (RacePath, "__post_init__", self.wrap("packing", RacePath.__post_init__)),  # RaceLine's calls it
            (rollout, "kernel_for", lambda step, made=rollout.kernel_for: self.wrap("kernel", made(step))),
        ]
        saved = [(owner, name, owner.__dict__[name]) for owner, name, _ in patches]
        try:
            for owner, name, patched in patches:
                setattr(owner, name, patched)
            yield
        finally:
            for owner, name, original in saved:
                setattr(owner, name, original)


def evaluator_and_candidate(profile: str, seed: int) -> tuple[RacecarEvaluator, Candidate]:
    """A worker's evaluator as a CLI run builds it, and a candidate with random offsets."""
    config = compose_config(["system=racecar", "track=spielberg", "controller=pure_pursuit",
                             f"system.profile={profile}"])
    system = setup(config)
    initial = system.space.initial()
    offsets = system.space["offsets"]
    values = dict(initial.values)
    values["offsets"] = np.random.default_rng(seed).uniform(offsets.lower, offsets.upper, offsets.size)
    candidate = Candidate(index=0, generation=0, params=Params(values, initial.subspaces), seed=seed)
    return system.make_evaluator(), candidate


def breakdown(evaluator: RacecarEvaluator, candidate: Candidate, evaluations: int) -> dict[str, float]:
    """Mean seconds per evaluation of each row of :data:`ROWS`, over ``evaluations`` evaluations."""
    watch = Stopwatch()
    with watch.on(evaluator):
        start = time.thread_time()
        for _ in range(evaluations):
            evaluator.evaluate(candidate)
        total = time.thread_time() - start
    s = {name: value / evaluations for name, value in watch.seconds.items()}
    total /= evaluations
    return {
        "line geometry": s["geometry"],
        "speed profile": s["speed"],
        "rest of RaceLine.build": s["build"] - s["geometry"] - s["speed"] - s["packing"],
        "RaceLine.validate": s["validate"],
        "path packing": s["packing"],
        "rest of evaluate": total - s["build"] - s["validate"] - s["kernel"],
        "preparation": total - s["kernel"],
        "rollout kernel": s["kernel"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--evaluations", type=int, default=5, help="evaluations per repeat")
    parser.add_argument("--seed", type=int, default=0, help="seed of the candidate's offsets")
    parser.add_argument("--profiles", nargs="+", default=list(PROFILES), choices=PROFILES)
    args = parser.parse_args()
    print(f"spielberg, pure pursuit, offsets uniform within their bounds (seed {args.seed}); "
          f"thread CPU time, medians of {args.repeats} repeats of {args.evaluations} evaluations")
    for profile in args.profiles:
        evaluator, candidate = evaluator_and_candidate(profile, args.seed)
        outcome = evaluator.evaluate(candidate)  # compiles (or loads the cache) outside the timings
        runs = [breakdown(evaluator, candidate, args.evaluations) for _ in range(args.repeats)]
        kernel = statistics.median(run["rollout kernel"] for run in runs)
        status = f"{outcome.objective:.2f} s" if outcome.feasible else outcome.reason
        print(f"\nsystem.profile={profile}: {evaluator.construction.name} race line, objective {status}")
        for row in ROWS:
            value = statistics.median(run[row] for run in runs)
            print(f"  {row:24s} {value * 1e3:7.3f} ms  {value / kernel:6.3f} of the rollout")
        ratio = statistics.median(run["preparation"] / run["rollout kernel"] for run in runs)
        print(f"  preparation / rollout: {ratio:.3f} (target <= {TARGET})")


if __name__ == "__main__":
    main()
