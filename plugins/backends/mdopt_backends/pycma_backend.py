"""pycma as an optimiser backend: Hansen's reference CMA-ES over the unit box.

A whole generation is asked from ``cma`` at once and handed out one of the loop's batches at
a time (decoded together); once all its losses are in, cma is told the generation. The box
[0, 1] is handled by cma's own bound handling (its ``bounds`` option), made cheaper by
:mod:`.pycma_bounds` with the same numbers. cma draws its samples from NumPy's global RNG
unless given a ``randn``; it is given :class:`SeededNormal`, a generator of its own, so the
strategy (pickled whole into checkpoints) carries its RNG and no other use of NumPy's global
RNG changes a run.

cma has no structure for a conditional parameter: it searches the conditional's coordinates in
the box like any others (one for the option, in equal slices, and one for every sub-parameter
of every option), and the core reads only the chosen option's (:mod:`mdopt.conditional`).
"""

from __future__ import annotations

import difflib
import pickle
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

import mdopt

NAME = "CMA"

# The initial step in the unit box, about Nevergrad's CMA's on a bounded box (mdopt's
# optimizer=cma, the paper's: 0.040 of the box from 18 dimensions up, 0.079 below; see
# docs/results.md). cma's own advice, x0 +- 3 sigma0 over the box (0.25), left the race car
# at 86 s for two laps where Nevergrad's CMA reaches 62 s; 0.025 and 0.05 reach about 65 s.
SIGMA0 = 0.05


class SeededNormal:
    """``randn(*shape)`` for cma, from a seeded generator that pickles with the strategy."""

    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def __call__(self, *shape: int) -> np.ndarray:
        return self._rng.standard_normal(shape)


def _popsize(spec: mdopt.OptimizerSpec, num_workers: int) -> int | None:
    popsize = spec.popsize
    if popsize is None:
        return None
    if isinstance(popsize, bool) or not isinstance(popsize, int) or popsize < 2:
        raise mdopt.ConfigError(f"optimizer.popsize={popsize!r} is invalid for pycma; use an integer >= 2 or null")
    if popsize % num_workers:
        raise mdopt.ConfigError(
            f"optimizer.popsize={popsize} is not a multiple of num_workers={num_workers}: pycma tells cma whole "
            f"generations, and the loop asks num_workers at a time; use {num_workers * -(-popsize // num_workers)}"
        )
    return popsize


def _checked_options(given: Mapping[str, Any], known: set[str], handlers: Mapping[str, Any]) -> dict[str, Any]:
    """The config's options for cma, each one checked; a box handler (``BoundaryHandler``) given by name."""
    options = {}
    for key, value in given.items():
        if key in ("bounds", "randn", "seed", "popsize"):
            raise mdopt.ConfigError(f"optimizer.options.{key} is set by mdopt for pycma; leave it out")
        if key not in known:
            close = difflib.get_close_matches(key, sorted(known), n=3, cutoff=0.6)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise mdopt.ConfigError(f"pycma has no option {key!r}; {hint}cma.CMAOptions() lists all {len(known)}")
        if key == "BoundaryHandler":
            if not isinstance(value, str) or value not in handlers:
                raise mdopt.ConfigError(
                    f"optimizer.options.BoundaryHandler={value!r} is not one of cma's box handlers; "
                    f"choose one of: {', '.join(handlers)}"
                )
            value = handlers[value]
        options[key] = value
    return options


class PycmaOptimizer(mdopt.Optimizer):
    """cma's ``CMAEvolutionStrategy`` over the free parameters' unit box, started at their initial values.

    A generation is a whole number of the loop's batches (``num_workers``), so each is asked
    and told whole: without ``popsize``, cma's own (4 + 3 ln d) rounded up to a multiple.
    ``budget`` (None: unknown) tells which generations a checkpoint can fall in the middle of.
    """

    def __init__(
        self, spec: mdopt.OptimizerSpec, space: mdopt.SearchSpace, num_workers: int, seed: int,
        budget: int | None = None,
    ) -> None:
        super().__init__(space)
        import cma

        from .pycma_bounds import BoxedStrategy, FastBoundTransform

        if spec.name != NAME:
            raise mdopt.ConfigError(f"unknown pycma optimizer {spec.name!r}; choose one of: {NAME}")
        # cma's own box handlers by name (cma itself reads only BoundTransform's from text);
        # BoundTransform, cma's default, made cheaper
        handlers = {"BoundTransform": FastBoundTransform, "BoundPenalty": cma.BoundPenalty}
        options = {"bounds": [0.0, 1.0], "verbose": -9, "BoundaryHandler": FastBoundTransform,
                   **_checked_options(spec.options or {}, set(cma.CMAOptions()), handlers)}
        x0, sigma0 = space.unit(space.initial()), spec.sigma0 or SIGMA0

        def strategy(more: dict[str, Any]) -> Any:
            # cma warns before it fails on a value it cannot read: the warnings are shown only if it does not fail
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    built = BoxedStrategy(x0, sigma0, {**options, **more, "randn": SeededNormal(seed)})
                except (TypeError, ValueError, AttributeError, KeyError) as error:  # a value cma refuses
                    raise mdopt.ConfigError(f"pycma refused its options {spec.options}: {error}") from None
            for warning in caught:
                warnings.warn_explicit(warning.message, warning.category, warning.filename, warning.lineno)
            return built

        popsize = _popsize(spec, num_workers)
        if popsize is None:
            popsize = num_workers * -(-strategy({}).popsize // num_workers)
        self._es = strategy({"popsize": popsize})
        self._batch, self._budget = num_workers, budget
        self._before_ask: bytes | None = None  # the strategy pickled before its last ask (see __getstate__)
        self._generation: list[np.ndarray] = []  # asked from cma, in its order
        self._handed = 0  # how many of the generation are handed out
        self._losses: dict[int, float] = {}

    @property
    def native(self) -> Any:
        """The underlying ``cma.CMAEvolutionStrategy``, for inspection."""
        return self._es

    def __getstate__(self) -> dict[str, Any]:
        # cma finds the generation it is told among the solutions it handed out by hash(bytes),
        # which differs in every process: a strategy pickled between ask and tell would not
        # recognise its own solutions once resumed. So mid-generation, the strategy as it was
        # before the ask is pickled, and asked again on loading (the same generation: its RNG
        # is pickled with it). The loop checkpoints between its batches only, so that copy is
        # made only for a generation that spans several batches or runs past the budget (a
        # resume may extend it): pickling the strategy costs about a quarter of cma's own
        # ask and tell in 100 dimensions.
        if not self._generation or len(self._losses) == len(self._generation):
            return {**self.__dict__, "_before_ask": None}
        if self._before_ask is None:  # a caller that asked part of a batch: a bug, named
            raise mdopt.OptimizerError("pycma cannot be pickled in the middle of a batch of num_workers")
        return {**self.__dict__, "_es": None}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        if self._es is None:
            self._es = pickle.loads(self._before_ask)
            again = self._es.ask()
            if not np.array_equal(again, self._generation):
                raise mdopt.OptimizerError("pycma asked again after resuming gave another generation")

    def _ask(self) -> tuple[Any, Any]:
        return self._hand(1)[0]

    def _ask_many(self) -> list[tuple[Any, Any]]:
        return self._hand(self._batch)  # one of the loop's batches, decoded together

    def _hand(self, count: int) -> list[tuple[int, np.ndarray]]:
        """The next ``count`` of the generation (fewer at its end), asking cma for a new one once all are handed."""
        if self._handed == len(self._generation):
            popsize = self._es.popsize
            spans = popsize > self._batch or self._budget is None or self.asked + popsize > self._budget
            self._before_ask = pickle.dumps(self._es) if spans else None
            self._generation, self._handed, self._losses = list(self._es.ask()), 0, {}
        start = self._handed
        self._handed = min(start + count, len(self._generation))
        return [(index, self._generation[index]) for index in range(start, self._handed)]

    def _tell(self, token: Any, loss: float) -> None:
        self._losses[token] = loss
        if len(self._losses) == len(self._generation):
            self._es.tell(self._generation, [self._losses[i] for i in range(len(self._generation))])
