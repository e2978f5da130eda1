"""Pure pursuit: steer along the circular arc through a goal point one lookahead ahead."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..per_step import per_step, per_step_jitable
from ._config import ControllerConfig, check_positive
from ._path import P_V, P_X, P_Y, nearest_local


@per_step
def pure_pursuit_step(path, inv_spacing, max_chord, i_prev, x, y, psi, wheelbase, lookahead):
    """(steer_cmd, speed_cmd, nearest index) for the car's centre of gravity at (x, y, psi).

    The goal is where the line, followed forward from the nearest point, first leaves the
    circle of radius ``lookahead`` around the car, interpolated on that segment.
    """
    n = path.shape[1]
    i = nearest_local(path, inv_spacing, i_prev, x, y)
    l2 = lookahead * lookahead
    gx = path[P_X, i]
    gy = path[P_Y, i]
    d_near = math.sqrt((gx - x) ** 2 + (gy - y) ** 2)
    if d_near < lookahead:
        # Points less than (lookahead - d_near) of chord length ahead are surely inside the
        # circle (triangle inequality), so the scan can start past them.
        a = i + min(int((lookahead - d_near) / max_chord), n - 1)
        if a >= n:
            a -= n
        gx = path[P_X, a]
        gy = path[P_Y, a]
        for _ in range(n):
            b = a + 1 if a + 1 < n else 0
            bx = path[P_X, b] - x
            by = path[P_Y, b] - y
            if bx * bx + by * by >= l2:
                # |A + t (B - A) - car| = lookahead with A inside, B outside: one root in [0, 1].
                fx = gx - x
                fy = gy - y
                dx = bx - fx
                dy = by - fy
                qa = dx * dx + dy * dy
                qb = 2.0 * (fx * dx + fy * dy)
                qc = fx * fx + fy * fy - l2
                t = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa) if qa > 0.0 else 1.0
                gx += t * dx
                gy += t * dy
                break
            a = b
            gx = bx + x
            gy = by + y
    dxg = gx - x
    dyg = gy - y
    dist2 = dxg * dxg + dyg * dyg
    if dist2 <= 0.0:
        return 0.0, path[P_V, i], i
    y_goal = -math.sin(psi) * dxg + math.cos(psi) * dyg  # lateral offset in the car frame, left positive
    return math.atan(2.0 * wheelbase * y_goal / dist2), path[P_V, i], i


@per_step_jitable
def rollout_step(params, gains, gain_dv, path, inv_spacing, max_chord, i_path, x, y, psi, v, yaw_rate, beta, lf,
                 wheelbase, dt, memory):
    """Pure pursuit as the rollout calls it (a StepKernel): ``params`` is [lookahead]."""
    return pure_pursuit_step(path, inv_spacing, max_chord, i_path, x, y, psi, wheelbase, params[0])


@dataclass(frozen=True)
class PurePursuit(ControllerConfig):
    """Pure pursuit with a fixed lookahead distance [m]; speed from the profile at the nearest point."""

    lookahead: float = 1.5

    step = staticmethod(rollout_step)

    def __post_init__(self) -> None:
        check_positive(self, "lookahead")

    def params_array(self) -> np.ndarray:
        return np.array([self.lookahead])
