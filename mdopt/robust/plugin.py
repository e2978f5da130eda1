"""``mdopt evaluate``'s registration: a plugin of mdopt's own, loaded through its entry point
(``mdopt.robust.plugin`` in the ``mdopt`` group), since it reopens runs with the registry and so
cannot be reached from :mod:`mdopt.builtins`, which the registry loads (as ``mdopt sensitivity``)."""

from __future__ import annotations

from collections.abc import Callable

from ..hookspecs import hookimpl
from ..records import Command


def _evaluate(argv: list[str]) -> int:
    from .evaluate import main

    return main(argv)


SUMMARY = "RUN_DIR --scenarios N --seed S: a run's best on fresh held-out scenarios (success rate, objective spread)"


@hookimpl
def register_commands(register: Callable[[Command], None]) -> None:
    register(Command("evaluate", SUMMARY, _evaluate))
