"""Helpers shared by the core's tests: reading run directories and finding a test's processes."""

from __future__ import annotations

import csv
import os
import threading
import time
from pathlib import Path
from typing import Any

from mdopt.run import RunResult, run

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


def kill_when(process: Any, ready: Any, seconds: float) -> None:
    """SIGKILL ``process`` (a ``subprocess.Popen``) as soon as ``ready()`` holds, at most ``seconds`` on.

    Fails the test if the process ended first: a kill/resume test must kill a run mid-way.
    """
    deadline = time.monotonic() + seconds
    while not ready() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    assert process.poll() is None, "the run ended before it could be killed"
    process.kill()  # SIGKILL
    process.wait(timeout=60)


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


def _count_rows(run_dir: Path) -> int:
    try:
        return max(0, sum(1 for _ in open(run_dir / "history.csv")) - 1)
    except FileNotFoundError:
        return 0


class Background:
    """``run(config, run_dir)`` in a thread, so that the test can kill a worker (or a node) meanwhile."""

    def __init__(self, config: dict[str, Any], run_dir: Path) -> None:
        self.run_dir = run_dir
        self.result: RunResult | None = None
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(config,), daemon=True)
        self._thread.start()

    def _run(self, config: dict[str, Any]) -> None:
        try:
            self.result = run(config, self.run_dir)
        except BaseException as error:  # handed to the test in wait()
            self.error = error

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def rows(self) -> int:
        """Evaluations in the run's history.csv so far."""
        return _count_rows(self.run_dir)

    def wait_for_rows(self, count: int, timeout: float = 120) -> None:
        deadline = time.monotonic() + timeout
        while self.rows() < count and self.running and time.monotonic() < deadline:
            time.sleep(0.005)
        assert self.running, f"the run ended before it had {count} rows: {self.error!r}"

    def wait(self, timeout: float = 120) -> RunResult:
        self._thread.join(timeout)
        assert not self.running, "the run did not end"
        if self.error is not None:
            raise self.error
        assert self.result is not None
        return self.result
