"""A worker builds its evaluator with what it imported frozen out of the garbage collector.

Building the race car's evaluator otherwise began, in each worker, with a full collection of
everything the worker had imported (0.1 s of each local worker's start, about as much in a Ray
actor: docs/benchmarks-log.md). The evaluator here reports, as its objective, how many objects
were frozen when it was built.
"""

from __future__ import annotations

import gc
from dataclasses import dataclass

import pytest

from mdopt import Float, SearchSpace
from mdopt.executors.local import LocalExecutor
from mdopt.system import Candidate, Outcome

SPACE = SearchSpace([Float("x", "physical", 0.0, 1.0, init=0.5)])


@dataclass(frozen=True)
class FrozenCount:
    count: int

    def evaluate(self, candidate: Candidate) -> Outcome:
        return Outcome(float(self.count))


class FrozenAtBuild:
    """An evaluator factory whose evaluator says how many objects were frozen as it was built."""

    def __call__(self) -> FrozenCount:
        return FrozenCount(gc.get_freeze_count())


def _frozen_in_a_worker(executor) -> float:  # type: ignore[no-untyped-def]
    try:
        executor.start(FrozenAtBuild())
        executor.submit(Candidate(0, 0, SPACE.initial(), seed=0))
        (outcome,) = executor.results()
    finally:
        executor.close()
    return outcome.objective


@pytest.mark.parametrize("start_method", ["forkserver", "spawn"])
def test_a_local_worker_builds_its_evaluator_with_its_imports_frozen(start_method):
    assert _frozen_in_a_worker(LocalExecutor(1, start_method=start_method)) > 10_000


@pytest.mark.e2e  # a real local Ray instance
@pytest.mark.slow
@pytest.mark.xdist_group("ray")
def test_a_ray_actor_builds_its_evaluator_with_its_imports_frozen():
    from mdopt.executors.ray_executor import RayExecutor

    assert _frozen_in_a_worker(RayExecutor(1, num_cpus=1)) > 10_000
