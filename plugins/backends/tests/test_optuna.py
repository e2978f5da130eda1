"""The Optuna backend: the space as Optuna distributions, seeding, pickling mid-run, bad input."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import mdopt
from mdopt_backends.optuna_backend import OptunaOptimizer, distributions

SAMPLERS = ["TPESampler", "CmaEsSampler", "NSGAIISampler", "RandomSampler", "QMCSampler"]


def _optuna(space, name="TPESampler", seed=0, **settings) -> OptunaOptimizer:
    return OptunaOptimizer(mdopt.OptimizerSpec("optuna", name, **settings), space, seed)


def test_every_kind_of_parameter_becomes_its_own_distribution(space):
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    table = distributions(space)
    assert list(table) == ["mass", "gain", "laps", "mode", "line[0]", "line[1]", "line[2]"]
    assert table["gain"] == FloatDistribution(0.01, 10.0, log=True)
    assert table["mass"] == FloatDistribution(1.0, 3.0)
    assert table["laps"] == IntDistribution(1, 5)
    assert table["mode"] == CategoricalDistribution(("slow", "fast", "safe"))
    assert table["line[2]"] == FloatDistribution(-1.0, 1.0)


def test_a_frozen_parameter_is_not_searched(space):
    assert list(distributions(space.freeze(["physical", "control"]))) == ["laps", "mode", "line[0]", "line[1]", "line[2]"]


def test_the_candidates_are_the_values_optuna_sampled(space):
    optimizer = _optuna(space, "RandomSampler")
    proposal = optimizer.ask()
    (trial,) = optimizer.native.get_trials(deepcopy=False)
    params = proposal.params
    assert params["laps"] == trial.params["laps"] and params["mode"] == trial.params["mode"]
    assert params["mass"] == pytest.approx(trial.params["mass"]) and params["gain"] == pytest.approx(trial.params["gain"])
    assert np.allclose(params["line"], [trial.params[f"line[{i}]"] for i in range(3)])


@pytest.mark.parametrize("name", SAMPLERS)
def test_same_seed_same_candidates_and_another_seed_others(space, drive, name):
    first, again = (drive(_optuna(space, name, seed=3), 4, 6) for _ in range(2))
    assert first == again
    assert drive(_optuna(space, name, seed=4), 4, 6) != first


@pytest.mark.parametrize("name", SAMPLERS)
def test_a_pickled_study_carries_on_as_the_uninterrupted_one(space, drive, name):
    whole = drive(_optuna(space, name), 6, 4)
    optimizer = _optuna(space, name)
    before = drive(optimizer, 3, 4)
    np.random.seed(123)  # the sampler's RNG is its own: NumPy's global one does not matter
    resumed = pickle.loads(pickle.dumps(optimizer))
    assert before + drive(resumed, 3, 4) == whole


def test_tpe_learns_the_bowl(space, drive):
    rows = drive(_optuna(space, "TPESampler", options={"n_startup_trials": 10}), 10, 8)
    masses = [row[0] for row in rows]
    assert abs(np.mean(masses[-16:]) - 1.5) < abs(np.mean(masses[:16]) - 1.5)  # 0.25 of [1, 3] is 1.5


def test_popsize_reaches_the_samplers_with_a_population(space):
    assert _optuna(space, "CmaEsSampler", popsize=6).native.sampler._popsize == 6
    assert _optuna(space, "NSGAIISampler", popsize=6).native.sampler._population_size == 6


def test_only_the_genetic_samplers_are_refused_for_one_objective():
    from mdopt.registry import registry

    backend = registry().optimizer_backend("optuna")
    for name in backend.names():
        if name in ("NSGAIISampler", "NSGAIIISampler"):
            with pytest.raises(mdopt.ConfigError, match=rf"^optimizer.name={name} needs several objectives .*"
                               r"choose one of: TPESampler, CmaEsSampler, GPSampler, RandomSampler, QMCSampler$"):
                backend.check_objectives(name, 1)
        else:
            backend.check_objectives(name, 1)
        backend.check_objectives(name, 2)  # what a run of several objectives will ask


@pytest.mark.parametrize(
    ("name", "settings", "message"),
    [
        ("TPE", {}, r"^unknown Optuna sampler 'TPE' \(did you mean TPESampler\?\); choose one of: TPESampler, CmaEsSampler, "),
        ("GridSampler", {}, r"^unknown Optuna sampler 'GridSampler'.*; choose one of: .*NSGAIISampler"),
        ("TPESampler", {"options": {"n_startup": 3}}, r"^Optuna's TPESampler takes no option 'n_startup'; its options: .*n_startup_trials"),
        ("TPESampler", {"options": {"seed": 3}}, r"^optimizer.options.seed is set by mdopt; use seed$"),
        ("TPESampler", {"popsize": 8}, r"^Optuna's TPESampler has no optimizer.popsize; samplers that do: CmaEsSampler, NSGAIISampler"),
        ("CmaEsSampler", {"sigma0": 0.2}, r"^optimizer.sigma0 is pycma's setting; Optuna's CmaEsSampler takes none$"),
        ("NSGAIISampler", {"popsize": 1}, r"^optimizer.popsize=1 is invalid for NSGAIISampler; use an integer >= 2$"),
    ],
)
def test_bad_settings_are_named_in_one_line(space, name, settings, message):
    with pytest.raises(mdopt.ConfigError, match=message) as caught:
        _optuna(space, name, **settings)
    assert "\n" not in str(caught.value)


def test_a_conditional_is_asked_define_by_run_the_option_then_only_its_sub_parameters():
    space = mdopt.SearchSpace.from_table({
        "mass": {"subspace": "physical", "lower": 1.0, "upper": 3.0},
        "loop": {"subspace": "control", "choices": ["pd", "damped", "off"],
                 "pd": {"kp": {"lower": 0.5, "upper": 8.0, "log": True}, "kd": {"lower": 0.1, "upper": 2.0}},
                 "damped": {"w": {"size": 2, "lower": 1.0, "upper": 3.0}}},
    })
    assert list(distributions(space)) == ["mass"]  # the conditional is asked trial by trial
    optimizer = _optuna(space, "TPESampler", seed=3)
    seen = set()
    for _ in range(30):
        proposal = optimizer.ask()
        trial = optimizer.native.get_trials(deepcopy=False)[-1]
        option = proposal.params["loop"]
        wanted = {"pd": ["loop.pd.kp", "loop.pd.kd"], "damped": ["loop.damped.w[0]", "loop.damped.w[1]"], "off": []}
        assert list(trial.params) == ["mass", "loop", *wanted[option]]
        assert {k for k in proposal.params if k.startswith("loop.")} == {k.split("[")[0] for k in wanted[option]}
        if option == "pd":
            assert proposal.params["loop.pd.kp"] == pytest.approx(trial.params["loop.pd.kp"])
        seen.add(option)
        optimizer.tell(proposal, float(proposal.params["mass"]) + (0.0 if option == "pd" else 1.0))
    assert seen == {"pd", "damped", "off"}
