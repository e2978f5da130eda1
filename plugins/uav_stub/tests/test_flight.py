"""Whole flights through the evaluator: completion, determinism, infeasibility, speed."""

from __future__ import annotations

import math
import pickle
import time
from typing import Any

import pytest
from mdopt.testing import sample_params

from mdopt_uav_stub.evaluator import METRICS
from mdopt_uav_stub.plugin import setup

# Close to what a 1500-evaluation CMA run finds: 7.9 s against 19.0 s for the initial values.
TUNED = {"mass": 1.95, "arm_length": 0.29, "cruise_speed": 7.0, "acceptance_radius": 1.5,
         "kp_pos": 8.0, "kd_pos": 3.4, "kp_att": 1.8, "kd_att": 0.4}
UNSTABLE = {"kp_att": 1000.0, "kd_att": 0.01}  # attitude loop unstable behind the rotor lag


@pytest.fixture
def outcome_of(system_setup: Any, evaluator: Any, make_candidate: Any) -> Any:
    """``outcome_of(kp_att=1000.0)``: evaluate the initial values with some replaced."""
    return lambda **changes: evaluator.evaluate(make_candidate(system_setup.space, **changes))


def test_initial_parameters_complete_the_course(outcome_of: Any) -> None:
    outcome = outcome_of()
    assert outcome.feasible, outcome.reason
    assert outcome.metrics["waypoints_reached"] == 8
    assert 10.0 < outcome.objective < 30.0
    assert outcome.metrics["flight_time"] == outcome.objective
    assert outcome.metrics["path_length"] > 40.0  # the course's polyline is 44.8 m


def test_same_parameters_give_identical_outcomes(system_setup: Any, evaluator: Any, make_candidate: Any) -> None:
    tuned = make_candidate(system_setup.space, **TUNED)
    first = evaluator.evaluate(tuned)
    again = evaluator.evaluate(tuned)
    in_a_worker = pickle.loads(pickle.dumps(system_setup.make_evaluator))()
    elsewhere = in_a_worker.evaluate(pickle.loads(pickle.dumps(tuned)))
    assert first == again == elsewhere


def test_the_seed_does_not_matter(system_setup: Any, evaluator: Any, make_candidate: Any) -> None:
    a = evaluator.evaluate(make_candidate(system_setup.space, index=1))
    b = evaluator.evaluate(make_candidate(system_setup.space, index=2))
    assert a.objective == b.objective and a.metrics == b.metrics


def test_a_tuned_candidate_is_much_faster_than_the_initial_one(outcome_of: Any) -> None:
    tuned = outcome_of(**TUNED)
    assert tuned.feasible, tuned.reason
    assert tuned.objective < 0.5 * outcome_of().objective


def test_the_tuned_flight_needs_its_airframe(outcome_of: Any) -> None:
    tuned = outcome_of(**TUNED)
    # On the initial airframe (thrust-to-weight 1.48, against 1.77) the same flight crashes ...
    assert outcome_of(**{**TUNED, "mass": 1.5, "arm_length": 0.2}).reason == "crash"
    # ... and the airframe with the most thrust-to-weight (1.96) is slower: more inertia.
    strongest = outcome_of(**{**TUNED, "mass": 2.5, "arm_length": 0.35})
    assert strongest.metrics["thrust_to_weight"] > tuned.metrics["thrust_to_weight"]
    assert strongest.feasible and strongest.objective > tuned.objective


@pytest.mark.parametrize(
    "changes",
    [
        UNSTABLE,
        {"kp_att": 0.01, "kd_att": 0.01, "cruise_speed": 10.0},  # far too soft to hold attitude
        {"mass": 1.0, "arm_length": 0.35},  # the frame alone weighs 1 kg: no propulsion left
    ],
)
def test_absurd_designs_crash(outcome_of: Any, changes: dict[str, float]) -> None:
    outcome = outcome_of(**changes)
    assert not outcome.feasible
    assert outcome.reason == "crash"
    assert outcome.metrics["waypoints_reached"] < 8


def test_tiny_cruise_speed_times_out(outcome_of: Any) -> None:
    outcome = outcome_of(cruise_speed=0.2)
    assert not outcome.feasible
    assert outcome.reason == "timeout"
    assert outcome.metrics["flight_time"] == pytest.approx(30.0)


def test_every_declared_metric_is_returned_feasible_or_not(system_setup: Any, outcome_of: Any) -> None:
    for changes in ({}, {"cruise_speed": 0.2}, UNSTABLE):
        outcome = outcome_of(**changes)
        assert tuple(outcome.metrics) == METRICS == system_setup.metrics
        assert all(isinstance(v, float) for v in outcome.metrics.values())


def test_penalty_is_worse_than_any_finish_and_rewards_progress(outcome_of: Any) -> None:
    limit = 30.0
    early = outcome_of(**UNSTABLE)
    late = outcome_of(cruise_speed=0.9)
    assert late.reason == "timeout"
    assert late.metrics["waypoints_reached"] > early.metrics["waypoints_reached"]
    for outcome in (early, late):
        assert limit <= outcome.penalty <= 2 * limit
    assert late.penalty < early.penalty


def test_shaped_penalty_can_be_switched_off(make_config: Any, make_candidate: Any) -> None:
    flat = setup(make_config(shaped_penalty=False))
    outcome = flat.make_evaluator().evaluate(make_candidate(flat.space, cruise_speed=0.2))
    assert not outcome.feasible and outcome.penalty is None


def test_an_evaluation_takes_about_a_millisecond(system_setup: Any, evaluator: Any, make_candidate: Any) -> None:
    space = system_setup.space
    candidates = [make_candidate(space)]
    candidates += [make_candidate(space, index=i, **p.values) for i, p in enumerate(sample_params(space, 49, 0))]
    evaluator.evaluate(candidates[0])  # compile, or load numba's cache
    started = time.perf_counter()
    for c in candidates:
        evaluator.evaluate(c)
    per_evaluation = (time.perf_counter() - started) / len(candidates)
    # About 0.4 ms on one laptop core; the bound leaves room for a loaded CI machine.
    assert per_evaluation < 0.01, f"{per_evaluation * 1e3:.2f} ms per evaluation"


def test_a_finer_step_changes_the_course_time_little(outcome_of: Any, make_config: Any, make_candidate: Any) -> None:
    fine = setup(make_config(dt=0.001))
    outcome = fine.make_evaluator().evaluate(make_candidate(fine.space))
    assert outcome.feasible
    assert math.isclose(outcome.objective, outcome_of().objective, rel_tol=0.02)
