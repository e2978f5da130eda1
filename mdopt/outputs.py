"""The run directory's files, written as the run goes.

``history.csv`` gets one row per evaluation, appended after every generation in one
write, and cut back to whole rows if that write fails (a full disk). The rows are formatted
(:mod:`mdopt.csvtext`, the bytes ``csv`` writes, its floats in bulk) and written by a thread
of the head, while the loop goes on with the next generation: the head mostly waits for its
workers, which leaves the thread the time. A crash of the process loses at most the generation in flight and the one being
written (``sync`` waits for the thread and makes the rows durable against power loss too;
checkpoints call it, so the history always holds the checkpoint's rows). ``best.yaml`` is replaced atomically
(write, then rename) when the best candidate has improved, at most once per checkpoint interval
(an improvement can come every generation, and each write costs a YAML dump and an ``fsync``),
and at the end.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
import queue
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import yaml

from .csvtext import csv_bytes, csv_columns
from .errors import StorageError
from .loop import Evaluation, GenerationReport, LoopState, Observer
from .space import SearchSpace

# libyaml's emitter when PyYAML has it (same text, five times faster for a 100-element vector)
SafeDumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
HISTORY = "history.csv"
BEST = "best.yaml"
TIMING_COLUMNS = ("wall_time",)
_WRITES = itertools.count()  # numbers this process's temporary files


def atomic_write(path: Path, data: bytes) -> None:
    """Replace ``path`` with ``data`` so that readers see the old file or the new one, never half.

    The temporary file's name is unique, so processes writing the same path never share one;
    it is removed whatever happens, and a failure (a full disk) leaves ``path`` as it was.
    """
    temporary = path.with_name(f".{path.name}.{os.getpid()}-{next(_WRITES)}.tmp")
    try:
        with open(temporary, "xb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except OSError as error:
        raise StorageError.of(error, f"writing {path}") from None
    finally:
        temporary.unlink(missing_ok=True)


def _flag(value: bool) -> str:
    return "true" if value else "false"


class HistoryWriter(Observer):
    """Appends every generation's evaluations to ``history.csv``."""

    def __init__(
        self, path: Path, space: SearchSpace, metrics: Sequence[str], keep: int = 0, constraints: Sequence[str] = (),
    ) -> None:
        """Start ``path`` afresh, or, resuming, keep its first ``keep`` rows and append after them.

        ``constraints`` names the run's constrained metrics: each gets a ``violation.NAME`` column
        at the end (0 within its bounds), so a run without constraints has the columns it always had.
        """
        self.path = path
        self.space = space
        self.metrics = tuple(metrics)
        self.constrained = bool(constraints)
        self.columns = (
            ["generation", "index", *space.columns(), "objective", "loss", "feasible", "failed", "reason"]
            + list(self.metrics)
            + ["seed", *TIMING_COLUMNS]
            + [f"violation.{name}" for name in constraints]
        )
        kept = self._existing_rows(keep) if keep else []
        start = csv_bytes([self.columns, *kept])
        atomic_write(path, start)  # the kept rows stay if this fails (a full disk)
        try:
            # Unbuffered: each generation's rows go down in one write, so none is half kept in a buffer.
            self._handle: BinaryIO = open(path, "ab", buffering=0)
        except OSError as error:
            raise StorageError.of(error, f"writing {path}") from None
        self._size = len(start)  # bytes of whole rows in the file
        # Generations' evaluations to write, in order (None: stop); the thread starts with the first.
        self._queue: queue.Queue[tuple[Evaluation, ...] | None] = queue.Queue()
        self._thread: threading.Thread | None = None
        self._error: Exception | None = None  # what the thread met, raised in the loop's thread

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

    def columns_of(self, evaluations: Sequence[Evaluation]) -> list[np.ndarray | list[Any]]:
        """A generation's cells, column by column, in the order of :attr:`columns`; its parameters in one
        float matrix where the space allows (:meth:`SearchSpace.rows`), which ``csv_columns`` writes as its
        elements, as ``csv`` writes floats."""
        candidates = [e.candidate for e in evaluations]
        outcomes = [e.outcome for e in evaluations]
        params = self.space.rows([c.params for c in candidates])
        columns: list[np.ndarray | list[Any]] = [
            [c.generation for c in candidates], [c.index for c in candidates],
            *([params] if isinstance(params, np.ndarray) else [list(cells) for cells in zip(*params, strict=True)]),
            [o.objective for o in outcomes], [e.loss for e in evaluations],
            [_flag(o.feasible) for o in outcomes], [_flag(o.failed) for o in outcomes], [o.reason for o in outcomes],
            *([o.metrics.get(name, math.nan) for o in outcomes] for name in self.metrics),
            [c.seed for c in candidates], [o.wall_time for o in outcomes],
        ]
        if self.constrained:
            columns += [list(cells) for cells in zip(*(e.violations for e in evaluations), strict=True)]
        return columns

    def _append(self, evaluations: Sequence[Evaluation]) -> None:
        """Append a generation's rows whole; on a failure (a full disk) cut the file back to the rows before them."""
        data = memoryview(csv_columns(self.columns_of(evaluations)))
        try:
            written = 0
            while written < len(data):
                written += self._handle.write(data[written:]) or 0
        except OSError as error:
            os.ftruncate(self._handle.fileno(), self._size)
            os.lseek(self._handle.fileno(), self._size, os.SEEK_SET)
            raise StorageError.of(error, f"writing {self.path}") from None
        self._size += len(data)

    def _write(self) -> None:
        """The writing thread: append each generation's rows until told to stop; after an error, drop them."""
        while (evaluations := self._queue.get()) is not None:
            try:
                if self._error is None:
                    self._append(evaluations)
            except Exception as error:  # a full disk, or a bug: the loop's thread raises it
                self._error = error
            finally:
                self._queue.task_done()
        self._queue.task_done()

    def _raise_error(self) -> None:
        if self._error is not None:
            raise self._error

    def sync(self) -> None:
        """Wait until every generation handed over is written, and push the rows to the disk itself."""
        self._queue.join()
        self._raise_error()
        try:
            os.fsync(self._handle.fileno())
        except OSError as error:
            raise StorageError.of(error, f"writing {self.path}") from None

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        self._raise_error()  # a write of an earlier generation failed: stop the run now
        if self._thread is None:
            self._thread = threading.Thread(target=self._write, name="mdopt-history", daemon=True)
            self._thread.start()
        self._queue.put(report.evaluations)

    def close(self) -> None:
        """Write what is handed over, stop the thread and close the file; safe to call twice."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        if not self._handle.closed:
            self._handle.close()


def best_document(space: SearchSpace, best: Evaluation, extra: dict[str, Any]) -> dict[str, Any]:
    """The content of ``best.yaml``: ``extra`` (the run's system, optimiser and seed), then the
    best candidate's objective, place, own seed (``candidate_seed``), parameters by subspace and metrics."""
    outcome, candidate = best.outcome, best.candidate
    return {
        **extra,
        "objective": outcome.objective,
        "generation": candidate.generation,
        "index": candidate.index,
        "candidate_seed": candidate.seed,
        "params": space.by_subspace(candidate.params),
        "metrics": {k: float(v) for k, v in outcome.metrics.items()},
    }


class BestWriter(Observer):
    """Keeps ``best.yaml`` equal to the best feasible candidate so far, at most ``interval`` seconds behind."""

    def __init__(self, path: Path, space: SearchSpace, extra: dict[str, Any], interval: float = 0.0) -> None:
        self.path = path
        self.space = space
        self.extra = extra
        self.interval = interval
        self._pending: Evaluation | None = None  # a better candidate than the file's
        self._last = -math.inf

    def write(self, best: Evaluation) -> None:
        text = yaml.dump(best_document(self.space, best, self.extra), Dumper=SafeDumper, sort_keys=False)
        atomic_write(self.path, text.encode())
        self._pending, self._last = None, time.monotonic()

    def flush(self) -> None:
        """Write the best candidate if the file is behind it; the run calls this at its end."""
        if self._pending is not None:
            self.write(self._pending)

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        if report.improved and report.best is not None:
            self._pending = report.best
        if time.monotonic() - self._last >= self.interval:
            self.flush()
