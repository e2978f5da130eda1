"""A faster, identical ``es`` for Nevergrad's CMA: the same optimiser, without rebuilding a helper per call.

Nevergrad's ``_CMA.es`` property builds a ``Normalizer`` of the parametrization every time
it is read (to choose the initial step size, which only matters when the strategy is
created), and it is read on every ask and every tell: about 0.25 ms a candidate in 100
dimensions, half of Nevergrad's CMA cost. :class:`CachedCMA` returns the existing strategy
when the property would, and defers to Nevergrad's own code whenever it would create or
restart one, so every number it produces is the same. Instances are switched to it in
place (``__class__``), which keeps all their state; the class lives at module level, so
checkpoints pickle it.

:func:`set_population` gives a CMA the population its config asked for, and
:func:`restore_verbosity` gives a process that unpickled a checkpoint the cma package's
global setting that the strategy's constructor set in the process that made it.
"""

from __future__ import annotations

from typing import Any

from nevergrad.optimization.optimizerlib import _CMA

from .nevergrad_tree import optimizer_tree


class CachedCMA(_CMA):
    @property
    def es(self) -> Any:
        strategy = self._es
        if strategy is not None and (self._config.fcmaes or not strategy.stop()):
            return strategy
        return _CMA.es.fget(self)  # create or restart exactly as Nevergrad does


def speed_up(optimizer: Any) -> None:
    """Switch every plain Nevergrad CMA in ``optimizer``'s tree of wrapped optimisers to :class:`CachedCMA`.

    Wrappers create their inner optimiser on first use, so call this after an ``ask``; it
    reads private attributes only, never the properties that would create one.
    """
    for current in optimizer_tree(optimizer):
        if type(current) is _CMA:
            current.__class__ = CachedCMA


def set_population(optimizer: Any, popsize: int, num_workers: int) -> None:
    """Give a plain Nevergrad CMA exactly ``popsize`` candidates per generation of its strategy.

    Nevergrad's CMA raises its population to at least ``num_workers``; the paper's code built
    CMA for all its cores and then overwrote ``_popsize`` with the configured one
    (hzheng40/tunercar, ``es/head.py`` at 4e7ad7b, with ``es/configs/default_spielberg_lowestpop.yaml``).
    With a population below the batch, the cma package takes one tell per ask, so of each batch
    only the first ``popsize`` results update the strategy and Nevergrad drops the rest (its
    ``_CMA`` catches the refusal): that is what the paper's population study ran, and a note on
    stderr says so. Set before the strategy exists (it is made on the first ask). Other
    optimisers are left alone.
    """
    if type(optimizer) not in (_CMA, CachedCMA) or optimizer._es is not None:
        return
    optimizer._popsize = popsize
    if popsize < num_workers:
        import sys

        print(f"mdopt: note: optimizer.popsize={popsize} is below num_workers={num_workers}: as in the paper's "
              f"code, CMA's strategy learns from the first {popsize} of each batch of {num_workers}", file=sys.stderr)


def restore_verbosity(optimizer: Any) -> None:
    """Give the cma package the verbosity of the strategies in ``optimizer``, unpickled from a checkpoint.

    A strategy's constructor sets the package's global verbosity from its options (Nevergrad
    asks for -9: silent); unpickling runs no constructor, so a resumed process would keep
    the default and print warnings the uninterrupted run keeps quiet, such as "genotype for
    elitist not found" at every tell of an elitist CMA.
    """
    from cma.utilities import utils

    for current in optimizer_tree(optimizer):
        strategy = vars(current).get("_es") if isinstance(current, _CMA) else None
        if strategy is not None:
            utils.global_verbosity = strategy.opts.eval("verbose")
