"""The race car as an mdopt system: conformance, every controller on every track, penalties."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mdopt_racecar.conf
import numpy as np
import pytest
from mdopt import Candidate, SpaceError
from mdopt.testing import check_system
from mdopt_racecar.controllers.table import CONTROLLERS, VARIANTS
from mdopt_racecar.models import DEFAULT_MODEL, MODELS
from mdopt_racecar.plugin import RACECAR
from mdopt_racecar.system import ANY, RacecarEvaluator, RacecarSettings, controller_for, setup
from racecar_support import compose_config

TRACKS = ("spielberg", "silverstone", "monza")


def test_the_controller_table_and_the_config_group_list_the_same_controllers():
    group = Path(mdopt_racecar.conf.__file__).parent / "controller"
    assert sorted(p.stem for p in group.glob("*.yaml")) == sorted([*CONTROLLERS, ANY])  # any: each candidate's
    steps = [config.step for kind in CONTROLLERS.values() for config in kind.variants.values()]
    assert len(set(steps)) == len(steps), f"two configurations share a step kernel: {steps}"  # one inherited it
    for name, kind in CONTROLLERS.items():
        config = compose_config(f"controller={name}")
        group_config = config["controller"]
        assert group_config["name"] == name
        assert tuple(group_config["params"]) == kind.params
        assert ("variant" in group_config) == kind.has_variants
        assert set(kind.options) <= set(group_config)
        settings = RacecarSettings.from_config(config)
        params = setup(config).space.initial()
        for variant in VARIANTS:
            built = controller_for(dataclasses.replace(settings, controller_variant=variant), params)
            assert type(built) is kind.config_type(variant)


def _candidate(config: dict, **values: object) -> Candidate:
    space = setup(config).space
    params = space.initial()
    params.values.update(values)
    return Candidate(index=0, generation=0, params=params, seed=0)


def test_conformance():
    check_system(RACECAR, compose_config(), evaluations=6)


# The default model's laps are test_raceline_robust.py's, from the initial candidate.
@pytest.mark.parametrize("model", [model for model in MODELS if model != DEFAULT_MODEL])
@pytest.mark.parametrize("track", TRACKS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_each_controller_drives_each_track_for_two_laps_on_the_centerline(track, controller, model):
    config = compose_config(f"track={track}", f"controller={controller}", f"system.model={model}")
    evaluator = RacecarEvaluator(RacecarSettings.from_config(config))
    outcome = evaluator.evaluate(_candidate(config, v_min=1.0, v_max=6.0))  # offsets 0: the centerline
    assert outcome.feasible, outcome.reason
    assert outcome.metrics["collision"] == 0.0 and outcome.metrics["progress"] == 1.0
    assert outcome.objective == pytest.approx(outcome.metrics["lap_1"] + outcome.metrics["lap_2"], abs=1e-9)
    length = evaluator.track.clength
    assert 2 * length / 6.0 < outcome.objective < 240.0  # never faster than v_max all the way


def test_a_crash_gets_a_progress_shaped_penalty_above_every_feasible_time():
    config = compose_config("bounds=relaxed")
    evaluator = RacecarEvaluator(RacecarSettings.from_config(config))
    outcome = evaluator.evaluate(_candidate(config, v_min=10.0, v_max=20.0, lookahead=0.2))
    assert not outcome.feasible and outcome.reason in ("collision", "diverged")
    progress = outcome.metrics["progress"]
    assert 0.0 < progress < 1.0
    assert outcome.penalty == pytest.approx(240.0 * (2.0 - progress))
    flat = compose_config("bounds=relaxed", "system.penalty=flat")
    crashed = RacecarEvaluator(RacecarSettings.from_config(flat)).evaluate(
        _candidate(flat, v_min=10.0, v_max=20.0, lookahead=0.2)
    )
    assert not crashed.feasible and crashed.penalty is None  # the run's flat penalty applies


def test_an_invalid_race_line_is_infeasible_not_an_error():
    config = compose_config("system.control_points=300")
    offsets = np.where(np.arange(300) % 2 == 0, 0.5, -0.5)  # +-0.55 m every 1.1 m: curvature beyond the car
    outcome = RacecarEvaluator(RacecarSettings.from_config(config)).evaluate(_candidate(config, offsets=offsets))
    assert not outcome.feasible and outcome.reason.startswith("invalid race line:")
    assert outcome.penalty == 480.0 and math.isnan(outcome.metrics["lap_1"])


def test_lr_follows_lf_and_mass_reaches_the_car():
    from mdopt_racecar.system import vehicle_for

    car = vehicle_for({"mass": 3.2, "lf": 0.16})
    assert car.m == 3.2 and car.lf == 0.16 and car.lr == pytest.approx(0.3302 - 0.16)
    assert car.I == pytest.approx(0.04712)


def test_relaxed_bounds_and_overrides_reach_the_space():
    space = setup(compose_config("bounds=relaxed")).space
    assert (space["mass"].lower, space["mass"].upper) == (1.0, 10.0)
    assert (space["lookahead"].lower, space["lookahead"].upper) == (0.2, 10.0)
    space = setup(compose_config("system.params.mass.upper=5", "system.control_points=110", "track=monza")).space
    assert space["mass"].upper == 5.0 and space["offsets"].width == 110
    lqr = setup(compose_config("controller=lqr")).space
    assert [p.name for p in lqr.parameters if p.subspace.value == "control"] == ["q1", "q2", "q3", "q4", "r"]


def test_inverted_bounds_and_unknown_controller_params_are_named():
    with pytest.raises(SpaceError, match="parameter 'v_max': lower bound 15 must be below upper bound 6"):
        setup(compose_config("system.params.v_max.lower=15", "system.params.v_max.upper=6"))
    with pytest.raises(SpaceError, match="controller.params: unknown gain; expected: lookahead"):
        setup(compose_config("+controller.params.gain={subspace: control, lower: 0, upper: 1}"))


def test_the_profile_and_steering_delay_reach_the_simulator():
    settings = RacecarSettings.from_config(compose_config("system.profile=paper2021", "system.steer_delay=0"))
    profile = settings.sim_profile()
    assert (profile.integrator, profile.k, profile.v_kin, profile.steer_delay_steps) == ("euler", 2.0, 0.1, 0)
    assert RacecarSettings.from_config(compose_config()).sim_profile().steer_delay_steps == 2
    config = compose_config("system.profile=paper2021")
    outcome = RacecarEvaluator(RacecarSettings.from_config(config)).evaluate(_candidate(config, v_max=6.0))
    assert outcome.feasible, outcome.reason
