"""The backends through the `mdopt` command: every option runs, executors agree, SIGKILL then
``resume=`` gives the uninterrupted run, bad settings give one line and exit 2."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.e2e, pytest.mark.slow]  # the mdopt command in subprocesses

MDOPT = str(Path(sys.executable).with_name("mdopt"))
COMMON = ["system=uav_stub", "num_workers=8", "seed=5", "progress=none", "tracking=none"]
OPTIONS = ["optuna_tpe", "optuna_cmaes", "optuna_nsga2", "pycma"]


def run_dir(cwd: Path) -> Path:
    (found,) = {p.parent for p in (cwd / "outputs").glob("*/*/history.csv")}
    return found


def rows_in(cwd: Path) -> int:
    found = list((cwd / "outputs").glob("*/*/history.csv"))
    return max(0, len(found[0].read_text().splitlines()) - 1) if found else 0


def history(directory: Path) -> list[list[str]]:
    """history.csv but its wall-time column: what equivalent runs share."""
    with open(directory / "history.csv", newline="") as handle:
        rows = list(csv.reader(handle))
    drop = rows[0].index("wall_time")
    return [row[:drop] + row[drop + 1 :] for row in rows]


def mdopt(cwd: Path, *args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.Popen([MDOPT, *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.DEVNULL, stderr=open(cwd / "stderr.txt", "a"))


def finished(cwd: Path, *args: str) -> Path:
    assert mdopt(cwd, *args).wait(timeout=300) == 0, (cwd / "stderr.txt").read_text()
    return run_dir(cwd)


@pytest.mark.parametrize("option", OPTIONS)
def test_serial_and_two_local_processes_give_the_same_history(tmp_path, option):
    args = [*COMMON, f"optimizer={option}", "budget=48"]
    histories = []
    for name, executor in (("serial", ["executor=serial"]), ("local", ["executor=local", "executor.processes=2"])):
        (tmp_path / name).mkdir()
        histories.append(history(finished(tmp_path / name, *args, *executor)))
    assert len(histories[0]) == 49 and histories[0] == histories[1]


@pytest.mark.parametrize("option", ["optuna_tpe", "optuna_nsga2", "pycma"])
def test_sigkill_then_resume_gives_the_uninterrupted_run(tmp_path, option):
    args = [*COMMON, f"optimizer={option}", "budget=240", "executor=serial", "checkpoint_interval=0"]
    (tmp_path / "reference").mkdir()
    reference = finished(tmp_path / "reference", *args)
    cwd = tmp_path / "killed"
    cwd.mkdir()
    process = mdopt(cwd, *args)
    deadline = time.monotonic() + 120
    while rows_in(cwd) < 80 and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    assert process.poll() is None, "the run ended before it could be killed"
    process.send_signal(signal.SIGKILL)
    process.wait(timeout=60)
    killed = run_dir(cwd)
    assert rows_in(cwd) < 240
    assert finished(cwd, *args, f"resume={killed}") == killed
    assert history(killed) == history(reference)
    assert (killed / "best.yaml").read_text() == (reference / "best.yaml").read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["optimizer=optuna_tpe", "optimizer.name=TPE"], "unknown Optuna sampler 'TPE' (did you mean TPESampler?); choose one of: TPESampler, "),
        (["optimizer=optuna_tpe", "+optimizer.options.n_startup=3"], "Optuna's TPESampler takes no option 'n_startup'; its options: "),
        (["optimizer=optuna_tpe", "optimizer.popsize=8"], "Optuna's TPESampler has no optimizer.popsize"),
        (["optimizer=pycma", "optimizer.popsize=1"], "optimizer.popsize=1 is invalid for pycma; use an integer >= 2 or null"),
        (["optimizer=pycma", "optimizer.sigma0=0"], "optimizer.sigma0=0 must be a positive number"),
        (["optimizer.backend=optuna", "optimizer.name=Nope"], "unknown Optuna sampler 'Nope'"),
        (["optimizer.backend=pycmaa"], "unknown optimizer backend 'pycmaa'; choose one of: nevergrad, optuna, pycma"),
    ],
)
def test_bad_settings_give_one_line_and_exit_2(tmp_path, args, message):
    done = subprocess.run([MDOPT, *COMMON, "budget=8", *args], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120, env={**os.environ, "HYDRA_FULL_ERROR": "0"})
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and message in lines[0], done.stderr
