"""Conditional parameters: a choice whose options carry their own sub-parameters, in the core's
space, the Nevergrad parametrization and the conformance check."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from mdopt import Conditional, Float, Outcome, SearchSpace, SpaceError, System, SystemSetup
from mdopt.optimizers.base import OptimizerSpec
from mdopt.optimizers.nevergrad_backend import NevergradOptimizer
from mdopt.optimizers.nevergrad_space import parametrization
from mdopt.testing import ConformanceError, check_system, every_option

TABLE = {
    "mass": {"subspace": "physical", "lower": 1.0, "upper": 2.0},
    "loop": {
        "subspace": "control", "choices": ["pd", "damped", "off"], "init": "damped",
        "pd": {"kp": {"lower": 0.5, "upper": 8.0, "log": True}, "kd": {"lower": 0.1, "upper": 2.0}},
        "damped": {"w": {"lower": 1.0, "upper": 3.0, "init": 1.5}},
    },
    "v": {"subspace": "decision", "size": 2, "lower": 0.0, "upper": 1.0},
}


def space(**changes) -> SearchSpace:
    table = {**TABLE, "loop": {**TABLE["loop"], **changes}}
    return SearchSpace.from_table(table)


def test_a_choice_with_sub_tables_is_a_conditional_named_by_its_table_paths():
    s = space()
    loop = s["loop"]
    assert isinstance(loop, Conditional) and loop.choices == ("pd", "damped", "off")
    assert [sub.name for sub in loop.subs] == ["loop.pd.kp", "loop.pd.kd", "loop.damped.w"]
    assert all(sub.subspace.value == "control" for sub in loop.subs)  # the choice's, unless given
    assert isinstance(loop.branches["pd"][0], Float) and loop.branches["pd"][0].log
    assert s.names == ("mass", "loop", "v")
    assert s.columns() == ["mass", "loop", "loop.pd.kp", "loop.pd.kd", "loop.damped.w", "v[0]", "v[1]"]
    assert s.dimension == 1 + 1 + 3 + 2


def test_params_hold_only_the_chosen_options_values():
    s = space()
    initial = s.initial()
    assert dict(initial.values) == {"mass": 1.5, "loop": "damped", "loop.damped.w": 1.5, "v": pytest.approx([0.5, 0.5])}
    assert dict(initial.branch("loop")) == {"w": 1.5}
    assert s.row(initial) == [1.5, "damped", None, None, 1.5, 0.5, 0.5]  # inactive cells empty in history.csv
    assert s.by_subspace(initial)["control"] == {"loop": "damped", "loop.damped.w": 1.5}
    point = s.unit(initial)
    point[1] = 0.1  # the first slice: pd
    point[2:4] = [0.0, 1.0]
    decoded = s.decode(point)
    assert decoded["loop"] == "pd" and "loop.damped.w" not in decoded
    assert decoded["loop.pd.kp"] == pytest.approx(0.5) and decoded["loop.pd.kd"] == pytest.approx(2.0)
    assert s.decode(s.unit(decoded)).values.keys() == decoded.values.keys()
    off = s.decode(np.r_[0.5, 0.9, np.full(5, 0.5)])
    assert off["loop"] == "off" and dict(off.branch("loop")) == {}


def test_space_params_rebuilds_a_best_yaml_and_drops_inactive_values():
    s = space()
    flat = {"mass": 1.2, "loop": "pd", "loop.pd.kp": 2.0, "loop.pd.kd": 0.5, "loop.damped.w": 2.0, "v": [0.1, 0.2]}
    assert "loop.damped.w" not in s.params(flat)
    with pytest.raises(SpaceError, match="option 'pd' needs loop.pd.kd"):
        s.params({k: v for k, v in flat.items() if k != "loop.pd.kd"})


def test_freezing_the_subspace_holds_the_option_and_its_sub_parameters():
    frozen = space().freeze(["control"])
    assert frozen.dimension == 3
    params = frozen.decode(np.full(3, 0.9))
    assert params["loop"] == "damped" and params["loop.damped.w"] == 1.5


def test_a_changed_sub_parameter_bound_changes_the_description_a_resume_compares():
    table = {**TABLE, "loop": {**TABLE["loop"], "pd": {**TABLE["loop"]["pd"], "kd": {"lower": 0.1, "upper": 5.0}}}}
    assert SearchSpace.from_table(table).describe() != space().describe()


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"pid": {"ki": {"lower": 0, "upper": 1}}},
         "parameter 'loop': unknown field(s) or option(s) pid; valid: subspace, choices, init or an option with "
         "sub-parameters: pd, damped, off"),
        ({"init": "pid"}, "parameter 'loop': initial value 'pid' is not one of: pd, damped, off"),
        ({"pd": {"kp": {"subspace": "physical", "lower": 0, "upper": 1}}},
         "parameter 'loop.pd.kp': sub-parameters share their choice's subspace (control), got physical"),
        ({"pd": {"kp": {"lower": 2, "upper": 1}}}, "parameter 'loop.pd.kp': lower bound 2 must be below upper bound 1"),
        ({"pd": {"kp": {"lower": 0, "uper": 1}}}, "parameter 'loop.pd.kp': unknown field(s) uper"),
        ({"pd": {}}, "parameter loop.pd: expected a table of sub-parameters"),
        ({"choices": ["pd", "pd.x"], "pd": {"kp": {"lower": 0, "upper": 1}}, "damped": None, "init": None},
         "parameter 'loop': option 'pd.x' must be a name without dots"),
    ],
)
def test_a_bad_conditional_is_one_line_naming_the_valid_ones(changes, message):
    entry = {k: v for k, v in {**TABLE["loop"], **changes}.items() if v is not None or k == "init"}
    with pytest.raises(SpaceError) as error:
        SearchSpace.from_table({**TABLE, "loop": entry})
    assert str(error.value).startswith(message) and "\n" not in str(error.value)


def test_without_a_conditional_nevergrad_searches_one_flat_array_as_before():
    import nevergrad as ng

    plain = SearchSpace.from_table({"mass": TABLE["mass"], "v": TABLE["v"]})
    assert type(parametrization(plain, 0)) is ng.p.Array
    assert type(parametrization(space().freeze(["control"]), 0)) is ng.p.Array  # a frozen conditional is not searched
    root = parametrization(space(), 0)
    assert isinstance(root, ng.p.Dict) and isinstance(root["loop"], ng.p.Choice)
    assert isinstance(root["loop"].choices[0], ng.p.Array) and root["loop"].choices[2].value == "off"


def _loss(params) -> float:
    gains = params.branch("loop")
    return (params["mass"] - 1.2) ** 2 + {"pd": gains.get("kd", 0.0), "damped": 0.5, "off": 1.0}[params["loop"]]


@pytest.mark.parametrize("name", ["CMA", "TwoPointsDE"])
def test_nevergrad_learns_the_option_and_a_pickled_optimiser_carries_on_alike(name):
    optimizer = NevergradOptimizer(OptimizerSpec("nevergrad", name), space(), budget=800, num_workers=8, seed=1)
    chosen, blob = [], None
    for generation in range(60):
        proposals = [optimizer.ask() for _ in range(8)]
        for proposal in proposals:
            optimizer.tell(proposal, _loss(proposal.params))
        chosen.append([p.params["loop"] for p in proposals])
        if generation == 29:
            blob = pickle.dumps(optimizer)
    assert chosen[-1].count("pd") > 4  # the best option (pd with a small kd) dominates the last generation
    resumed = pickle.loads(blob)
    for generation in range(30, 60):
        proposals = [resumed.ask() for _ in range(8)]
        for proposal in proposals:
            resumed.tell(proposal, _loss(proposal.params))
        assert [p.params["loop"] for p in proposals] == chosen[generation]


class _ReadsItsOptionsGains:
    def __init__(self, careless: bool = False) -> None:
        self.careless = careless

    def __call__(self) -> "_ReadsItsOptionsGains":
        return self

    def evaluate(self, candidate) -> Outcome:
        params = candidate.params
        if self.careless:  # reads pd's gain whatever the option
            return Outcome(float(params["loop.pd.kp"]))
        return Outcome(_loss(params))


def _system(careless: bool) -> System:
    def setup(config):
        return SystemSetup(space=SearchSpace.from_table(config["system"]["params"]),
                           make_evaluator=_ReadsItsOptionsGains(careless), metrics=())

    return System(name="gains", summary="a system with a conditional parameter", setup=setup)


def test_check_system_tries_every_option_and_names_a_system_that_reads_an_inactive_one():
    config = {"system": {"params": TABLE}, "seed": 0}
    assert [p["loop"] for p in every_option(space())] == ["pd", "off"]
    check_system(_system(careless=False), config, evaluations=4)
    with pytest.raises(ConformanceError, match=r"candidate 0 \(loop=damped\): evaluate raised KeyError"):
        check_system(_system(careless=True), config, evaluations=4)
