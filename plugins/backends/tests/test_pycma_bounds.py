"""FastBoundTransform and BoxedStrategy give cma's own numbers, bit for bit, on every branch."""

from __future__ import annotations

import cma.evolution_strategy
import numpy as np
import pytest
from cma import BoundTransform, CMAEvolutionStrategy
from mdopt_backends.pycma_backend import SeededNormal
from mdopt_backends.pycma_bounds import BoxedStrategy, FastBoundTransform

# Per-coordinate bounds of several widths and signs, a one-sided and an open coordinate, and
# the unit box the backend uses.
BOUNDS = [
    [0.0, 1.0],
    [[-5.0, -3.0, 0.0, 2.0, None, -1e3], [5.0, 7.0, 1e-3, 2.0 + 1e-9, 4.0, None]],
]


def _values(dimension: int, rng: np.random.Generator) -> np.ndarray:
    """Vectors that reach every step: the linear part, both margins, the mirrors, the periodic shift."""
    scale = rng.choice([1e-3, 0.05, 0.5, 3.0, 40.0, 1e6], size=(400, 1))
    centre = rng.choice([-1e3, -5.0, 0.0, 0.5, 1.0, 2.0, 6.0], size=(400, 1))
    values = centre + scale * rng.standard_normal((400, dimension))
    values[:40] = rng.uniform(0.06, 0.89, (40, dimension))  # wholly in the unit box's linear part
    return values


@pytest.mark.parametrize("bounds", BOUNDS)
def test_every_value_is_cmas_to_the_bit(bounds):
    dimension = 6
    ours, theirs = FastBoundTransform(bounds), BoundTransform(bounds)
    theirs.repair(np.zeros(dimension))  # size cma's transformation first, as its first call does in ours
    ours.repair(np.zeros(dimension))
    mapped = 0
    for x in _values(dimension, np.random.default_rng(0)):
        given = x.copy()
        expected, got = theirs.repair(x.copy()), ours.repair(x)
        assert np.array_equal(got, expected) and got.tobytes() == expected.tobytes(), (x, got, expected)
        assert np.array_equal(x, given)  # the input is left alone, as cma leaves it
        mapped += not np.array_equal(got, given)
    assert mapped > 300  # most vectors had coordinates outside the linear part


def test_an_unchanged_solution_comes_back_as_the_same_array_and_a_changed_one_as_a_copy():
    ours = FastBoundTransform([0.0, 1.0])
    inside = np.full(4, 0.5)
    ours.repair(inside)
    assert ours.repair(inside) is inside
    outside = np.array([0.5, 1.2, -0.3, 0.01])
    assert ours.repair(outside) is not outside and outside[1] == 1.2
    in_place = outside.copy()
    assert ours.repair(in_place, copy_if_changed=False) is in_place and np.array_equal(in_place, ours.repair(outside))


def test_infinities_nan_lists_integers_and_another_length_get_cmas_values():
    ours, theirs = FastBoundTransform([0.0, 1.0]), BoundTransform([0.0, 1.0])
    with np.errstate(invalid="ignore"):  # cma's own shift of an infinite coordinate
        for x in ([0.5, 2.0, -1.0], np.array([0.5, np.inf, 0.2]), np.array([0.5, np.nan, 3.0]), np.arange(3)):
            np.testing.assert_array_equal(ours.repair(x), theirs.repair(x))
    assert np.array_equal(ours.repair(np.array([3.0, 0.5])), theirs.repair(np.array([3.0, 0.5])))  # another length


@pytest.mark.parametrize(("sigma0", "bites"), [(0.05, False), (0.3, True), (0.33335, False), (0.5, True)])
def test_the_strategy_with_both_asks_what_cmas_own_asks(sigma0, bites):
    """106 dimensions from the box's corner: many coordinates bounce every generation, and the
    wider steps grow past cma's limit of a third of the box, or start past it (0.33335: within
    the slack cma allows on its first iterations)."""

    def strategy(kind, handler):
        options = {"bounds": [0.0, 1.0], "verbose": -9, "popsize": 24, "randn": SeededNormal(3), "BoundaryHandler": handler}
        return kind(np.r_[np.zeros(53), np.full(53, 0.97)], sigma0, options)

    ours, theirs = strategy(BoxedStrategy, FastBoundTransform), strategy(CMAEvolutionStrategy, BoundTransform)
    for _ in range(30):
        asked, expected = ours.ask(), theirs.ask()
        assert all(np.array_equal(a, b) for a, b in zip(asked, expected, strict=True))
        losses = [float(np.sum((x - 0.9) ** 2)) for x in asked]
        ours.tell(asked, losses)
        theirs.tell(expected, losses)
    for name in ("mean", "sigma", "pc", "pc2"):
        assert np.array_equal(getattr(ours, name), getattr(theirs, name)), name
    assert np.array_equal(ours.sm.C, theirs.sm.C) and np.array_equal(ours.sigma_vec.scaling, theirs.sigma_vec.scaling)
    assert np.any(ours.sigma_vec.scaling != 1.0) == bites  # the limit changed the steps where it should


def test_a_lower_limit_and_a_step_to_redistribute_are_left_to_cma():
    options = {"bounds": [0.0, 1.0], "verbose": -9, "randn": SeededNormal(0)}
    strategy = BoxedStrategy(np.full(4, 0.5), 0.05, options)
    assert strategy._within_limits()
    assert not BoxedStrategy(np.full(4, 0.5), 0.05, {**options, "minstd": 0.01})._within_limits()
    strategy.sigma = np.max(strategy.opts["maxstd"]) * 1.00005 / np.max(strategy.stds / strategy.sigma)
    assert strategy._within_limits()  # within the slack cma allows on its first two iterations
    strategy.countiter = 3
    assert not strategy._within_limits()
    strategy.sigma_vec.scaling = np.full(4, 2e3)  # every coordinate's factor above cma's 1e3
    strategy.sigma = 1e-6  # the steps themselves within the limit
    redistributes = hasattr(cma.evolution_strategy, "_redistribute_sigma_vec_above")  # not cma 4.0
    assert strategy._within_limits() != redistributes
