"""The tracker seam. A tracker is an observer of the loop that also opens and closes a run."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..loop import Observer
from ..stats import GenerationStats


@dataclass(frozen=True)
class RunInfo:
    """What a tracker needs to open (or reopen, when resuming) a run."""

    experiment: str
    run_name: str
    params: Mapping[str, str]
    tags: Mapping[str, str]
    resume_id: str | None = None
    #: Continuing a run directory: its tracker's run is ``resume_id``, or, if its checkpoint was saved
    #: before that run was open, the one the tracker finds by the directory (``tags["run_dir"]``).
    resuming: bool = False


class Tracker(Observer):
    """Opens a run in ``start``, takes generations as an observer, closes it in ``finish``."""

    #: The tracker's own id for the run, once started (kept in checkpoints to resume it).
    run_id: str | None = None
    #: Where a person can look at the run, for the end-of-run summary.
    location: str = ""

    def start(self, info: RunInfo) -> None:
        """Called once before the first generation. It may open the run in the background, for
        the loop need not wait for it; then :meth:`opened` says when it is done."""

    def opened(self, wait: bool = True) -> bool:
        """Whether the run is open and ``run_id`` final, after waiting for it if ``wait``.

        Checkpoints keep ``run_id``; one saved before the run is open keeps None (see
        ``RunInfo.resuming``). An error in opening the run is raised here (and by the observer's
        next generation).
        """
        return True

    def catch_up(self, stats: Sequence[GenerationStats]) -> None:
        """Called on resuming, before the first new generation, with the statistics of every
        generation so far: log those the interrupted process had not yet sent."""

    def finish(self, status: str, artifacts: Sequence[Path] = ()) -> None:
        """Called once at the end with FINISHED, FAILED or KILLED, also after an error."""


@dataclass
class NullTracker(Tracker):
    """``tracking=none``: keep nothing beyond the run directory."""

    run_id: str | None = field(default=None)
