"""Where a worker's time goes in the paper's run: evaluating, or waiting, and waiting for what.

The race car's run of ``bench_executors.py`` (Spielberg, pure pursuit, CMA, num_workers=24,
tracking off), with one worker and with two, on ``local`` processes and ``ray`` actors. Each
evaluation is stamped by its worker (``time.monotonic``, one clock for every process of the
machine, and the thread's CPU time), and the head stamps the end of every generation. Over
every generation but the first, each worker's time is split into:

- **evaluating** (its CPU time, and the wall time beyond it: waiting for a core while the
  head or another process had it);
- **first**: from the end of the last generation to its first evaluation of this one (the
  head asking and sending, the candidate's trip);
- **gaps**: between two of its evaluations in one generation (its queue ran dry);
- **barrier**: from its last evaluation of the generation to the generation's last (the
  other worker still evaluating);
- **after**: from the generation's last evaluation to the generation's end (the trip back,
  the last tells, statistics and the observers).

Each share is a median over ``--repeats`` runs of the worker's loop time, summed over the
workers. Beside it, the median evaluation's wall and CPU time with one worker and with two
(how much the two simulators slow each other), and each worker's first evaluation (which
pays for whatever its evaluator leaves to its first call, a kernel's compilation say).

    python benchmarks/bench_timeline.py [--budget 960] [--repeats 3] [--executors local ray]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import tempfile
import time
from collections import defaultdict
from itertools import pairwise
from pathlib import Path
from typing import Any

from bench_executors import ONE_AND_TWO, RACECAR, compose

from mdopt.loop import GenerationReport, LoopState, Observer
from mdopt.run import close_run, drive, open_run, prepare
from mdopt.system import Candidate, Evaluator, EvaluatorFactory, Outcome

STAMPS = ("t_start", "t_end", "cpu", "pid")
PARTS = ("evaluating", "waiting for a core", "first", "gaps", "barrier", "after")


class Stamped:
    """A factory of evaluators that stamp each evaluation with its start, end, CPU time and process."""

    def __init__(self, make_evaluator: EvaluatorFactory) -> None:
        self.make_evaluator = make_evaluator

    def __call__(self) -> Evaluator:
        return StampedEvaluator(self.make_evaluator())


class StampedEvaluator:
    def __init__(self, inner: Evaluator) -> None:
        self.inner = inner
        self.pid = float(os.getpid())

    def evaluate(self, candidate: Candidate) -> Outcome:
        start, cpu = time.monotonic(), time.thread_time()
        outcome = self.inner.evaluate(candidate)
        stamps = {"t_start": start, "t_end": time.monotonic(), "cpu": time.thread_time() - cpu, "pid": self.pid}
        return dataclasses.replace(outcome, metrics={**outcome.metrics, **stamps})


class Ends(Observer):
    """Each generation's end on the head's clock, and its evaluations' stamps."""

    def __init__(self) -> None:
        self.ends: list[float] = []
        self.stamps: list[list[dict[str, float]]] = []

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        self.ends.append(time.monotonic())
        self.stamps.append([dict(e.outcome.metrics) for e in report.evaluations])


def timeline(config: dict[str, Any], executor: dict[str, Any], workdir: Path) -> Ends:
    """Run ``config`` on ``executor`` with stamped evaluations; what the head saw."""
    prepared = prepare({**config, "executor": executor})
    setup = prepared.setup
    prepared = dataclasses.replace(prepared, setup=dataclasses.replace(
        setup, make_evaluator=Stamped(setup.make_evaluator), metrics=(*setup.metrics, *STAMPS)))
    ends = Ends()
    opened = open_run(prepared, Path(tempfile.mkdtemp(dir=workdir)), workdir)
    opened.observers.append(ends)
    try:
        drive(opened)
    finally:
        close_run(opened)
    return ends


def first_evaluations(ends: Ends) -> list[float]:
    """Each worker's first evaluation, wall time."""
    firsts: dict[float, dict[str, float]] = {}
    for stamps in ends.stamps:
        for s in stamps:
            if s["pid"] not in firsts or s["t_start"] < firsts[s["pid"]]["t_start"]:
                firsts[s["pid"]] = s
    return [s["t_end"] - s["t_start"] for s in firsts.values()]


def split(ends: Ends) -> tuple[dict[str, float], float, list[float], list[float], list[float]]:
    """The workers' time by part (seconds, summed over the workers), the loop's time, and the
    evaluations' wall and CPU times, over every generation but the first; each worker's first evaluation."""
    parts: dict[str, float] = defaultdict(float)
    walls, cpus = [], []
    workers = {s["pid"] for stamps in ends.stamps[1:] for s in stamps}
    for before, end, stamps in zip(ends.ends, ends.ends[1:], ends.stamps[1:], strict=False):
        last = max(s["t_end"] for s in stamps)
        parts["after"] += (end - last) * len(workers)
        for pid in workers:
            mine = sorted((s for s in stamps if s["pid"] == pid), key=lambda s: s["t_start"])
            if not mine:  # it took nothing this generation
                parts["barrier"] += last - before
                continue
            parts["first"] += mine[0]["t_start"] - before
            parts["gaps"] += sum(b["t_start"] - a["t_end"] for a, b in pairwise(mine))
            parts["barrier"] += last - mine[-1]["t_end"]
            for s in mine:
                wall = s["t_end"] - s["t_start"]
                parts["evaluating"] += s["cpu"]
                parts["waiting for a core"] += wall - s["cpu"]
                walls.append(wall)
                cpus.append(s["cpu"])
    return parts, ends.ends[-1] - ends.ends[0], walls, cpus, first_evaluations(ends)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=960)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--executors", nargs="+", default=["local", "ray"], choices=list(ONE_AND_TWO))
    args = parser.parse_args()
    config = compose([*RACECAR, f"budget={args.budget}"])
    print(f"{os.cpu_count()} CPUs; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"racecar spielberg pure_pursuit CMA, budget {args.budget}, num_workers 24; every generation but the "
          f"first; medians of {args.repeats}, one and two workers in turn")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.executors:
            runs: dict[int, list[tuple[dict[str, float], float, list[float], list[float], list[float]]]] = \
                defaultdict(list)
            for executor in ONE_AND_TWO[name]:
                timeline(config, executor, Path(tmp))  # warm-up: numba's and the OS's caches
            for _ in range(args.repeats):
                for count, executor in enumerate(ONE_AND_TWO[name], start=1):
                    runs[count].append(split(timeline(config, executor, Path(tmp))))
            for count, measured in runs.items():
                loop = statistics.median(m[1] for m in measured)
                shares = {p: statistics.median(m[0][p] / (m[1] * count) for m in measured) for p in PARTS}
                wall = statistics.median(statistics.median(m[2]) for m in measured)
                cpu = statistics.median(statistics.median(m[3]) for m in measured)
                first = statistics.median(t for m in measured for t in m[4])
                print(f"\n{name}, {count} worker{'s' if count > 1 else ''}: loop {loop:.2f} s; "
                      f"an evaluation {wall * 1e3:.2f} ms wall, {cpu * 1e3:.2f} ms CPU (medians); "
                      f"a worker's first {first * 1e3:.1f} ms")
                for part in PARTS:
                    print(f"   {part:<20}{shares[part]:>7.1%}")
                print(f"   {'(sum)':<20}{sum(shares.values()):>7.1%}", flush=True)
    print(f"\nload average at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
