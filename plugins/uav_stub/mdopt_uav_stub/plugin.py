"""The plugin's registration: one :class:`mdopt.System` named ``uav_stub``.

Loaded through the ``mdopt`` entry-point group (see ``pyproject.toml``); the core calls
:func:`register_systems` once per process and :func:`setup` once per run, on the head node.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from typing import Any

from mdopt import ConfigError, SearchSpace, System, SystemSetup, hookimpl

NAME = "uav_stub"


def setup(config: Mapping[str, Any]) -> SystemSetup:
    """Build the search space and the evaluator factory from the run's ``system`` section."""
    # Imported here, not at the top: they pull in numba, and loading plugins must stay fast.
    from .evaluator import METRICS, UavEvaluator, scenario_space
    from .settings import UavSettings, check_space

    section = config.get("system")
    if not isinstance(section, Mapping):
        raise ConfigError(f"the run config has no 'system' section for {NAME}")
    if "params" not in section:
        raise ConfigError(f"system.params is missing: {NAME} needs its table of parameters")
    # uav_position's params are merged over system.params, and an entry set to null is left
    # out: uav_position=choice replaces kp_pos and kd_pos by the conditional position_loop.
    table = {**section["params"], **((config.get("uav_position") or {}).get("params") or {})}
    space = SearchSpace.from_table({name: entry for name, entry in table.items() if entry is not None})
    check_space(space)
    settings = UavSettings.from_config(section)
    return SystemSetup(
        space=space,
        make_evaluator=functools.partial(UavEvaluator, settings),
        metrics=METRICS,
        objective_label="course time [s]",
        scenarios=scenario_space(),
    )


SYSTEM = System(
    name=NAME,
    summary="planar quadrotor flying a waypoint loop: airframe, guidance and PD gains against course time",
    setup=setup,
    config_package="mdopt_uav_stub.conf",
)


@hookimpl
def register_systems(register: Callable[[System], None]) -> None:
    register(SYSTEM)
