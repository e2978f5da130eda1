"""The waypoint course: where the vehicle starts, the waypoints it must reach in order, and
the box it must stay in. The ground is ``z = 0``."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mdopt import ConfigError

Point = tuple[float, float]


@dataclass(frozen=True)
class Course:
    """A start point, ordered waypoints ``(x, z)`` [m] and the flight box ``x_min..x_max, 0..z_max``."""

    start: Point
    waypoints: tuple[Point, ...]
    x_min: float
    x_max: float
    z_max: float

    def __post_init__(self) -> None:
        if not self.waypoints:
            raise ConfigError("system.course.waypoints: the course needs at least one waypoint")
        if not (self.x_min < self.x_max and self.z_max > 0):
            raise ConfigError(
                f"system.course: the box x in [{self.x_min:g}, {self.x_max:g}], z in [0, {self.z_max:g}] is empty"
            )
        for label, point in (("start", self.start), *((f"waypoints[{i}]", p) for i, p in enumerate(self.waypoints))):
            x, z = point
            if not (self.x_min < x < self.x_max and 0 < z < self.z_max):
                raise ConfigError(
                    f"system.course.{label} = [{x:g}, {z:g}] is outside the box "
                    f"x in ({self.x_min:g}, {self.x_max:g}), z in (0, {self.z_max:g})"
                )

    @classmethod
    def from_config(cls, section: Mapping[str, Any]) -> "Course":
        """From the ``system.course`` table: ``start``, ``waypoints``, ``box: {x_min, x_max, z_max}``."""
        try:
            box = section["box"]
            return cls(
                start=_point("start", section["start"]),
                waypoints=tuple(_point(f"waypoints[{i}]", p) for i, p in enumerate(section["waypoints"])),
                x_min=float(box["x_min"]),
                x_max=float(box["x_max"]),
                z_max=float(box["z_max"]),
            )
        except ConfigError:
            raise
        except KeyError as missing:
            raise ConfigError(f"system.course: missing key {missing}; needs start, waypoints, box") from None
        except (TypeError, ValueError) as error:
            raise ConfigError(f"system.course: {error}") from None

    @property
    def length(self) -> float:
        """Length of the polyline start -> waypoints [m], a lower bound on the path flown."""
        points = (self.start, *self.waypoints)
        return sum(math.dist(a, b) for a, b in zip(points, points[1:]))

    def waypoint_array(self) -> np.ndarray:
        """Waypoints as an ``(n, 2)`` float array for the kernels."""
        return np.array(self.waypoints, dtype=float).reshape(-1, 2)


def _point(label: str, value: object) -> Point:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        raise ConfigError(f"system.course.{label}: expected [x, z], got {value!r}")
    x, z = (float(v) for v in value)
    if not (math.isfinite(x) and math.isfinite(z)):
        raise ConfigError(f"system.course.{label}: expected finite [x, z], got {value!r}")
    return (x, z)
