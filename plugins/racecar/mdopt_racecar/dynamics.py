"""Single-track vehicle dynamics (CommonRoad ST model, as the F1TENTH gym runs it).

State and inputs, as in the gym:

=====  ===================  ======  =====  =====================================
index  state                unit    input  meaning
=====  ===================  ======  =====  =====================================
0      x                    m       0      steering velocity delta_dot [rad/s]
1      y                    m       1      longitudinal acceleration a [m/s^2]
2      steering angle delta rad
3      speed v              m/s
4      yaw psi              rad
5      yaw rate psi_dot     rad/s
6      slip angle beta      rad
=====  ===================  ======  =====  =====================================

Below ``|v| < v_kin`` the model switches to the kinematic single-track model, because
the dynamic one divides by v. The input constraints are applied inside every derivative
evaluation, as in the gym. The kernels are pure: parameters come in as the float64
vector of :meth:`VehicleParams.as_array`; the state as scalars in the hot loop.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .per_step import per_step
from .vehicle import A_MAX, C_SF, C_SR, H, I_Z, LF, LR, M, MU, S_MAX, S_MIN, SV_MAX, SV_MIN, V_MAX, V_MIN, V_SWITCH

G = 9.81
TWO_PI = 2.0 * math.pi

# Integrator codes passed into the jitted kernels.
EULER = 0
RK4 = 1
INTEGRATORS = {"euler": EULER, "rk4": RK4}


@per_step
def steering_constraint(delta, steer_vel, s_min, s_max, sv_min, sv_max):
    """Steering velocity after the angle and rate limits: 0 when pushing past an angle limit."""
    if (delta <= s_min and steer_vel <= 0.0) or (delta >= s_max and steer_vel >= 0.0):
        return 0.0
    if steer_vel <= sv_min:
        return sv_min
    if steer_vel >= sv_max:
        return sv_max
    return steer_vel


@per_step
def accel_constraint(v, accel, v_switch, a_max, v_min, v_max):
    """Acceleration after the speed and power limits; above v_switch the drive limit falls as 1/v."""
    upper = a_max * v_switch / v if v > v_switch else a_max
    if (v <= v_min and accel <= 0.0) or (v >= v_max and accel >= 0.0):
        return 0.0
    if accel <= -a_max:
        return -a_max
    if accel >= upper:
        return upper
    return accel


@per_step
def st_derivatives(p, v_kin, delta, v, psi, yaw_rate, beta, steer_vel, accel):
    """Time derivatives of the 7 states as a tuple; x and y do not enter."""
    sv = steering_constraint(delta, steer_vel, p[S_MIN], p[S_MAX], p[SV_MIN], p[SV_MAX])
    a = accel_constraint(v, accel, p[V_SWITCH], p[A_MAX], p[V_MIN], p[V_MAX])
    lf = p[LF]
    lr = p[LR]
    lwb = lf + lr
    if abs(v) < v_kin:
        tan_d = math.tan(delta)
        cos_d = math.cos(delta)
        return (
            v * math.cos(psi),
            v * math.sin(psi),
            sv,
            a,
            v * tan_d / lwb,
            a * tan_d / lwb + v * sv / (lwb * cos_d * cos_d),
            0.0,
        )
    mu = p[MU]
    csf = p[C_SF]
    csr = p[C_SR]
    h = p[H]
    ff = G * lr - a * h  # load-transfer-scaled normal force terms, front and rear
    fr = G * lf + a * h
    k_yaw = mu * p[M] / (p[I_Z] * lwb)
    k_slip = mu / (v * lwb)
    dd_psi = (
        -k_yaw / v * (lf * lf * csf * ff + lr * lr * csr * fr) * yaw_rate
        + k_yaw * (lr * csr * fr - lf * csf * ff) * beta
        + k_yaw * lf * csf * ff * delta
    )
    d_beta = (
        (k_slip / v * (csr * fr * lr - csf * ff * lf) - 1.0) * yaw_rate
        - k_slip * (csr * fr + csf * ff) * beta
        + k_slip * csf * ff * delta
    )
    return (v * math.cos(psi + beta), v * math.sin(psi + beta), sv, a, yaw_rate, dd_psi, d_beta)


@per_step
def wrap_yaw(psi):
    """Yaw wrapped to [0, 2 pi)."""
    if psi < 0.0 or psi >= TWO_PI:
        psi = psi - TWO_PI * math.floor(psi / TWO_PI)
        if psi >= TWO_PI:  # rounding of a tiny negative angle lands on 2 pi
            psi = 0.0
    return psi


@per_step
def step_scalars(x, y, delta, v, psi, yaw_rate, beta, steer_vel, accel, p, v_kin, dt, integrator):
    """One integration step with the inputs held; returns the new state as a 7-tuple."""
    d1 = st_derivatives(p, v_kin, delta, v, psi, yaw_rate, beta, steer_vel, accel)
    if integrator == EULER:
        return (
            x + dt * d1[0],
            y + dt * d1[1],
            delta + dt * d1[2],
            v + dt * d1[3],
            wrap_yaw(psi + dt * d1[4]),
            yaw_rate + dt * d1[5],
            beta + dt * d1[6],
        )
    hdt = 0.5 * dt
    d2 = st_derivatives(
        p, v_kin, delta + hdt * d1[2], v + hdt * d1[3], psi + hdt * d1[4], yaw_rate + hdt * d1[5],
        beta + hdt * d1[6], steer_vel, accel,
    )
    d3 = st_derivatives(
        p, v_kin, delta + hdt * d2[2], v + hdt * d2[3], psi + hdt * d2[4], yaw_rate + hdt * d2[5],
        beta + hdt * d2[6], steer_vel, accel,
    )
    d4 = st_derivatives(
        p, v_kin, delta + dt * d3[2], v + dt * d3[3], psi + dt * d3[4], yaw_rate + dt * d3[5],
        beta + dt * d3[6], steer_vel, accel,
    )
    w = dt / 6.0
    return (
        x + w * (d1[0] + 2.0 * d2[0] + 2.0 * d3[0] + d4[0]),
        y + w * (d1[1] + 2.0 * d2[1] + 2.0 * d3[1] + d4[1]),
        delta + w * (d1[2] + 2.0 * d2[2] + 2.0 * d3[2] + d4[2]),
        v + w * (d1[3] + 2.0 * d2[3] + 2.0 * d3[3] + d4[3]),
        wrap_yaw(psi + w * (d1[4] + 2.0 * d2[4] + 2.0 * d3[4] + d4[4])),
        yaw_rate + w * (d1[5] + 2.0 * d2[5] + 2.0 * d3[5] + d4[5]),
        beta + w * (d1[6] + 2.0 * d2[6] + 2.0 * d3[6] + d4[6]),
    )


@njit(cache=True)
def vehicle_dynamics_st(state, inputs, p, v_kin):
    """Derivative of a state vector for raw inputs [steer_vel, accel], as a new array."""
    d = st_derivatives(p, v_kin, state[2], state[3], state[4], state[5], state[6], inputs[0], inputs[1])
    out = np.empty(7)
    for i in range(7):
        out[i] = d[i]
    return out


@njit(cache=True)
def step(state, inputs, p, v_kin, dt, integrator):
    """One integration step of a state vector, as a new array."""
    s = step_scalars(
        state[0], state[1], state[2], state[3], state[4], state[5], state[6], inputs[0], inputs[1],
        p, v_kin, dt, integrator,
    )
    out = np.empty(7)
    for i in range(7):
        out[i] = s[i]
    return out
