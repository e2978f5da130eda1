"""Planar quadrotor rigid-body dynamics: pure jitted kernels over a state vector.

The vehicle flies in the vertical x-z plane. It has two rotors on arms of length ``arm``
either side of its centre of mass; each pushes along the body's up axis. Pitch ``theta``
is measured from the vertical and is positive when the thrust leans towards +x, which is
what happens when the left rotor pushes harder than the right one.

State (``state[i]``):

    ====  =========  =====================================================  ======
    i     name       meaning                                                unit
    ====  =========  =====================================================  ======
    0     x          horizontal position                                    m
    1     z          altitude above the ground                              m
    2     theta      pitch from vertical, + leans the thrust towards +x     rad
    3     vx         horizontal velocity                                    m/s
    4     vz         vertical velocity                                      m/s
    5     omega      pitch rate                                             rad/s
    6     t_left     thrust of the left (-x side) rotor                     N
    7     t_right    thrust of the right (+x side) rotor                    N
    ====  =========  =====================================================  ======

Input: the commanded rotor thrusts ``(cmd_left, cmd_right)``, each in
``[0, body.max_thrust]``. The rotors follow their command with a first-order lag of time
constant ``body.motor_tau``; that lag is what makes overly aggressive attitude gains unstable
(a PD loop on a double integrator behind a lag needs ``kd / kp > motor_tau``).

Equations of motion (``T = t_left + t_right``, linear drag ``c``)::

    m * ddx     =  T sin(theta) - c vx
    m * ddz     =  T cos(theta) - c vz - m g
    I * ddtheta =  arm (t_left - t_right)
    dt_i/dt     =  (cmd_i - t_i) / motor_tau

Integration is semi-implicit (symplectic) Euler with a fixed step: velocities are advanced
with the accelerations at the start of the step, then positions with the new velocities.
It costs one derivative evaluation per step, as explicit Euler does, but does not pump
energy into the lightly damped attitude oscillation the way explicit Euler would. The rotor
lag is integrated exactly (``1 - exp(-dt / tau)``), so it stays stable for any ``dt``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

X, Z, THETA, VX, VZ, OMEGA, T_LEFT, T_RIGHT = range(8)
STATE_SIZE = 8


class Body(NamedTuple):
    """The rigid body as the kernels see it (derived from :class:`~mdopt_uav_stub.vehicle.Airframe`).

    A NamedTuple rather than a dataclass because numba can pass it into jitted code and
    read its fields by name.
    """

    mass: float  # kg
    inertia: float  # kg m^2, about the pitch axis
    arm: float  # m, centre of mass to each rotor
    max_thrust: float  # N, per rotor
    drag: float  # N s/m, linear drag on the velocity
    motor_tau: float  # s, rotor thrust lag
    gravity: float  # m/s^2
    power_factor: float  # W / N^1.5: ideal induced power of one rotor is power_factor * T^1.5


def hover_state(x: float, z: float, body: Body) -> np.ndarray:
    """At rest at ``(x, z)`` with both rotors already at hover thrust."""
    state = np.zeros(STATE_SIZE)
    state[X] = x
    state[Z] = z
    state[T_LEFT] = state[T_RIGHT] = 0.5 * body.mass * body.gravity
    return state


@njit(cache=True)
def accelerations(state: np.ndarray, body: Body, wind: float = 0.0) -> tuple[float, float, float]:
    """``(ddx, ddz, ddtheta)`` of the rigid body at ``state``, in a horizontal ``wind`` [m/s]
    (drag acts on the velocity relative to the air)."""
    thrust = state[T_LEFT] + state[T_RIGHT]
    theta = state[THETA]
    ddx = (thrust * math.sin(theta) - body.drag * (state[VX] - wind)) / body.mass
    ddz = (thrust * math.cos(theta) - body.drag * state[VZ]) / body.mass - body.gravity
    ddtheta = body.arm * (state[T_LEFT] - state[T_RIGHT]) / body.inertia
    return ddx, ddz, ddtheta


@njit(cache=True)
def step(state: np.ndarray, cmd_left: float, cmd_right: float, body: Body, dt: float, wind: float = 0.0) -> None:
    """Advance ``state`` in place by ``dt`` (semi-implicit Euler; exact rotor lag)."""
    ddx, ddz, ddtheta = accelerations(state, body, wind)
    state[VX] += ddx * dt
    state[VZ] += ddz * dt
    state[OMEGA] += ddtheta * dt
    state[X] += state[VX] * dt
    state[Z] += state[VZ] * dt
    state[THETA] += state[OMEGA] * dt
    blend = 1.0 - math.exp(-dt / body.motor_tau)
    state[T_LEFT] += (cmd_left - state[T_LEFT]) * blend
    state[T_RIGHT] += (cmd_right - state[T_RIGHT]) * blend


@njit(cache=True)
def rotor_power(state: np.ndarray, body: Body) -> float:
    """Ideal induced power of both rotors [W] (momentum theory, divided by the figure of merit)."""
    return body.power_factor * (max(state[T_LEFT], 0.0) ** 1.5 + max(state[T_RIGHT], 0.0) ** 1.5)
