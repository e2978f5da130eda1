"""The system's own config section (``config["system"]``), read into typed settings.

Everything a worker needs besides the candidate lives in :class:`UavSettings`, which is
frozen and picklable so that it can travel to worker processes inside ``make_evaluator``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from mdopt import Conditional, ConfigError, Float, Integer, SearchSpace, SpaceError

from .course import Course
from .flight import Limits
from .vehicle import Technology

# Every parameter the evaluator reads; the config's table must list exactly these. The shipped
# table puts the first two in physical, the next two in decision and the gains in control.
PARAMETER_NAMES: tuple[str, ...] = (
    "mass", "arm_length", "cruise_speed", "acceptance_radius", "kp_pos", "kd_pos", "kp_att", "kd_att",
)
#: The conditional that may replace kp_pos and kd_pos (``uav_position=choice``): the position
#: loop's structure, each option with the gains it reads (controller.position_gains).
POSITION_LOOP = "position_loop"
POSITION_OPTIONS: dict[str, tuple[str, ...]] = {"pd": ("kp", "kd"), "damped": ("bandwidth",)}


@dataclass(frozen=True)
class UavSettings:
    """What is fixed for a run: the technology, the course, the limits and the penalty rule."""

    technology: Technology
    course: Course
    limits: Limits
    max_tilt_command: float  # rad
    shaped_penalty: bool = True

    @classmethod
    def from_config(cls, section: Mapping[str, Any]) -> "UavSettings":
        """From the ``system`` section; every setting has a default except the course."""
        if "course" not in section:
            raise ConfigError("system.course is missing: uav_stub needs a start point, waypoints and a box")
        limits = Limits(
            dt=_positive(section, "dt", Limits.dt),
            time_limit=_positive(section, "time_limit", Limits.time_limit),
            tilt_limit=math.radians(_positive(section, "tilt_limit_deg", math.degrees(Limits.tilt_limit))),
        )
        if limits.dt >= limits.time_limit:
            raise ConfigError(f"system.dt = {limits.dt:g} must be below system.time_limit = {limits.time_limit:g}")
        max_tilt_command = math.radians(_positive(section, "max_tilt_command_deg", 45.0))
        if not max_tilt_command < min(limits.tilt_limit, math.pi / 2):
            raise ConfigError(
                f"system.max_tilt_command_deg = {math.degrees(max_tilt_command):g} must be below both "
                f"system.tilt_limit_deg = {math.degrees(limits.tilt_limit):g} and 90"
            )
        shaped = section.get("shaped_penalty", True)
        if not isinstance(shaped, bool):
            raise ConfigError(f"system.shaped_penalty must be true or false, got {shaped!r}")
        return cls(
            technology=_technology(section.get("technology", {})),
            course=Course.from_config(section["course"]),
            limits=limits,
            max_tilt_command=max_tilt_command,
            shaped_penalty=shaped,
        )


def check_space(space: SearchSpace) -> None:
    """Refuse a parameter table that is not exactly what the evaluator reads."""
    expected = PARAMETER_NAMES
    if POSITION_LOOP in space.names:
        expected = tuple(n for n in PARAMETER_NAMES if n not in ("kp_pos", "kd_pos")) + (POSITION_LOOP,)
    missing = [name for name in expected if name not in space.names]
    unknown = [name for name in space.names if name not in expected]
    if missing or unknown:
        problems = []
        if missing:
            problems.append(f"missing {', '.join(missing)}")
        if unknown:
            problems.append(f"unknown {', '.join(unknown)}")
        raise SpaceError(
            f"system.params for uav_stub: {'; '.join(problems)}; expected exactly: {', '.join(expected)}"
        )
    for parameter in space.parameters:
        if isinstance(parameter, Conditional):
            _check_position_loop(parameter)
    for parameter in (p for top in space.parameters for p in (top.subs if isinstance(top, Conditional) else [top])):
        if not isinstance(parameter, (Float, Integer)):
            kind = type(parameter).__name__
            raise SpaceError(f"parameter {parameter.name!r}: uav_stub needs a real scalar (lower/upper), not a {kind}")
        # All of them are sizes, speeds or gains: zero or less is meaningless (and kp_pos divides).
        if parameter.lower <= 0:
            raise SpaceError(f"parameter {parameter.name!r}: lower bound {parameter.lower:g} must be positive")


def _check_position_loop(loop: Conditional) -> None:
    options = {option: tuple(sub.name.rsplit(".", 1)[1] for sub in loop.branches[option]) for option in loop.choices}
    if options != POSITION_OPTIONS:
        wanted = "; ".join(f"{option}: {', '.join(gains)}" for option, gains in POSITION_OPTIONS.items())
        raise SpaceError(f"system.params.{POSITION_LOOP} for uav_stub: expected the options and gains {wanted}")


def _positive(section: Mapping[str, Any], key: str, default: float) -> float:
    return _number(f"system.{key}", section.get(key, default))


def _technology(table: object) -> Technology:
    if not isinstance(table, Mapping):
        raise ConfigError(f"system.technology must be a table of constants, got {table!r}")
    fields = [f.name for f in dataclasses.fields(Technology)]
    unknown = sorted(set(table) - set(fields))
    if unknown:
        raise ConfigError(f"system.technology: unknown key(s) {', '.join(unknown)}; valid: {', '.join(fields)}")
    # Drag may be switched off; every other constant is a mass, power, ratio or time.
    return Technology(
        **{key: _number(f"system.technology.{key}", value, allow_zero=key == "drag") for key, value in table.items()}
    )


def _number(where: str, value: object, *, allow_zero: bool = False) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"{where} must be a number, got {value!r}") from None
    if not math.isfinite(number) or number < 0 or (number == 0 and not allow_zero):
        raise ConfigError(f"{where} must be {'zero or more' if allow_zero else 'positive'}, got {value!r}")
    return number
