"""The run directory's files, written as the run goes.

``history.csv`` gets one row per evaluation, appended and flushed after every generation,
so a crash of the process loses at most the generation in flight (``sync`` makes the rows
durable against power loss too; checkpoints call it). ``best.yaml`` is replaced atomically
(write, then rename) whenever the best candidate improves.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any

import yaml

from .loop import Evaluation, GenerationReport, LoopState, Observer
from .space import SearchSpace

# libyaml's emitter when PyYAML has it (same text, five times faster for a 100-element vector)
SafeDumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
HISTORY = "history.csv"
BEST = "best.yaml"
TIMING_COLUMNS = ("wall_time",)


def atomic_write(path: Path, data: bytes) -> None:
    """Replace ``path`` with ``data`` so that readers see the old file or the new one, never half."""
    temporary = path.with_name(f".{path.name}.tmp")
    with open(temporary, "wb") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def _flag(value: bool) -> str:
    return "true" if value else "false"


class HistoryWriter(Observer):
    """Appends every generation's evaluations to ``history.csv``."""

    def __init__(self, path: Path, space: SearchSpace, metrics: Sequence[str], keep: int = 0) -> None:
        """Start ``path`` afresh, or, resuming, keep its first ``keep`` rows and append after them."""
        self.path = path
        self.space = space
        self.metrics = tuple(metrics)
        self.columns = (
            ["generation", "index", *space.columns(), "objective", "loss", "feasible", "failed", "reason"]
            + list(self.metrics)
            + ["seed", *TIMING_COLUMNS]
        )
        kept = self._existing_rows(keep) if keep else []
        self._handle: IO[str] = open(path, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._handle)
        self._writer.writerow(self.columns)
        self._writer.writerows(kept)
        self.sync()

    def _existing_rows(self, keep: int) -> list[list[str]]:
        from .errors import ResumeError

        try:
            with open(self.path, newline="", encoding="utf-8") as handle:
                rows = list(csv.reader(handle))
        except OSError as error:
            raise ResumeError(f"cannot read {self.path} to resume: {error}") from None
        if not rows or rows[0] != self.columns:
            raise ResumeError(f"{self.path} does not have the columns of this run; cannot resume")
        if len(rows) - 1 < keep:
            raise ResumeError(f"{self.path} has {len(rows) - 1} rows but the checkpoint needs {keep}")
        return rows[1 : keep + 1]  # rows past the checkpoint belong to a generation that is run again

    def row(self, evaluation: Evaluation) -> list[Any]:
        """The row's cells; ``csv`` writes a Python float as its shortest exact text (``repr``)."""
        candidate, outcome = evaluation.candidate, evaluation.outcome
        metrics = [outcome.metrics.get(name, math.nan) for name in self.metrics]
        return [
            candidate.generation, candidate.index, *self.space.row(candidate.params), outcome.objective,
            evaluation.loss, _flag(outcome.feasible), _flag(outcome.failed), outcome.reason, *metrics, candidate.seed,
            outcome.wall_time,
        ]

    def sync(self) -> None:
        """Push the rows written so far to the disk itself."""
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        self._writer.writerows(self.row(e) for e in report.evaluations)
        self._handle.flush()

    def close(self) -> None:
        if not self._handle.closed:
            self._handle.close()


def best_document(space: SearchSpace, best: Evaluation, extra: dict[str, Any]) -> dict[str, Any]:
    """The content of ``best.yaml``: the best candidate by subspace, its objective and metrics."""
    outcome, candidate = best.outcome, best.candidate
    return {
        **extra,
        "objective": outcome.objective,
        "generation": candidate.generation,
        "index": candidate.index,
        "seed": candidate.seed,
        "params": space.by_subspace(candidate.params),
        "metrics": {k: float(v) for k, v in outcome.metrics.items()},
    }


class BestWriter(Observer):
    """Keeps ``best.yaml`` equal to the best feasible candidate so far."""

    def __init__(self, path: Path, space: SearchSpace, extra: dict[str, Any]) -> None:
        self.path = path
        self.space = space
        self.extra = extra

    def write(self, best: Evaluation) -> None:
        text = yaml.dump(best_document(self.space, best, self.extra), Dumper=SafeDumper, sort_keys=False)
        atomic_write(self.path, text.encode())

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        if report.improved and report.best is not None:
            self.write(report.best)
