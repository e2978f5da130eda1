"""Open-loop simulation: a given sequence of raw inputs, no controller, no track."""

from __future__ import annotations

import math
from numbers import Real

import numpy as np
from numba import njit

from mdopt import ConfigError

from .dynamics import INTEGRATORS, step_scalars
from .vehicle import VehicleParams


@njit(cache=True)
def open_loop_kernel(x0, inputs, p, v_kin, dt, integrator):
    """States (N+1, 7) from x0 under N raw inputs [steer_vel, accel], each held for dt."""
    n = inputs.shape[0]
    out = np.empty((n + 1, 7))
    out[0, :] = x0
    s = (x0[0], x0[1], x0[2], x0[3], x0[4], x0[5], x0[6])
    for k in range(n):
        s = step_scalars(s[0], s[1], s[2], s[3], s[4], s[5], s[6], inputs[k, 0], inputs[k, 1], p, v_kin, dt, integrator)
        for i in range(7):
            out[k + 1, i] = s[i]
    return out


def simulate_open_loop(
    x0: np.ndarray,
    inputs: np.ndarray,
    params: VehicleParams | None = None,
    dt: float = 0.01,
    integrator: str = "rk4",
    *,
    v_kin: float = 0.5,
) -> np.ndarray:
    """Integrate the single-track model from ``x0`` under raw inputs ``[steer_vel, accel]``.

    ``x0`` is the length-7 state ``[x, y, delta, v, psi, psi_dot, beta]``; ``inputs`` is
    (N, 2). Returns the (N+1, 7) states, ``x0`` first. ``v_kin`` is the speed below which
    the kinematic model is used (0.5 m/s, as the ``current`` profile).
    """
    if params is None:
        params = VehicleParams()
    elif not isinstance(params, VehicleParams):
        raise ConfigError(f"params must be a VehicleParams or None, got {type(params).__name__}")
    if integrator not in INTEGRATORS:
        raise ConfigError(f"unknown integrator {integrator!r}; choose one of: " + ", ".join(sorted(INTEGRATORS)))
    if isinstance(dt, bool) or not isinstance(dt, Real) or not (math.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt must be a positive number of seconds, got {dt!r}")
    if isinstance(v_kin, bool) or not isinstance(v_kin, Real) or not (math.isfinite(v_kin) and v_kin >= 0):
        raise ConfigError(f"v_kin must be a number >= 0, got {v_kin!r}")
    x0_arr = _as_float_array("x0", x0)
    if x0_arr.shape != (7,):
        raise ConfigError(f"x0 must have 7 entries [x, y, delta, v, psi, psi_dot, beta], got shape {x0_arr.shape}")
    u = _as_float_array("inputs", inputs)
    if u.ndim != 2 or u.shape[1] != 2:
        raise ConfigError(f"inputs must have shape (N, 2) of [steer_vel, accel] rows, got shape {u.shape}")
    p = params.as_array()
    return open_loop_kernel(x0_arr, np.ascontiguousarray(u), p, float(v_kin), float(dt), INTEGRATORS[integrator])


def _as_float_array(name: str, value: object) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be an array of numbers: {exc}") from None
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} contains NaN or infinite values")
    return arr
