"""``mdopt report``'s registration: a plugin of mdopt's own, loaded through its entry point
(``mdopt.report.plugin`` in the ``mdopt`` group), as the report looks systems up in the
registry and so cannot be reached from :mod:`mdopt.builtins`, which the registry loads."""

from __future__ import annotations

from collections.abc import Callable

from ..hookspecs import hookimpl
from ..records import Command


def _report(argv: list[str]) -> int:
    from .command import main

    return main(argv)


@hookimpl
def register_commands(register: Callable[[Command], None]) -> None:
    register(Command("report", "tables and figures comparing runs: PATH... (sweep or run dirs) or mlflow:EXPERIMENT",
                     _report))
