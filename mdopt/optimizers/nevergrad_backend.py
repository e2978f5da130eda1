"""Nevergrad as an optimiser backend: any optimiser in its registry, by name.

``popsize`` reaches the optimisers that have a population: CMA (an integer; with it, the
plain ``ParametrizedCMA`` replaces Nevergrad's meta-CMA, which picks a variant itself), the
differential-evolution family (``standard``, ``dimension``, ``large`` or an integer) and PSO
(an integer). CMA gets exactly the population asked for, even one smaller than the batch:
Nevergrad would raise it to ``num_workers``, the paper's code did not (see
:func:`~.nevergrad_cma.set_population`). ``options`` sets any other constructor argument of a configured optimiser.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Any

import numpy as np

from ..errors import ConfigError, OptimizerError
from ..objectives import Goals
from ..space import SearchSpace
from .base import Optimizer, OptimizerSpec
from .nevergrad_space import parametrization, unit_point
from .nevergrad_tree import optimizer_tree

_DE_POPSIZES = ("standard", "dimension", "large")
PAPER_SIX = ("CMA", "TwoPointsDE", "NoisyDE", "PSO", "OnePlusOne", "RandomSearch")
__all__ = ["NevergradOptimizer", "PAPER_SIX", "optimizer_names", "parametrization"]


def optimizer_names() -> Iterable[str]:
    import nevergrad as ng

    return sorted(ng.optimizers.registry)


def _configured(spec: OptimizerSpec) -> Any:
    import nevergrad as ng
    from nevergrad.optimization.base import ConfiguredOptimizer

    registry = ng.optimizers.registry
    if spec.name not in registry:
        close = difflib.get_close_matches(spec.name, list(registry), n=5, cutoff=0.5)
        hint = f"; did you mean: {', '.join(close)}?" if close else ""
        raise ConfigError(
            f"unknown optimizer {spec.name!r} in Nevergrad's registry of {len(registry)} names{hint} "
            f"(the paper's six: {', '.join(PAPER_SIX)})"
        )
    family = registry[spec.name]
    if spec.sigma0 is not None:
        raise ConfigError(
            f"optimizer.sigma0 is not a Nevergrad setting (set CMA's step with optimizer.options.scale); "
            f"got optimizer.sigma0={spec.sigma0:g} for {spec.name!r}"
        )
    changes: dict[str, Any] = dict(spec.options or {})
    if spec.popsize is not None:
        changes["popsize"] = spec.popsize
    if not changes:
        return family
    if spec.name in ("CMA", "MetaCMA") and not isinstance(family, ConfiguredOptimizer):
        family = ng.optimizers.ParametrizedCMA()
    if not isinstance(family, ConfiguredOptimizer):
        raise ConfigError(f"optimizer {spec.name!r} takes no settings; got {', '.join(sorted(changes))}")
    config = dict(family._config)  # Nevergrad keeps a configured optimiser's arguments here
    unknown = set(changes) - set(config)
    if unknown:
        what = "population size" if unknown == {"popsize"} else f"option(s) {', '.join(sorted(unknown))}"
        raise ConfigError(f"optimizer {spec.name!r} has no {what}; its options: {', '.join(sorted(config))}")
    _check_popsize(spec, family)
    return type(family)(**{**config, **changes})


def _check_popsize(spec: OptimizerSpec, family: Any) -> None:
    popsize = spec.popsize
    if popsize is None:
        return
    accepts_words = "crossover" in family._config  # the differential-evolution family
    if isinstance(popsize, str) and accepts_words and popsize in _DE_POPSIZES:
        return
    if isinstance(popsize, int) and not isinstance(popsize, bool) and popsize >= 2:
        return
    valid = "an integer >= 2" + (f" or one of {', '.join(_DE_POPSIZES)}" if accepts_words else "")
    raise ConfigError(f"optimizer.popsize={popsize!r} is invalid for {spec.name}; use {valid}")


def _quiet_cma() -> None:
    # Nevergrad's CMA injects the initial point into the first population, which the cma
    # package reports as an "orphanated injected solution" on every ask: noise, not news.
    import warnings

    try:
        from cma.evolution_strategy import InjectionWarning
    except ImportError:
        return
    warnings.filterwarnings("ignore", category=InjectionWarning)


def _quiet_multiobjective() -> None:
    # Nevergrad scalarises several losses by hypervolume and gives a point worse than its bounds in
    # every objective an infinite loss on purpose, then warns that it clips it: its own design, not news.
    import warnings

    from nevergrad.common.errors import BadLossWarning, LossTooLargeWarning

    for category in (LossTooLargeWarning, BadLossWarning):
        warnings.filterwarnings("ignore", message=".* inf( |$)", category=category)


class NevergradOptimizer(Optimizer):
    """A Nevergrad optimiser over the free parameters of a search space."""

    def __init__(
        self, spec: OptimizerSpec, space: SearchSpace, budget: int, num_workers: int, seed: int,
        goals: Goals | None = None,
    ) -> None:
        super().__init__(space)
        _quiet_cma()
        family = _configured(spec)
        self.name = spec.name
        self._optimizer = family(parametrization=parametrization(space, seed), budget=budget, num_workers=num_workers)
        if isinstance(spec.popsize, int):
            from .nevergrad_cma import set_population

            set_population(self._optimizer, spec.popsize, num_workers)
        self._sped_up = False
        self._direct = None
        self.takes_violations = goals is not None and bool(goals.constraints)
        self._multi = goals is not None and goals.multi
        if self._multi:
            _quiet_multiobjective()
        if goals is not None and goals.multi and goals.reference is not None:
            # Nevergrad's hypervolume scalarisation bounds its front by this point, else by the first tells.
            import nevergrad as ng

            upper = np.array(goals.reference) * np.array(goals.signs)
            self._optimizer.tell(ng.p.MultiobjectiveReference(), upper)
        if not self._multi and not self.takes_violations:
            from .nevergrad_direct import DirectCMA, drives

            if drives(self._optimizer):
                self._direct = DirectCMA(self._optimizer)

    @property
    def native(self) -> Any:
        """The underlying ``nevergrad`` optimiser, for inspection.

        For a plain CMA over the flat box, driven by :class:`~.nevergrad_direct.DirectCMA`, its
        strategy and counters are the run's but its archive and bests stay empty.
        """
        return self._optimizer

    def close(self) -> None:
        # Nevergrad's recast optimisers (Cobyla, Powell... which NGOpt may pick) drive scipy
        # from a thread of their own that would keep the process alive; stop every one, in
        # whichever wrapper (NGOpt, MetaCMA, portfolios) it sits.
        for optimizer in optimizer_tree(self._optimizer):
            thread = getattr(optimizer, "_messaging_thread", None)
            if thread is not None:
                thread.stop()

    def __setstate__(self, state: dict[str, Any]) -> None:
        # A checkpoint loaded in a new process: set up its warnings as __init__ does.
        from .nevergrad_cma import restore_verbosity

        self.__dict__.update(state)
        _quiet_cma()
        if self.__dict__.get("_multi"):
            _quiet_multiobjective()
        restore_verbosity(self._optimizer)

    def _ask(self) -> tuple[Any, Any]:
        direct = self.__dict__.get("_direct")  # absent from checkpoints of before it
        try:
            if direct is not None:
                return direct.ask()
            candidate = self._optimizer.ask()
        except Exception as error:  # a bug inside the library, named rather than dumped
            raise OptimizerError(f"Nevergrad's {self.name} failed in ask: {type(error).__name__}: {error}") from error
        if not self._sped_up:  # after the first ask, once wrappers have made their inner optimisers
            from .nevergrad_cma import speed_up

            speed_up(self._optimizer)
            self._sped_up = True
        return candidate, unit_point(self.space, candidate)

    def _tell(self, token: Any, loss: float) -> None:
        direct = self.__dict__.get("_direct")
        try:
            if direct is not None:
                direct.tell(token, loss)
            else:
                self._optimizer.tell(token, loss)
        except Exception as error:
            raise OptimizerError(f"Nevergrad's {self.name} failed in tell: {type(error).__name__}: {error}") from error

    def _tell_values(self, token: Any, losses: tuple[float, ...], violations: tuple[float, ...]) -> None:
        # Several losses go to Nevergrad's multi-objective tell as an array (it scalarises them by
        # hypervolume and keeps the front); violations as its constraint_violation (> 0: violated).
        # Only a real violation is passed: Nevergrad multiplies its penalty's factor by the sum of the
        # violations, and 0 times the infinite scalarised loss of a point outside its bounds is NaN.
        loss = losses[0] if len(losses) == 1 else np.array(losses)
        violated = list(violations) if any(v > 0 for v in violations) else None
        try:
            self._optimizer.tell(token, loss, constraint_violation=violated)
        except Exception as error:
            raise OptimizerError(f"Nevergrad's {self.name} failed in tell: {type(error).__name__}: {error}") from error
