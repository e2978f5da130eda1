"""Nevergrad's CMA driven directly (mdopt/optimizers/nevergrad_direct.py) gives Nevergrad's own numbers, bit for bit."""

from __future__ import annotations

import pickle
import warnings

import nevergrad as ng
import numpy as np
import pytest

from mdopt.optimizers.nevergrad_cma import CachedCMA, set_population, speed_up
from mdopt.optimizers.nevergrad_direct import DirectCMA, drives


def _cma(dimension: int, seed: int, num_workers: int, popsize: int | None = None, init: float = 0.5):
    root = ng.p.Array(init=np.full(dimension, init), lower=0.0, upper=1.0)
    root.random_state = np.random.RandomState(seed)
    family = ng.optimizers.registry["CMA"] if popsize is None else ng.optimizers.ParametrizedCMA(popsize=popsize)
    optimizer = family(parametrization=root, budget=10_000, num_workers=num_workers)
    if popsize is not None:
        set_population(optimizer, popsize, num_workers)
    return optimizer


def _loss(x: np.ndarray, kind: str) -> float:
    if kind == "flat":  # every point equal: the strategy stops and Nevergrad restarts it
        return 1.0
    target = 1.1 if kind == "edge" else 0.3  # beyond the box: most samples bounce off its faces
    return float(np.sum((x - target) ** 2))


def _count_bounces(direct: DirectCMA, counts: list[int]) -> None:
    """Count, into ``counts``, the samples of each generation that leave the box (and so are bounced)."""
    mapped = DirectCMA._mapped.__get__(direct)

    def counting(samples: np.ndarray):
        inside = direct._sigma * (samples + direct._reduced_init)
        counts.append(int(((inside < 0.0) | (inside > 1.0)).any(axis=1).sum()))
        return mapped(samples)

    direct._mapped = counting  # an instance attribute: set again after each pickling


CASES = {
    "MetaCMA's bounded CMA, the race car's 106 dimensions": (106, None, 24, "edge", 25),
    "a population below the batch (the paper's study)": (12, 3, 8, "edge", 40),
    "a population of two batches": (30, 48, 24, "inside", 12),
    "restarts of a stopped strategy": (6, None, 8, "flat", 80),
}


@pytest.mark.parametrize("case", CASES)
def test_direct_cma_asks_and_learns_what_nevergrads_own_path_does(case):
    dimension, popsize, num_workers, kind, generations = CASES[case]
    init = 0.97 if kind == "edge" else 0.5  # at the edge, many samples leave the box
    own, ours = (_cma(dimension, 3, num_workers, popsize, init) for _ in range(2))
    assert drives(ours)
    direct, bounced, strategies = DirectCMA(ours), [], set()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # cma's notes on the bounced points Nevergrad tells it
        for generation in range(generations):
            if generation == generations // 2:
                del direct._mapped
                direct = pickle.loads(pickle.dumps(direct))  # as a checkpoint and a resume do
            _count_bounces(direct, bounced)
            expected = [own.ask() for _ in range(num_workers)]
            if generation == 0:
                speed_up(own)
            asked = [direct.ask() for _ in range(num_workers)]
            for candidate, (_, value) in zip(expected, asked, strict=True):
                assert value.tobytes() == candidate.value.tobytes()
            for candidate, (token, value) in zip(expected, asked, strict=True):
                own.tell(candidate, _loss(candidate.value, kind))
                direct.tell(token, _loss(value, kind))
            strategies.add(id(direct._cma._es))
    mine, theirs = direct._cma.es, (own.optim if hasattr(own, "optim") else own).es
    assert mine.countiter == theirs.countiter
    assert mine.sigma == theirs.sigma and np.array_equal(mine.mean, theirs.mean) and np.array_equal(mine.C, theirs.C)
    assert direct._cma.num_tell == generations * num_workers
    if kind == "edge":
        assert sum(bounced) > generations  # the bounce was exercised, not only the inside of the box
    if kind == "flat":
        assert len(strategies) > 2  # stopped and restarted by Nevergrad's own code


def test_direct_cma_drives_only_the_plain_cma_over_a_flat_box():
    assert drives(_cma(4, 0, 2)) and drives(_cma(4, 0, 2, popsize=6))
    assert not drives(_cma(1, 0, 2))  # one dimension: Nevergrad picks another optimiser
    root = ng.p.Array(init=np.full(4, 0.5), lower=0.0, upper=1.0)
    assert not drives(ng.optimizers.registry["TwoPointsDE"](parametrization=root, budget=10))
    clipped = ng.p.Array(init=np.full(4, 0.5)).set_bounds(0.0, 1.0, method="clipping")
    assert not drives(ng.optimizers.registry["CMA"](parametrization=clipped, budget=10))
    constrained = ng.p.Array(init=np.full(4, 0.5), lower=0.0, upper=1.0)
    constrained.register_cheap_constraint(lambda x: x[0] < 0.9)
    assert not drives(ng.optimizers.registry["CMA"](parametrization=constrained, budget=10))
    started = _cma(4, 0, 2)
    started.tell(started.ask(), 1.0)
    assert not drives(started)  # asked through Nevergrad already
    optimizer = _cma(4, 0, 2)
    DirectCMA(optimizer)
    assert type(optimizer.optim) is CachedCMA
