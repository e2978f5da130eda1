"""The paper's experiments (conf/experiment/): each composes as a sweep of the paper's set-up,
keys stay overridable, and one runs end to end as a real CLI multirun at a tiny budget."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_module
from mlflow.tracking import MlflowClient

from mdopt.cli import _jobs, register_search_path

MDOPT = str(Path(sys.executable).with_name("mdopt"))
EXPERIMENTS = {
    "paper_optimizers": 18, "paper_popsize": 60, "paper_tracks": 9, "paper_controllers": 9, "paper_relaxed": 3,
}
SAFE = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._-")


@pytest.fixture(scope="module", autouse=True)
def _hydra():
    register_search_path()
    with initialize_config_module(config_module="mdopt.conf", version_base="1.3"):
        yield


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_each_experiment_composes_as_the_papers_sweep(name):
    cfg = compose(config_name="config", overrides=[f"+experiment={name}"], return_hydra_config=True)
    assert (cfg.system.name, cfg.budget, cfg.num_workers) == ("racecar", 9600, 24)
    assert cfg.experiment.name == name == cfg.tracking.experiment
    assert cfg.hydra.sweeper.params.seed == "0,1,2"
    assert all("value" in entry and "match" in entry for entry in cfg.experiment.paper)
    jobs = _jobs([f"+experiment={name}"], multirun=True)
    assert len(jobs) == EXPERIMENTS[name]


def test_experiment_keys_stay_overridable():
    cfg = compose(config_name="config", overrides=["+experiment=paper_tracks", "budget=960", "track=monza"])
    assert (cfg.budget, cfg.track.name) == (960, "monza")
    jobs = _jobs(["+experiment=paper_popsize", "optimizer=cma", "seed=0"], multirun=True)
    assert sorted(j for job in jobs for j in job if j.startswith("optimizer.popsize=")) == sorted(
        f"optimizer.popsize={n}" for n in (6, 12, 24, 48, 96))
    assert all("optimizer=cma" in job and "seed=0" in job for job in jobs)  # the command line wins


def test_relaxed_uses_the_relaxed_bounds():
    cfg = compose(config_name="config", overrides=["+experiment=paper_relaxed"])
    assert list(cfg.bounds.mass) == [1.0, 10.0] and list(cfg.bounds.v_max) == [10.0, 20.0]


@pytest.mark.e2e
@pytest.mark.slow
def test_an_experiment_runs_end_to_end_as_a_tagged_nested_sweep(tmp_path):
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    done = subprocess.run(
        [MDOPT, "-m", "+experiment=paper_controllers", "controller=pure_pursuit,lqr", "seed=0", "budget=24",
         "num_workers=12", "executor=serial", "progress=none"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env,
    )
    assert done.returncode == 0, done.stderr
    (sweep,) = (tmp_path / "multirun" / "paper_controllers").iterdir()
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir())
    assert [j.name for j in jobs] == ["0_budget-24_controller-pure_pursuit_num_workers-12_seed-0",
                                      "1_budget-24_controller-lqr_num_workers-12_seed-0"]
    assert all(set(j.name) <= SAFE for j in jobs)
    config = yaml.safe_load((jobs[1] / "config.yaml").read_text())
    assert config["experiment"]["name"] == "paper_controllers" and config["controller"]["name"] == "lqr"
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("paper_controllers")
    found = client.search_runs([experiment.experiment_id])
    (parent,) = [r for r in found if r.data.tags.get("mdopt.role") == "sweep"]
    children = [r for r in found if r is not parent]
    assert len(children) == 2
    assert all(r.data.tags["experiment"] == "paper_controllers" for r in found)
    assert all(r.data.tags["mlflow.parentRunId"] == parent.info.run_id for r in children)
    assert yaml.safe_load((sweep / "sweep.yaml").read_text())["parent_run_id"] == parent.info.run_id


@pytest.mark.e2e
def test_an_unknown_experiment_is_one_line_naming_them(tmp_path):
    done = subprocess.run([MDOPT, "-m", "+experiment=nope"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.strip().count("\n") == 0
    assert "unknown experiment 'nope'; choose one of: paper_controllers, paper_optimizers" in done.stderr


@pytest.mark.e2e
@pytest.mark.slow
def test_a_failed_sweep_closes_its_parent_run_as_failed(tmp_path):
    done = subprocess.run(
        [MDOPT, "-m", "system=uav_stub", "budget=16", "num_workers=8", "progress=none", "executor.processes=1",
         "executor.eval_timeout=0.0001", "seed=0,1", "hydra.sweep.dir=sweep"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    assert done.returncode == 1 and "above max_failure_rate" in done.stderr
    parent = yaml.safe_load((tmp_path / "sweep" / "sweep.yaml").read_text())["parent_run_id"]
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert client.get_run(parent).info.status == "FAILED"
