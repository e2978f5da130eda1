"""``mdopt sensitivity``'s registration: a plugin of mdopt's own, loaded through its entry point
(``mdopt.sensitivity.plugin`` in the ``mdopt`` group), since a study reopens runs with the
registry and so cannot be reached from :mod:`mdopt.builtins`, which the registry loads."""

from __future__ import annotations

from collections.abc import Callable

from ..hookspecs import hookimpl
from ..records import Command


def _sensitivity(argv: list[str]) -> int:
    from .command import main

    return main(argv)


@hookimpl
def register_commands(register: Callable[[Command], None]) -> None:
    register(Command("sensitivity", "RUN_DIR: how fragile is the optimum (noise around it, or SALib's Sobol'/Morris)",
                     _sensitivity))
