"""How the functions the rollout calls at every step are compiled: without reference counts.

numba counts the references to each array an ``@njit`` function takes: an atomic increment
when the call starts and an atomic decrement when it ends, which its optimiser cannot remove
where the function branches (numba#2345). A race-car step makes about fifteen such calls,
passing some twenty arrays (the controller, the model's four RK4 stages, six nearest-point
searches), and the counts took 44 % of an evaluation's CPU time (perf, 2026-12-24:
docs/benchmarks-log.md). A function that only reads and writes the arrays it is given, and
neither makes nor returns one, needs no counts, so these decorators compile it with numba's
runtime off; numba refuses to compile one that makes an array. The paper's LQR step, which
makes arrays at every step, keeps them.

``_nrt`` is a private option of numba's ``jit``; pyproject.toml bounds numba to the versions
it was checked with.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from numba import njit
from numba.extending import register_jitable

F = TypeVar("F", bound=Callable[..., object])

_NO_RUNTIME = {"_nrt": False}


def per_step(function: F) -> F:
    """``@njit(cache=True)`` for a function called at every step, with no reference counts."""
    return njit(cache=True, **_NO_RUNTIME)(function)  # type: ignore[no-any-return]


def per_step_jitable(function: F) -> F:
    """``@register_jitable`` for a controller's step (see ``rollout.kernel_for``), with no reference counts."""
    return register_jitable(**_NO_RUNTIME)(function)  # type: ignore[no-any-return]
