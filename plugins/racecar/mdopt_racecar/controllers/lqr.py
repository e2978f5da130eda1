"""LQR steering on the lateral error state, with a gain table over speed.

Error state ``[e, e_dot, theta_e, theta_e_dot]``: e is the car's offset left of the path
(centre of gravity, against the nearest point's tangent), theta_e = psi - psi_path. The
discrete model at speed v is

    A = [[1, dt, 0, 0], [0, 0, v, 0], [0, 0, 1, dt], [0, 0, 0, 0]],  B = [0, 0, 0, v / wb]^T

and steering = -K x + wb * kappa_path. Solving the Riccati equation every step would
dominate the rollout, so :func:`gain_table` solves it once per evaluation on a speed grid
(structure-preserving doubling, a few iterations per speed) and the step interpolates.
The derivatives are the exact rates, e_dot = v sin(theta_e + beta) and theta_e_dot =
psi_dot - v kappa_path, rather than finite differences, which jump whenever the nearest
path point changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from mdopt import ConfigError

from ..per_step import per_step, per_step_jitable
from ._config import ControllerConfig, KernelInputs, check_positive
from ._path import P_COS, P_KAPPA, P_PSI, P_SIN, P_V, P_X, P_Y, nearest_local, wrap_angle

if TYPE_CHECKING:
    from ..actuation import SimProfile
    from ..vehicle import VehicleParams

GAIN_DV = 0.1  # m/s between gain-table rows
# Below this speed its gain is used. At v = 0, B vanishes and the DARE has no stabilising
# solution (the Riccati solution grows as 1/v^2), but the gain itself has a finite limit
# as v -> 0, so holding it there changes little.
MIN_GAIN_SPEED = 0.1


@njit(cache=True)
def _matmul(a, b, out):
    for i in range(4):
        for j in range(4):
            acc = 0.0
            for k in range(4):
                acc += a[i, k] * b[k, j]
            out[i, j] = acc


@njit(cache=True)
def _inverse(a, out, work):
    """Gauss-Jordan inverse of a 4x4 matrix with partial pivoting; False if singular."""
    for i in range(4):
        for j in range(4):
            work[i, j] = a[i, j]
            out[i, j] = 1.0 if i == j else 0.0
    for c in range(4):
        p = c
        for r in range(c + 1, 4):
            if abs(work[r, c]) > abs(work[p, c]):
                p = r
        if work[p, c] == 0.0:
            return False
        if p != c:
            for j in range(4):
                work[c, j], work[p, j] = work[p, j], work[c, j]
                out[c, j], out[p, j] = out[p, j], out[c, j]
        inv_piv = 1.0 / work[c, c]
        for j in range(4):
            work[c, j] *= inv_piv
            out[c, j] *= inv_piv
        for r in range(4):
            if r != c:
                f = work[r, c]
                if f != 0.0:
                    for j in range(4):
                        work[r, j] -= f * work[c, j]
                        out[r, j] -= f * out[c, j]
    return True


@njit(cache=True)
def lqr_gain(v, q, r, wheelbase, dt):
    """Discrete LQR gain (4,) at speed v from the DARE, by structure-preserving doubling.

    Iterates A <- A W^-1 A, G <- G + A W^-1 G A^T, H <- H + A^T H W^-1 A with W = I + G H,
    from A, G = B R^-1 B^T, H = Q; H converges quadratically to the Riccati solution.
    """
    b = v / wheelbase
    ak = np.zeros((4, 4))
    ak[0, 0] = 1.0
    ak[0, 1] = dt
    ak[1, 2] = v
    ak[2, 2] = 1.0
    ak[2, 3] = dt
    a0 = ak.copy()
    gk = np.zeros((4, 4))
    gk[3, 3] = b * b / r
    hk = np.zeros((4, 4))
    for i in range(4):
        hk[i, i] = q[i]
    w = np.empty((4, 4))
    winv = np.empty((4, 4))
    work = np.empty((4, 4))
    t1 = np.empty((4, 4))
    t2 = np.empty((4, 4))
    akt = np.empty((4, 4))
    for _ in range(100):
        _matmul(gk, hk, w)
        for i in range(4):
            w[i, i] += 1.0
        if not _inverse(w, winv, work):
            return np.full(4, np.nan)
        akt[:, :] = ak.T
        _matmul(ak, winv, t1)  # A W^-1
        _matmul(t1, gk, t2)
        _matmul(t2, akt, w)  # A W^-1 G A^T (w is free again)
        gk += w
        _matmul(hk, winv, t2)
        _matmul(t2, ak, work)  # H W^-1 A
        _matmul(akt, work, t2)  # A^T H W^-1 A
        _matmul(t1, ak, work)  # A W^-1 A
        ak[:, :] = work
        change = 0.0
        size = 0.0
        for i in range(4):
            for j in range(4):
                change = max(change, abs(t2[i, j]))
                hk[i, j] += t2[i, j]
                size = max(size, abs(hk[i, j]))
        if change <= 1e-14 * size:
            break
    # K = (R + B^T X B)^-1 B^T X A with B = b e_4.
    gain = np.empty(4)
    denom = r + b * b * hk[3, 3]
    for j in range(4):
        acc = 0.0
        for m in range(4):
            acc += hk[3, m] * a0[m, j]
        gain[j] = b * acc / denom
    return gain


@njit(cache=True)
def gain_table(q, r, wheelbase, dt, v_max, dv):
    """Gains (n, 4) at speeds 0, dv, 2 dv, ... up to v_max (held below MIN_GAIN_SPEED)."""
    n = int(math.ceil(v_max / dv - 1e-9)) + 1
    table = np.empty((n, 4))
    for i in range(n):
        table[i, :] = lqr_gain(max(i * dv, MIN_GAIN_SPEED), q, r, wheelbase, dt)
    return table


@per_step
def interpolate_gain(gains, dv, v):
    """Gain row at |v|, linear between table rows and held beyond the last."""
    f = abs(v) / dv
    j = int(f)
    last = gains.shape[0] - 1
    if j >= last:
        return gains[last, 0], gains[last, 1], gains[last, 2], gains[last, 3]
    t = f - j
    u = 1.0 - t
    return (
        u * gains[j, 0] + t * gains[j + 1, 0],
        u * gains[j, 1] + t * gains[j + 1, 1],
        u * gains[j, 2] + t * gains[j + 1, 2],
        u * gains[j, 3] + t * gains[j + 1, 3],
    )


@per_step
def lqr_step(path, inv_spacing, i_prev, x, y, psi, v, yaw_rate, beta, wheelbase, gains, gain_dv):
    """(steer_cmd, speed_cmd, nearest index) for the car's centre of gravity."""
    i = nearest_local(path, inv_spacing, i_prev, x, y)
    e = -(x - path[P_X, i]) * path[P_SIN, i] + (y - path[P_Y, i]) * path[P_COS, i]
    theta_e = wrap_angle(psi - path[P_PSI, i])
    kappa = path[P_KAPPA, i]
    e_dot = v * math.sin(theta_e + beta)
    theta_dot = yaw_rate - v * kappa
    k0, k1, k2, k3 = interpolate_gain(gains, gain_dv, v)
    steer = -(k0 * e + k1 * e_dot + k2 * theta_e + k3 * theta_dot) + wheelbase * kappa
    return steer, path[P_V, i], i


@per_step_jitable
def rollout_step(params, gains, gain_dv, path, inv_spacing, max_chord, i_path, x, y, psi, v, yaw_rate, beta, lf,
                 wheelbase, dt, memory):
    """LQR as the rollout calls it (a StepKernel): it reads the gain table, not ``params``."""
    return lqr_step(path, inv_spacing, i_path, x, y, psi, v, yaw_rate, beta, wheelbase, gains, gain_dv)


@dataclass(frozen=True)
class LQR(ControllerConfig):
    """LQR with state weights Q = diag(q1..q4) on [e, e_dot, theta_e, theta_e_dot] and input weight r."""

    q1: float = 1.0
    q2: float = 0.0
    q3: float = 1.0
    q4: float = 0.0
    r: float = 1.0

    step = staticmethod(rollout_step)

    def __post_init__(self) -> None:
        # q1 > 0 makes (Q, A) detectable, so the DARE has a stabilising solution.
        for name in ("q1", "r"):
            check_positive(self, name)
        for name in ("q2", "q3", "q4"):
            check_positive(self, name, allow_zero=True)

    def params_array(self) -> np.ndarray:
        return np.array([self.q1, self.q2, self.q3, self.q4, self.r])

    def gains(self, wheelbase: float, dt: float, v_max: float, dv: float = GAIN_DV) -> np.ndarray:
        """The (n, 4) gain table over speeds 0..v_max in steps of dv."""
        q = np.array([self.q1, self.q2, self.q3, self.q4])
        table = gain_table(q, self.r, float(wheelbase), float(dt), float(v_max), float(dv))
        if not np.all(np.isfinite(table)):
            raise ConfigError(f"{self}: the Riccati iteration did not converge to finite gains")
        return table

    def kernel_inputs(self, vehicle: VehicleParams, profile: SimProfile) -> KernelInputs:
        table = self.gains(vehicle.wheelbase, profile.dt, vehicle.v_max)
        return KernelInputs(self.params_array(), table, GAIN_DV, self.lead(vehicle))
