"""The contract between the core and a system plugin.

A plugin registers a :class:`System`. For a run, the core calls ``System.setup(config)``
once on the head node and gets a :class:`SystemSetup`: the search space and a picklable
``make_evaluator`` factory. Each worker process calls the factory once and then turns
every :class:`Candidate` it receives into an :class:`Outcome` with ``evaluate``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from .scenarios import Scenario, ScenarioSpace
from .space import Params, SearchSpace

if TYPE_CHECKING:
    from .report.records import GroupBest


@dataclass(frozen=True)
class Candidate:
    """One evaluation to run: its place in the run, its parameters and its own seed.

    ``seed`` is derived from the run seed and ``index`` only, so a stochastic evaluator
    gives the same result whichever worker runs it, and in whichever order. ``scenario`` is
    set in a robust run (``robust.scenarios=K``): the evaluator applies its values (and draws
    any noise from ``scenario.seed``, shared by every candidate that sees the scenario).
    """

    index: int
    generation: int
    params: Params
    seed: int
    scenario: Scenario | None = None


@dataclass(frozen=True)
class Outcome:
    """What an evaluation gives back.

    ``objective`` is minimised. An infeasible outcome (crashed, timed out) may carry a
    finite ``penalty`` to tell the optimiser instead of the run's flat penalty, so that a
    system can shape it (worse the earlier it crashed, say). ``reason`` says why it is
    infeasible; ``failed`` marks evaluations that did not complete (an exception, a NaN,
    a time-out of the evaluation itself), which the core records on its own.
    """

    objective: float
    feasible: bool = True
    metrics: Mapping[str, float] = field(default_factory=dict)
    penalty: float | None = None
    reason: str = ""
    failed: bool = False
    wall_time: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "objective", float(self.objective))
        object.__setattr__(self, "metrics", {str(k): float(v) for k, v in self.metrics.items()})

    def timed(self, seconds: float) -> "Outcome":
        """This outcome with its wall time: a copy of its fields, checked once already (``dataclasses.replace``
        and the constructor check them again, several µs once per evaluation)."""
        timed = object.__new__(Outcome)
        timed.__dict__.update(self.__dict__, wall_time=seconds)
        return timed

    @classmethod
    def infeasible(
        cls, reason: str, *, penalty: float | None = None, metrics: Mapping[str, float] | None = None,
        objective: float = math.nan,
    ) -> "Outcome":
        return cls(objective=objective, feasible=False, metrics=metrics or {}, penalty=penalty, reason=reason)

    @classmethod
    def failure(cls, reason: str, *, metrics: Mapping[str, float] | None = None) -> "Outcome":
        return cls(objective=math.nan, feasible=False, metrics=metrics or {}, reason=reason, failed=True)


@runtime_checkable
class Evaluator(Protocol):
    """Built once per worker; may hold a simulator and precomputed data."""

    def evaluate(self, candidate: Candidate) -> Outcome:
        """Called for each candidate this worker is given, in any order."""
        ...


EvaluatorFactory = Callable[[], Evaluator]


@dataclass(frozen=True)
class SystemSetup:
    """A system configured for one run.

    ``make_evaluator`` must be picklable (a module-level function, a ``functools.partial``
    of one, or an instance of a module-level class): it crosses into worker processes.
    ``metrics`` names every metric an outcome may carry, in the order of the history's columns.
    ``scenarios``, if given, is what the system can perturb for ``robust.scenarios=K``
    (:mod:`mdopt.scenarios`); its evaluator then honours ``candidate.scenario``.
    """

    space: SearchSpace
    make_evaluator: EvaluatorFactory
    metrics: tuple[str, ...] = ()
    objective_label: str = "objective"
    artifacts: Callable[["BestResult", str], list[str]] | None = None
    scenarios: ScenarioSpace | None = None


@dataclass(frozen=True)
class BestResult:
    """The best feasible candidate of a run so far, as handed to a system's artifact hook."""

    candidate: Candidate
    outcome: Outcome


@dataclass(frozen=True)
class System:
    """A system plugin's registration.

    ``setup`` receives the run's whole resolved config as plain containers (so a system can
    read its own groups, ``track`` say) and returns a :class:`SystemSetup`. ``config_package``
    names the package holding the plugin's Hydra config groups (``system/<name>.yaml`` and
    any of its own), added to Hydra's search path as ``pkg://<config_package>``.
    ``report_figures``, if given, is called by ``mdopt report`` with each group's best
    (a sequence of :class:`mdopt.GroupBest`) and the report's directory, and returns the
    paths of the figures it drew there.
    """

    name: str
    summary: str
    setup: Callable[[Mapping[str, Any]], SystemSetup]
    config_package: str | None = None
    report_figures: Callable[[Sequence[GroupBest], str], list[str]] | None = None
