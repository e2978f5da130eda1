"""``mdopt sensitivity`` end to end: real subprocesses, a real uav_stub run, its real MLflow store."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

# On one worker, so the launch directory's run is made once.
pytestmark = [pytest.mark.e2e, pytest.mark.slow, pytest.mark.xdist_group("sensitivity_cli")]

MDOPT = str(Path(sys.executable).with_name("mdopt"))


def mdopt(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([MDOPT, *args], cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


@pytest.fixture(scope="module")
def launch(tmp_path_factory) -> Path:
    """A directory holding one short uav_stub run on two local workers, tracked in ``mlflow.db``."""
    cwd = tmp_path_factory.mktemp("launch")
    done = mdopt(cwd, "system=uav_stub", "budget=16", "executor.processes=2", "progress=none")
    assert done.returncode == 0, done.stderr
    return cwd


def the_run(cwd: Path) -> Path:
    (found,) = {p.parent for p in (cwd / "outputs").glob("*/*/best.yaml")}
    return found


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_a_study_of_a_run_writes_its_table_and_figure_and_logs_them_to_the_run(launch):
    run_dir = the_run(launch)
    done = mdopt(launch, "sensitivity", str(run_dir), "--scales", "0.001,0.1", "--trials", "4", "--progress", "plain")
    assert done.returncode == 0, done.stderr
    assert "sensitivity:      32/32 evaluations" in done.stderr  # the progress line
    table = rows(run_dir / "sensitivity" / "sensitivity.csv")
    assert [(r["subspace"], float(r["sigma"])) for r in table] == [
        (s, sigma) for s in ("all", "physical", "decision", "control") for sigma in (0.001, 0.1)
    ]
    client = MlflowClient(tracking_uri=f"sqlite:///{launch / 'mlflow.db'}")
    (run,) = client.search_runs([client.get_experiment_by_name("uav_stub").experiment_id])
    assert run.info.status == "FINISHED"  # the study adds to the run, it does not reopen it
    logged = {a.path for a in client.list_artifacts(run.info.run_id, "sensitivity")}
    assert logged == {"sensitivity/sensitivity.csv", "sensitivity/sensitivity.png"}
    history = client.get_metric_history(run.info.run_id, "sensitivity/all/success_rate")
    assert [m.value for m in history] == [float(r["success_rate"]) for r in table if r["subspace"] == "all"]


def test_a_study_stopped_by_ctrl_c_resumes_to_the_same_trials(launch, tmp_path):
    run_dir = the_run(launch)
    args = [MDOPT, "sensitivity", str(run_dir), "--trials", "12", "--progress", "none"]
    whole = mdopt(launch, *args[1:], "--out", str(tmp_path / "whole"))
    assert whole.returncode == 0, whole.stderr
    trials = tmp_path / "cut" / "gaussian_trials.csv"
    # Started with SIGINT ignored, as a script's background job or a test runner's worker is:
    # the study must stop on Ctrl-C all the same.
    process = subprocess.Popen([*args, "--out", str(tmp_path / "cut")], cwd=launch, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.monotonic() + 120
    while (not trials.is_file() or len(trials.read_text().splitlines()) < 101) and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    _, error = process.communicate(timeout=60)
    assert process.returncode == 130, error
    assert "run the same command again to resume" in error
    kept = len(rows(trials))
    assert 100 <= kept < 624  # stopped after the 100 trials waited for (a header and 100 rows), before the end
    again = mdopt(launch, *args[1:], "--out", str(tmp_path / "cut"))
    assert again.returncode == 0, again.stderr
    assert trials.read_text() == (tmp_path / "whole" / "gaussian_trials.csv").read_text()
    assert rows(tmp_path / "cut" / "sensitivity.csv") == rows(tmp_path / "whole" / "sensitivity.csv")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--method", "fast"], "argument --method: invalid choice: 'fast' (choose from 'gaussian', 'sobol', 'morris')"),
        (["--scales", "0.01,0"], "every sigma in --scales must be a positive number, got 0.0"),
        (["--trials", "x"], "argument --trials: invalid int value: 'x'"),
    ],
)
def test_bad_settings_give_one_line_and_exit_2(launch, args, message):
    done = mdopt(launch, "sensitivity", str(the_run(launch)), *args)
    assert done.returncode == 2
    assert done.stderr.splitlines() == [f"mdopt: error: {message}"], done.stderr


def test_a_directory_without_a_run_gives_one_line_and_exit_2(tmp_path):
    done = mdopt(tmp_path, "sensitivity", "outputs")
    assert done.returncode == 2
    assert done.stderr.splitlines() == [
        "mdopt: error: no mdopt run in 'outputs' (expected config.yaml and best.yaml there)"
    ]


def test_help_lists_the_command(tmp_path):
    listed = mdopt(tmp_path, "--help")
    assert listed.returncode == 0 and "sensitivity" in listed.stdout
    own = mdopt(tmp_path, "sensitivity", "--help")
    assert own.returncode == 0 and "--scales" in own.stdout and "--method" in own.stdout
