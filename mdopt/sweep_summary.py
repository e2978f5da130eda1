"""A sweep's jobs as a person follows them: each one's place ("job 2/6") and, once all have
run, one table comparing them."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class JobSummary:
    """One finished job of a sweep: its overrides, best objective, feasible share, time, directory."""

    number: int
    overrides: tuple[str, ...]
    best: float | None
    feasible_share: float
    seconds: float
    run_dir: Path
    status: str


def job_label(number: int, total: int) -> str:
    """``job 2/6`` for the second of six jobs (``number`` counts from 0, as Hydra's job.num)."""
    return f"job {number + 1}/{total}"


def table(jobs: Sequence[JobSummary], launch_dir: Path) -> str:
    """The jobs as an aligned text table, one row each, in the order they ran; the overrides
    shown are those that differ between jobs, the directories relative to ``launch_dir``."""
    common = set.intersection(*(set(job.overrides) for job in jobs)) if len(jobs) > 1 else set()
    header = ("job", "overrides", "best", "feasible", "time", "status", "directory")
    rows = [
        (
            str(job.number + 1), " ".join(o for o in job.overrides if o not in common) or "-", "-" if job.best is None else f"{job.best:.6g}",
            f"{job.feasible_share:.0%}" if math.isfinite(job.feasible_share) else "-", _seconds(job.seconds),
            job.status.lower(), _relative(job.run_dir, launch_dir),
        )
        for job in jobs
    ]
    widths = [max(len(row[i]) for row in (header, *rows)) for i in range(len(header))]
    lines = ["  ".join(cell.ljust(width) for cell, width in zip(row, widths)).rstrip() for row in (header, *rows)]
    lines.insert(1, "  ".join("-" * width for width in widths))
    return "\n".join([f"sweep of {len(jobs)} jobs:", *lines])


def _relative(path: Path, base: Path) -> str:
    try:
        return str(path.resolve().relative_to(base.resolve()))
    except ValueError:  # elsewhere
        return str(path)


def _seconds(seconds: float) -> str:
    minutes, rest = divmod(seconds, 60)
    return f"{int(minutes)}m{rest:04.1f}s" if minutes else f"{rest:.1f}s"
