"""Each candidate as K scenario tasks for the executor, and their K outcomes as one, in the head.

:class:`ScenarioExecutor` wraps the run's executor: ``submit`` sends one task per scenario of
the candidate's generation (the candidate with ``scenario`` set), so K x batch tasks spread
over the workers; ``results`` reads them back in order and yields one aggregated outcome per
candidate. The loop, the budget (candidates) and the optimiser see one evaluation each.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import replace

from ..executors.base import Executor
from ..loop import loss_of
from ..system import Candidate, EvaluatorFactory, Outcome
from .settings import RobustPlan


class ScenarioExecutor(Executor):
    """The run's executor, with every candidate evaluated in its generation's K scenarios."""

    def __init__(self, inner: Executor, plan: RobustPlan, penalty: float, metrics: Sequence[str]) -> None:
        self.inner = inner
        self.plan = plan
        self.penalty = penalty
        # the system's own metrics, averaged over the scenarios; the plan's own are made by combine
        self.metrics = tuple(m for m in metrics if m not in plan.metric_names())
        self.parallelism = inner.parallelism
        self.simulations = 0
        self._pending = 0
        self._drawn: tuple[int, tuple] = (-1, ())

    def launch(self, make_evaluator: EvaluatorFactory) -> None:
        self.inner.launch(make_evaluator)

    def start(self, make_evaluator: EvaluatorFactory) -> None:
        self.inner.start(make_evaluator)

    def submit(self, candidate: Candidate) -> None:
        round_ = self.plan.round_of(candidate.generation)
        if self._drawn[0] != round_:
            self._drawn = (round_, self.plan.scenarios(round_))
        for scenario in self._drawn[1]:
            self.inner.submit(replace(candidate, scenario=scenario))
        self._pending += 1

    def results(self) -> Iterator[Outcome]:
        count, pending = self.plan.count, self._pending
        self._pending = 0
        outcomes = self.inner.results()
        for _ in range(pending):
            group = [next(outcomes) for _ in range(count)]
            self.simulations += count
            yield combine(group, self.plan, self.penalty, self.metrics)
        for _ in outcomes:  # nothing is left; let the inner generator finish its bookkeeping
            pass

    def close(self) -> None:
        self.inner.close()


def combine(outcomes: Sequence[Outcome], plan: RobustPlan, penalty: float, metrics: Sequence[str]) -> Outcome:
    """One candidate's K scenario outcomes as the one outcome the optimiser is told.

    Each scenario's loss is what a nominal run would tell (the objective, or the shaped or flat
    penalty of a crash), and the objective is their aggregate. The candidate is feasible if its
    success rate (share of scenarios finished) reaches ``min_success`` (without it: if one
    finished); below, its penalty is the aggregate plus the shortfall times the flat penalty, so
    the optimiser learns from how many scenarios it lost and how badly.
    """
    settings = plan.settings
    losses = [loss_of(o, penalty) for o in outcomes]
    success = sum(o.feasible for o in outcomes) / len(outcomes)
    value = settings.aggregate_of(losses)
    table = {name: _mean([o.metrics.get(name, math.nan) for o in outcomes]) for name in metrics}
    table["success_rate"] = success
    for i, o in enumerate(outcomes):
        table[f"scenario_objective[{i}]"] = o.objective if o.feasible else math.nan
    wall = sum(o.wall_time for o in outcomes)
    if all(o.failed for o in outcomes):
        return Outcome.failure(outcomes[0].reason, metrics=table).timed(wall)
    least = settings.min_success
    if (success >= least) if least is not None else success > 0:
        return Outcome(value, metrics=table, wall_time=wall)
    reasons = sorted({o.reason for o in outcomes if not o.feasible})
    shortfall = (least if least is not None else 1.0 / len(outcomes)) - success
    reason = f"success rate {success:.3g} below {least if least is not None else 'one scenario'}: {'; '.join(reasons)}"
    return Outcome.infeasible(reason[:300], penalty=value + shortfall * penalty, metrics=table,
                              objective=value).timed(wall)


def _mean(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return sum(finite) / len(finite) if finite else math.nan
