"""A conditional parameter through the `mdopt` command (uav_stub's ``uav_position=choice``): every
executor gives the same history, SIGKILL then ``resume=`` gives the uninterrupted run, for each
backend (Nevergrad's Choice, Optuna define-by-run, pycma in its box); bad input is one line."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from support import history_without_times as history
from support import kill_when, rows_in, run_dir

pytestmark = [pytest.mark.e2e, pytest.mark.slow]  # the mdopt command in subprocesses

MDOPT = str(Path(sys.executable).with_name("mdopt"))
COMMON = ["system=uav_stub", "uav_position=choice", "num_workers=8", "seed=4", "progress=none", "tracking=none"]
OPTIMIZERS = ["cma", "optuna_tpe", "pycma"]
LOOP = "position_loop"


def mdopt(cwd: Path, *args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.Popen([MDOPT, *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.DEVNULL, stderr=open(cwd / "stderr.txt", "a"))


def finished(cwd: Path, *args: str) -> Path:
    cwd.mkdir(exist_ok=True)
    assert mdopt(cwd, *args).wait(timeout=600) == 0, (cwd / "stderr.txt").read_text()
    return run_dir(cwd)


@pytest.mark.parametrize("optimizer", OPTIMIZERS)
def test_every_executor_gives_the_same_history_with_the_option_and_only_its_gains(tmp_path, optimizer):
    args = [*COMMON, f"optimizer={optimizer}", "budget=48"]
    if optimizer == "pycma":  # its option is a box coordinate: the default step (0.05) keeps the initial one
        args.append("optimizer.sigma0=0.25")
    serial = finished(tmp_path / "serial", *args, "executor=serial")
    local = finished(tmp_path / "local", *args, "executor=local", "executor.processes=2")
    assert history(local) == history(serial)
    rows = list(csv.DictReader(open(serial / "history.csv")))
    assert len(rows) == 48 and {r[LOOP] for r in rows} == {"pd", "damped"}  # both searched
    assert "kp_pos" not in rows[0]
    for row in rows:
        active = {"pd": ("position_loop.pd.kp", "position_loop.pd.kd"), "damped": ("position_loop.damped.bandwidth",)}
        for option, gains in active.items():
            assert all((row[g] != "") == (row[LOOP] == option) for g in gains), row
    best = yaml.safe_load((serial / "best.yaml").read_text())["params"]["control"]
    assert best[LOOP] in ("pd", "damped") and {k for k in best if k.startswith(f"{LOOP}.")} == {
        f"{LOOP}.{best[LOOP]}.{g}" for g in ({"pd": ("kp", "kd"), "damped": ("bandwidth",)}[best[LOOP]])
    }


def _killed_after(cwd: Path, args: list[str], rows: int) -> Path:
    """Start a run, SIGKILL it once it has ``rows`` rows and a checkpoint, and return its directory."""
    cwd.mkdir()
    process = mdopt(cwd, *args)
    checkpoint = lambda: next((cwd / "outputs").glob("*/*/checkpoint.pkl"), None)  # noqa: E731
    kill_when(process, lambda: rows_in(cwd) >= rows and checkpoint() is not None, 300)
    return run_dir(cwd)


@pytest.mark.parametrize("optimizer", OPTIMIZERS)
def test_sigkill_then_resume_gives_the_uninterrupted_run(tmp_path, optimizer):
    budget = 240
    args = [*COMMON, f"optimizer={optimizer}", f"budget={budget}", "executor=serial", "checkpoint_interval=0"]
    reference = finished(tmp_path / "reference", *args)
    cwd = tmp_path / "killed"
    killed = _killed_after(cwd, args, budget // 3)
    assert rows_in(cwd) < budget
    assert finished(cwd, *args, f"resume={killed}") == killed
    assert history(killed) == history(reference)
    assert (killed / "best.yaml").read_text() == (reference / "best.yaml").read_text()


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("uav_position.params.position_loop.pid.ki.upper=3",
         "unknown setting 'uav_position.params.position_loop.pid.ki.upper' in "
         "'uav_position.params.position_loop.pid.ki.upper=3'; uav_position.params.position_loop has: subspace, "
         "choices, init, pd, damped"),
        ("uav_position.params.position_loop.pd.ki.upper=3",
         "uav_position.params.position_loop.pd has: kp, kd"),
        ("uav_position.params.position_loop.init=pid",
         "parameter 'position_loop': initial value 'pid' is not one of: pd, damped"),
        ("uav_position.params.position_loop.pd.kp.upper=0.1",
         "parameter 'position_loop.pd.kp': lower bound 0.5 must be below upper bound 0.1"),
        ("uav_position=pid", "unknown uav_position 'pid'; choose one of: choice, fixed"),
    ],
)
def test_a_bad_condition_or_override_is_one_line_and_exit_2(tmp_path, override, message):
    done = subprocess.run([MDOPT, *COMMON, "budget=8", override], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert message in line
    assert not (tmp_path / "outputs").exists()


def test_a_sub_parameter_bound_override_reaches_the_space(tmp_path):
    run = finished(tmp_path, *COMMON, "budget=16", "executor=serial",
                   "uav_position.params.position_loop.damped.bandwidth.upper=1.5")
    values = [float(r[f"{LOOP}.damped.bandwidth"]) for r in csv.DictReader(open(run / "history.csv"))
              if r[LOOP] == "damped"]
    assert values and max(values) <= 1.5


def test_report_and_sensitivity_read_a_run_with_a_conditional(tmp_path):
    run = finished(tmp_path / "run", *COMMON, "budget=16", "executor=serial")
    report = subprocess.run([MDOPT, "report", str(run), "--out", str(tmp_path / "report")], capture_output=True,
                            text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    best = (tmp_path / "report" / "best_parameters.csv").read_text()
    assert LOOP in best
    noise = subprocess.run([MDOPT, "sensitivity", str(run), "--trials", "4", "--scales", "0.05", "--progress", "none",
                            "--out", str(tmp_path / "noise")], capture_output=True, text=True, timeout=300)
    assert noise.returncode == 0, noise.stderr
    rows = list(csv.DictReader(open(tmp_path / "noise" / "sensitivity.csv")))
    assert {r["subspace"] for r in rows} >= {"control"}
