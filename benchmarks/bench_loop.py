"""How fast the core's loop runs around a trivial evaluator, so it never dominates a fast simulator.

Measures evaluations per second of a whole mdopt run (ask, evaluate, tell, history.csv,
best.yaml, checkpoints, MLflow metrics) with the serial executor, excluding the start-up
of the tracker, and the same Nevergrad ask/tell loop with no mdopt around it, as the
baseline measured in the same process. The three are measured in turn within each repeat
(this VM's speed drifts by 10 to 20 % over minutes), and each figure is the median over
the repeats; the ratio is the median of the per-repeat ratios.

    python benchmarks/bench_loop.py [--budget 16000] [--repeats 5] [--num-workers 8] [--optimizers CMA ...]

With ``--head``, it measures instead the head's time per evaluation (ask, tell, decoding,
statistics, history row, best.yaml, checkpoints) per backend in the race car's 106 dimensions,
with batches of 24 (``--num-workers``): the process's CPU time from the end of the first
generation to the end of the last (every thread: the history's writer too) less the
evaluations' own CPU time, per evaluation; the CPU clock, since
on a shared machine the wall clock mostly measures the waiting for a core. Beside each
backend, its library's bare ask/tell loop over the same box (where there is one here:
Nevergrad's and cma's), in CPU time too, measured in the same repeats: what the library
itself costs. For pycma also that loop with the handling of the box the backend gives cma
(``mdopt_backends.pycma_bounds``: the same numbers, fewer NumPy calls): the floor of its head.
The head is also split: cma's own ask and tell inside the run (both CMAs are cma's
``CMAEvolutionStrategy``; each call is timed with the thread's CPU clock), the rest of the
loop's thread (mdopt's own work there), and the other threads (the history's writer).
The default backends are the two CMAs. Optuna's samplers are measured when named
(``--backends optuna:CmaEsSampler optuna:TPESampler``), best with ``--budget 480``: their ask
and tell cost 12 to 80 ms an evaluation here, TPE's growing with the trials, so at 2400 they
take over a quarter of an hour.

    python benchmarks/bench_loop.py --head [--budget 2400] [--repeats 3] [--num-workers 24] [--backends pycma:CMA ...]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import nevergrad as ng
import numpy as np

from mdopt import GenerationReport, hookimpl, register_plugin
from mdopt.loop import LoopState, Observer
from mdopt.optimizers.nevergrad_backend import PAPER_SIX
from mdopt.optimizers.nevergrad_cma import speed_up
from mdopt.run import RunResult, close_run, drive, open_run, prepare, run
from mdopt.system import Candidate, Outcome
from mdopt.testing import QuadraticEvaluator, quadratic_system
from mdopt.threads import one_native_thread

PARAMS = {f"x{i}": {"subspace": ("physical", "decision", "control")[i % 3], "lower": -1.0, "upper": 1.0}
          for i in range(6)}
# The race car's shape: 100 race-line offsets and 6 scalars.
RACECAR_PARAMS = {**PARAMS, "line": {"subspace": "decision", "size": 100, "lower": -1.0, "upper": 1.0}}
HEAD_BACKENDS = ["nevergrad:CMA", "pycma:CMA"]  # Optuna's, when named: see the docstring


class _TimedQuadratic(QuadraticEvaluator):
    """The quadratic, adding up the CPU time of its evaluations (the serial executor runs them in this thread)."""

    cpu = 0.0

    def evaluate(self, candidate: Candidate) -> Outcome:
        start = time.thread_time()
        try:
            return super().evaluate(candidate)
        finally:
            _TimedQuadratic.cpu += time.thread_time() - start


class _Plugin:
    @hookimpl
    def register_systems(self, register):
        register(quadratic_system("quadratic"))
        register(quadratic_system("timed", _TimedQuadratic()))


def config_of(budget: int, optimizer: str, tracking: str, num_workers: int, backend: str = "nevergrad",
              params: dict = PARAMS, system: str = "quadratic") -> dict:
    return {
        "system": {"name": system, "params": params},
        "optimizer": {"backend": backend, "name": optimizer, "popsize": None, "options": {}},
        "executor": {"name": "serial"},
        "tracking": {"name": tracking, "uri": None, "experiment": "bench"},
        "budget": budget, "num_workers": num_workers, "seed": 0, "penalty": 99999.0, "max_failure_rate": 0.5,
        "progress": "none", "space": {"freeze": []},
    }


def mdopt_run(budget: int, optimizer: str, tracking: str, workdir: Path, num_workers: int) -> RunResult:
    config = config_of(budget, optimizer, tracking, num_workers)
    return run(config, Path(tempfile.mkdtemp(dir=workdir)), launch_dir=workdir)


def mdopt_rate(budget: int, optimizer: str, tracking: str, workdir: Path, num_workers: int) -> float:
    return budget / mdopt_run(budget, optimizer, tracking, workdir, num_workers).loop_seconds


class _LibraryClock:
    """The CPU time cma's ``CMAEvolutionStrategy.ask`` and ``tell`` take, while :meth:`timing` is on."""

    cpu = 0.0

    @classmethod
    @contextlib.contextmanager
    def timing(cls) -> Iterator[None]:
        import cma

        strategy = cma.CMAEvolutionStrategy
        originals = {name: vars(strategy)[name] for name in ("ask", "tell")}

        def timed(method):
            def call(*args, **kwargs):
                start = time.thread_time()
                try:
                    return method(*args, **kwargs)
                finally:
                    cls.cpu += time.thread_time() - start
            return call

        for name, method in originals.items():
            setattr(strategy, name, timed(method))
        try:
            yield
        finally:
            for name, method in originals.items():
                setattr(strategy, name, method)


@dataclass(frozen=True)
class Mark:
    """The clocks at the end of a generation: the wall clock, the process's CPU time, the loop's thread's,
    the evaluations done, the timed evaluations' CPU time and cma's ask and tell's."""

    wall: float
    process: float
    thread: float
    evaluations: int
    evaluating: float
    library: float


@dataclass(frozen=True)
class HeadSplit:
    """The head's CPU time per evaluation, and its parts (``library``: None where no cma call was timed)."""

    total: float
    library: float | None
    loop_thread: float  # the loop's thread less the evaluations and the library: mdopt's own work there
    other_threads: float  # the history's writer, chiefly

    @classmethod
    def between(cls, first: Mark, last: Mark) -> HeadSplit:
        count = last.evaluations - first.evaluations
        evaluating = last.evaluating - first.evaluating
        library = last.library - first.library
        loop = last.thread - first.thread - evaluating
        total = last.process - first.process - evaluating
        return cls(total / count, library / count if library else None, (loop - library) / count,
                   (total - loop) / count)


class Clock(Observer):
    """The clocks (:class:`Mark`) at the end of the first and of the last generation: the run's steady
    state, without its start and end."""

    def __init__(self) -> None:
        self.marks: list[Mark] = []

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        mark = Mark(time.perf_counter(), time.process_time(), time.thread_time(), state.evaluations, _TimedQuadratic.cpu,
                    _LibraryClock.cpu)
        if self.marks:
            self.marks[1:] = [mark]
        else:
            self.marks.append(mark)


def clocked(config: dict, workdir: Path) -> list[Mark]:
    """Run ``config`` in a fresh directory under ``workdir``; the :class:`Clock`'s two marks."""
    clock = Clock()
    opened = open_run(prepare(config), Path(tempfile.mkdtemp(dir=workdir)), workdir)
    opened.observers.append(clock)
    try:
        drive(opened)
    finally:
        close_run(opened)
    return clock.marks


def head_seconds(budget: int, backend: str, name: str, workdir: Path, num_workers: int) -> HeadSplit:
    """The head's own CPU time per evaluation: the process's over the run's steady state, less the evaluations'
    (the serial executor runs them in the loop's thread), and its parts.

    The history's thread writes a generation while the loop runs the next, one behind at
    either mark, so its work over the span is counted.
    """
    config = config_of(budget, name, "none", num_workers, backend, RACECAR_PARAMS, system="timed")
    with _LibraryClock.timing():
        first, last = clocked(config, workdir)
    return HeadSplit.between(first, last)


def bare_seconds(budget: int, backend: str, num_workers: int, backends_box: bool = False) -> float | None:
    """The library's own ask/tell loop over the race car's unit box, per evaluation (None: not measured here).

    ``backends_box``: pycma's loop with the handling of the box the backend gives cma
    (:mod:`mdopt_backends.pycma_bounds`, the same numbers) instead of cma's own.
    """
    x0 = np.full(sum(p.get("size", 1) for p in RACECAR_PARAMS.values()), 0.5)
    if backend == "nevergrad":
        parametrization = ng.p.Array(init=x0, lower=0.0, upper=1.0)
        parametrization.random_state = np.random.RandomState(0)
        opt = ng.optimizers.registry["CMA"](parametrization=parametrization, budget=budget, num_workers=num_workers)
        opt.tell(opt.ask(), 1.0)
        speed_up(opt)  # as mdopt's backend does: the same numbers, without a helper rebuilt per call
        start = time.process_time()
        for _ in range(budget // num_workers):
            asked = [opt.ask() for _ in range(num_workers)]
            for candidate in asked:
                opt.tell(candidate, float(np.sum((candidate.value - 0.375) ** 2)))
    elif backend == "pycma":
        import cma
        from mdopt_backends.pycma_backend import SIGMA0  # the backend's default step
        from mdopt_backends.pycma_bounds import BoxedStrategy, FastBoundTransform

        options = {"bounds": [0.0, 1.0], "verbose": -9, "popsize": num_workers, "seed": 1}
        strategy = cma.CMAEvolutionStrategy
        if backends_box:
            options["BoundaryHandler"], strategy = FastBoundTransform, BoxedStrategy
        es = strategy(x0, SIGMA0, options)
        start = time.process_time()
        for _ in range(budget // num_workers):
            asked = es.ask()
            es.tell(asked, [float(np.sum((x - 0.375) ** 2)) for x in asked])
    else:
        return None
    return (time.process_time() - start) / budget


def nevergrad_rate(budget: int, optimizer: str, num_workers: int) -> float:
    # The same parametrization mdopt builds: one Array over the unit box.
    parametrization = ng.p.Array(init=np.full(len(PARAMS), 0.5), lower=0.0, upper=1.0)
    parametrization.random_state = np.random.RandomState(0)
    opt = ng.optimizers.registry[optimizer](parametrization=parametrization, budget=budget, num_workers=num_workers)
    start = time.perf_counter()
    for _ in range(budget // num_workers):
        asked = [opt.ask() for _ in range(num_workers)]
        for candidate in asked:
            opt.tell(candidate, float(np.sum((2.0 * candidate.value - 1.0 - 0.25) ** 2)))
    return budget / (time.perf_counter() - start)


def head_costs(budget: int, repeats: int, num_workers: int, backends: list[str], workdir: Path) -> None:
    """Milliseconds of head time per evaluation, per ``backend:name``, in the race car's 106 dimensions."""
    print(f"head CPU time per evaluation: 106 dimensions, budget {budget}, batch {num_workers}, median of {repeats}")
    head: dict[str, list[HeadSplit]] = {both: [] for both in backends}
    bare: dict[str, list[float]] = {both: [] for both in backends}
    boxed: list[float] = []  # pycma's bare loop with the backend's handling of the box
    with one_native_thread():  # as the head runs its loop (mdopt/run.py), the bare loops too
        for _ in range(repeats):  # the backends in turn within each repeat, as the VM's speed drifts
            for both in backends:
                backend, name = both.split(":")
                head[both].append(head_seconds(budget, backend, name, workdir, num_workers))
                floor = bare_seconds(budget, backend, num_workers) if name in ("CMA",) else None
                if floor is not None:
                    bare[both].append(floor)
                if backend == "pycma" and name == "CMA":
                    boxed.append(bare_seconds(budget, backend, num_workers, backends_box=True))
    print(f"{'backend:optimiser':<24}{'head':>10}{'bare ask/tell':>15}{'head / bare':>13}"
          f"{'cma in the run':>16}{'mdopt, loop':>13}{'other threads':>15}")
    for both in backends:
        floor = f"{1000.0 * statistics.median(bare[both]):>12.3f} ms" if bare[both] else f"{'-':>15}"
        ratio = (f"{statistics.median(h.total / b for h, b in zip(head[both], bare[both])):>13.2f}" if bare[both]
                 else f"{'':>13}")
        libraries = [h.library for h in head[both] if h.library is not None]
        library = f"{1000.0 * statistics.median(libraries):>13.3f} ms" if libraries else f"{'-':>16}"
        loop = statistics.median(h.loop_thread for h in head[both])
        others = statistics.median(h.other_threads for h in head[both])
        print(f"{both:<24}{1000.0 * statistics.median(h.total for h in head[both]):>7.3f} ms{floor}{ratio}{library}"
              f"{1000.0 * loop:>10.3f} ms{1000.0 * others:>12.3f} ms", flush=True)
    if boxed:
        print(f"pycma's bare ask/tell with the backend's handling of the box: {1000.0 * statistics.median(boxed):.3f} ms, "
              f"{statistics.median(r / b for r, b in zip(boxed, bare['pycma:CMA'])):.2f}× with cma's own")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=None, help="16000; 2400 with --head")
    parser.add_argument("--repeats", type=int, default=None, help="5; 3 with --head")
    parser.add_argument("--num-workers", type=int, default=None, help="8; 24 with --head")
    parser.add_argument("--optimizers", nargs="+", default=list(PAPER_SIX), help="Nevergrad names")
    parser.add_argument("--head", action="store_true", help="the head's time per evaluation, per backend")
    parser.add_argument("--backends", nargs="+", default=HEAD_BACKENDS, help="with --head: backend:name pairs")
    args = parser.parse_args()
    register_plugin(_Plugin(), "bench")
    if args.head:
        with tempfile.TemporaryDirectory() as tmp:
            head_costs(args.budget or 2400, args.repeats or 3, args.num_workers or 24, args.backends, Path(tmp))
        return
    args.budget, args.repeats, args.num_workers = args.budget or 16000, args.repeats or 5, args.num_workers or 8
    with tempfile.TemporaryDirectory() as tmp:
        workdir = Path(tmp)
        n = args.num_workers
        print(f"budget {args.budget}, num_workers {n}, serial executor, median of {args.repeats}")
        print(f"{'optimizer':<14}{'nevergrad alone':>18}{'mdopt, no tracking':>22}{'mdopt + MLflow':>18}{'ratio':>8}")
        for optimizer in args.optimizers:
            mdopt_rate(args.budget // 4, optimizer, "mlflow", workdir, n)  # warm-up: creates the store
            raw, bare, full = [], [], []
            for _ in range(args.repeats):
                raw.append(nevergrad_rate(args.budget, optimizer, n))
                bare.append(mdopt_rate(args.budget, optimizer, "none", workdir, n))
                full.append(mdopt_rate(args.budget, optimizer, "mlflow", workdir, n))
            ratio = statistics.median(f / r for f, r in zip(full, raw))
            print(f"{optimizer:<14}{statistics.median(raw):>14,.0f}/s {statistics.median(bare):>18,.0f}/s "
                  f"{statistics.median(full):>14,.0f}/s {ratio:>7.2f}", flush=True)


if __name__ == "__main__":
    main()
