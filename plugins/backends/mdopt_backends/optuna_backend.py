"""Optuna as an optimiser backend: a study asked and told one trial at a time.

The core's space is translated parameter by parameter into Optuna's distributions (a
float, on a log scale if ``log``; an integer; a categorical choice; a vector as one float
per element, named ``name[i]``), so samplers such as TPE model the real values. A
conditional parameter is asked define-by-run: its option as a categorical, then only that
option's sub-parameters. A trial's
values are mapped back to the unit box, which the core decodes. The study lives in memory
and is pickled whole into checkpoints, with the sampler and its RNG.
"""

from __future__ import annotations

import copy
import threading
import warnings
from typing import Any

import numpy as np

import mdopt

from .optuna_samplers import make_sampler, takes_constraints

_LOCK = type(threading.Lock())


def distributions(space: mdopt.SearchSpace) -> dict[str, Any]:
    """One Optuna distribution per free scalar coordinate of ``space`` outside its conditionals, in order."""
    table: dict[str, Any] = {}
    for p in space.free:
        if not isinstance(p, mdopt.Conditional):
            table.update(_distributions_of(p))
    return table


def _distributions_of(p: mdopt.Parameter) -> dict[str, Any]:
    from optuna.distributions import CategoricalDistribution, FloatDistribution, IntDistribution

    if isinstance(p, mdopt.Float):
        return {p.name: FloatDistribution(p.lower, p.upper, log=p.log)}
    if isinstance(p, mdopt.Integer):
        return {p.name: IntDistribution(p.lower, p.upper)}
    if isinstance(p, mdopt.Choice):
        return {p.name: CategoricalDistribution(p.choices)}
    if isinstance(p, mdopt.FloatVector):
        lower, upper = np.broadcast_to(p.lower, p.size), np.broadcast_to(p.upper, p.size)
        return {column: FloatDistribution(float(lo), float(hi)) for column, lo, hi in zip(p.columns(), lower, upper)}
    raise mdopt.ConfigError(f"the Optuna backend cannot search parameter {p.name!r} of kind {type(p).__name__}")


def _suggest(trial: Any, column: str, distribution: Any) -> None:
    from optuna.distributions import CategoricalDistribution, IntDistribution

    if isinstance(distribution, CategoricalDistribution):
        trial.suggest_categorical(column, distribution.choices)
    elif isinstance(distribution, IntDistribution):
        trial.suggest_int(column, distribution.low, distribution.high)
    else:
        trial.suggest_float(column, distribution.low, distribution.high, log=distribution.log)


def _unit(p: mdopt.Parameter, values: dict[str, Any]) -> np.ndarray:
    return p.unit(np.array([values[c] for c in p.columns()]) if isinstance(p, mdopt.FloatVector) else values[p.name])


def _quiet() -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)  # not a log line per trial
    # Experimental samplers (GP) and the CMA-ES sampler's fallback for choices warn on use.
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    warnings.filterwarnings("ignore", category=UserWarning, module="optuna")


class OptunaOptimizer(mdopt.Optimizer):
    """An Optuna sampler over the free parameters of a search space, minimising the loss or losses.

    With several objectives (``goals``) the study has one direction per objective, each
    minimised (the core negates maximised ones); with constraints, each trial's violations
    are set on it by name (Optuna's ``Trial.set_constraint``, > 0: violated), which the
    samplers that handle constraints (TPE, NSGA-II, NSGA-III, GP) read.
    """

    def __init__(
        self, spec: mdopt.OptimizerSpec, space: mdopt.SearchSpace, seed: int, goals: mdopt.Goals | None = None,
    ) -> None:
        super().__init__(space)
        import optuna

        _quiet()
        self.name = spec.name
        self._distributions = distributions(space)
        count = len(goals.objectives) if goals is not None else 1
        self.takes_violations = goals is not None and bool(goals.constraints) and takes_constraints(spec.name)
        self._constraints = tuple(c.name for c in goals.constraints) if self.takes_violations else ()
        self._study = optuna.create_study(sampler=make_sampler(spec, seed, count), directions=["minimize"] * count)

    @property
    def native(self) -> Any:
        """The underlying ``optuna.Study``, for inspection."""
        return self._study

    def __getstate__(self) -> dict[str, Any]:
        # The genetic samplers (NSGA-II, NSGA-III) hold a thread lock, which cannot be pickled:
        # pickle a copy of the study whose sampler holds none, and name the locks to remake.
        sampler = self._study.sampler
        locks = [k for k, v in vars(sampler).items() if isinstance(v, _LOCK)]
        if not locks:
            return self.__dict__
        unlocked = copy.copy(sampler)
        for name in locks:
            setattr(unlocked, name, None)
        study = copy.copy(self._study)
        study.sampler = unlocked
        return {**self.__dict__, "_study": study, "_locks": locks}

    def __setstate__(self, state: dict[str, Any]) -> None:
        locks = state.pop("_locks", [])
        self.__dict__.update(state)
        for name in locks:
            setattr(self._study.sampler, name, threading.Lock())
        _quiet()  # a resumed run is a fresh process

    def _ask(self) -> tuple[Any, Any]:
        try:
            trial = self._study.ask(self._distributions)
            unit = [self._conditional(trial, p) if isinstance(p, mdopt.Conditional) else _unit(p, trial.params)
                    for p in self.space.free]
        except Exception as error:
            raise mdopt.OptimizerError(f"Optuna's {self.name} failed in ask: {type(error).__name__}: {error}") from error
        return trial, np.concatenate(unit)

    @staticmethod
    def _conditional(trial: Any, p: mdopt.Conditional) -> np.ndarray:
        # Define-by-run: the option first, then only the chosen option's sub-parameters, so the
        # samplers see each sub-parameter only in the trials where it means something.
        option = trial.suggest_categorical(p.name, p.choices)
        subs = p.branches[option]
        for sub in subs:
            for column, distribution in _distributions_of(sub).items():
                _suggest(trial, column, distribution)
        sub_unit = [_unit(sub, trial.params) for sub in subs]
        return p.join(option, np.concatenate(sub_unit) if sub_unit else np.zeros(0))

    def _tell(self, token: Any, loss: float) -> None:
        try:
            self._study.tell(token, loss)
        except Exception as error:
            raise mdopt.OptimizerError(f"Optuna's {self.name} failed in tell: {type(error).__name__}: {error}") from error

    def _tell_values(self, token: Any, losses: tuple[float, ...], violations: tuple[float, ...]) -> None:
        try:
            for name, violation in zip(self._constraints, violations):
                token.set_constraint(name, violation)
            self._study.tell(token, list(losses))
        except Exception as error:
            raise mdopt.OptimizerError(f"Optuna's {self.name} failed in tell: {type(error).__name__}: {error}") from error
