"""The progress display, as a person sees it: a bar on a terminal (a real pty), log lines in a
pipe, and a sweep's job numbers and closing table."""

from __future__ import annotations

import fcntl
import os
import pty
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest

MDOPT = str(Path(sys.executable).with_name("mdopt"))
ENV = {**os.environ, "HYDRA_FULL_ERROR": "0"}


def _on_a_terminal(cwd: Path, *args: str, timeout: float = 120) -> tuple[int, str]:
    """Run mdopt with stdout and stderr on a pseudo-terminal of 120 columns; its exit code and output."""
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    process = subprocess.Popen([MDOPT, *args], cwd=cwd, env=ENV, stdin=follower, stdout=follower, stderr=follower)
    os.close(follower)
    output = b""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([leader], [], [], 0.5)
        if ready:
            try:
                data = os.read(leader, 65536)
            except OSError:  # the other end closed: the process exited
                break
            if not data:
                break
            output += data
        elif process.poll() is not None:
            break
    os.close(leader)
    return process.wait(timeout=30), output.decode()


@pytest.mark.slow
@pytest.mark.e2e
def test_on_a_terminal_a_bar_shows_evaluations_time_rate_best_and_feasible_share(tmp_path):
    code, output = _on_a_terminal(tmp_path, "system=uav_stub", "budget=24", "tracking=none")
    assert code == 0, output
    frames = output.split("\r")
    final = next(f for f in frames if "24/24 [" in f)
    assert final.lstrip().startswith("100%|") and "█" in final
    # elapsed<remaining, rate, then the generation, best so far and the feasible share
    assert "<00:00, " in final and " evals/s, gen 2  best " in final and "  feasible " in final and "%]" in final
    assert any("8/24 [" in f for f in frames)  # redrawn in place, generation by generation


@pytest.mark.slow
@pytest.mark.e2e
def test_without_a_terminal_plain_lines_say_the_same(tmp_path):
    done = subprocess.run([MDOPT, "system=uav_stub", "budget=24", "tracking=none"], cwd=tmp_path, env=ENV,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "\r" not in done.stderr and "█" not in done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("gen ")]
    assert lines, done.stderr
    last = lines[-1].split()
    assert last[:4] == ["gen", "2", "evals", "24/24"] and last[4] == "best"
    assert "feasible" in last and "evals/s" in last and "elapsed" in last and last[-2:] == ["eta", "00:00"]


@pytest.mark.slow
@pytest.mark.e2e
def test_a_sweep_numbers_its_jobs_and_ends_with_a_table_of_them(tmp_path):
    done = subprocess.run(
        [MDOPT, "-m", "system=uav_stub", "seed=0,1", "budget=16", "tracking=none", "progress=plain"],
        cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=240,
    )
    assert done.returncode == 0, done.stderr
    assert any(line.startswith("job 1/2  gen ") for line in done.stderr.splitlines()), done.stderr
    assert any(line.startswith("job 2/2  gen ") for line in done.stderr.splitlines()), done.stderr
    table = done.stdout[done.stdout.index("sweep of 2 jobs:"):].splitlines()[1:]
    assert table[0].split() == ["job", "overrides", "best", "feasible", "time", "status", "directory"]
    rows = [line.split() for line in table[2:]]
    assert [row[:2] for row in rows] == [["1", "seed=0"], ["2", "seed=1"]]
    for row in rows:
        float(row[2])  # the best objective
        assert row[3].endswith("%") and row[5] == "finished"
        assert (tmp_path / row[6] / "history.csv").is_file()
