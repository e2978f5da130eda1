"""Robust optimisation over scenarios (mdopt/robust/, mdopt/scenarios.py), in-process on uav_stub
with Hydra's composition: the settings and their refusals, the scenario draws, the aggregation,
a run's history and scenarios.csv, common random numbers, and executor parity."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
import yaml

from mdopt import ConfigError, Normal, OneOf, Outcome, Quantity, ScenarioSpace, Uniform, compose_config
from mdopt.robust.fanout import combine
from mdopt.robust.settings import RobustPlan, RobustSettings
from mdopt.run import prepare, run
from support import history_rows
from support import history_without_times as without_times

CONFIG_YAML = Path(__file__).resolve().parents[1] / "conf" / "config.yaml"
BASE = ["system=uav_stub", "budget=24", "num_workers=6", "seed=5", "executor=serial", "tracking=none",
        "progress=none", "checkpoint_interval=0"]
ROBUST = ["robust.scenarios=3"]


def start(tmp_path: Path, *overrides: str, name: str = "run") -> Path:
    run(compose_config([*BASE, *overrides]), tmp_path / name)
    return tmp_path / name


def scenario_rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "scenarios.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_config_yaml_has_every_robust_setting_with_its_default():
    shipped = yaml.safe_load(CONFIG_YAML.read_text())["robust"]
    assert RobustSettings.from_config(shipped) == RobustSettings()
    assert set(shipped) == set(RobustSettings.__dataclass_fields__)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["robust.scenarios=0"], "robust.scenarios must be an integer >= 1 or null, got 0"),
        (["robust.scenarios=3", "robust.cvar_alpha=0"], "robust.cvar_alpha must be in (0, 1], got 0"),
        (["robust.scenarios=3", "robust.cvar_alpha=1.5"], "robust.cvar_alpha must be in (0, 1], got 1.5"),
        (["robust.scenarios=3", "robust.aggregate=median"], "unknown robust.aggregate 'median'; choose one of: mean"),
        (["robust.scenarios=3", "robust.resample=never"], "unknown robust.resample 'never'; choose one of: generation"),
        (["robust.scenarios=3", "robust.min_success=2"], "robust.min_success must be in [0, 1] or null, got 2"),
        (["robust.scenarios=3", "robust.distributions.gust=1"],
         "robust.distributions: unknown scenario quantity 'gust'; choose one of: mass_offset, wind_gust"),
        (["robust.distributions.gust=1"], "unknown scenario quantity 'gust'"),  # named even in a nominal run
        (["robust.scenarios=3", "robust.distributions.wind_gust={kind:normal,std:-1}"],
         "robust.distributions.wind_gust: normal needs std >= 0"),
        (["robust.scenarios=3", "robust.distributions.wind_gust={kind:gauss}"],
         "robust.distributions.wind_gust: unknown kind 'gauss'; choose one of: normal, uniform, integers, choice"),
    ],
)
def test_bad_robust_settings_are_refused_naming_the_value(overrides, message):
    with pytest.raises(ConfigError) as caught:
        prepare(compose_config([*BASE, *overrides]))
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_scenarios_of_a_system_without_a_scenario_space_are_refused(make_config):
    config = make_config(robust={"scenarios": 2})  # conftest's quadratic system declares none
    with pytest.raises(ConfigError, match=r"^robust.scenarios=2: system 'quadratic' declares no scenario space$"):
        prepare(config)


def test_the_same_seed_draws_the_same_scenarios_and_another_seed_others():
    space = ScenarioSpace((Quantity("a", Normal(0, 1)), Quantity("b", Uniform(2, 3)), Quantity("c", OneOf(("x", "y")))))
    one, again, other = space.draw(4, (1, 2)), space.draw(4, (1, 2)), space.draw(4, (1, 3))
    assert one == again and one != other
    assert [s.number for s in one] == [0, 1, 2, 3] and len({s.seed for s in one}) == 4
    assert all(2 <= s["b"] <= 3 and s["c"] in ("x", "y") for s in one)
    assert space.draw(2, (1, 2)) == one[:2]  # a scenario does not depend on how many are drawn


def test_a_clipped_normal_stays_within_its_bounds():
    space = ScenarioSpace((Quantity("a", Normal(1.0, 10.0, 0.5, 1.5)),))
    values = [s["a"] for s in space.draw(200, (0,))]
    assert min(values) == 0.5 and max(values) == 1.5


def _plan(**settings: object) -> RobustPlan:
    space = ScenarioSpace((Quantity("a", Normal(0, 1)),))
    return RobustPlan(RobustSettings(scenarios=4, **settings), space, 0)  # type: ignore[arg-type]


FOUR = [Outcome(10.0), Outcome(12.0), Outcome(14.0), Outcome.infeasible("crash", penalty=100.0)]


@pytest.mark.parametrize(
    ("settings", "objective"),
    [({"aggregate": "mean"}, 34.0), ({"aggregate": "worst"}, 100.0),
     ({"aggregate": "cvar", "cvar_alpha": 0.5}, 57.0), ({"aggregate": "cvar", "cvar_alpha": 1.0}, 34.0)],
)
def test_the_aggregate_of_the_scenarios_losses(settings, objective):
    outcome = combine(FOUR, _plan(**settings), 99999.0, ())
    assert outcome.feasible and outcome.objective == objective
    assert outcome.metrics["success_rate"] == 0.75
    assert [outcome.metrics[f"scenario_objective[{i}]"] for i in range(3)] == [10.0, 12.0, 14.0]
    assert math.isnan(outcome.metrics["scenario_objective[3]"])


def test_below_min_success_a_candidate_is_infeasible_with_a_penalty_shaped_by_its_shortfall():
    outcome = combine(FOUR, _plan(min_success=0.9), 1000.0, ())
    assert not outcome.feasible and outcome.objective == 34.0
    assert outcome.penalty == pytest.approx(34.0 + 0.15 * 1000.0)
    assert "success rate 0.75 below 0.9" in outcome.reason and "crash" in outcome.reason
    worse = combine([Outcome(10.0), *[Outcome.infeasible("crash", penalty=100.0)] * 3], _plan(min_success=0.9),
                    1000.0, ())
    assert worse.penalty > outcome.penalty
    assert combine(FOUR, _plan(min_success=0.75), 1000.0, ()).feasible


def test_a_robust_run_records_each_scenario_and_counts_candidates(tmp_path):
    run_dir = start(tmp_path, *ROBUST, "robust.distributions.wind_gust={kind:uniform,low:-3,high:3}")
    rows = history_rows(run_dir)
    assert len(rows) == 24  # the budget counts candidates
    for row in rows:
        objectives = [float(row[f"scenario_objective[{i}]"]) for i in range(3)]
        finished = [v for v in objectives if not math.isnan(v)]
        assert float(row["success_rate"]) == pytest.approx(len(finished) / 3)
        if row["feasible"] == "true" and len(finished) == 3:
            assert float(row["objective"]) == pytest.approx(sum(objectives) / 3)
    drawn = scenario_rows(run_dir)
    assert len(drawn) == 4 * 3  # a fresh set of three for each of the four generations
    assert list(drawn[0]) == ["round", "scenario", "seed", "mass_offset", "wind_gust", "gust_start", "gust_duration"]
    assert all(-3 <= float(r["wind_gust"]) <= 3 for r in drawn)
    assert len({r["wind_gust"] for r in drawn}) == 12


def test_resample_run_draws_one_set_for_the_whole_run(tmp_path):
    drawn = scenario_rows(start(tmp_path, *ROBUST, "robust.resample=run"))
    assert [(r["round"], r["scenario"]) for r in drawn] == [("0", "0"), ("0", "1"), ("0", "2")]


def test_a_nominal_run_is_unchanged_by_the_robust_table(tmp_path):
    nominal = start(tmp_path, name="nominal")
    assert not (nominal / "scenarios.csv").exists()
    assert "success_rate" not in history_rows(nominal)[0]


def _outcomes(resample: str, generations: tuple[int, ...]) -> list[Outcome]:
    """The initial candidate's aggregated outcome in each of ``generations``, through the run's fan-out."""
    from mdopt.executors.serial import SerialExecutor
    from mdopt.robust.fanout import ScenarioExecutor
    from mdopt.system import Candidate

    prepared = prepare(compose_config([*BASE, *ROBUST, f"robust.resample={resample}",
                                       "robust.distributions.wind_gust={kind:normal,std:4}"]))
    prepared.optimizer.close()
    assert prepared.robust is not None
    executor = ScenarioExecutor(SerialExecutor(), prepared.robust, 99999.0, ())
    executor.start(prepared.setup.make_evaluator)
    params = prepared.space.initial()
    for index, generation in enumerate(generations):
        executor.submit(Candidate(index, generation, params, seed=index))
    outcomes = list(executor.results())
    assert executor.simulations == 3 * len(generations)
    return outcomes


def test_common_random_numbers_every_candidate_of_a_generation_sees_the_same_scenarios():
    same, twin, other = _outcomes("generation", (0, 0, 1))
    assert same.metrics == twin.metrics and same.objective == twin.objective  # one generation: the same scenarios
    assert other.metrics != same.metrics  # the next generation draws afresh
    first, later = _outcomes("run", (0, 7))
    assert first.metrics == later.metrics  # robust.resample=run: one set for the whole run


def test_same_history_and_scenarios_whatever_the_executor(tmp_path):
    serial = start(tmp_path, *ROBUST, name="serial")
    local = start(tmp_path, *ROBUST, "executor=local", "executor.processes=2", name="local")
    assert without_times(serial) == without_times(local)
    for name in ("scenarios.csv", "best.yaml"):
        assert (serial / name).read_text() == (local / name).read_text()


@pytest.mark.e2e  # a real local Ray instance
@pytest.mark.slow
@pytest.mark.xdist_group("ray")  # one Ray instance at a time under dev.py's -n
def test_same_history_and_scenarios_on_ray(tmp_path):
    serial = start(tmp_path, *ROBUST, name="serial")
    ray = start(tmp_path, *ROBUST, "executor=ray", "executor.num_cpus=2", name="ray")
    assert without_times(serial) == without_times(ray)
    assert (serial / "scenarios.csv").read_text() == (ray / "scenarios.csv").read_text()


def test_the_robust_spielberg_experiment_compares_runs_at_the_same_number_of_simulations():
    from hydra import initialize_config_module

    from mdopt.cli import _compose, _jobs, register_search_path

    register_search_path()
    with initialize_config_module(config_module="mdopt.conf", version_base="1.3"):
        jobs = [_compose(job) for job in _jobs(["+experiment=robust_spielberg"], multirun=True)]
    shown = [(c["robust"]["scenarios"], c["budget"], c["robust"]["min_success"], c["track"]["name"]) for c in jobs]
    assert shown == [(None, 7680, 0.9, "spielberg"), (8, 960, 0.9, "spielberg"), (16, 480, 0.9, "spielberg")]
    assert {(c["robust"]["scenarios"] or 1) * c["budget"] for c in jobs} == {7680}


def test_check_system_checks_a_declared_scenario_space(make_config):
    from dataclasses import replace

    from mdopt.testing import ConformanceError, check_system, quadratic_system

    base = quadratic_system("quadratic")
    space = ScenarioSpace((Quantity("a", Normal(0.0, 1.0)),))
    check_system(replace(base, setup=lambda c: replace(base.setup(c), scenarios=space)), make_config())
    broken = replace(base, setup=lambda c: replace(base.setup(c), scenarios=("a",)))
    with pytest.raises(ConformanceError, match="SystemSetup.scenarios must be an mdopt.ScenarioSpace, got tuple"):
        check_system(broken, make_config())
