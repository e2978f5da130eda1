"""Helpers shared by the core's tests: reading run directories and finding a test's processes."""

from __future__ import annotations

import csv
import os
import time
from pathlib import Path

#: An environment variable each test run sets to its own value; every process it starts inherits it.
MARK = "MDOPT_TEST_MARK"


def history_rows(run_dir: Path) -> list[dict[str, str]]:
    """history.csv as one dict per evaluation."""
    with open(run_dir / "history.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def history_without_times(run_dir: Path) -> list[list[str]]:
    """history.csv without its wall-time column: what must be identical between equivalent runs."""
    with open(run_dir / "history.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    drop = rows[0].index("wall_time")
    return [row[:drop] + row[drop + 1 :] for row in rows]


def run_dir(cwd: Path) -> Path:
    """The one run directory under ``cwd/outputs``."""
    (found,) = {p.parent for p in (cwd / "outputs").glob("*/*/history.csv")}
    return found


def rows_in(cwd: Path) -> int:
    """Evaluations written so far by the run under ``cwd/outputs`` (0 before it starts)."""
    found = list((cwd / "outputs").glob("*/*/history.csv"))
    return max(0, sum(1 for _ in open(found[0])) - 1) if found else 0


def marked(mark: str) -> dict[int, str]:
    """Live processes other than this one whose environment holds ``MARK=mark``: pid -> command line."""
    needle = f"{MARK}={mark}".encode()
    found: dict[int, str] = {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            with open(f"/proc/{entry.name}/environ", "rb") as handle:
                if needle not in handle.read().split(b"\0"):
                    continue  # a zombie's environment reads empty, so it is not counted either
            with open(f"/proc/{entry.name}/cmdline", "rb") as handle:
                found[int(entry.name)] = handle.read().replace(b"\0", b" ").decode(errors="replace").strip()
        except OSError:
            continue
    return found


class SlowToPickle:
    """An object that takes ``seconds`` to pickle, standing in for a large optimiser state."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds

    def __reduce__(self) -> tuple[type, tuple[float]]:
        time.sleep(self.seconds)
        return SlowToPickle, (self.seconds,)
