"""Single-track drift model (CommonRoad STD): the single-track car with spinning wheels and
Pacejka tyres, whose forces saturate at the friction limit.

States 0-6 and the two inputs are the ST model's (the table in :mod:`.dynamics`); the
drift model adds the wheel speeds:

=====  ===================  ======  ==========================================
index  state                unit    meaning
=====  ===================  ======  ==========================================
7      omega_f              rad/s   front wheel's angular speed (>= 0)
8      omega_r              rad/s   rear wheel's angular speed (>= 0)
=====  ===================  ======  ==========================================

The equations are those of CommonRoad's vehicle-models documentation (section "Single-Track
Drift Model"), checked against ``vehiclemodels.vehicle_dynamics_std`` 3.0.2: the
acceleration input becomes a drive or brake torque on the wheels, the tyres' slips give
their forces, and the forces move the body. Below a few tenths of a m/s the model blends
into the kinematic single-track model (weight ``0.5 (tanh((v - 0.2) / 0.05) + 1)``),
because the slips divide by the speed. The kernels are pure: the car's parameters come in
as :meth:`VehicleParams.as_array`, the wheels' and tyres' as :meth:`DriftParams.as_array`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .drift_params import FRONT, I_Y_W, R_W, REAR, T_SB, T_SE
from .dynamics import G, accel_constraint, steering_constraint
from .per_step import per_step
from .tyre import held_forces, slip_terms
from .vehicle import A_MAX, H, I_Z, LF, LR, M, S_MAX, S_MIN, SV_MAX, SV_MIN, V_MAX, V_MIN, V_SWITCH

# CommonRoad's blend into the kinematic model: centre and width of the tanh, and the floor
# under the speeds the slips divide by.
V_BLEND = 0.2
V_BLEND_WIDTH = 0.05
V_FLOOR = 0.5 * V_BLEND
WHEEL_RELAX = 0.02  # s; at blend speeds the wheels relax to rolling with this time constant


@per_step
def wheel_ground_speeds(p, v, yaw_rate, sin_b, cos_b, sin_d, cos_d):
    """(u_wf, u_wr): each wheel's ground speed along its own plane, >= 0 (b: beta, d: delta)."""
    v_lon = v * cos_b
    return max(0.0, v_lon * cos_d + (v * sin_b + p[LF] * yaw_rate) * sin_d), max(0.0, v_lon)


@per_step
def axle_kinematics(p, delta, v, yaw_rate, sin_b, cos_b, a):
    """(alpha_f, alpha_r, F_zf, F_zr): the tyres' slip angles, and their normal loads with the
    load transfer of the acceleration ``a``."""
    lf, lr = p[LF], p[LR]
    lwb = lf + lr
    if v > V_FLOOR:
        v_lon, v_lat = v * cos_b, v * sin_b
        alpha_f = math.atan((v_lat + yaw_rate * lf) / v_lon) - delta
        alpha_r = math.atan((v_lat - yaw_rate * lr) / v_lon)
    else:
        alpha_f = 0.0
        alpha_r = 0.0
    return alpha_f, alpha_r, p[M] * (G * lr - a * p[H]) / lwb, p[M] * (G * lf + a * p[H]) / lwb


@per_step
def dynamic_weight(v):
    """The dynamic model's weight in the blend with the kinematic one, 1.0 above ~1.2 m/s."""
    if v > V_BLEND + 20.0 * V_BLEND_WIDTH:  # tanh is 1.0 exactly from 19.1 on: skip it
        return 1.0
    return 0.5 * (math.tanh((v - V_BLEND) / V_BLEND_WIDTH) + 1.0)


@per_step
def axle_torques(p, q, a):
    """(front, rear) wheel torques of the acceleration ``a``: drive when > 0, brake otherwise."""
    torque = p[M] * q[R_W] * a
    share_f = q[T_SE] if a > 0.0 else q[T_SB]
    return share_f * torque, (1.0 - share_f) * torque


@per_step
def spin_rate(q, omega, fx, torque):
    """A wheel's angular acceleration under its drive or brake torque and its tyre's force;
    0 once it stands still backwards (the model forbids spinning backwards)."""
    return (torque - q[R_W] * fx) / q[I_Y_W] if omega >= 0.0 else 0.0


@per_step
def std_derivatives(p, q, delta, v, psi, yaw_rate, beta, omega_f, omega_r, steer_vel, accel):
    """Time derivatives of the 9 states as a tuple; x and y do not enter."""
    sv, a = input_limits(p, delta, v, steer_vel, accel)
    sin_b, cos_b, sin_d, cos_d = math.sin(beta), math.cos(beta), math.sin(delta), math.cos(delta)
    alpha_f, alpha_r, fz_f, fz_r = axle_kinematics(p, delta, v, yaw_rate, sin_b, cos_b, a)
    u_wf, u_wr = wheel_ground_speeds(p, v, yaw_rate, sin_b, cos_b, sin_d, cos_d)
    kappa_f = 1.0 - q[R_W] * omega_f / max(u_wf, V_FLOOR)
    kappa_r = 1.0 - q[R_W] * omega_r / max(u_wr, V_FLOOR)
    angle_f, _, wx_f, wy_f, iy_f = slip_terms(kappa_f, alpha_f, q, FRONT)
    angle_r, _, wx_r, wy_r, iy_r = slip_terms(kappa_r, alpha_r, q, REAR)
    fx_f, fy_f = held_forces(alpha_f, fz_f, angle_f, wx_f, wy_f, iy_f, q, FRONT)
    fx_r, fy_r = held_forces(alpha_r, fz_r, angle_r, wx_r, wy_r, iy_r, q, REAR)
    return rates(p, q, delta, v, psi, yaw_rate, beta, sin_b, cos_b, sin_d, cos_d, omega_f, omega_r, sv, a, u_wf, u_wr,
                 fx_f, fy_f, fx_r, fy_r)


@per_step
def input_limits(p, delta, v, steer_vel, accel):
    """The inputs after the steering and acceleration limits, as the ST model applies them."""
    sv = steering_constraint(delta, steer_vel, p[S_MIN], p[S_MAX], p[SV_MIN], p[SV_MAX])
    return sv, accel_constraint(v, accel, p[V_SWITCH], p[A_MAX], p[V_MIN], p[V_MAX])


@per_step
def rates(p, q, delta, v, psi, yaw_rate, beta, sin_b, cos_b, sin_d, cos_d, omega_f, omega_r, sv, a, u_wf, u_wr,
          fx_f, fy_f, fx_r, fy_r):
    """The 9 derivatives from the limited inputs, the wheels' ground speeds and the tyre forces."""
    lf, lr, m, r_w = p[LF], p[LR], p[M], q[R_W]
    lwb = lf + lr
    torque_f, torque_r = axle_torques(p, q, a)
    sin_db, cos_db = sin_d * cos_b - cos_d * sin_b, cos_d * cos_b + sin_d * sin_b  # of delta - beta
    d_v = (-fy_f * sin_db + fy_r * sin_b + fx_r * cos_b + fx_f * cos_db) / m
    dd_psi = (fy_f * cos_d * lf - fy_r * lr + fx_f * sin_d * lf) / p[I_Z]
    if v > V_FLOOR:
        d_beta = -yaw_rate + (fy_f * cos_db + fy_r * cos_b - fx_r * sin_b + fx_f * sin_db) / (m * v)
    else:
        d_beta = 0.0
    d_omega_f = spin_rate(q, omega_f, fx_f, torque_f)
    d_omega_r = spin_rate(q, omega_r, fx_r, torque_r)

    w_std = dynamic_weight(v)
    if w_std == 1.0:  # the kinematic weight is exactly 0: skip it
        return (v * math.cos(psi + beta), v * math.sin(psi + beta), sv, d_v, yaw_rate, dd_psi, d_beta,
                d_omega_f, d_omega_r)
    w_ks = 1.0 - w_std
    tan_d = math.tan(delta)
    beta_ks = math.atan(tan_d * lr / lwb)
    yaw_rate_ks = v * math.cos(beta_ks) * tan_d / lwb
    # CommonRoad's derivative of the kinematic slip angle, with the square where its code has it
    d_beta_ks = lr * sv / (lwb * cos_d * cos_d * (1.0 + (tan_d * tan_d * lr / lwb) ** 2))
    dd_psi_ks = (a * cos_b * tan_d - v * sin_b * d_beta_ks * tan_d + v * cos_b * sv / (cos_d * cos_d)) / lwb
    d_omega_f_ks = (u_wf / r_w - max(0.0, omega_f)) / WHEEL_RELAX
    d_omega_r_ks = (u_wr / r_w - max(0.0, omega_r)) / WHEEL_RELAX
    return (
        v * math.cos(psi + beta),
        v * math.sin(psi + beta),
        sv,
        w_std * d_v + w_ks * a,
        w_std * yaw_rate + w_ks * yaw_rate_ks,
        w_std * dd_psi + w_ks * dd_psi_ks,
        w_std * d_beta + w_ks * d_beta_ks,
        w_std * d_omega_f + w_ks * d_omega_f_ks,
        w_std * d_omega_r + w_ks * d_omega_r_ks,
    )


@njit(cache=True)
def vehicle_dynamics_std(state, inputs, p, q):
    """Derivative of a 9-state vector for raw inputs [steer_vel, accel], as a new array."""
    d = std_derivatives(p, q, state[2], state[3], state[4], state[5], state[6], state[7], state[8],
                        inputs[0], inputs[1])
    out = np.empty(9)
    for i in range(9):
        out[i] = d[i]
    return out
