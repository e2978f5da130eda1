"""One run through the Python API: outputs, determinism, penalties, failures, freezing."""

from __future__ import annotations

import gc
import math
import multiprocessing
import time

import numpy as np
import pytest
import yaml

from mdopt import ConfigError, EvaluationError, SpaceError, StorageError, UnknownNameError
from mdopt.loop import candidate_seed, loss_of
from mdopt.run import prepare, run
from mdopt.stats import covariance_norm
from mdopt.system import Outcome
from support import history_rows as _rows
from support import history_without_times as _without_times


def test_a_run_writes_history_best_and_config(tmp_path, config):
    config["budget"] = 43  # not a multiple of num_workers: the last generation is smaller
    result = run(config, tmp_path / "run")
    rows = _rows(tmp_path / "run")
    assert len(rows) == 43 and result.evaluations == 43
    assert [int(r["index"]) for r in rows] == list(range(43))
    assert int(rows[-1]["generation"]) == 5 and result.generations == 6
    assert list(rows[0])[:8] == ["generation", "index", "mass", "line[0]", "line[1]", "line[2]", "gain", "objective"]
    best = yaml.safe_load((tmp_path / "run" / "best.yaml").read_text())
    objectives = [float(r["objective"]) for r in rows]
    assert best["objective"] == min(objectives) == result.best.outcome.objective
    assert set(best["params"]) == {"physical", "decision", "control"}
    assert best["params"]["physical"]["mass"] == float(rows[best["index"]]["mass"])
    assert yaml.safe_load((tmp_path / "run" / "config.yaml").read_text())["budget"] == 43
    assert (tmp_path / "run" / "convergence.png").stat().st_size > 1000
    stats = result.stats
    assert [s.evaluations for s in stats] == [8, 16, 24, 32, 40, 43]
    assert all(b2 <= b1 for b1, b2 in zip([s.best for s in stats], [s.best for s in stats][1:]))
    assert stats[-1].best == min(objectives)


@pytest.mark.parametrize("executor", [{"name": "local", "processes": 1}, {"name": "local", "processes": 2}])
def test_same_seed_same_history_whatever_the_executor(tmp_path, executor, make_config):
    serial = run(make_config(budget=24), tmp_path / "serial")
    other = run(make_config(budget=24, executor=executor), tmp_path / "other")
    assert _without_times(tmp_path / "serial") == _without_times(tmp_path / "other")
    assert serial.best.outcome.objective == other.best.outcome.objective


def test_a_different_seed_gives_a_different_history(tmp_path, make_config):
    run(make_config(seed=1), tmp_path / "a")
    run(make_config(seed=2), tmp_path / "b")
    assert _without_times(tmp_path / "a") != _without_times(tmp_path / "b")


def test_candidate_seeds_depend_on_run_seed_and_index_only(tmp_path, make_config):
    run(make_config(seed=5, budget=16), tmp_path / "run")
    assert [int(r["seed"]) for r in _rows(tmp_path / "run")] == [candidate_seed(5, i) for i in range(16)]


def test_infeasible_candidates_are_told_the_penalty(tmp_path, make_config):
    config = make_config(system={"name": "bounded", "params": make_config()["system"]["params"]}, penalty=1234.5)
    config["system"]["params"]["mass"]["init"] = 0.9  # start in the infeasible region
    run(config, tmp_path / "run")
    rows = _rows(tmp_path / "run")
    infeasible = [r for r in rows if r["feasible"] == "false"]
    assert infeasible, "the test needs some infeasible candidates"
    assert all(float(r["loss"]) == 1234.5 and r["reason"] == "first parameter above the limit" for r in infeasible)
    assert all(float(r["mass"]) > 0.8 for r in infeasible)
    feasible = [r for r in rows if r["feasible"] == "true"]
    assert all(float(r["loss"]) == float(r["objective"]) for r in feasible)


def test_a_shaped_penalty_replaces_the_flat_one():
    assert loss_of(Outcome.infeasible("crash", penalty=500.0), 99999.0) == 500.0
    assert loss_of(Outcome.infeasible("crash"), 99999.0) == 99999.0
    assert loss_of(Outcome(3.0), 99999.0) == 3.0
    assert loss_of(Outcome.failure("boom"), 7.0) == 7.0


def test_failures_are_recorded_with_their_reason_and_the_run_goes_on(tmp_path, make_config):
    config = make_config(system={"name": "flaky", "params": make_config()["system"]["params"]}, budget=16)
    result = run(config, tmp_path / "run")
    rows = _rows(tmp_path / "run")
    assert len(rows) == 16 and result.status == "FINISHED"
    assert rows[3]["failed"] == "true" and rows[3]["reason"] == "RuntimeError: deliberate failure on evaluation 3"
    assert rows[5]["failed"] == "true" and rows[5]["reason"] == "objective is nan"
    assert float(rows[3]["loss"]) == float(rows[5]["loss"]) == 99999.0
    assert sum(r["failed"] == "true" for r in rows) == 2


def test_too_many_failures_stop_the_run(tmp_path, make_config):
    config = make_config(system={"name": "broken", "params": make_config()["system"]["params"]})
    with pytest.raises(EvaluationError, match="8 of 8 evaluations failed in generation 0, above max_failure_rate=0.5"):
        run(config, tmp_path / "run")
    assert len(_rows(tmp_path / "run")) == 8  # the generation was recorded before stopping


def test_the_head_collects_no_set_up_objects_until_the_run_is_closed(tmp_path, make_config, monkeypatch):
    # Frozen as the loop starts, the set-up's objects stay out of the collector through the final outputs
    # (which would otherwise begin with a full collection of the whole heap), and are back in it after.
    import mdopt.run

    frozen_at_the_end, final_outputs = [], mdopt.run._final_outputs
    monkeypatch.setattr(mdopt.run, "_final_outputs",
                        lambda *args: frozen_at_the_end.append(gc.get_freeze_count()) or final_outputs(*args))
    run(make_config(budget=16), tmp_path / "run")
    assert frozen_at_the_end[0] > 10_000 and gc.get_freeze_count() == 0
    with pytest.raises(EvaluationError):
        run(make_config(system={"name": "broken", "params": make_config()["system"]["params"]}), tmp_path / "broken")
    assert gc.get_freeze_count() == 0


def test_a_hanging_evaluation_is_killed_after_eval_timeout(tmp_path, make_config):
    config = make_config(
        system={"name": "hanging", "params": make_config()["system"]["params"]}, budget=8,
        executor={"name": "local", "processes": 2, "eval_timeout": 1.0},
    )
    result = run(config, tmp_path / "run")
    rows = _rows(tmp_path / "run")
    assert len(rows) == 8 and result.status == "FINISHED"
    assert rows[2]["failed"] == "true" and rows[2]["reason"].startswith("timeout: evaluation ran past eval_timeout=1")
    assert all(r["failed"] == "false" for i, r in enumerate(rows) if i != 2)


def test_freezing_a_subspace_keeps_it_at_its_initial_value_in_every_row(tmp_path, make_config):
    run(make_config(space={"freeze": ["physical", "decision"]}), tmp_path / "run")
    rows = _rows(tmp_path / "run")
    assert {r["mass"] for r in rows} == {"0.5"}
    assert {r["line[1]"] for r in rows} == {"0.0"}
    assert len({r["gain"] for r in rows}) == len(rows)


@pytest.mark.parametrize(
    ("changes", "error", "message"),
    [
        ({"budget": -1}, ConfigError, "budget must be a positive integer, got -1"),
        ({"num_workers": 0}, ConfigError, "num_workers must be a positive integer, got 0"),
        ({"seed": "x"}, ConfigError, "seed must be a non-negative integer, got 'x'"),
        ({"penalty": math.inf}, ConfigError, "penalty must be a finite number, got inf"),
        ({"progress": "loud"}, ConfigError, "unknown progress mode 'loud'; choose one of: auto, live, plain, none"),
        ({"executor": {"name": "nope"}}, UnknownNameError, "unknown executor 'nope'; choose one of: local, ray, serial"),
        ({"tracking": {"name": "nope"}}, UnknownNameError, "unknown tracker 'nope'; choose one of: mlflow, none"),
        ({"system": {"name": "nope"}}, UnknownNameError, "unknown system 'nope'; choose one of: "),
        ({"space": {"freeze": ["hardware"]}}, SpaceError, "unknown subspace 'hardware'"),
    ],
)
def test_bad_config_values_are_named(tmp_path, changes, error, message, make_config):
    with pytest.raises(error) as raised:
        run(make_config(**changes), tmp_path / "run")
    assert message in str(raised.value)


def test_inverted_bounds_from_the_config_name_the_parameter(tmp_path, make_config):
    config = make_config()
    config["system"]["params"]["mass"].update(lower=2.0, upper=1.0)
    with pytest.raises(SpaceError, match="parameter 'mass': lower bound 2 must be below upper bound 1"):
        run(config, tmp_path / "run")


def test_covariance_norm_shrinks_as_cma_converges(tmp_path, make_config):
    result = run(make_config(budget=160), tmp_path / "run")
    norms = [s.cov_norm for s in result.stats]
    assert np.mean(norms[-3:]) < 0.5 * np.mean(norms[:3])
    assert math.isnan(covariance_norm(np.zeros((1, 3))))
    assert covariance_norm(np.array([[0.0, 0.0], [1.0, 1.0]])) == pytest.approx(1.0)


@pytest.mark.parametrize("shape", [(24, 106), (106, 24), (2, 1), (5, 5)])
def test_covariance_norm_is_the_norm_of_numpys_covariance(shape):
    points = np.random.default_rng(0).uniform(0.2, 0.4, shape)
    expected = np.linalg.norm(np.atleast_2d(np.cov(points, rowvar=False)))
    assert covariance_norm(points) == pytest.approx(expected, rel=1e-12)


def test_workers_launched_before_a_failing_set_up_are_stopped(tmp_path, make_config):
    # The local workers start while the head builds the tracker and the run's files (run.open_run);
    # a file that cannot be written then fails the run, and must take the workers with it.
    (tmp_path / "run" / "config.yaml").mkdir(parents=True)  # the run's config cannot be written
    with pytest.raises(StorageError, match="config.yaml"):
        run(make_config(budget=8, executor={"name": "local", "processes": 2}), tmp_path / "run")
    assert multiprocessing.active_children() == []


def test_workers_launched_while_the_optimiser_is_built_are_stopped_if_the_config_is_bad(make_config):
    # prepare(launch=True) starts the workers before the optimiser's import and build; a config
    # found bad after that (an objective no metric has) must not leave them running.
    config = make_config(executor={"name": "local", "processes": 2}, objectives=["nope"])
    with pytest.raises(ConfigError, match="nope"):
        prepare(config, launch=True)
    assert multiprocessing.active_children() == []


def test_prepare_launches_the_workers_only_when_asked(make_config):
    config = make_config(executor={"name": "local", "processes": 2})
    idle = prepare(config)
    launched = prepare(config, launch=True)
    try:
        deadline = time.monotonic() + 60  # the pool is made in a thread (the fork server's first import)
        while len(multiprocessing.active_children()) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.2)
        assert len(multiprocessing.active_children()) == 2  # the launched pool's, and none of the idle one
    finally:
        launched.executor.close()
    idle.executor.close()
    assert multiprocessing.active_children() == []
