"""Speed profiles along a race line: target speed at every point from the curvature.

Two profiles, each configured by its own frozen dataclass:

* :class:`CurvatureSpeed`, the paper's curvature map ``v = v_min + f(|kappa|) (v_max - v_min)``
  with ``f(kappa) = 2 - 2 / (1 + exp(-gain kappa))`` (so ``f(0) = 1``, falling towards 0),
  smoothed by a centred moving average that wraps around the lap (the paper's code did
  not wrap, which left a jump at the start line);
* :class:`FrictionSpeed`, a friction-limited profile: the lateral limit
  ``v <= sqrt(a_lat / |kappa|)``, then a forward pass limited by ``a_accel`` and a backward
  pass limited by ``a_brake``, each scaled by what the friction ellipse leaves after the
  lateral acceleration in use.

Both take curvature at uniform spacing ``ds`` around a closed lap and return speeds (m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real
from typing import Union

import numpy as np
from numba import njit

from mdopt import ConfigError


def _check(owner: object, name: str, *, positive: bool = False) -> None:
    value = getattr(owner, name)
    ok = isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (value > 0 if positive else value >= 0)
    if not ok:
        need = "a positive" if positive else "a non-negative"
        raise ConfigError(f"{type(owner).__name__}.{name} must be {need} finite number, got {value!r}")


@dataclass(frozen=True)
class CurvatureSpeed:
    """The paper's curvature map. ``v_min`` and ``v_max`` need not be ordered (the map is literal)."""

    v_min: float  # m/s, approached in the tightest corners
    v_max: float  # m/s, on straights (kappa = 0)
    gain: float = 10.0  # m, the 10 in f(kappa) = 2 - 2 / (1 + exp(-10 kappa))
    window: float = 2.0  # m, length of the wrap-around moving average; 0 turns it off

    def __post_init__(self) -> None:
        for name in ("v_min", "v_max", "window"):
            _check(self, name)
        _check(self, "gain", positive=True)


@dataclass(frozen=True)
class FrictionSpeed:
    """A friction-limited profile: lateral limit, then acceleration and braking passes."""

    a_lat: float  # m/s^2, largest lateral acceleration
    a_accel: float  # m/s^2, largest forward acceleration (with no lateral load)
    a_brake: float  # m/s^2, largest deceleration, positive (with no lateral load)
    v_max: float  # m/s, top speed
    v_min: float = 0.5  # m/s, floor, so that no corner stops the car; wins over the lateral limit

    def __post_init__(self) -> None:
        for name in ("a_lat", "a_accel", "a_brake", "v_max"):
            _check(self, name, positive=True)
        _check(self, "v_min")
        if self.v_min > self.v_max:
            raise ConfigError(f"FrictionSpeed.v_min ({self.v_min}) must not exceed v_max ({self.v_max})")


SpeedParams = Union[CurvatureSpeed, FrictionSpeed]


def curvature_factor(kappa: np.ndarray, gain: float = 10.0) -> np.ndarray:
    """The paper's f(|kappa|) = 2 - 2 / (1 + exp(-gain |kappa|)): 1 on a straight, towards 0 in a corner."""
    return 2.0 - 2.0 / (1.0 + np.exp(-gain * np.abs(kappa)))


def window_points(window: float, ds: float, n: int) -> int:
    """The odd number of points a centred window of ``window`` metres covers, at most n."""
    points = 2 * int(round(window / (2.0 * ds))) + 1
    return max(1, min(points, n if n % 2 else n - 1))


def periodic_moving_average(values: np.ndarray, points: int) -> np.ndarray:
    """Centred moving average over an odd number of points, wrapping around the end of the array."""
    if points <= 1:
        return np.array(values, dtype=float)
    half = points // 2
    padded = np.concatenate((values[-half:], values, values[:half]))
    total = np.concatenate(([0.0], np.cumsum(padded)))
    return (total[points:] - total[:-points]) / points


def curvature_speed_profile(kappa: np.ndarray, ds: float, params: CurvatureSpeed) -> np.ndarray:
    """Speeds from the paper's curvature map, smoothed around the lap."""
    raw = params.v_min + curvature_factor(kappa, params.gain) * (params.v_max - params.v_min)
    return periodic_moving_average(raw, window_points(params.window, ds, len(kappa)))


@njit(cache=True)
def _friction_passes(v: np.ndarray, kappa: np.ndarray, ds: float, a_lat: float, a_accel: float, a_brake: float) -> None:
    # In place. Each pass goes round twice so the start of the lap sees the end of it.
    n = v.shape[0]
    for k in range(2 * n):
        i = k % n
        j = (i + 1) % n
        used = v[i] * v[i] * abs(kappa[i]) / a_lat
        room = math.sqrt(max(0.0, 1.0 - used * used))
        reach = math.sqrt(v[i] * v[i] + 2.0 * a_accel * ds * room)
        if reach < v[j]:
            v[j] = reach
    for k in range(2 * n):
        j = n - 1 - (k % n)
        i = (j - 1) % n
        used = v[j] * v[j] * abs(kappa[j]) / a_lat
        room = math.sqrt(max(0.0, 1.0 - used * used))
        reach = math.sqrt(v[j] * v[j] + 2.0 * a_brake * ds * room)
        if reach < v[i]:
            v[i] = reach


def friction_speed_profile(kappa: np.ndarray, ds: float, params: FrictionSpeed) -> np.ndarray:
    """Speeds limited by lateral grip, then by acceleration and braking along the lap."""
    kappa = np.ascontiguousarray(kappa, dtype=np.float64)
    with np.errstate(divide="ignore"):
        lateral = np.sqrt(params.a_lat / np.abs(kappa))
    v = np.maximum(np.minimum(lateral, params.v_max), params.v_min)
    _friction_passes(v, kappa, float(ds), params.a_lat, params.a_accel, params.a_brake)
    return v


def speed_profile(kappa: np.ndarray, ds: float, params: SpeedParams) -> np.ndarray:
    """The profile ``params`` describes, at uniform spacing ``ds`` around a closed lap."""
    if isinstance(params, CurvatureSpeed):
        return curvature_speed_profile(kappa, ds, params)
    if isinstance(params, FrictionSpeed):
        return friction_speed_profile(kappa, ds, params)
    raise ConfigError(f"unknown speed profile {type(params).__name__}; use CurvatureSpeed or FrictionSpeed")
