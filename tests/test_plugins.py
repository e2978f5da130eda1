"""The plugin API: registration through pluggy's hook caller, broken plugins named, public imports only."""

from __future__ import annotations

import ast
import typing
from collections.abc import Callable, Iterator
from pathlib import Path

import pluggy
import pytest

import mdopt
from mdopt import Command, ExecutorKind, PluginError, System, hookimpl
from mdopt.registry import Registry, _make_manager
from mdopt.testing import quadratic_system

ROOT = Path(__file__).resolve().parents[1]
#: What a shipped plugin's package may import from mdopt: the package itself, nothing internal.
PUBLIC = {"mdopt"}


def _registry(*plugins: object) -> Registry:
    """A registry of the built-ins and ``plugins``, each registered with a real pluggy manager."""
    from mdopt import builtins, hookspecs

    manager = pluggy.PluginManager("mdopt")
    manager.add_hookspecs(hookspecs)
    manager.register(builtins, name="mdopt.builtins")
    for number, plugin in enumerate(plugins):
        manager.register(plugin, name=f"test.plugin{number}")
    return Registry(manager)


class _Systems:
    def __init__(self, *names: str) -> None:
        self.names = names

    @hookimpl
    def register_systems(self, register: Callable[[System], None]) -> None:
        for name in self.names:
            register(quadratic_system(name))


def test_plugins_register_systems_and_commands_through_the_hooks():
    class Commands:
        @hookimpl
        def register_commands(self, register: Callable[[Command], None]) -> None:
            register(Command("hello", "say hello", lambda argv: 0))

    registry = _registry(_Systems("one", "two"), Commands())
    assert set(registry.systems) == {"one", "two"}
    assert registry.command("hello").main([]) == 0
    assert set(registry.executors) == {"serial", "local", "ray"} and set(registry.trackers) == {"mlflow", "none"}


def test_a_plugin_that_raises_is_named():
    class Raising:
        @hookimpl
        def register_systems(self, register: Callable[[System], None]) -> None:
            raise RuntimeError("no simulator here")

    with pytest.raises(PluginError, match=r"plugin 'test.plugin0' failed in register_systems: RuntimeError: no sim"):
        _registry(Raising())


def test_a_plugin_that_registers_the_wrong_type_is_named():
    class Wrong:
        @hookimpl
        def register_executors(self, register: Callable[[ExecutorKind], None]) -> None:
            register(quadratic_system("not-an-executor"))  # type: ignore[arg-type]

    with pytest.raises(PluginError, match=r"'test.plugin0': register_executors expects ExecutorKind objects, got System"):
        _registry(Wrong())


def test_a_name_registered_twice_names_both_plugins():
    with pytest.raises(PluginError, match=r"system 'twice' registered twice: by 'test.plugin0' and by 'test.plugin1'"):
        _registry(_Systems("twice"), _Systems("twice"))
    with pytest.raises(PluginError, match=r"executor 'serial' registered twice: by 'mdopt.builtins'"):

        class Shadow:
            @hookimpl
            def register_executors(self, register: Callable[[ExecutorKind], None]) -> None:
                register(ExecutorKind("serial", "another serial", lambda settings, n: None))  # type: ignore[arg-type]

        _registry(Shadow())


def test_hook_wrappers_run_around_every_registration():
    seen: list[str] = []

    class Wrapper:
        @hookimpl(wrapper=True)
        def register_systems(self, register: Callable[[System], None]) -> Iterator[None]:
            seen.append("before")
            yield
            seen.append("after")

    registry = _registry(Wrapper(), _Systems("wrapped"))
    assert "wrapped" in registry.systems and seen == ["before", "after"]


def test_an_unknown_plugin_in_mdopt_plugins_is_named(monkeypatch):
    monkeypatch.setenv("MDOPT_PLUGINS", "uav_stub,typo")
    with pytest.raises(PluginError, match=r"unknown plugin 'typo' in MDOPT_PLUGINS; installed plugins: .*uav_stub"):
        _make_manager()


def test_mdopt_plugins_narrows_the_plugins_loaded(monkeypatch):
    monkeypatch.setenv("MDOPT_PLUGINS", "uav_stub")
    assert set(Registry(_make_manager()).systems) == {"uav_stub"}


def test_mdopt_trace_hooks_prints_every_hook_call(monkeypatch, capsys):
    monkeypatch.setenv("MDOPT_TRACE_HOOKS", "1")
    monkeypatch.setenv("MDOPT_PLUGINS", "uav_stub")
    Registry(_make_manager())
    traced = capsys.readouterr().err
    for hook in ("register_systems", "register_optimizers", "register_executors", "register_trackers"):
        assert f"{hook} [hook]" in traced and f"finish {hook} -->" in traced


def test_every_hook_takes_a_typed_register_callback_and_its_record_is_public():
    import inspect

    from mdopt import hookspecs

    hooks = [f for name, f in vars(hookspecs).items() if name.startswith("register_")]
    assert len(hooks) == 5
    for hook in hooks:
        assert list(inspect.signature(hook).parameters) == ["register"]
        annotation = inspect.get_annotations(hook, eval_str=True)["register"]
        (record,), returned = typing.get_args(annotation)  # Callable[[Record], None]
        assert returned in (None, type(None))
        assert record.__name__ in mdopt.__all__ and getattr(mdopt, record.__name__) is record


def _mdopt_imports(path: Path) -> Iterator[tuple[int, str]]:
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from ((node.lineno, alias.name) for alias in node.names if alias.name.split(".")[0] == "mdopt")
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").split(".")[0] == "mdopt":
            yield node.lineno, node.module  # type: ignore[misc]


def test_shipped_plugins_import_only_mdopts_public_names():
    sources = sorted(ROOT.glob("plugins/*/mdopt_*/**/*.py"))
    assert len(sources) > 10
    internal = [f"{path.relative_to(ROOT)}:{line}: {module}" for path in sources
                for line, module in _mdopt_imports(path) if module not in PUBLIC]
    assert not internal, "plugins import mdopt internals:\n" + "\n".join(internal)
    imported = {name for path in sources for name in _public_names(path)}
    assert imported <= set(mdopt.__all__), f"not exported by mdopt: {sorted(imported - set(mdopt.__all__))}"


def _public_names(path: Path) -> Iterator[str]:
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module == "mdopt":
            yield from (alias.name for alias in node.names)


def test_a_plugin_command_composes_a_run_config_as_the_command_does():
    config = mdopt.compose_config(["system=uav_stub", "budget=5", "optimizer=pso"])
    assert config["budget"] == 5 and config["optimizer"]["name"] == "PSO" and config["system"]["name"] == "uav_stub"
    with pytest.raises(mdopt.ConfigError, match=r"^unknown system 'nope'; choose one of: racecar, uav_stub$"):
        mdopt.compose_config(["system=nope"])
