"""Stanley: steer by the heading error plus a cross-track term measured at the front axle."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..per_step import per_step, per_step_jitable
from ._config import ControllerConfig, check_positive
from ._path import P_COS, P_PSI, P_SIN, P_V, P_X, P_Y, nearest_local, wrap_angle

if TYPE_CHECKING:
    from ..vehicle import VehicleParams


@per_step
def stanley_step(path, inv_spacing, i_prev, x, y, psi, v, lf, gain, softening):
    """(steer_cmd, speed_cmd, nearest index to the front axle).

    e_f > 0 when the front axle is right of the path and theta_e > 0 when the path heads
    left of the car, so both terms steer left (positive) back onto the path.
    """
    c = math.cos(psi)
    s = math.sin(psi)
    fx = x + lf * c
    fy = y + lf * s
    i = nearest_local(path, inv_spacing, i_prev, fx, fy)
    # Right-pointing normal of the path is (sin, -cos) of its heading.
    e_f = (fx - path[P_X, i]) * path[P_SIN, i] - (fy - path[P_Y, i]) * path[P_COS, i]
    theta_e = wrap_angle(path[P_PSI, i] - psi)
    steer = theta_e + math.atan2(gain * e_f, v + softening)
    return steer, path[P_V, i], i


@per_step_jitable
def rollout_step(params, gains, gain_dv, path, inv_spacing, max_chord, i_path, x, y, psi, v, yaw_rate, beta, lf,
                 wheelbase, dt, memory):
    """Stanley as the rollout calls it (a StepKernel): ``params`` is [k, softening]."""
    return stanley_step(path, inv_spacing, i_path, x, y, psi, v, lf, params[0], params[1])


@dataclass(frozen=True)
class Stanley(ControllerConfig):
    """Stanley with cross-track gain ``k`` [1/s] and low-speed ``softening`` [m/s]."""

    k: float = 2.0
    softening: float = 1.0

    step = staticmethod(rollout_step)

    def __post_init__(self) -> None:
        check_positive(self, "k", allow_zero=True)
        check_positive(self, "softening")

    def params_array(self) -> np.ndarray:
        return np.array([self.k, self.softening])

    def lead(self, vehicle: VehicleParams) -> float:
        return vehicle.lf  # the front axle
