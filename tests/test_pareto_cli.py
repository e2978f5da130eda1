"""`mdopt objectives=[...] constraints...` end to end: SIGKILL and resume= give the uninterrupted
run's history, front and hypervolumes; bad goals are one line and exit 2."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient
from support import history_without_times as history
from support import kill_when, rows_in, run_dir

pytestmark = pytest.mark.e2e  # the mdopt command in subprocesses

MDOPT = str(Path(sys.executable).with_name("mdopt"))
BUDGET, WORKERS = 160, 8
GOALS = ["system=uav_stub", f"budget={BUDGET}", f"num_workers={WORKERS}", "seed=5", "progress=none",
         "objectives=[objective,energy]", "constraints.max_tilt_deg.upper=40", "checkpoint_interval=0"]


def mdopt(cwd: Path, *args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.Popen([MDOPT, *args], cwd=cwd, env=env, text=True, stdout=subprocess.DEVNULL,
                            stderr=open(cwd / "stderr.txt", "a"))


def finished(process: subprocess.Popen[str], cwd: Path) -> None:
    assert process.wait(timeout=300) == 0, (cwd / "stderr.txt").read_text()


@pytest.mark.slow
def test_sigkill_then_resume_gives_the_uninterrupted_front(tmp_path):
    reference = tmp_path / "reference"
    reference.mkdir()
    finished(mdopt(reference, *GOALS, "executor=serial", "tracking=none"), reference)
    killed = tmp_path / "killed"
    killed.mkdir()
    args = [*GOALS, "executor=local", "executor.processes=2"]
    kill_when(mdopt(killed, *args), lambda: rows_in(killed) >= 7 * WORKERS, 120)
    directory = run_dir(killed)
    assert pickle.loads((directory / "checkpoint.pkl").read_bytes()).state.evaluations < BUDGET
    finished(mdopt(killed, *args, f"resume={directory}"), killed)
    expected = run_dir(reference)
    assert history(directory) == history(expected)
    for name in ("pareto.csv", "best.yaml"):
        assert (directory / name).read_text() == (expected / name).read_text(), name
    client = MlflowClient(tracking_uri=f"sqlite:///{killed / 'mlflow.db'}")
    (mlflow_run,) = client.search_runs([client.get_experiment_by_name("uav_stub").experiment_id])
    volumes = client.get_metric_history(mlflow_run.info.run_id, "hypervolume")
    assert sorted(m.step for m in volumes) == list(range(BUDGET // WORKERS))  # each generation once
    by_step = [m.value for m in sorted(volumes, key=lambda m: m.step)]
    assert by_step == sorted(by_step) and by_step[-1] > 0  # a front only grows what it dominates
    artifacts = {a.path for a in client.list_artifacts(mlflow_run.info.run_id)}
    assert {"pareto.csv", "pareto.png"} <= artifacts


@pytest.mark.parametrize(("args", "message"), [
    (["optimizer=pycma", "objectives=[objective,energy]"],
     "mdopt: error: optimizer backend 'pycma' optimises one objective; for objectives=[objective,energy] use a "
     "backend that takes several: nevergrad, optuna"),
    (["objectives=[objective,lap_time]"],
     "mdopt: error: objectives names unknown metric 'lap_time'; declared metrics: objective, waypoints_reached"),
    (["constraints.tilt.upper=3"], "mdopt: error: constraints.tilt names unknown metric 'tilt'; declared metrics"),
    (["constraints.energy.lower=9", "constraints.energy.upper=1"],
     "mdopt: error: constraints.energy: lower=9 is above upper=1"),
])
def test_bad_goals_are_one_line_and_exit_2(tmp_path, args, message):
    done = subprocess.run([MDOPT, "system=uav_stub", "tracking=none", *args], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 2
    assert done.stderr.startswith(message) and done.stderr.count("\n") == 1, done.stderr
    assert not (tmp_path / "outputs").exists()
