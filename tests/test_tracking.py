"""MLflow tracking against a real SQLite store, read back with MlflowClient."""

from __future__ import annotations

import csv
import math
import re
import sqlite3
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from mdopt import StorageError
from mdopt.run import run
from mdopt.tracking.store import ensure_sqlite_store


def test_a_run_lands_in_the_sqlite_store_with_per_generation_metrics(tmp_path, make_config):
    config = make_config(budget=32, tracking={"name": "mlflow", "uri": None, "experiment": None})
    result = run(config, tmp_path / "out" / "run", launch_dir=tmp_path)
    assert (tmp_path / "mlflow.db").exists()
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("quadratic")
    runs = client.search_runs([experiment.experiment_id])
    assert len(runs) == 1
    mlflow_run = runs[0]
    assert mlflow_run.info.run_id == result.tracker_run_id
    assert mlflow_run.info.status == "FINISHED"
    assert mlflow_run.data.tags["system"] == "quadratic" and mlflow_run.data.tags["optimizer"] == "CMA"
    assert mlflow_run.data.tags["seed"] == "0"
    assert mlflow_run.data.params["budget"] == "32"
    assert mlflow_run.data.params["system.params.mass.upper"] == "1.0"
    best = client.get_metric_history(mlflow_run.info.run_id, "best")
    assert [m.step for m in best] == [0, 1, 2, 3]
    assert best[-1].value == result.best.outcome.objective
    for key in ("mean", "std", "n_infeasible", "cov_norm"):
        assert len(client.get_metric_history(mlflow_run.info.run_id, key)) == 4
    artifacts = {a.path for a in client.list_artifacts(mlflow_run.info.run_id)}
    assert {"history.csv", "best.yaml", "config.yaml", "convergence.png"} <= artifacts
    local = Path(client.download_artifacts(mlflow_run.info.run_id, "history.csv", str(tmp_path / "dl")))
    assert len(list(csv.reader(open(local)))) == 33


def test_runs_share_an_experiment_named_by_tracking_experiment(tmp_path, make_config):
    for seed in (0, 1):
        config = make_config(budget=8, seed=seed, tracking={"name": "mlflow", "uri": None, "experiment": "study"})
        run(config, tmp_path / f"run{seed}", launch_dir=tmp_path)
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("study")
    assert {r.data.tags["seed"] for r in client.search_runs([experiment.experiment_id])} == {"0", "1"}


def test_metrics_costing_too_much_time_move_to_a_writer_process_and_all_arrive(tmp_path, monkeypatch):
    from mdopt.tracking import mlflow_tracker
    from mdopt.tracking.base import RunInfo

    monkeypatch.setattr(mlflow_tracker, "OFFLOAD_SHARE", 0.0)  # any time spent on metrics is too much
    monkeypatch.setattr(mlflow_tracker, "_FLUSH_SECONDS", 0.0)  # a batch after every generation
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracker = mlflow_tracker.MlflowTracker(uri, artifact_root=tmp_path / "mlruns")
    tracker.start(RunInfo(experiment="offload", run_name="r", params={}, tags={}))
    assert tracker.opened()
    generations = 60  # a batch each: the first pays the set-up and is not judged, the second moves them
    for generation in range(generations):
        tracker.on_generation(_report(generation), None)  # type: ignore[arg-type]
    deadline = time.monotonic() + 60
    while not tracker.offloaded and time.monotonic() < deadline:  # the tracker's thread writes the batches
        time.sleep(0.01)
    assert tracker.offloaded
    tracker.finish("FINISHED")
    client = MlflowClient(tracking_uri=uri)
    best = client.get_metric_history(tracker.run_id, "best")
    assert sorted(m.step for m in best) == list(range(generations))
    assert {m.step: m.value for m in best}[generations - 1] == 1.0 / generations
    assert client.get_run(tracker.run_id).info.status == "FINISHED"


def _report(generation: int):
    from mdopt.loop import GenerationReport
    from mdopt.stats import GenerationStats

    stats = GenerationStats(generation, 8 * (generation + 1), 1.0 / (generation + 1), 2.0, 0.5, 1.0, 8, 0, 0,
                            math.nan, 0.0)
    return GenerationReport(stats, (), None, False)


def test_the_loop_goes_on_while_the_run_is_opened_and_its_first_metrics_arrive(tmp_path, monkeypatch):
    # start opens the MLflow run in a thread (MLflow's imports cost the head seconds); generations
    # observed meanwhile wait in the buffer. Here the store is held locked while they come.
    from mdopt.tracking import mlflow_tracker
    from mdopt.tracking.base import RunInfo

    monkeypatch.setattr(mlflow_tracker, "_FLUSH_SECONDS", 0.0)  # a flush is due after every generation
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    ensure_sqlite_store(tmp_path / "mlflow.db", tmp_path / "mlruns")  # as a run before this one left it
    tracker = mlflow_tracker.build({"uri": uri}, tmp_path)
    holder = sqlite3.connect(tmp_path / "mlflow.db", isolation_level=None)
    holder.execute("BEGIN EXCLUSIVE")  # no other connection reads or writes until the commit
    tracker.start(RunInfo(experiment="busy", run_name="r", params={"budget": "24"}, tags={}))
    for generation in range(3):
        tracker.on_generation(_report(generation), None)  # type: ignore[arg-type]
    assert not tracker.opened(wait=False)  # nothing waited for the locked store
    holder.execute("COMMIT")
    holder.close()
    assert tracker.opened()
    tracker.finish("FINISHED")
    client = MlflowClient(tracking_uri=uri)
    assert [m.step for m in client.get_metric_history(tracker.run_id, "evaluations")] == [0, 1, 2]
    assert client.get_run(tracker.run_id).data.params == {"budget": "24"}


def test_a_first_runs_store_is_made_by_the_trackers_thread_while_the_loop_goes_on(tmp_path, monkeypatch):
    # Making a SQLite store runs MLflow's migrations, seconds of work: not on the head's path to its first
    # generation. The generations observed meanwhile wait, and land once the store and the run are made.
    from mdopt.tracking import mlflow_tracker
    from mdopt.tracking.base import RunInfo

    monkeypatch.setattr(mlflow_tracker, "_FLUSH_SECONDS", 0.0)
    tracker = mlflow_tracker.build({}, tmp_path)  # the default store, mlflow.db of the launch directory
    assert not (tmp_path / "mlflow.db").exists()
    tracker.start(RunInfo(experiment="first", run_name="r", params={}, tags={}))
    for generation in range(3):
        tracker.on_generation(_report(generation), None)  # type: ignore[arg-type]
    assert tracker.opened()
    tracker.finish("FINISHED")
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert [m.step for m in client.get_metric_history(tracker.run_id, "evaluations")] == [0, 1, 2]
    experiment = client.get_experiment_by_name("first")
    assert experiment.artifact_location == (tmp_path / "mlruns" / "first").resolve().as_uri()
    assert not list(tmp_path.glob(".*.tmp"))  # the store was built aside and renamed into place


def test_a_store_that_cannot_be_made_ends_the_run_with_the_systems_reason_in_one_line(tmp_path):
    # Its directory would be where a file is (filelock, making the lock's directory, says the file exists).
    from mdopt.tracking import mlflow_tracker
    from mdopt.tracking.base import RunInfo

    (tmp_path / "plain").write_text("a file, not a directory\n")
    uri = f"sqlite:///{tmp_path / 'plain' / 'mlflow.db'}"
    tracker = mlflow_tracker.build({"uri": uri}, tmp_path)
    tracker.start(RunInfo(experiment="nowhere", run_name="r", params={}, tags={}))
    with pytest.raises(StorageError, match="^file exists creating the MLflow store " + re.escape(str(tmp_path / "plain" / "mlflow.db"))):
        tracker.opened()
    tracker.finish("FAILED")  # nothing more to say: the failure was raised once


@pytest.mark.parametrize("name", ["run", "it's"])  # a directory a filter cannot quote is looked for run by run
def test_a_resume_whose_checkpoint_names_no_run_continues_the_run_its_directory_opened(tmp_path, name):
    # A checkpoint saved before the tracker's run was open names none; the killed run may have opened it since.
    from mdopt.tracking import mlflow_tracker
    from mdopt.tracking.base import RunInfo

    def info(directory: Path, resuming: bool = False) -> RunInfo:
        return RunInfo(experiment="e", run_name=directory.name, params={"budget": "24"},
                       tags={"run_dir": str(directory)}, resuming=resuming)

    def tracked(run: RunInfo, generations: range, status: str) -> str:
        tracker = mlflow_tracker.build({}, tmp_path)
        tracker.start(run)
        if run.resuming:
            tracker.catch_up([_report(g).stats for g in generations])
        else:
            for generation in generations:
                tracker.on_generation(_report(generation), None)  # type: ignore[arg-type]
        tracker.finish(status)
        assert tracker.run_id is not None
        return tracker.run_id

    directory = tmp_path / name
    neighbour = tracked(info(tmp_path / "neighbour"), range(1), "FINISHED")
    killed = tracked(info(directory), range(2), "KILLED")
    assert tracked(info(directory, resuming=True), range(4), "FINISHED") == killed
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert [m.step for m in client.get_metric_history(killed, "evaluations")] == [0, 1, 2, 3]  # each once
    assert client.get_run(killed).info.status == "FINISHED"
    never_opened = tracked(info(tmp_path / "never", resuming=True), range(2), "FINISHED")
    again = tracked(info(directory), range(1), "FINISHED")  # a new run in a used directory is not a resume
    assert len({neighbour, killed, never_opened, again}) == 4


def test_metrics_the_store_refuses_end_the_run_with_one_line(tmp_path, monkeypatch):
    # The tracker's thread writes the batches; what the store says is raised in the loop's thread.
    from mdopt.errors import TrackingError
    from mdopt.tracking import mlflow_tracker
    from mdopt.tracking.base import RunInfo

    monkeypatch.setattr(mlflow_tracker, "_FLUSH_SECONDS", 0.0)
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    tracker = mlflow_tracker.build({"uri": uri}, tmp_path)
    tracker.start(RunInfo(experiment="refused", run_name="r", params={}, tags={}))
    assert tracker.opened()
    MlflowClient(tracking_uri=uri).delete_run(tracker.run_id)  # no more metrics are taken for it
    tracker.on_generation(_report(0), None)  # type: ignore[arg-type]
    with pytest.raises(TrackingError, match=f"refused the metrics of run {tracker.run_id}: .*'active' state"):
        tracker.finish("FINISHED")
