"""The paper's Stanley and LQR, as its code computed them (TunerCar, branch sdcps,
``es/planners.py`` StanleyPlanner and LQRPlanner, ``es/planner_utils.py`` solve_lqr).

Both measure from a point one wheelbase ahead of the car's position along its heading
(the code's "front axle"), projected onto the nearest race-line segment:

* ``e_f``: the offset of that point from its projection along the car's right, positive
  when the point is right of the line;
* ``theta_e = psi_line - psi``, with the line's heading, speed and curvature read at the
  segment's first point.

Stanley steers ``theta_e + atan2(k e_f, v)``, without mdopt's low-speed softening.

LQR steers ``K x + wb kappa`` with ``x = [e_f, (e_f - e_f') / dt, theta_e,
(theta_e - theta_e') / dt]`` (primes: the previous step's values, 0 at the start) and
``K`` from the discrete Riccati recursion on mdopt's lateral model at the car's speed,
redone at every step: from ``P = Q`` at most ``iterations`` times while
``|max(P_next - P)| > tolerance`` (the code's test; not the largest absolute change), then
``K = (R + B'PB)^-1 B'PA``. With the code's 50 iterations and 1e-3 this stops short of
the Riccati solution, which is why it is kept apart from mdopt's tabulated LQR.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit
from numba.extending import register_jitable

from mdopt import ConfigError

from ..per_step import per_step, per_step_jitable
from ._config import ControllerConfig, KernelInputs, check_positive
from ._path import P_KAPPA, P_PSI, P_V, P_X, P_Y, nearest_local, wrap_angle
from .lqr import LQR

if TYPE_CHECKING:
    from ..actuation import SimProfile
    from ..vehicle import VehicleParams

#: The paper's code's LQR settings (es/configs/default_spielberg_lqr.yaml: iteration, eps).
ITERATIONS = 50
TOLERANCE = 1e-3


@per_step
def _segment_projection(path, j, x, y):
    """(squared distance, fx, fy) from (x, y) to the segment from point j to the next."""
    n = path.shape[1]
    k = j + 1 if j + 1 < n else 0
    ax, ay = path[P_X, j], path[P_Y, j]
    dx, dy = path[P_X, k] - ax, path[P_Y, k] - ay
    length2 = dx * dx + dy * dy
    t = ((x - ax) * dx + (y - ay) * dy) / length2 if length2 > 0.0 else 0.0
    t = min(max(t, 0.0), 1.0)
    px, py = ax + t * dx, ay + t * dy
    return (x - px) ** 2 + (y - py) ** 2, px, py


@per_step
def front_errors(path, inv_spacing, i_prev, x, y, psi, wheelbase):
    """(e_f, theta_e, segment index, nearest point index) for the point one wheelbase ahead."""
    c = math.cos(psi)
    s = math.sin(psi)
    fx = x + wheelbase * c
    fy = y + wheelbase * s
    i = nearest_local(path, inv_spacing, i_prev, fx, fy)
    before = i - 1 if i > 0 else path.shape[1] - 1
    d_after, px, py = _segment_projection(path, i, fx, fy)
    d_before, qx, qy = _segment_projection(path, before, fx, fy)
    seg = i
    if d_before < d_after:
        seg, px, py = before, qx, qy
    e_f = (fx - px) * s - (fy - py) * c  # along the car's right, (cos(psi - pi/2), sin(psi - pi/2))
    theta_e = wrap_angle(path[P_PSI, seg] - psi)
    return e_f, theta_e, seg, i


@per_step
def paper_stanley_step(path, inv_spacing, i_prev, x, y, psi, v, wheelbase, gain):
    """(steer_cmd, speed_cmd, nearest index) of the paper's Stanley."""
    e_f, theta_e, seg, i = front_errors(path, inv_spacing, i_prev, x, y, psi, wheelbase)
    return theta_e + math.atan2(gain * e_f, v), path[P_V, seg], i


@njit(cache=True)
def paper_lqr_gain(v, q, r, wheelbase, dt, iterations, tolerance):
    """The paper's gain (4,) at speed v: its Riccati recursion from P = Q, stopped early.

    A = [[1, dt, 0, 0], [0, 0, v, 0], [0, 0, 1, dt], [0, 0, 0, 0]] and B = (v / wb) e_4, so
    B'PB = b^2 P[3, 3] and A'PB B'PA is the outer product of g = b A'P e_4 with itself.
    """
    b = v / wheelbase
    p = np.zeros((4, 4))
    for i in range(4):
        p[i, i] = q[i]
    pa = np.empty((4, 4))
    nxt = np.empty((4, 4))
    g = np.empty(4)
    count = 0
    diff = math.inf
    while count < iterations and diff > tolerance:
        count += 1
        for i in range(4):  # pa = P A, by A's columns
            pa[i, 0] = p[i, 0]
            pa[i, 1] = dt * p[i, 0]
            pa[i, 2] = v * p[i, 1] + p[i, 2]
            pa[i, 3] = dt * p[i, 2]
        # g = b A' P e_4 (A' y = [y0, dt y0, v y1 + y2, dt y2] for y = P e_4)
        g[0] = b * p[0, 3]
        g[1] = b * dt * p[0, 3]
        g[2] = b * (v * p[1, 3] + p[2, 3])
        g[3] = b * dt * p[2, 3]
        scale = 1.0 / (r + b * b * p[3, 3])
        largest = -math.inf
        for j in range(4):  # nxt = A' (P A) - g g' / (R + B'PB) + Q, by A's rows
            top = pa[0, j]
            nxt[0, j] = top
            nxt[1, j] = dt * top
            nxt[2, j] = v * pa[1, j] + pa[2, j]
            nxt[3, j] = dt * pa[2, j]
            for i in range(4):
                nxt[i, j] -= g[i] * g[j] * scale
        for i in range(4):
            nxt[i, i] += q[i]
            for j in range(4):
                largest = max(largest, nxt[i, j] - p[i, j])
        diff = abs(largest)
        p[:, :] = nxt
    # K = (R + B'PB)^-1 B'PA, and B'PA = b (P A)[3, :].
    scale = b / (r + b * b * p[3, 3])
    gain = np.empty(4)
    gain[0] = scale * p[3, 0]
    gain[1] = scale * dt * p[3, 0]
    gain[2] = scale * (v * p[3, 1] + p[3, 2])
    gain[3] = scale * dt * p[3, 2]
    return gain


@njit(cache=True)
def paper_lqr_step(path, inv_spacing, i_prev, x, y, psi, v, wheelbase, dt, q, r, iterations, tolerance, memory):
    """(steer_cmd, speed_cmd, nearest index) of the paper's LQR; ``memory`` holds the
    previous step's (e_f, theta_e) and is updated in place."""
    e_f, theta_e, seg, i = front_errors(path, inv_spacing, i_prev, x, y, psi, wheelbase)
    k = paper_lqr_gain(v, q, r, wheelbase, dt, iterations, tolerance)
    feedback = (k[0] * e_f + k[1] * (e_f - memory[0]) / dt + k[2] * theta_e
                + k[3] * (theta_e - memory[1]) / dt)
    memory[0] = e_f
    memory[1] = theta_e
    return feedback + path[P_KAPPA, seg] * wheelbase, path[P_V, seg], i


@per_step_jitable
def stanley_rollout_step(params, gains, gain_dv, path, inv_spacing, max_chord, i_path, x, y, psi, v, yaw_rate, beta, lf,
                         wheelbase, dt, memory):
    """The paper's Stanley as the rollout calls it (a StepKernel): ``params`` is [k]."""
    return paper_stanley_step(path, inv_spacing, i_path, x, y, psi, v, wheelbase, params[0])


@register_jitable
def lqr_rollout_step(params, gains, gain_dv, path, inv_spacing, max_chord, i_path, x, y, psi, v, yaw_rate, beta, lf,
                     wheelbase, dt, memory):
    """The paper's LQR as the rollout calls it (a StepKernel): ``params`` is PaperLQR.params_array."""
    return paper_lqr_step(path, inv_spacing, i_path, x, y, psi, v, wheelbase, dt, params[:4], params[4],
                          int(params[5]), params[6], memory)


@dataclass(frozen=True)
class PaperStanley(ControllerConfig):
    """The paper's Stanley with cross-track gain ``k`` [1/s]."""

    k: float

    step = staticmethod(stanley_rollout_step)

    def __post_init__(self) -> None:
        check_positive(self, "k", allow_zero=True)

    def params_array(self) -> np.ndarray:
        return np.array([self.k])

    def lead(self, vehicle: VehicleParams) -> float:
        return vehicle.wheelbase  # the paper's "front axle"


@dataclass(frozen=True)
class PaperLQR(LQR):
    """The paper's LQR: mdopt's LQR weights, the limits of the paper's recursion, its own kernel."""

    iterations: int = ITERATIONS
    tolerance: float = TOLERANCE

    step = staticmethod(lqr_rollout_step)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive(self, "tolerance", allow_zero=True)
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 1:
            raise ConfigError(f"PaperLQR.iterations must be an integer >= 1, got {self.iterations!r}")

    def params_array(self) -> np.ndarray:
        return np.append(super().params_array(), [float(self.iterations), self.tolerance])

    def lead(self, vehicle: VehicleParams) -> float:
        return vehicle.wheelbase  # the paper's "front axle"

    def kernel_inputs(self, vehicle: VehicleParams, profile: SimProfile) -> KernelInputs:
        return ControllerConfig.kernel_inputs(self, vehicle, profile)  # no gain table: the kernel solves each step
