"""Every hook mdopt offers to plugins. Hooks take a ``register`` callback and only ever gain
keyword arguments, so a plugin written today keeps working. The core's own optimisers,
executors and trackers are registered through these same hooks. Each is called once per
process, when plugins are first loaded."""

from __future__ import annotations

from collections.abc import Callable

import pluggy

from .records import Command, ExecutorKind, OptimizerBackend, TrackerKind
from .system import System

hookspec = pluggy.HookspecMarker("mdopt")
hookimpl = pluggy.HookimplMarker("mdopt")


@hookspec
def register_systems(register: Callable[[System], None]) -> None:
    """Register systems: call ``register(mdopt.System(...))`` once for each."""


@hookspec
def register_optimizers(register: Callable[[OptimizerBackend], None]) -> None:
    """Register optimiser backends: call ``register(mdopt.OptimizerBackend(...))`` for each."""


@hookspec
def register_executors(register: Callable[[ExecutorKind], None]) -> None:
    """Register executors: call ``register(mdopt.ExecutorKind(...))`` for each."""


@hookspec
def register_trackers(register: Callable[[TrackerKind], None]) -> None:
    """Register experiment trackers: call ``register(mdopt.TrackerKind(...))`` for each."""


@hookspec
def register_commands(register: Callable[[Command], None]) -> None:
    """Register extra ``mdopt <command>`` subcommands: call ``register(mdopt.Command(...))`` for each."""
