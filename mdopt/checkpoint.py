"""Checkpoints: the loop's whole state after a generation, to resume a run exactly.

A checkpoint is a pickle (so it is trusted data: load only checkpoints you wrote) holding
the loop state (the optimiser with its RNG, counters, best, statistics), the tracker's run
id, and a fingerprint of the system and search
space. It is written atomically (write, then rename) after a generation once ``interval`` seconds
have passed since the last one (0: after every generation), and after the last one. The
history's rows are made durable first, so the history always holds at least the
checkpoint's evaluations; a resumed run runs again, identically, what came after it.

Nevergrad's archive of every point it was told grows with the run, and so does the time
to pickle it (about 25 ms after 1,000 evaluations of the race car, ten times that after
10,000). With a positive ``interval``, the wait between checkpoints therefore also grows
so that writing them takes at most ``MAX_SHARE`` of the run's time, as Ray Tune's
automatic experiment checkpointing does.
"""

from __future__ import annotations

import pickle
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ResumeError
from .loop import GenerationReport, LoopState, Observer
from .outputs import HistoryWriter, atomic_write
from .tracking.base import Tracker

CHECKPOINT = "checkpoint.pkl"
MAX_SHARE = 0.02  # of the wall time, spent writing checkpoints (when ``interval`` > 0)
_FORMAT = 1


@dataclass(frozen=True)
class Checkpoint:
    state: LoopState
    fingerprint: dict[str, Any]
    tracker_run_id: str | None
    format: int = _FORMAT


def fingerprint(config: Mapping[str, Any], space_description: Mapping[str, Any], core_keys: set[str]) -> dict[str, Any]:
    """What must not change between a run and its resumption: the system, its groups, the space, the seed."""
    return {
        "system": config.get("system"),
        "groups": {k: v for k, v in config.items() if k not in core_keys and isinstance(v, Mapping)},
        "space": dict(space_description),
        "seed": config.get("seed"),
        "num_workers": config.get("num_workers"),
        "optimizer": config.get("optimizer"),
    }


def differences(old: Any, new: Any, path: str = "") -> list[str]:
    """Every leaf where two nested configs differ, as ``path: old -> new``."""
    if isinstance(old, Mapping) and isinstance(new, Mapping):
        found: list[str] = []
        for key in list(old) + [k for k in new if k not in old]:
            child = f"{path}.{key}" if path else str(key)
            found += differences(old.get(key, "<absent>"), new.get(key, "<absent>"), child)
        return found
    return [] if old == new else [f"{path}: {old!r} -> {new!r}"]


def load(run_dir: Path) -> Checkpoint:
    path = run_dir / CHECKPOINT
    if not path.is_file():
        raise ResumeError(f"no checkpoint to resume in {run_dir} (expected {CHECKPOINT})")
    try:
        checkpoint = pickle.loads(path.read_bytes())
    except Exception as error:
        raise ResumeError(f"cannot read checkpoint {path}: {type(error).__name__}: {error}") from None
    if not isinstance(checkpoint, Checkpoint) or checkpoint.format != _FORMAT:
        raise ResumeError(f"{path} is not a checkpoint this version of mdopt can resume")
    return checkpoint


class Checkpointer(Observer):
    """Saves checkpoints as the run goes; observes after the history and tracker observers."""

    def __init__(
        self, run_dir: Path, fingerprint: dict[str, Any], tracker: Tracker, history: HistoryWriter, interval: float,
    ) -> None:
        self.run_dir = run_dir
        self.fingerprint = fingerprint
        self.tracker = tracker
        self.history = history
        self.interval = interval
        self.enabled = True
        self._last = time.monotonic()
        self._wait = interval

    def save(self, state: LoopState) -> None:
        started = time.monotonic()
        self.history.sync()
        if self.enabled:
            try:
                data = pickle.dumps(Checkpoint(state, self.fingerprint, self.tracker.run_id),
                                    protocol=pickle.HIGHEST_PROTOCOL)
            except Exception as error:  # pickle raises whatever the object does
                # Some optimisers hold threads or handles (Nevergrad's recast ones): run on, say so once.
                self.enabled = False
                print(f"mdopt: this optimiser cannot be checkpointed ({type(error).__name__}: {error}); "
                      "the run goes on without checkpoints and cannot be resumed", file=sys.stderr)
            else:
                # A write that fails (a full disk) ends the run, and the last good checkpoint stays.
                atomic_write(self.run_dir / CHECKPOINT, data)
        self._last = time.monotonic()
        if self.interval > 0:
            self._wait = max(self.interval, (self._last - started) / MAX_SHARE)

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        # The run saves the last one itself. One saved before the tracker's run is open names no
        # run: the tracker finds it by the run's directory when resuming.
        if time.monotonic() - self._last >= self._wait:
            self.save(state)
