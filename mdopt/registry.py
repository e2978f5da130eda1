"""Loading plugins and looking up what they registered.

Built-in features and third-party plugins take the same path: the core's own module
:mod:`mdopt.builtins` and every entry point of the ``mdopt`` group are registered with one
pluggy manager, and their ``register_*`` hooks fill a :class:`Registry`. Loading happens once
per process. ``MDOPT_PLUGINS=name,name`` narrows which entry points load;
``MDOPT_TRACE_HOOKS=1`` prints every hook call, for debugging a plugin.
"""

from __future__ import annotations

import functools
import os
import sys
from importlib.metadata import entry_points
from typing import Any, Generic, TypeVar

import pluggy

from . import hookspecs
from .errors import PluginError, UnknownNameError
from .records import Command, ExecutorKind, OptimizerBackend, TrackerKind
from .system import System

ENTRY_POINT_GROUP = "mdopt"

T = TypeVar("T")


class _Table(Generic[T]):
    def __init__(self, kind: str) -> None:
        self.kind = kind
        self.items: dict[str, T] = {}
        self.owners: dict[str, str] = {}

    def add(self, item: T, owner: str) -> None:
        name = getattr(item, "name", None)
        if not isinstance(name, str) or not name:
            raise PluginError(f"plugin {owner!r} registered a {self.kind} without a name: {item!r}")
        if name in self.items:
            raise PluginError(
                f"{self.kind} {name!r} registered twice: by {self.owners[name]!r} and by {owner!r}"
            )
        self.items[name] = item
        self.owners[name] = owner

    def get(self, name: str) -> T:
        try:
            return self.items[name]
        except KeyError:
            raise UnknownNameError(self.kind, name, self.items) from None


class Registry:
    """Everything the loaded plugins registered, by kind and name."""

    def __init__(self, manager: pluggy.PluginManager) -> None:
        self.manager = manager
        self._systems: _Table[System] = _Table("system")
        self._optimizers: _Table[OptimizerBackend] = _Table("optimizer backend")
        self._executors: _Table[ExecutorKind] = _Table("executor")
        self._trackers: _Table[TrackerKind] = _Table("tracker")
        self._commands: _Table[Command] = _Table("command")
        for table, hook, kind in (
            (self._systems, "register_systems", System),
            (self._optimizers, "register_optimizers", OptimizerBackend),
            (self._executors, "register_executors", ExecutorKind),
            (self._trackers, "register_trackers", TrackerKind),
            (self._commands, "register_commands", Command),
        ):
            self._collect(table, hook, kind)

    def _collect(self, table: _Table[Any], name: str, kind: type) -> None:
        # Through pluggy's hook caller (so tracing and wrappers apply), one registering plugin
        # at a time, so that every registration has a known owner.
        impls = getattr(self.manager.hook, name).get_hookimpls()
        plugins = [impl.plugin for impl in impls if not (impl.wrapper or impl.hookwrapper)]
        for plugin in plugins:
            owner = self.manager.get_name(plugin) or repr(plugin)
            caller = self.manager.subset_hook_caller(name, [p for p in plugins if p is not plugin])

            def register(item: Any, _owner: str = owner) -> None:
                if not isinstance(item, kind):
                    raise PluginError(
                        f"plugin {_owner!r}: {name} expects {kind.__name__} objects, got {type(item).__name__}"
                    )
                table.add(item, _owner)

            try:
                caller(register=register)
            except PluginError:
                raise
            except Exception as error:  # a plugin's own bug: say whose
                raise PluginError(f"plugin {owner!r} failed in {name}: {type(error).__name__}: {error}") from error

    def system(self, name: str) -> System:
        return self._systems.get(name)

    def optimizer_backend(self, name: str) -> OptimizerBackend:
        return self._optimizers.get(name)

    def executor(self, name: str) -> ExecutorKind:
        return self._executors.get(name)

    def tracker(self, name: str) -> TrackerKind:
        return self._trackers.get(name)

    def command(self, name: str) -> Command | None:
        return self._commands.items.get(name)

    @property
    def systems(self) -> dict[str, System]:
        return dict(self._systems.items)

    @property
    def optimizer_backends(self) -> dict[str, OptimizerBackend]:
        return dict(self._optimizers.items)

    @property
    def executors(self) -> dict[str, ExecutorKind]:
        return dict(self._executors.items)

    @property
    def trackers(self) -> dict[str, TrackerKind]:
        return dict(self._trackers.items)

    @property
    def commands(self) -> dict[str, Command]:
        return dict(self._commands.items)

    def config_packages(self) -> list[str]:
        """Packages whose Hydra config groups belong on the search path, in load order."""
        named = [s.config_package for s in self._systems.items.values()]
        named += [b.config_package for b in self._optimizers.items.values()]
        return list(dict.fromkeys(p for p in named if p))  # one plugin may name its package twice


def _make_manager() -> pluggy.PluginManager:
    manager = pluggy.PluginManager("mdopt")
    manager.add_hookspecs(hookspecs)
    from . import builtins

    manager.register(builtins, name="mdopt.builtins")
    installed = entry_points(group=ENTRY_POINT_GROUP)
    wanted = os.environ.get("MDOPT_PLUGINS")
    allowed = None if wanted is None else {n.strip() for n in wanted.split(",") if n.strip()}
    unknown = sorted((allowed or set()) - set(installed.names))
    if unknown:
        listed = ", ".join(sorted(installed.names)) or "(none installed)"
        raise PluginError(f"unknown plugin {unknown[0]!r} in MDOPT_PLUGINS; installed plugins: {listed}")
    for entry in installed:
        if allowed is not None and entry.name not in allowed:
            continue
        if manager.has_plugin(entry.name):
            continue
        try:
            plugin = entry.load()
        except Exception as error:
            raise PluginError(
                f"could not load plugin {entry.name!r} ({entry.value}): {type(error).__name__}: {error}"
            ) from error
        manager.register(plugin, name=entry.name)
    if os.environ.get("MDOPT_TRACE_HOOKS"):
        manager.trace.root.setwriter(lambda message: sys.stderr.write(message))
        manager.enable_tracing()
    return manager


@functools.cache
def _manager() -> pluggy.PluginManager:
    return _make_manager()


@functools.cache
def registry() -> Registry:
    """The process's registry, loading plugins on first use."""
    return Registry(_manager())


def register_plugin(plugin: object, name: str) -> None:
    """Add a plugin object in-process (a notebook's system, a test's), beside the installed ones.

    Worker processes load installed plugins only; a system registered here still runs on
    any executor, since workers receive its pickled evaluator factory, not its name.
    """
    manager = _manager()
    if manager.get_plugin(name) is plugin:
        return
    manager.register(plugin, name=name)
    registry.cache_clear()
