"""The race car's registration with mdopt: the system and its commands (replay, minimum curvature, tracks)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from mdopt import Command, System, hookimpl


def _setup(config: Any) -> Any:
    from .system import setup

    return setup(config)


def _replay(argv: list[str]) -> int:
    from .replay import main

    return main(argv)


def _report_figures(bests: Any, out_dir: str) -> list[str]:
    from .report_figures import report_figures

    return report_figures(bests, out_dir)


def _tracks(argv: list[str]) -> int:
    from .track_list import main

    return main(argv)


RACECAR = System(
    name="racecar",
    summary="F1TENTH 1/10 race car: mass, CoG, race line, speeds, controller gains; time for 2 laps",
    setup=_setup,
    config_package="mdopt_racecar.conf",
    report_figures=_report_figures,
)


def _mincurv(argv: list[str]) -> int:
    from .mincurv_command import main

    return main(argv)


@hookimpl
def register_systems(register: Callable[[System], None]) -> None:
    register(RACECAR)


@hookimpl
def register_commands(register: Callable[[Command], None]) -> None:
    register(Command("racecar-replay", "simulate a racecar run's best candidate again; write its trajectory and picture",
                     _replay))
    register(Command("racecar-mincurv", "the minimum-curvature race line on a track, its lap time and LQR laps",
                     _mincurv))
    register(Command("racecar-tracks", "list the built-in and catalogue tracks, their lengths, and which are cached",
                     _tracks))
