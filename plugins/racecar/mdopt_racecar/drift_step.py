"""One integration step of the drift model: RK4 for the body, linearly implicit wheels.

The wheel spin is stiff: at small slip a wheel relaxes to rolling at the rate
``R_w^2 F_z p_kx1 / (I_y_w u)``, about 2,600 / u per second on the F1TENTH car,
which no explicit method survives at dt = 0.01 s. So each step

1. integrates the seven body states by RK4 with each tyre's longitudinal slip held at its
   value at the step's start (the wheel follows the body within the step, as its fast
   dynamics make it do), so the forces do not swing with the body's change of speed. The
   load-free slip terms (:func:`.tyre.slip_terms`: the longitudinal magic-formula angle
   and the combined-slip weights) are held with it; the loads and the lateral pure-slip
   force follow every RK4 stage;
2. then moves each wheel speed by implicit Euler at the new body state, linearised at
   that held slip: ``omega = omega* + (omega_0 - omega* + h f*) / (1 - h J)``, where
   ``omega*`` is the wheel speed of the held slip at the new speed, ``f*`` the wheel's
   angular acceleration there and ``J <= 0`` its derivative (from the slope of the tyre's
   pure-slip force, times the combined-slip weight; 0 past the force's peak, where spinning
   up is unstable in the physics too). It is stable for any step;
3. keeps the wheel speeds >= 0, as the model forbids spinning backwards.

The body's own stiffness grows as 1/v too (the slips divide by the speed), so at low
speed a step is split into sub-steps that keep RK4 inside its stability region.
"""

from __future__ import annotations

import math

from .drift import (
    V_FLOOR, WHEEL_RELAX, axle_kinematics, axle_torques, dynamic_weight, input_limits, rates, spin_rate,
    wheel_ground_speeds,
)
from .drift_params import FRONT, I_Y_W, R_W, REAR
from .dynamics import G, wrap_yaw
from .per_step import per_step
from .tyre import P_DX1, P_KX1, P_KY1, P_VX1, held_forces, slip_terms
from .vehicle import I_Z, LF, LR, M

RK4_REACH = 2.5  # RK4 is stable for real eigenvalues down to -2.79 / h; a margin below it
MAX_SUBSTEPS = 64


@per_step
def substeps(p, q, v, dt):
    """Sub-steps that keep the body's fastest tyre mode, rate ~ g k / v, inside RK4's reach."""
    w_std = dynamic_weight(v)
    k_lon = max(q[FRONT + P_KX1], q[REAR + P_KX1])
    k_lat = max(-q[FRONT + P_KY1], -q[REAR + P_KY1])
    arm = max(p[LF], p[LR])
    rate = w_std * G * max(k_lon, k_lat * (1.0 + p[M] * arm * arm / p[I_Z])) / max(abs(v), V_FLOOR)
    return min(MAX_SUBSTEPS, max(1, int(math.ceil(rate * dt / RK4_REACH))))


@per_step
def _implicit_wheel(q, o, omega0, kappa, u_w, alpha, fz, torque, w_std, h, angle_x, dangle_x, weight_x,
                    weight_y, induced_y):
    """The wheel speed after a step of h: implicit Euler linearised at the held slip ``kappa``."""
    r_w = q[R_W]
    u_c = max(u_w, V_FLOOR)
    held = (1.0 - kappa) * u_c / r_w
    fx, _ = held_forces(alpha, fz, angle_x, weight_x, weight_y, induced_y, q, o)
    rate = w_std * spin_rate(q, held, fx, torque) + (1.0 - w_std) * (u_w / r_w - max(0.0, held)) / WHEEL_RELAX
    # d(omega_dot)/d(omega) = R_w^2 dF_x/dkappa / (I u_c), the weight's own slope left out
    slope = weight_x * q[o + P_DX1] * fz * math.cos(angle_x + fz * q[o + P_VX1]) * dangle_x
    jac = 0.0 if held < 0.0 else min(0.0, r_w * r_w * slope / (q[I_Y_W] * u_c))
    jac = w_std * jac - (1.0 - w_std) / WHEEL_RELAX
    return max(0.0, held + (omega0 - held + h * rate) / (1.0 - h * jac))


@per_step
def _held_stage(p, q, delta, v, psi, yaw_rate, beta, kappa_f, kappa_r, hf, hr, steer_vel, accel):
    """The derivatives with the slips and the slip terms ``hf``, ``hr`` held, the wheels
    turning at the held slips."""
    sv, a = input_limits(p, delta, v, steer_vel, accel)
    sin_b, cos_b, sin_d, cos_d = math.sin(beta), math.cos(beta), math.sin(delta), math.cos(delta)
    alpha_f, alpha_r, fz_f, fz_r = axle_kinematics(p, delta, v, yaw_rate, sin_b, cos_b, a)
    u_wf, u_wr = wheel_ground_speeds(p, v, yaw_rate, sin_b, cos_b, sin_d, cos_d)
    omega_f = (1.0 - kappa_f) * max(u_wf, V_FLOOR) / q[R_W]
    omega_r = (1.0 - kappa_r) * max(u_wr, V_FLOOR) / q[R_W]
    fx_f, fy_f = held_forces(alpha_f, fz_f, hf[0], hf[2], hf[3], hf[4], q, FRONT)
    fx_r, fy_r = held_forces(alpha_r, fz_r, hr[0], hr[2], hr[3], hr[4], q, REAR)
    return rates(p, q, delta, v, psi, yaw_rate, beta, sin_b, cos_b, sin_d, cos_d, omega_f, omega_r, sv, a, u_wf, u_wr,
                 fx_f, fy_f, fx_r, fy_r)


@per_step
def _substep(x, y, delta, v, psi, yaw_rate, beta, omega_f, omega_r, steer_vel, accel, p, q, h):
    r_w = q[R_W]
    _, a = input_limits(p, delta, v, steer_vel, accel)
    sin_b, cos_b, sin_d, cos_d = math.sin(beta), math.cos(beta), math.sin(delta), math.cos(delta)
    alpha_f, alpha_r, _, _ = axle_kinematics(p, delta, v, yaw_rate, sin_b, cos_b, a)
    u_wf, u_wr = wheel_ground_speeds(p, v, yaw_rate, sin_b, cos_b, sin_d, cos_d)
    kappa_f = 1.0 - r_w * omega_f / max(u_wf, V_FLOOR)
    kappa_r = 1.0 - r_w * omega_r / max(u_wr, V_FLOOR)
    hf = slip_terms(kappa_f, alpha_f, q, FRONT)
    hr = slip_terms(kappa_r, alpha_r, q, REAR)
    hh = 0.5 * h
    d1 = _held_stage(p, q, delta, v, psi, yaw_rate, beta, kappa_f, kappa_r, hf, hr, steer_vel, accel)
    d2 = _held_stage(p, q, delta + hh * d1[2], v + hh * d1[3], psi + hh * d1[4], yaw_rate + hh * d1[5],
                     beta + hh * d1[6], kappa_f, kappa_r, hf, hr, steer_vel, accel)
    d3 = _held_stage(p, q, delta + hh * d2[2], v + hh * d2[3], psi + hh * d2[4], yaw_rate + hh * d2[5],
                     beta + hh * d2[6], kappa_f, kappa_r, hf, hr, steer_vel, accel)
    d4 = _held_stage(p, q, delta + h * d3[2], v + h * d3[3], psi + h * d3[4], yaw_rate + h * d3[5],
                     beta + h * d3[6], kappa_f, kappa_r, hf, hr, steer_vel, accel)
    w = h / 6.0
    x += w * (d1[0] + 2.0 * d2[0] + 2.0 * d3[0] + d4[0])
    y += w * (d1[1] + 2.0 * d2[1] + 2.0 * d3[1] + d4[1])
    delta += w * (d1[2] + 2.0 * d2[2] + 2.0 * d3[2] + d4[2])
    v += w * (d1[3] + 2.0 * d2[3] + 2.0 * d3[3] + d4[3])
    psi = wrap_yaw(psi + w * (d1[4] + 2.0 * d2[4] + 2.0 * d3[4] + d4[4]))
    yaw_rate += w * (d1[5] + 2.0 * d2[5] + 2.0 * d3[5] + d4[5])
    beta += w * (d1[6] + 2.0 * d2[6] + 2.0 * d3[6] + d4[6])

    _, a = input_limits(p, delta, v, steer_vel, accel)
    sin_b, cos_b, sin_d, cos_d = math.sin(beta), math.cos(beta), math.sin(delta), math.cos(delta)
    alpha_f, alpha_r, fz_f, fz_r = axle_kinematics(p, delta, v, yaw_rate, sin_b, cos_b, a)
    u_wf, u_wr = wheel_ground_speeds(p, v, yaw_rate, sin_b, cos_b, sin_d, cos_d)
    torque_f, torque_r = axle_torques(p, q, a)
    w_std = dynamic_weight(v)
    omega_f = _implicit_wheel(q, FRONT, omega_f, kappa_f, u_wf, alpha_f, fz_f, torque_f, w_std, h,
                              hf[0], hf[1], hf[2], hf[3], hf[4])
    omega_r = _implicit_wheel(q, REAR, omega_r, kappa_r, u_wr, alpha_r, fz_r, torque_r, w_std, h,
                              hr[0], hr[1], hr[2], hr[3], hr[4])
    return x, y, delta, v, psi, yaw_rate, beta, omega_f, omega_r


@per_step
def std_step_scalars(x, y, delta, v, psi, yaw_rate, beta, omega_f, omega_r, steer_vel, accel, p, q, dt):
    """One step of dt with the inputs held, in :func:`substeps` sub-steps; the new 9-tuple."""
    n = substeps(p, q, v, dt)
    h = dt / n
    s = (x, y, delta, v, psi, yaw_rate, beta, omega_f, omega_r)
    for _ in range(n):
        s = _substep(s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], steer_vel, accel, p, q, h)
    return s
