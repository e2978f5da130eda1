"""Nevergrad's CMA driven without a Nevergrad ``Parameter`` per candidate: the same numbers at a quarter of the cost.

Over the flat unit box (``nevergrad_space.parametrization`` without a choice), Nevergrad's
``ask`` and ``tell`` for its plain CMA spend more than four fifths of their time on the generic
machinery around the strategy: a child ``Parameter`` per candidate (copied, frozen,
checked against constraints there are none of), and an archive of every told point with
its running best, which only Nevergrad's ``recommend`` reads (mdopt keeps its own best).
:class:`DirectCMA` does what that path does to the numbers and nothing else:

- **ask**: the strategy's next sample ``z`` (the cma package's, a generation at a time, as
  Nevergrad's ``_to_be_asked`` queue), mapped as Nevergrad's bounded ``Array`` maps it:
  ``x = sigma * (z + init / sigma)``, bounced once into the box where it leaves it (its
  ``Bound`` layer, method ``bouncing``); the candidate's value is ``x``;
- **tell**: ``(x - init) / sigma``, what Nevergrad hands back to the strategy (the bounced
  point's coordinates, so cma sees a point it did not sample where ``x`` was bounced), in
  the order told; a whole population of them goes to the strategy's ``tell``, a refusal
  (the paper's populations below the batch) dropping the rest as Nevergrad does.

Every access to the strategy goes through ``_CMA.es`` (:class:`~.nevergrad_cma.CachedCMA`)
exactly where Nevergrad's code reads it, so a restart happens at the same tell. Where a
run differs from that plain case (a ``Dict`` space, constraints, several objectives, another
optimiser, Nevergrad's fcmaes for one dimension), :func:`drives` says no and Nevergrad runs
as it is. ``tests/test_nevergrad_direct.py`` holds both paths to the same bits.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from .nevergrad_cma import CachedCMA, speed_up

_LOSS_CEILING = 5.0e20  # Nevergrad's tell clips a loss at this (and warns)


def _inner(optimizer: Any) -> Any:
    """The optimiser holding the strategy: ``optimizer``, or the one Nevergrad's ``CMA`` (a ``MetaCMA``) picks.

    ``MetaCMA`` picks by the space and budget only, so making its choice now gives the
    optimiser its first ask would make.
    """
    from nevergrad.optimization.optimizerlib import CMA, MetaCMA

    if type(optimizer) in (CMA, MetaCMA) and optimizer.parametrization.dimension > 1:
        return optimizer.optim
    return optimizer


def drives(optimizer: Any) -> bool:
    """Whether :class:`DirectCMA` gives ``optimizer`` the numbers Nevergrad's own ask and tell would."""
    from nevergrad.optimization.optimizerlib import _CMA
    from nevergrad.parametrization import _datalayers, _layering
    from nevergrad.parametrization import parameter as p

    if optimizer._callbacks or optimizer._suggestions or optimizer.num_ask:
        return False
    inner = _inner(optimizer)
    if type(inner) not in (_CMA, CachedCMA) or inner._es is not None or inner._callbacks:
        return False
    root = inner.parametrization
    if type(root) is not p.Array or root._constraint_checkers or root.dimension < 2 or inner._config.fcmaes:
        return False  # one dimension: Nevergrad switches to fcmaes
    layers = root._layers
    return (
        len(layers) == 3
        and layers[0] is root
        and type(layers[1]) is _datalayers.Bound
        and layers[1]._method == "bouncing"
        and type(layers[2]) is _layering.ArrayCasting
        and not isinstance(root.sigma, p.Data)  # a fixed step, not a mutable one
    )


class DirectCMA:
    """Ask and tell a plain Nevergrad CMA (:func:`drives` said yes) by data arrays; tokens are the told data.

    Keeps Nevergrad's counters (``num_ask``, ``num_tell``), not its archive or bests.
    """

    def __init__(self, optimizer: Any) -> None:
        inner = _inner(optimizer)
        speed_up(optimizer)  # the inner CMA, made by _inner, becomes a CachedCMA in place
        self._cma = inner
        self._counted = (optimizer, inner) if inner is not optimizer else (inner,)  # each keeps num_ask and num_tell
        root = inner.parametrization
        bound = root._layers[1]._transform
        self._sigma = root.sigma.value
        self._init = root._value
        self._reduced_init = root._to_reduced_space()
        self._lower, self._upper = bound.a_min, bound.a_max
        self._asked: deque[tuple[np.ndarray, np.ndarray]] = deque()  # (value, told data) per sample
        self._told: list[tuple[np.ndarray, float]] = []
        for counted in self._counted:
            counted.num_objectives = 1  # what Nevergrad's first tell of a float sets

    def ask(self) -> tuple[np.ndarray, np.ndarray]:
        """The next candidate: its token (the data its tell hands the strategy) and its value in the box."""
        cma = self._cma
        if not self._asked:
            self._asked.extend(self._mapped(np.asarray(cma.es.ask(), dtype=float)))
        value, told = self._asked.popleft()
        for counted in self._counted:
            counted._num_ask += 1
        return told, value

    def _mapped(self, samples: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each sample's value and told data, as Nevergrad's ``set_standardized_data``, ``value``
        and ``get_standardized_data`` make them: element by element, so a whole generation at
        once gives each sample's own bits.
        """
        inside = self._sigma * (samples + self._reduced_init)
        rows = ((inside < self._lower) | (inside > self._upper)).any(axis=1)  # Nevergrad bounces a whole row
        values = inside
        if rows.any():
            clipped = np.clip(inside[rows], self._lower, self._upper)
            values = inside.copy()
            values[rows] = np.clip(2 * clipped - inside[rows], self._lower, self._upper)
        told = (values - self._init) / self._sigma
        return list(zip(values, told))

    def tell(self, told: np.ndarray, loss: float) -> None:
        """Take the loss of the candidate whose token is ``told``; a full population goes to the strategy."""
        cma = self._cma
        if not loss < _LOSS_CEILING:
            from nevergrad.common import errors

            warning = f"Clipping very high value {loss} in tell (rescale the cost function?)."
            cma._warn(warning, errors.LossTooLargeWarning)
            loss = _LOSS_CEILING
        self._told.append((told, loss))
        if len(self._told) >= cma.es.popsize:
            listx, listy = [x for x, _ in self._told], [y for _, y in self._told]
            try:
                cma.es.tell(listx, listy)
            except (RuntimeError, AssertionError):  # a population below the batch: the rest is dropped
                pass
            self._told = []
        for counted in self._counted:
            counted._num_tell += 1
