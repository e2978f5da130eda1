"""The `mdopt` command end to end, in real subprocesses, with uav_stub and a real MLflow store."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mlflow.tracking import MlflowClient
from support import history_without_times as history

pytestmark = pytest.mark.e2e  # the mdopt command in subprocesses

MDOPT = str(Path(sys.executable).with_name("mdopt"))


def mdopt(cwd: Path, *args: str, timeout: float = 300, **env_changes: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0", **env_changes}
    return subprocess.run([MDOPT, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


def run_dirs(cwd: Path) -> list[Path]:
    return sorted(p.parent for top in ("outputs", "multirun") for p in (cwd / top).glob("**/history.csv"))


def client(cwd: Path) -> MlflowClient:
    return MlflowClient(tracking_uri=f"sqlite:///{cwd / 'mlflow.db'}")


def test_a_run_of_uav_stub_end_to_end(tmp_path):
    # One optimiser here: test_optimizer.py runs each of the paper's six in-process.
    done = mdopt(tmp_path, "system=uav_stub", "optimizer=pso", "budget=96", "seed=0")
    assert done.returncode == 0, done.stderr
    (run_dir,) = run_dirs(tmp_path)
    assert len(history(run_dir)) == 97
    best = yaml.safe_load((run_dir / "best.yaml").read_text())
    assert best["system"] == "uav_stub" and set(best["params"]) == {"physical", "decision", "control"}
    assert "best objective" in done.stdout and str(run_dir.name) in done.stdout
    (experiment,) = [e for e in client(tmp_path).search_experiments() if e.name == "uav_stub"]
    (mlflow_run,) = client(tmp_path).search_runs([experiment.experiment_id])
    best_metric = client(tmp_path).get_metric_history(mlflow_run.info.run_id, "best")
    assert [m.step for m in best_metric] == list(range(12))  # 96 evaluations, 8 per generation
    assert best_metric[-1].value == pytest.approx(best["objective"])


def test_same_command_same_history_whatever_the_executor(tmp_path):
    common = ["system=uav_stub", "budget=48", "seed=3", "tracking=none"]
    # The same command twice, and serially: test_run.py compares the executors in-process.
    variants = [[], [], ["executor=serial"]]
    histories = []
    for i, extra in enumerate(variants):
        workdir = tmp_path / str(i)
        workdir.mkdir()
        done = mdopt(workdir, *common, *extra)
        assert done.returncode == 0, done.stderr
        histories.append(history(run_dirs(workdir)[0]))
    assert all(h == histories[0] for h in histories[1:])
    assert len(histories[0]) == 49


def test_a_sweep_lands_in_one_experiment(tmp_path):
    done = mdopt(tmp_path, "-m", "system=uav_stub", "optimizer=cma,pso", "budget=48")
    assert done.returncode == 0, done.stderr
    assert len(run_dirs(tmp_path)) == 2
    (experiment,) = [e for e in client(tmp_path).search_experiments() if e.name == "uav_stub"]
    found = client(tmp_path).search_runs([experiment.experiment_id])
    (parent,) = [r for r in found if r.data.tags.get("mdopt.role") == "sweep"]
    runs = [r for r in found if r is not parent]
    assert sorted(r.data.tags["optimizer"] for r in runs) == ["CMA", "PSO"]
    assert all(r.data.tags["mlflow.parentRunId"] == parent.info.run_id for r in runs)  # nested under the sweep
    assert all(r.info.status == "FINISHED" for r in found)


def test_freezing_a_subspace_from_the_command_line(tmp_path):
    done = mdopt(tmp_path, "system=uav_stub", "budget=24", "tracking=none", "space.freeze=[physical]")
    assert done.returncode == 0, done.stderr
    rows = list(csv.DictReader(open(run_dirs(tmp_path)[0] / "history.csv")))
    config = yaml.safe_load((run_dirs(tmp_path)[0] / "config.yaml").read_text())
    for name, entry in config["system"]["params"].items():
        values = {float(r[name]) for r in rows}
        if entry["subspace"] == "physical":
            assert values == {float(entry["init"])}, name
        else:
            assert len(values) > 1, name


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["system=nope"], "unknown system 'nope'; choose one of: racecar, uav_stub"),
        (["system=uav_stub", "optimizer=nope"], "unknown optimizer 'nope'; choose one of: cma, noisyde, oneplusone"),
        (["system=uav_stub", "budget=-1"], "budget must be a positive integer, got -1"),
        (["system=uav_stub", "system.params.mass.lower=5", "system.params.mass.upper=1"],
         "parameter 'mass': lower bound 5 must be below upper bound 1"),
        (["system=uav_stub", "system.params.nope.lower=1"], "unknown setting 'system.params.nope.lower'"),
        (["system=uav_stub", "executor=nope"], "unknown executor 'nope'; choose one of: local, ray, serial"),
        (["system=uav_stub", "optimizer=cma,pso"], "lists several values; add -m"),
        ([], "no system chosen; add system=NAME with NAME one of: racecar, uav_stub"),
        (["-m", "system=uav_stub", "budget=8,-1"], "budget must be a positive integer, got -1"),
    ],
)
def test_bad_input_gives_one_line_naming_the_choices(tmp_path, args, message):
    done = mdopt(tmp_path, *args)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr + done.stdout
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mdopt: error: ") and message in lines[0], done.stderr
    assert not run_dirs(tmp_path)  # nothing ran


def test_an_unknown_plugin_in_mdopt_plugins_gives_one_line(tmp_path):
    done = mdopt(tmp_path, "system=uav_stub", MDOPT_PLUGINS="uav_stub,typo")
    assert done.returncode == 2 and done.stderr.strip().splitlines() == [
        "mdopt: error: unknown plugin 'typo' in MDOPT_PLUGINS; "
        "installed plugins: backends, evaluate, racecar, report, sensitivity, uav_stub"
    ]


def test_help_lists_systems_optimizers_and_groups(tmp_path):
    done = mdopt(tmp_path, "--help")
    assert done.returncode == 0
    for word in ("racecar", "uav_stub", "cma", "twopointsde", "randomsearch", "local", "ray", "mlflow",
                 "track", "spielberg", "controller", "lqr", "racecar-replay", "report", "paper_popsize", "optuna_tpe",
                 "pycma", "optuna           any of Optuna's samplers by class name: TPESampler, CmaEsSampler"):
        assert word in done.stdout, word


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["system=uav_stub", "executor.processes=0"], "executor.processes must be a positive number, got 0"),
        (["system=uav_stub", "executor.eval_timeout=0"], "executor.eval_timeout must be a positive number, got 0"),
        (["system=uav_stub", "executor.start_method=bogus"], "unknown executor.start_method 'bogus'; choose one of"),
        (["system=uav_stub", "executor=ray", "executor.num_cpus=0"], "executor.num_cpus must be a positive number"),
        (["system=racecar", "system.laps=0"], "laps must be an integer >= 1, got 0"),
    ],
)
def test_executor_and_plugin_settings_are_checked_before_anything_is_written(tmp_path, args, message):
    done = mdopt(tmp_path, *args)
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("mdopt: error: ") and message in line, done.stderr
    assert list(tmp_path.iterdir()) == []  # no run directory, no mlflow.db


def test_a_store_that_cannot_be_opened_gives_one_line_naming_it(tmp_path):
    # The run is opened in the background (mlflow_tracker.MlflowTracker.start); its failure still ends
    # the command with one line, once the loop meets it.
    (tmp_path / "mlflow.db").write_text("not a database\n")
    done = mdopt(tmp_path, "system=uav_stub", "budget=48", "progress=none")
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr
    (line,) = [line for line in done.stderr.splitlines() if line.startswith("mdopt: error:")]
    assert f"cannot open the run in the MLflow store sqlite:///{tmp_path / 'mlflow.db'}:" in line
    assert "file is not a database" in line and "tracking=none" in line


@pytest.mark.parametrize(
    ("where", "args"),
    [
        ("run.prepare", ["-m", "system=uav_stub", "seed=0,1"]),  # validating the second job, the first's launched
        ("cli._own_directory", ["system=uav_stub"]),  # validated: the job's workers launched, Hydra not started
    ],
)
def test_a_ctrl_c_before_the_run_begins_is_one_line_and_stops_the_launched_workers(
    tmp_path, monkeypatch, capsys, where, args,
):
    # The user's Ctrl-C lands at a chosen point (where Python would raise KeyboardInterrupt for it).
    import multiprocessing
    import threading

    from mdopt import cli, run

    module, name = {"run": run, "cli": cli}[where.split(".")[0]], where.split(".")[1]
    real, calls = getattr(module, name), []

    def interrupted(*a, **k):
        calls.append(a)
        if len(calls) == (2 if name == "prepare" else 1):
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(module, name, interrupted)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stopped:
        cli.main([*args, "executor.processes=2", "tracking=none", "progress=none"])
    assert stopped.value.code == 130
    assert capsys.readouterr().err == "mdopt: interrupted\n"
    for thread in threading.enumerate():  # a pool still being made would show its workers only later
        if thread.name == "mdopt-launch":
            thread.join(60)
    assert multiprocessing.active_children() == []
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_a_bad_job_of_a_sweep_stops_the_workers_its_first_job_launched(tmp_path, monkeypatch):
    # validate launches the first job's workers as it prepares it (so they start while the head goes on);
    # the second job, bad, must take them down with it. In this process, to see its children.
    import multiprocessing
    import threading

    from mdopt import cli
    from mdopt.errors import MdoptError

    monkeypatch.chdir(tmp_path)
    cli.register_search_path()
    with pytest.raises(MdoptError, match="nope"):
        cli.validate(["system=uav_stub", "optimizer=cma,nope", "executor.processes=2"], multirun=True)
    for thread in threading.enumerate():  # a pool still being made would show its workers only later
        if thread.name == "mdopt-launch":
            thread.join(60)
    assert multiprocessing.active_children() == []


# The command's main, its final outputs watched: the collector's thresholds before, during them and after.
_THRESHOLDS_PROBE = """
import gc, json, sys
import mdopt.run
from mdopt import cli
seen, final_outputs = [], mdopt.run._final_outputs
mdopt.run._final_outputs = lambda *args: seen.append(gc.get_threshold()) or final_outputs(*args)
before = gc.get_threshold()
cli.main(sys.argv[1:])
print(json.dumps([before, seen, gc.get_threshold()]))
"""


def test_the_command_collects_the_whole_heap_less_often_and_puts_the_collector_back(tmp_path):
    # During a run ten times fewer full collections than Python's default; after the command returns, the
    # caller's thresholds again. A process of its own, as the command's logging and argv are the process's.
    from mdopt.cli import FULL_COLLECTION_EVERY

    done = subprocess.run([sys.executable, "-c", _THRESHOLDS_PROBE, "system=uav_stub", "budget=16", "executor=serial",
                           "tracking=none", "progress=none"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    before, during, after = json.loads(done.stdout.splitlines()[-1])
    assert during == [[*before[:2], FULL_COLLECTION_EVERY]] and FULL_COLLECTION_EVERY > before[2]
    assert after == before
