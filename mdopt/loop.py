"""The optimisation loop: ask a generation, evaluate it, tell it, record it, repeat.

Each generation asks ``num_workers`` candidates (Nevergrad's meaning: how many are
evaluated at once), hands them to the executor, tells the optimiser every loss in the
order of the candidates, and reports to the observers (history files, tracker, progress).
Infeasible and failed candidates are told a finite penalty, never NaN or inf. All the
loop's state is in :class:`LoopState`, which is what a checkpoint saves.
"""

from __future__ import annotations

import hashlib
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Protocol

from .errors import EvaluationError
from .executors.base import Executor
from .optimizers.base import Optimizer
from .settings import RunSettings
from .space import SearchSpace
from .stats import GenerationStats, summarise
from .system import Candidate, Outcome

if TYPE_CHECKING:
    from .optimizers.base import Proposal
    from .pareto import Front


@dataclass(frozen=True)
class Evaluation:
    """One evaluation as recorded: what was asked, what came back, what the optimiser was told."""

    candidate: Candidate
    outcome: Outcome
    loss: float
    #: With ``objectives``/``constraints`` (:mod:`mdopt.judge`): each objective's value, each
    #: constraint's violation, what the optimiser was told for each objective and violation.
    values: tuple[float, ...] = ()
    violations: tuple[float, ...] = ()
    told: tuple[float, ...] = ()
    told_violations: tuple[float, ...] = ()


@dataclass(frozen=True)
class GenerationReport:
    """What observers receive after each generation."""

    stats: GenerationStats
    evaluations: tuple[Evaluation, ...]
    best: Evaluation | None
    improved: bool


@dataclass
class LoopState:
    """Everything needed to continue a run exactly where it stopped."""

    optimizer: Optimizer
    generation: int = 0
    evaluations: int = 0
    best: Evaluation | None = None
    stats: list[GenerationStats] = field(default_factory=list)
    elapsed: float = 0.0
    #: The Pareto front so far, in a run with several objectives.
    front: Front | None = None


class Judge(Protocol):
    """Judges outcomes and tells them in a run with objectives or constraints (:class:`mdopt.judge.Judge`)."""

    def judge(self, candidate: Candidate, outcome: Outcome) -> Evaluation: ...

    def tell(self, optimizer: Optimizer, proposal: Proposal, evaluation: Evaluation) -> None: ...

    def better(self, evaluation: Evaluation, best: Evaluation | None) -> bool: ...

    def after(self, state: LoopState, evaluations: Sequence[Evaluation]) -> dict[str, float]: ...


class Observer:
    """Receives the loop's events; override what you need."""

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        """Called after each generation has been told to the optimiser."""


def candidate_seed(run_seed: int, index: int) -> int:
    """The seed of evaluation ``index``: depends on the run seed and the index only.

    A 32-bit hash (BLAKE2b) of both, ten times cheaper than a ``SeedSequence`` per
    candidate; an evaluator turns it into a generator with ``numpy.random.default_rng``,
    which mixes it through a ``SeedSequence`` itself.
    """
    digest = hashlib.blake2b(b"%d:%d" % (run_seed, index), digest_size=4).digest()
    return int.from_bytes(digest, "little")


def loss_of(outcome: Outcome, penalty: float) -> float:
    """What the optimiser is told: the objective if feasible, else a finite penalty."""
    if outcome.feasible and math.isfinite(outcome.objective):
        return outcome.objective
    if outcome.penalty is not None and math.isfinite(outcome.penalty):
        return outcome.penalty
    return penalty


class OptimisationLoop:
    """Runs generations until the budget is spent or ``should_stop`` says so."""

    def __init__(
        self, space: SearchSpace, executor: Executor, settings: RunSettings, observers: Sequence[Observer] = (),
        judge: Judge | None = None,
    ) -> None:
        self.space = space
        self.executor = executor
        self.settings = settings
        self.observers = list(observers)
        self.judge = judge  # None: one objective, no constraints, the loss is the objective or a penalty

    def run(self, state: LoopState, should_stop: Callable[[], bool] = lambda: False) -> LoopState:
        while state.evaluations < self.settings.budget and not should_stop():
            self.step(state)
        return state

    def step(self, state: LoopState) -> GenerationReport:
        """One generation: ask, evaluate, tell, record."""
        started = time.perf_counter()
        settings = self.settings
        size = min(settings.num_workers, settings.budget - state.evaluations)
        # Every candidate goes to the executor as soon as it is asked for, and every outcome is
        # told as soon as it and those before it are in, so the head's work overlaps the
        # workers'. All asks come before all tells, so the optimiser sees the same sequence
        # of calls whatever the timing.
        proposals, candidates = [], []
        for i in range(size):
            proposal = state.optimizer.ask()
            index = state.evaluations + i
            candidate = Candidate(index, state.generation, proposal.params, candidate_seed(settings.seed, index))
            self.executor.submit(candidate)
            proposals.append(proposal)
            candidates.append(candidate)
        evaluations: list[Evaluation] = []
        judge = self.judge
        for proposal, candidate, outcome in zip(proposals, candidates, self.executor.results(), strict=True):
            if judge is None:
                evaluations.append(Evaluation(candidate, outcome, loss_of(outcome, settings.penalty)))
                state.optimizer.tell(proposal, evaluations[-1].loss)
            else:
                evaluations.append(judge.judge(candidate, outcome))
                judge.tell(state.optimizer, proposal, evaluations[-1])
        outcomes = [e.outcome for e in evaluations]

        improved = False
        for evaluation in evaluations:
            if judge is not None:
                if judge.better(evaluation, state.best):
                    state.best, improved = evaluation, True
            elif evaluation.outcome.feasible and (
                state.best is None or evaluation.outcome.objective < state.best.outcome.objective
            ):
                state.best, improved = evaluation, True
        state.evaluations += size
        state.elapsed += time.perf_counter() - started
        best = state.best.outcome.objective if state.best else math.nan
        unit = self.space.units([c.params for c in candidates])
        stats = summarise(state.generation, state.evaluations, best, outcomes, unit, state.elapsed)
        if judge is not None:
            stats = replace(stats, extra=judge.after(state, evaluations))
        report = GenerationReport(stats, tuple(evaluations), state.best, improved)
        state.stats.append(stats)
        state.generation += 1
        for observer in self.observers:
            observer.on_generation(report, state)

        failed = stats.n_failed / size
        if failed > settings.max_failure_rate:
            reasons = sorted({e.outcome.reason for e in evaluations if e.outcome.failed})
            raise EvaluationError(
                f"{stats.n_failed} of {size} evaluations failed in generation {stats.generation}, "
                f"above max_failure_rate={settings.max_failure_rate:g}; reasons: {'; '.join(reasons)[:400]}"
            )
        return report
