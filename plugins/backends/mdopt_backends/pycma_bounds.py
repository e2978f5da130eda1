"""cma's handling of the box, made cheaper: the same numbers, far fewer NumPy calls.

Two parts of cma's own ask and tell cost a third of it in 106 dimensions, and both change
nothing nearly always:

- **The repair.** cma maps every solution it asks into the box through its ``BoundTransform``
  (the linear-quadratic ``BoxConstraintsLinQuadTransformation``), one solution at a time, with
  about twenty NumPy calls whatever the solution: 20 to 50 µs each. Most coordinates lie where
  the transformation is the identity, its linear part from ``lb + al`` to ``ub - au``.
  :class:`FastBoundTransform` finds the others with one comparison and maps only those, one
  coordinate at a time, with the transformation's own arithmetic in its own order.
- **The steps' limit.** With bounds, cma limits every coordinate's standard deviation to a
  third of the box (its ``maxstd``) after every tell, in a Python loop over the coordinates.
  :class:`BoxedStrategy` checks all of them in one comparison and leaves the loop to cma
  whenever it would change something.

Every value is cma's to the bit: ``tests/test_pycma_bounds.py`` compares them on every branch,
infinities and NaN included, and whole runs of both strategies. Anything else (not a float
vector, bounds made for another length, a ``minstd``) goes to cma's own code. Both read cma's
private attributes (the transformation's ``_lb``, ``_ub``, ``_al``, ``_au``; the strategy's
``_stds_into_limits``), hence the upper bound on cma in ``pyproject.toml``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cma.evolution_strategy
import numpy as np
from cma import BoundTransform, CMAEvolutionStrategy


@dataclass(frozen=True, eq=False)
class _Plan:
    """The transformation's bounds and margins, as arrays for the test and as floats for the mapping."""

    source: np.ndarray  # the transformation's ``_lb`` these were read from: a new one means new bounds
    lowest_linear: np.ndarray  # lb + al
    highest_linear: np.ndarray  # ub - au
    lb: list[float]
    ub: list[float]
    al: list[float]
    au: list[float]


def _map_coordinate(y: float, lb: float, ub: float, al: float, au: float) -> float:
    """One coordinate through ``BoxConstraintsLinQuadTransformation.__call__``'s steps, in its order."""
    if y < lb - 2 * al - (ub - lb) / 2.0 or y > ub + 2 * au + (ub - lb) / 2.0:
        period = 2 * (ub - lb + al + au)
        start = lb - 2 * al - (ub - lb) / 2.0
        y -= period * ((y - start) // period)  # shift into one period
    if y > ub + au:
        y -= 2 * (y - ub - au)  # mirror
    if y < lb - al:
        y += 2 * (lb - al - y)
    if y < lb + al:
        d = y - (lb - al)
        y = lb + d * d / 4 / al  # NumPy squares an array by multiplying; Python's ** would call pow
    if y > ub - au:
        d = y - (ub + au)
        y = ub - d * d / 4 / au
    return y


class FastBoundTransform(BoundTransform):
    """cma's ``BoundTransform`` whose ``repair`` maps only the coordinates outside the linear part."""

    def __init__(self, bounds: Any = None) -> None:
        super().__init__(bounds)
        self._plan: _Plan | None = None

    def repair(self, x: Any, copy_if_changed: bool = True) -> Any:
        plan = self._plan_for(x)
        if plan is None:
            return super().repair(x, copy_if_changed)
        outside = (x < plan.lowest_linear) | (x > plan.highest_linear)
        if not outside.any():
            return x  # cma returns the very array too
        (indices,) = outside.nonzero()
        y = x.copy() if copy_if_changed else x
        for i, value in zip(indices.tolist(), x[indices].tolist()):
            y[i] = _map_coordinate(value, plan.lb[i], plan.ub[i], plan.al[i], plan.au[i])
        return y

    def _plan_for(self, x: Any) -> _Plan | None:
        """The plan for ``x``'s length, or None where only cma's own code will do."""
        if self.bounds is None or type(x) is not np.ndarray or x.dtype != np.float64 or x.ndim != 1:
            return None
        transformation = self.bounds_tf
        lb = getattr(transformation, "_lb", None)
        if lb is None or len(lb) != len(x):
            return None  # cma's call sizes the transformation for x first
        plan = self._plan
        if plan is None or plan.source is not lb:
            ub, al, au = transformation._ub, transformation._al, transformation._au
            plan = _Plan(lb, lb + al, ub - au, lb.tolist(), ub.tolist(), al.tolist(), au.tolist())
            self._plan = plan
        return plan


class BoxedStrategy(CMAEvolutionStrategy):
    """cma's ``CMAEvolutionStrategy`` whose limit on the steps costs one comparison when it changes nothing."""

    def _stds_into_limits(self, warn: bool = False) -> None:
        if not self._within_limits():
            super()._stds_into_limits(warn)

    def _within_limits(self) -> bool:
        """Whether cma's ``_stds_into_limits`` would leave everything as it is."""
        options = self.opts
        if np.any(options["minstd"] > 0):
            return False  # a lower limit: cma's own loop checks it
        stds = self.stds
        maxstd = np.asarray(options["maxstd"], dtype=float)
        if maxstd.ndim and maxstd.shape != stds.shape:
            return False
        # cma's own slack on its first two iterations, and its test, coordinate by coordinate
        slack = np.exp(1e-4) if self.countiter <= 2 else 1
        if np.any(stds > maxstd * slack):
            return False
        # cma after 4.0 then rescales the step when every coordinate's factor is above this (4.0 does not)
        above = getattr(cma.evolution_strategy, "_redistribute_sigma_vec_above", math.inf)
        return not np.min(self.sigma_vec) > above > 1
