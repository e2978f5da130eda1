"""The Nevergrad backend: names, population sizes, options, and the loss guard."""

from __future__ import annotations

import math

import pytest

from mdopt import Choice, ConfigError, Float, SearchSpace
from mdopt.optimizers.base import OptimizerSpec
from mdopt.optimizers.nevergrad_backend import NevergradOptimizer, parametrization

SPACE = SearchSpace([Float(f"x{i}", "control", -1.0, 1.0) for i in range(4)])
PAPER_SIX = ["CMA", "TwoPointsDE", "NoisyDE", "PSO", "OnePlusOne", "RandomSearch"]


def _build(name: str, popsize=None, options=None, num_workers: int = 4) -> NevergradOptimizer:
    return NevergradOptimizer(OptimizerSpec("nevergrad", name, popsize, options), SPACE, 64, num_workers, 0)


@pytest.mark.parametrize("name", PAPER_SIX)
def test_the_papers_six_improve_on_a_quadratic(name):
    optimizer = _build(name)
    losses = []
    for _ in range(16):
        proposals = [optimizer.ask() for _ in range(4)]
        for proposal in proposals:
            loss = sum((proposal.params[f"x{i}"] - 0.3) ** 2 for i in range(4))
            losses.append(loss)
            optimizer.tell(proposal, loss)
    assert optimizer.asked == optimizer.told == 64
    assert min(losses) < min(losses[:4])  # later generations found better points than the first
    assert min(losses) < 0.5


def test_popsize_reaches_the_optimisers_that_have_one():
    assert _build("CMA", popsize=12).native._popsize == 12



def test_cma_keeps_a_population_below_the_batch_as_the_papers_code_did(capfd):
    # Nevergrad would raise it to num_workers; the paper's es/head.py overwrote it afterwards
    small = _build("CMA", popsize=3, num_workers=8)
    assert "optimizer.popsize=3 is below num_workers=8" in capfd.readouterr().err
    for generation in range(1, 3):
        proposals = [small.ask() for _ in range(8)]
        assert small.native._popsize == 3 and small.native.es.popsize == 3
        for proposal in proposals:
            small.tell(proposal, sum(proposal.params[f"x{i}"] ** 2 for i in range(4)))
        assert small.native.es.countiter == generation  # one update per batch, from its first 3
    assert small.told == 16
    _build("CMA", popsize=8, num_workers=8)
    assert capfd.readouterr().err == ""
    assert _build("TwoPointsDE", popsize="large").native.llambda == 30  # 7.5 x dimension 4
    assert _build("NoisyDE", popsize=30).native.llambda == 30
    assert _build("PSO", popsize=16).native.llambda == 16
    with pytest.raises(ConfigError, match="optimizer 'OnePlusOne' has no population size"):
        _build("OnePlusOne", popsize=8)
    with pytest.raises(ConfigError, match="optimizer.popsize='huge' is invalid for TwoPointsDE; use an integer >= 2 or"):
        _build("TwoPointsDE", popsize="huge")
    with pytest.raises(ConfigError, match="optimizer.popsize='large' is invalid for PSO; use an integer >= 2$"):
        _build("PSO", popsize="large")


def test_options_set_constructor_arguments_and_unknown_ones_are_named():
    assert _build("TwoPointsDE", options={"F1": 0.5}).native._config.F1 == 0.5
    with pytest.raises(ConfigError, match=r"optimizer 'PSO' has no option\(s\) warp; its options: "):
        _build("PSO", options={"warp": 2})


def test_sigma0_is_read_checked_and_refused_by_nevergrad():
    assert OptimizerSpec.from_config({"backend": "pycma", "name": "CMA", "sigma0": 1}).sigma0 == 1.0
    for bad in (0, -0.5, "big", True, math.inf):
        with pytest.raises(ConfigError, match=r"^optimizer.sigma0=.* must be a positive number"):
            OptimizerSpec.from_config({"name": "CMA", "sigma0": bad})
    with pytest.raises(ConfigError, match=r"^optimizer.sigma0 is not a Nevergrad setting .*options.scale"):
        NevergradOptimizer(OptimizerSpec("nevergrad", "CMA", sigma0=0.2), SPACE, 64, 4, 0)


def test_unknown_optimizer_is_named_with_close_matches():
    expected = r"unknown optimizer 'TwoPointDE' in Nevergrad's registry .*did you mean: TwoPointsDE"
    with pytest.raises(ConfigError, match=expected):
        _build("TwoPointDE")


def test_non_finite_losses_are_refused():
    optimizer = _build("CMA")
    with pytest.raises(ValueError, match="non-finite loss nan"):
        optimizer.tell(optimizer.ask(), math.nan)


def test_same_seed_same_proposals():
    def first_values(seed: int) -> list[float]:
        optimizer = NevergradOptimizer(OptimizerSpec("nevergrad", "CMA"), SPACE, 64, 4, seed)
        return [optimizer.ask().params["x0"] for _ in range(4)]

    assert first_values(1) == first_values(1)
    assert first_values(1) != first_values(2)


def test_cma_speed_up_changes_no_number_through_restarts_and_pickling():
    """mdopt's CMA (cached, and driven directly over the flat box) asks what Nevergrad's own CMA asks."""
    import pickle

    import nevergrad as ng
    import numpy as np

    from mdopt.optimizers.nevergrad_cma import CachedCMA

    space = SearchSpace([Float(f"x{i}", "control", -1.0, 1.0) for i in range(2)])
    ours = NevergradOptimizer(OptimizerSpec("nevergrad", "CMA"), space, 1600, 4, 0)
    plain = ng.optimizers.registry["CMA"](parametrization=parametrization(space, 0), budget=1600, num_workers=4)
    strategies = set()
    for generation in range(400):
        if generation == 200:
            ours = pickle.loads(pickle.dumps(ours))  # as a checkpoint and a resume do
        asked, expected = [ours.ask() for _ in range(4)], [plain.ask() for _ in range(4)]
        for proposal, candidate in zip(asked, expected, strict=True):
            assert proposal.params == space.decode(candidate.value)
            loss = float(np.sum((candidate.value - 0.3) ** 2))
            ours.tell(proposal, loss)
            plain.tell(candidate, loss)
        strategies.add(id(ours.native.optim._es))
    assert type(ours.native.optim) is CachedCMA
    assert len(strategies) > 2  # the strategy converged and was restarted, by Nevergrad's own code


def test_the_walk_over_nevergrads_wrappers_finds_their_optimizers():
    """The walk reads Nevergrad 1.0's private attributes; a Nevergrad that renames them fails here."""
    from nevergrad.optimization.optimizerlib import _CMA

    from mdopt.optimizers.nevergrad_cma import CachedCMA
    from mdopt.optimizers.nevergrad_tree import optimizer_tree

    for name in ("MetaCMA", "NGOpt", "Portfolio"):
        optimizer = _build(name)
        optimizer.tell(optimizer.ask(), 1.0)
        tree = list(optimizer_tree(optimizer.native))
        assert len(tree) > 1, f"found nothing inside {name}"
        assert not any(type(inner) is _CMA for inner in tree)  # every plain CMA switched to the cached one
        if name == "MetaCMA":
            assert any(isinstance(inner, CachedCMA) for inner in tree)


def test_nevergrad_is_capped_below_the_next_minor_version_and_the_installed_one_fits():
    import tomllib
    from importlib.metadata import version
    from pathlib import Path

    from packaging.requirements import Requirement

    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    (requirement,) = [Requirement(r) for r in pyproject["project"]["dependencies"] if r.startswith("nevergrad")]
    assert any(spec.operator == "<" for spec in requirement.specifier), "nevergrad needs an upper bound"
    assert requirement.specifier.contains(version("nevergrad"))
    assert not requirement.specifier.contains("1.1.0")


@pytest.mark.parametrize("name", ["RandomSearch", "OnePlusOne", "CMA"])
def test_a_choice_is_searched_over_all_its_options(name):
    # As one coordinate of the unit box, a choice was sampled around its initial option with a
    # sixth of the box as the step: RandomSearch drew the third option of three never in 160.
    space = SearchSpace([Float("x", "control", -1.0, 1.0), Choice("mode", "control", ("a", "b", "c"))])
    optimizer = NevergradOptimizer(OptimizerSpec("nevergrad", name), space, 240, 8, 0)
    drawn, best = [], (math.inf, None)
    for _ in range(10):
        proposals = [optimizer.ask() for _ in range(8)]
        for proposal in proposals:
            mode = proposal.params["mode"]
            loss = {"a": 2.0, "b": 1.0, "c": 0.0}[mode] + proposal.params["x"] ** 2
            drawn.append(mode)
            best = min(best, (loss, mode))
            optimizer.tell(proposal, loss)
    assert all(drawn.count(mode) >= 10 for mode in "abc"), drawn
    assert best[1] == "c"
