"""Checkpoints, graceful interruption and resuming, through the Python API."""

from __future__ import annotations

import csv
import pickle
import time

import pytest
import yaml
from mlflow.tracking import MlflowClient

from mdopt import Float, ResumeError, SearchSpace
from mdopt.checkpoint import CHECKPOINT, Checkpointer, differences
from mdopt.loop import LoopState
from mdopt.outputs import HistoryWriter
from mdopt.tracking import NullTracker
from mdopt.run import run
from support import SlowToPickle
from support import history_without_times as _without_times


def test_the_run_ends_with_a_checkpoint_of_its_final_state(tmp_path, make_config):
    run(make_config(budget=24), tmp_path / "run")
    checkpoint = pickle.loads((tmp_path / "run" / CHECKPOINT).read_bytes())
    assert checkpoint.state.evaluations == 24 and checkpoint.state.generation == 3
    assert not list((tmp_path / "run").glob(".*.tmp"))  # no temporary file left


@pytest.mark.parametrize(("interval", "saved"), [(0.0, [8, 16, 24]), (3600.0, [None, None, None])])
def test_checkpoints_follow_the_interval(tmp_path, interval, saved):
    space = SearchSpace([Float("x", "control", 0.0, 1.0)])
    history = HistoryWriter(tmp_path / "history.csv", space, ())
    checkpointer = Checkpointer(tmp_path, {}, NullTracker(), history, interval=interval)
    state = LoopState(optimizer=None)  # type: ignore[arg-type]  # only counters are read here
    seen = []
    for evaluations in (8, 16, 24):
        state.evaluations = evaluations
        checkpointer.on_generation(None, state)  # type: ignore[arg-type]
        path = tmp_path / CHECKPOINT
        seen.append(pickle.loads(path.read_bytes()).state.evaluations if path.exists() else None)
    assert seen == saved


def test_slow_checkpoints_are_spaced_out_to_a_small_share_of_the_time(tmp_path):
    space = SearchSpace([Float("x", "control", 0.0, 1.0)])
    history = HistoryWriter(tmp_path / "history.csv", space, ())
    checkpointer = Checkpointer(tmp_path, {}, NullTracker(), history, interval=0.001)
    state = LoopState(optimizer=SlowToPickle(0.05))  # type: ignore[arg-type]
    saved = []
    for evaluations in (8, 16, 24):
        state.evaluations = evaluations
        time.sleep(0.01)  # past the interval
        checkpointer.on_generation(None, state)  # type: ignore[arg-type]
        saved.append(pickle.loads((tmp_path / CHECKPOINT).read_bytes()).state.evaluations)
    assert saved == [8, 8, 8]  # each save took >= 0.05 s, so the next waits >= 0.05 / MAX_SHARE


@pytest.mark.e2e  # interrupted and resumed, with MLflow
def test_ctrl_c_stops_after_the_generation_and_resume_matches_an_uninterrupted_run(tmp_path, make_config):
    mlflow = {"name": "mlflow", "uri": None, "experiment": None}
    reference = run(make_config(budget=48), tmp_path / "reference")
    params = make_config()["system"]["params"]
    config = make_config(budget=48, system={"name": "interrupting", "params": params}, tracking=mlflow)
    stopped = run(config, tmp_path / "run", launch_dir=tmp_path)
    assert stopped.status == "KILLED" and stopped.evaluations == 24  # index 20 is in generation 2
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert client.get_run(stopped.tracker_run_id).info.status == "KILLED"
    assert len(list(csv.reader(open(tmp_path / "run" / "history.csv")))) == 25

    resumed = run({**config, "resume": str(tmp_path / "run")}, tmp_path / "elsewhere", launch_dir=tmp_path)
    assert resumed.status == "FINISHED" and resumed.evaluations == 48
    assert resumed.run_dir == tmp_path / "run" and not (tmp_path / "elsewhere" / "history.csv").exists()
    assert _without_times(tmp_path / "run") == _without_times(tmp_path / "reference")
    best = yaml.safe_load((tmp_path / "run" / "best.yaml").read_text())
    assert best["objective"] == reference.best.outcome.objective
    assert resumed.tracker_run_id == stopped.tracker_run_id
    mlflow_run = client.get_run(resumed.tracker_run_id)
    assert mlflow_run.info.status == "FINISHED"
    assert len(client.search_runs([mlflow_run.info.experiment_id])) == 1
    assert [m.step for m in client.get_metric_history(resumed.tracker_run_id, "best")] == list(range(6))


def test_resuming_with_a_changed_space_is_refused_with_the_differences(tmp_path, make_config):
    run(make_config(budget=16), tmp_path / "run")
    changed = make_config(budget=16, resume=str(tmp_path / "run"))
    changed["system"]["params"]["mass"]["upper"] = 2.0
    with pytest.raises(ResumeError, match=r"the run's settings differ: system.params.mass.upper: 1.0 -> 2.0"):
        run(changed, tmp_path / "other")
    with pytest.raises(ResumeError, match="no such directory"):
        run(make_config(resume=str(tmp_path / "nothing")), tmp_path / "other")
    assert not (tmp_path / "nothing").exists() and not (tmp_path / "other").exists()


def test_differences_lists_every_changed_leaf():
    assert differences({"a": {"b": 1, "c": 2}}, {"a": {"b": 1, "c": 3, "d": 4}}) == ["a.c: 2 -> 3", "a.d: '<absent>' -> 4"]
