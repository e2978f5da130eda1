"""The race car's scenario space: a neutral scenario drives exactly the nominal laps, each quantity
changes what it should, the noise follows the scenario's seed, and the track is a choice."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mdopt import Candidate, ConfigError, Scenario
from mdopt.run import prepare
from mdopt_racecar.scenario import apply
from mdopt_racecar.system import RacecarEvaluator, RacecarSettings, setup
from mdopt_racecar.vehicle import VehicleParams
from racecar_support import compose_config

NEUTRAL = {"mass_offset": 0.0, "friction_scale": 1.0, "stiffness_scale": 1.0, "steer_delay": 2,
           "actuator_noise": 0.0, "start_lateral": 0.0, "start_heading": 0.0, "track": "spielberg"}


def _scenario(**changes: object) -> Scenario:
    return Scenario(0, 1234, tuple({**NEUTRAL, **changes}.items()))


@pytest.fixture(scope="module")
def evaluator_and_params():
    config = compose_config("track=spielberg")
    params = setup(config).space.initial()
    params.values.update(v_min=1.0, v_max=6.0)
    return RacecarEvaluator(RacecarSettings.from_config(config)), params


def _outcome(evaluator_and_params, scenario: Scenario | None):
    evaluator, params = evaluator_and_params
    return evaluator.evaluate(Candidate(0, 0, params, seed=0, scenario=scenario))


def test_the_scenario_space_lists_every_quantity_with_the_runs_track():
    space = setup(compose_config("track=monza")).scenarios
    assert space is not None and space.names == tuple(NEUTRAL)
    assert all(s["track"] == "monza" for s in space.draw(5, (0,)))


def test_a_neutral_scenario_drives_exactly_the_nominal_laps(evaluator_and_params):
    nominal, neutral = _outcome(evaluator_and_params, None), _outcome(evaluator_and_params, _scenario())
    assert nominal.feasible and (neutral.objective, neutral.metrics) == (nominal.objective, nominal.metrics)


@pytest.mark.parametrize("change", [{"mass_offset": 0.3}, {"friction_scale": 0.9}, {"stiffness_scale": 1.1},
                                    {"steer_delay": 3}, {"actuator_noise": 0.01}, {"start_lateral": 0.1},
                                    {"start_heading": 0.05}, {"track": "monza"}])
def test_each_quantity_changes_the_laps(evaluator_and_params, change):
    nominal, changed = _outcome(evaluator_and_params, None), _outcome(evaluator_and_params, _scenario(**change))
    assert changed.metrics != nominal.metrics


def test_the_track_of_a_scenario_is_the_one_raced(evaluator_and_params):
    monza = _outcome(evaluator_and_params, _scenario(track="monza"))
    on_monza = RacecarEvaluator(RacecarSettings.from_config(compose_config("track=monza")))
    params = evaluator_and_params[1]
    alone = on_monza.evaluate(Candidate(0, 0, params, seed=0))
    assert (monza.objective, monza.feasible) == (alone.objective, alone.feasible)


def test_the_noise_follows_the_scenarios_seed():
    car = VehicleParams()
    from mdopt_racecar.actuation import SimProfile

    one = apply(_scenario(actuator_noise=0.01), car, SimProfile.named("current"), 100)
    again = apply(_scenario(actuator_noise=0.01), car, SimProfile.named("current"), 100)
    other = apply(Scenario(0, 99, _scenario(actuator_noise=0.01).values), car, SimProfile.named("current"), 100)
    assert np.array_equal(one.noise, again.noise) and not np.array_equal(one.noise, other.noise)
    assert one.noise.std() == pytest.approx(0.01, rel=0.3)
    heavy = apply(_scenario(mass_offset=0.2, friction_scale=0.9, stiffness_scale=1.1, steer_delay=3), car,
                  SimProfile.named("current"), 10)
    assert (heavy.vehicle.m, heavy.vehicle.mu) == pytest.approx((car.m + 0.2, car.mu * 0.9))
    assert heavy.vehicle.C_Sf == pytest.approx(car.C_Sf * 1.1) and heavy.profile.steer_delay_steps == 3
    assert heavy.noise is None


def test_an_unknown_track_in_the_scenarios_is_refused_naming_the_valid_ones():
    config = compose_config("robust.scenarios=2", "robust.distributions.track=[spielberg,nowhere]")
    with pytest.raises(ConfigError, match=r"robust.distributions.track: unknown track 'nowhere'; choose one of: "
                                          r"monza, silverstone, spielberg"):
        prepare(config)


@pytest.mark.e2e
def test_evaluate_a_race_car_run_on_held_out_scenarios(tmp_path):
    mdopt = str(Path(sys.executable).with_name("mdopt"))
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    common = ["system=racecar", "track=spielberg", "budget=4", "num_workers=4", "executor=serial", "tracking=none",
              "progress=none", "hydra.run.dir=run"]
    done = subprocess.run([mdopt, *common, "robust.scenarios=2"], cwd=tmp_path, env=env, text=True,
                          capture_output=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "(8 simulations: 2 scenarios each)" in done.stdout
    shown = subprocess.run([mdopt, "evaluate", "run", "--scenarios", "3", "executor=serial"], cwd=tmp_path, env=env,
                           text=True, capture_output=True, timeout=600)
    assert shown.returncode == 0, shown.stderr
    assert "scenarios      3" in shown.stdout
    assert (tmp_path / "run" / "evaluate_seed12345.csv").read_text().count("\n") == 4
    assert (tmp_path / "run" / "evaluate_seed12345.png").is_file()
