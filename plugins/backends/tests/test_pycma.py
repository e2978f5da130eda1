"""The pycma backend: whole generations, the unit box, seeding, pickling mid-run, bad input."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

import mdopt
from mdopt_backends.pycma_backend import SIGMA0, PycmaOptimizer

BOX = mdopt.SearchSpace([mdopt.FloatVector("x", "decision", 6, -5.0, 5.0, init=4.9)])


def _pycma(space, seed=0, num_workers=4, **settings) -> PycmaOptimizer:
    return PycmaOptimizer(mdopt.OptimizerSpec("pycma", "CMA", **settings), space, num_workers, seed)


def test_a_whole_generation_is_asked_from_cma_at_once_and_told_whole(space):
    optimizer = _pycma(space, num_workers=3, popsize=6)
    first = [optimizer.ask() for _ in range(3)]
    assert optimizer.native.countiter == 0 and len(optimizer._generation) == 6
    for proposal in first:
        optimizer.tell(proposal, 1.0)
    rest = [optimizer.ask() for _ in range(3)]
    for proposal in rest[:2]:
        optimizer.tell(proposal, 1.0)
    assert optimizer.native.countiter == 0
    optimizer.tell(rest[2], 0.5)
    assert optimizer.native.countiter == 1  # told once all six were in


def test_a_batch_of_the_loop_is_decoded_at_once_as_each_candidate_alone(space):
    optimizer, alone = _pycma(space, num_workers=3, popsize=6), _pycma(space, num_workers=3, popsize=6)
    first = optimizer.ask()
    assert len(optimizer._queued) == 2  # the rest of the batch of 3, decoded with it
    batch = [first, optimizer.ask(), optimizer.ask()]
    points = [alone._ask()[1] for _ in range(3)]
    assert [optimizer.space.row(p.params) for p in batch] == [space.row(space.decode(x)) for x in points]
    assert [p.token for p in batch] == [0, 1, 2] and not optimizer._queued and optimizer.asked == 3


@pytest.mark.parametrize(("num_workers", "popsize"), [(4, 12), (8, 16), (24, 24)])
def test_cmas_own_population_is_rounded_up_to_whole_batches(space, num_workers, popsize):
    assert _pycma(space, num_workers=num_workers).native.popsize == popsize  # cma's own: 4 + 3 ln 7 = 9


def test_candidates_stay_in_the_box_even_from_its_corner():
    optimizer = _pycma(BOX, sigma0=0.5)
    points = [optimizer.space.unit(optimizer.ask().params) for _ in range(50)]
    assert np.all(np.array(points) >= 0.0) and np.all(np.array(points) <= 1.0)


def test_popsize_and_sigma0_reach_cma(space):
    assert _pycma(space, popsize=12, sigma0=0.1).native.popsize == 12
    assert _pycma(space, sigma0=0.1).native.sigma0 == 0.1 and _pycma(space).native.sigma0 == SIGMA0


def test_cmas_box_handlers_are_taken_by_name(space):
    from cma import BoundPenalty
    from mdopt_backends.pycma_bounds import FastBoundTransform

    assert type(_pycma(space).native.boundary_handler) is FastBoundTransform
    assert type(_pycma(space, options={"BoundaryHandler": "BoundTransform"}).native.boundary_handler) is FastBoundTransform
    assert type(_pycma(space, options={"BoundaryHandler": "BoundPenalty"}).native.boundary_handler) is BoundPenalty


def test_cmas_warnings_are_shown_only_when_it_takes_the_options(space):
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        _pycma(space, options={"maxstd": 1e-4, "verbose": 1})  # cma warns of the steps it cut, at verbose 1
    assert any("Sampling standard deviation" in str(warning.message) for warning in shown)
    with warnings.catch_warnings(record=True) as caught, pytest.raises(mdopt.ConfigError, match="refused"):
        warnings.simplefilter("always")
        _pycma(space, options={"CMA_diagonal": "sometimes"})  # cma warns that it cannot read it, then fails
    assert not caught


def test_same_seed_same_candidates_whatever_numpys_global_rng(space, drive):
    np.random.seed(1)
    first = drive(_pycma(space, seed=3), 5, 4)
    np.random.seed(2)
    assert drive(_pycma(space, seed=3), 5, 4) == first
    assert drive(_pycma(space, seed=4), 5, 4) != first


def test_a_pickled_strategy_carries_on_as_the_uninterrupted_one(space, drive):
    whole = drive(_pycma(space), 7, 4)
    optimizer = _pycma(space)
    before = drive(optimizer, 4, 4)  # in the middle of cma's second generation of 12
    np.random.seed(123)
    assert before + drive(pickle.loads(pickle.dumps(optimizer)), 3, 4) == whole


def test_cma_converges_on_the_bowl(drive):
    rows = drive(_pycma(BOX, num_workers=8, popsize=8), 90, 8)  # from the corner, in steps of 0.05 of the box
    assert np.allclose(np.mean(rows[-8:], axis=0), -2.5, atol=0.1)  # 0.25 of [-5, 5]


@pytest.mark.parametrize(
    ("name", "settings", "message"),
    [
        ("CMAES", {}, r"^unknown pycma optimizer 'CMAES'; choose one of: CMA$"),
        ("CMA", {"popsize": 1}, r"^optimizer.popsize=1 is invalid for pycma; use an integer >= 2 or null$"),
        ("CMA", {"popsize": "large"}, r"^optimizer.popsize='large' is invalid for pycma"),
        ("CMA", {"popsize": 10}, r"^optimizer.popsize=10 is not a multiple of num_workers=4: .*; use 12$"),
        ("CMA", {"options": {"bounds": [0, 2]}}, r"^optimizer.options.bounds is set by mdopt for pycma; leave it out$"),
        ("CMA", {"options": {"CMA_nope": 1}}, r"^pycma has no option 'CMA_nope'"),
        ("CMA", {"options": {"BoundaryHandler": "BoundNope"}}, (
            r"^optimizer.options.BoundaryHandler='BoundNope' is not one of cma's box handlers; "
            r"choose one of: BoundTransform, BoundPenalty$"
        )),
        ("CMA", {"options": {"BoundaryHandler": [1]}}, r"^optimizer.options.BoundaryHandler=\[1\] is not one of"),
        ("CMA", {"options": {"CMA_diagonal": "sometimes"}}, r"^pycma refused its options .*CMA_diagonal"),
    ],
)
def test_bad_settings_are_named_in_one_line(space, name, settings, message):
    with pytest.raises(mdopt.ConfigError, match=message) as caught:
        PycmaOptimizer(mdopt.OptimizerSpec("pycma", name, **settings), space, 4, 0)
    assert "\n" not in str(caught.value)


def _ask_and_tell(optimizer: PycmaOptimizer, count: int) -> list:
    proposals = [optimizer.ask() for _ in range(count)]
    for proposal in proposals:
        optimizer.tell(proposal, float(np.sum((optimizer.space.unit(proposal.params) - 0.25) ** 2)))
    return [optimizer.space.row(p.params) for p in proposals]


def test_the_strategy_is_copied_before_an_ask_only_when_a_checkpoint_can_fall_inside_the_generation(space):
    # In generations of one batch, a checkpoint falls inside one only where the budget ends in it.
    reference = _pycma(space, popsize=4)
    whole = [row for _ in range(4) for row in _ask_and_tell(reference, 4)]
    optimizer = PycmaOptimizer(mdopt.OptimizerSpec("pycma", "CMA", popsize=4), space, 4, 0, budget=10)
    rows = _ask_and_tell(optimizer, 4) + _ask_and_tell(optimizer, 4)
    assert optimizer._before_ask is None
    rows += _ask_and_tell(optimizer, 2)  # the run's last, partial batch: 8 + 4 > 10
    assert optimizer._before_ask is not None
    resumed = pickle.loads(pickle.dumps(optimizer))  # and resumed with a larger budget
    assert rows + _ask_and_tell(resumed, 2) + _ask_and_tell(resumed, 4) == whole


def test_pickling_inside_a_batch_is_refused_with_the_reason(space):
    optimizer = PycmaOptimizer(mdopt.OptimizerSpec("pycma", "CMA", popsize=4), space, 4, 0, budget=100)
    optimizer.ask()
    with pytest.raises(mdopt.OptimizerError, match="in the middle of a batch"):
        pickle.dumps(optimizer)
