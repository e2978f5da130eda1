"""A study's points evaluated on the run's executor, each outcome appended to a CSV as it comes.

A study is a numbered list of points of the unit box, its design. Point ``i`` is evaluated
as the candidate of index ``i`` whose seed derives from the study's seed and ``i`` only, so
every outcome is the same whatever the executor, the worker count or the order the workers
finish in. Outcomes go into ``STEM_trials.csv`` in design order as they come back; a rerun
with the same design keeps those rows and evaluates only the rest, so an interrupted study
resumes. ``STEM_design.yaml`` records what the design was made from; a rerun whose design
differs is refused rather than mixing two studies in one file.
"""

from __future__ import annotations

import csv
import math
import sys
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, TextIO

import numpy as np
import yaml

from ..checkpoint import differences
from ..errors import ConfigError
from ..loop import candidate_seed, loss_of
from ..outputs import atomic_write
from ..registry import registry
from ..system import Candidate, Outcome
from .source import RunSource

COLUMNS = ("index", "feasible", "failed", "objective", "loss", "reason")
_PLAIN_EVERY = 2.0  # seconds between progress lines when not on a terminal


@dataclass(frozen=True)
class Design:
    """The points to evaluate, in order, and a plain description of what made them."""

    points: np.ndarray
    identity: Mapping[str, Any]


@dataclass(frozen=True)
class Trial:
    """One evaluated point: ``loss`` is what an optimiser would have been told for it."""

    index: int
    feasible: bool
    failed: bool
    objective: float
    loss: float
    reason: str


def evaluate(source: RunSource, design: Design, out_dir: Path, stem: str, seed: int, progress: str) -> list[Trial]:
    """Every point's trial, evaluating only those ``out_dir`` does not hold yet."""
    out_dir.mkdir(parents=True, exist_ok=True)
    _check_design(out_dir / f"{stem}_design.yaml", design)
    path = out_dir / f"{stem}_trials.csv"
    done = {t.index: t for t in _read(path) if t.index < len(design.points)}
    todo = [i for i in range(len(design.points)) if i not in done]
    with open(path, "w", newline="", encoding="utf-8") as handle:  # rewritten: drops a row torn by a kill
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        writer.writerows(_row(t) for t in sorted(done.values(), key=lambda t: t.index))
        handle.flush()
        if todo:
            meter = _Meter(len(design.points), progress)
            for trial in _run(source, design, todo, seed):
                writer.writerow(_row(trial))
                handle.flush()
                done[trial.index] = trial
                meter.update(len(done))
    return [done[i] for i in range(len(design.points))]


def _run(source: RunSource, design: Design, todo: list[int], seed: int) -> Iterator[Trial]:
    """The trials of ``todo``, in its order, on a fresh executor of the run's kind."""
    prepared = source.prepared
    executor_config = prepared.config["executor"]
    executor = registry().executor(str(executor_config["name"])).build(executor_config, prepared.settings.num_workers)
    try:
        executor.start(prepared.setup.make_evaluator)
        chunk = 4 * max(1, executor.parallelism)  # enough to keep every worker busy between reads
        for start in range(0, len(todo), chunk):
            indices = todo[start : start + chunk]
            for index in indices:
                params = source.space.decode(design.points[index])
                executor.submit(Candidate(index, 0, params, candidate_seed(seed, index)))
            for index, outcome in zip(indices, executor.results(), strict=True):
                yield _trial(index, outcome, prepared.settings.penalty)
    finally:
        executor.close()


def _trial(index: int, outcome: Outcome, penalty: float) -> Trial:
    return Trial(index, outcome.feasible, outcome.failed, outcome.objective, loss_of(outcome, penalty), outcome.reason)


def _row(trial: Trial) -> list[Any]:
    flag = {True: "true", False: "false"}
    return [trial.index, flag[trial.feasible], flag[trial.failed], trial.objective, trial.loss, trial.reason]


def _read(path: Path) -> list[Trial]:
    """The complete rows of an earlier attempt (none if there was none)."""
    if not path.is_file():
        return []
    trials = []
    with open(path, newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            try:
                trials.append(Trial(int(row["index"]), row["feasible"] == "true", row["failed"] == "true",
                                    float(row["objective"]), float(row["loss"]), row["reason"] or ""))
            except (KeyError, TypeError, ValueError):
                continue  # the last row of a killed study may be half written
    return trials


def _check_design(path: Path, design: Design) -> None:
    identity = yaml.safe_load(yaml.safe_dump(dict(design.identity)))
    if path.is_file():
        earlier = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        changed = differences(earlier, identity)
        if changed:
            raise ConfigError(
                f"{path.parent} holds a different study ({'; '.join(changed[:3])}); choose another --out or remove it"
            )
        return
    atomic_write(path, yaml.safe_dump(identity, sort_keys=False).encode())


class _Meter:
    """Evaluations done out of the total: one updating line on a terminal, a line every few seconds otherwise."""

    def __init__(self, total: int, mode: str, stream: TextIO | None = None) -> None:
        self.stream: IO[str] = stream or sys.stderr
        self.total = total
        self.enabled = mode != "none"
        self.live = mode == "live" or (mode == "auto" and self.stream.isatty())
        # From the first outcome on, so that the rate leaves out starting the workers.
        self.started: float | None = None
        self.first = 0
        self.last = -math.inf

    def update(self, done: int) -> None:
        now = time.monotonic()
        if self.started is None:
            self.started, self.first = now, done
        finished = done >= self.total
        if not self.enabled or (not finished and now - self.last < (0.2 if self.live else _PLAIN_EVERY)):
            return
        self.last = now
        rate = f"{(done - self.first) / (now - self.started):,.1f} evals/s" if done > self.first else ""
        line = f"sensitivity: {done:>7}/{self.total} evaluations  {rate}"
        self.stream.write(("\r\033[K" + line + ("\n" if finished else "")) if self.live else line + "\n")
        self.stream.flush()
