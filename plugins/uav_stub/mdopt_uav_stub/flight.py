"""One flight of the course: the jitted episode loop and the typed result around it.

Episode end, checked after every step (in this order):

* **crash**: the vehicle touches the ground (``z < 0``), pitches beyond ``tilt_limit``, leaves
  the course box, or its state stops being finite;
* **finished**: it came within ``acceptance_radius`` of every waypoint, in order;
* **timeout**: ``time_limit`` seconds passed first.

The controller runs at the integration rate (no sampling delay is modelled).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .controller import Autopilot, rotor_commands
from .course import Course
from .dynamics import THETA, VX, VZ, X, Z, Body, hover_state, rotor_power, step

# Status codes the jitted loop returns; Ending is their typed face.
FINISHED, CRASHED, TIMED_OUT = 1, 2, 3


class Ending(str, enum.Enum):
    """How a flight ended; the infeasible ones' values are the outcome's reason."""

    FINISHED = "finished"
    CRASHED = "crash"
    TIMED_OUT = "timeout"


@dataclass(frozen=True)
class Limits:
    """Integration step and what ends a flight early."""

    dt: float = 0.005  # s
    time_limit: float = 30.0  # s
    tilt_limit: float = math.radians(80.0)  # rad, |theta| beyond this is a loss of control


@dataclass(frozen=True)
class Flight:
    """How a flight ended and what it measured."""

    ending: Ending
    time: float  # s, until the flight ended
    waypoints_reached: int
    progress: float  # waypoints reached plus the fraction of the next leg covered, 0..n
    max_tilt: float  # rad
    max_speed: float  # m/s
    energy: float  # J, ideal rotor power integrated over the flight
    path_length: float  # m, distance flown


@dataclass(frozen=True)
class Disturbance:
    """What the world does to a flight: an unplanned payload, and a horizontal gust over a time window."""

    payload: float = 0.0  # kg on the airframe, unknown to the autopilot
    gust: float = 0.0  # m/s, horizontal wind while the gust blows
    gust_start: float = 0.0  # s
    gust_duration: float = 0.0  # s


def fly(body: Body, pilot: Autopilot, course: Course, limits: Limits,
        disturbance: Disturbance = Disturbance()) -> Flight:
    """Fly ``course`` from a hover at its start point; the autopilot knows ``body``, the air and the
    payload of ``disturbance`` act on the vehicle only."""
    plant = body._replace(mass=body.mass + disturbance.payload)
    gust = np.array([disturbance.gust, disturbance.gust_start, disturbance.gust_start + disturbance.gust_duration])
    status, time, reached, progress, max_tilt, max_speed, energy, path = _fly(
        hover_state(course.start[0], course.start[1], body),
        course.waypoint_array(),
        np.array(course.start, dtype=float),
        course.x_min,
        course.x_max,
        course.z_max,
        body,
        plant,
        gust,
        pilot,
        limits.dt,
        limits.time_limit,
        limits.tilt_limit,
    )
    ending = {FINISHED: Ending.FINISHED, CRASHED: Ending.CRASHED, TIMED_OUT: Ending.TIMED_OUT}[status]
    return Flight(ending, time, reached, progress, max_tilt, max_speed, energy, path)


@njit(cache=True)
def _fly(
    state: np.ndarray,
    waypoints: np.ndarray,
    start: np.ndarray,
    x_min: float,
    x_max: float,
    z_max: float,
    body: Body,
    plant: Body,
    gust: np.ndarray,
    pilot: Autopilot,
    dt: float,
    time_limit: float,
    tilt_limit: float,
) -> tuple[int, float, int, float, float, float, float, float]:
    count = waypoints.shape[0]
    steps = int(math.ceil(time_limit / dt - 1e-9))
    target = 0
    status = TIMED_OUT
    time = steps * dt
    max_tilt = 0.0
    max_speed = 0.0
    energy = 0.0
    path = 0.0
    for i in range(steps):
        left, right = rotor_commands(state, waypoints[target, 0], waypoints[target, 1], pilot, body)
        x_before = state[X]
        z_before = state[Z]
        t = i * dt
        step(state, left, right, plant, dt, gust[0] if gust[1] <= t < gust[2] else 0.0)
        energy += rotor_power(state, body) * dt
        path += math.hypot(state[X] - x_before, state[Z] - z_before)
        max_tilt = max(max_tilt, abs(state[THETA]))
        max_speed = max(max_speed, math.hypot(state[VX], state[VZ]))
        if not (
            state[Z] >= 0.0
            and abs(state[THETA]) <= tilt_limit
            and x_min <= state[X] <= x_max
            and state[Z] <= z_max
        ):  # also catches NaN, for which every comparison is false
            status = CRASHED
            time = (i + 1) * dt
            break
        if math.hypot(waypoints[target, 0] - state[X], waypoints[target, 1] - state[Z]) <= pilot.acceptance_radius:
            target += 1
            if target == count:
                status = FINISHED
                time = (i + 1) * dt
                break

    progress = float(target)
    if target < count:
        # Credit the part of the current leg already covered, so that a shaped penalty can
        # tell a flight that nearly got there from one that went nowhere.
        if target == 0:
            leg_start_x, leg_start_z = start[0], start[1]
        else:
            leg_start_x, leg_start_z = waypoints[target - 1, 0], waypoints[target - 1, 1]
        leg = math.hypot(waypoints[target, 0] - leg_start_x, waypoints[target, 1] - leg_start_z)
        left_to_go = math.hypot(waypoints[target, 0] - state[X], waypoints[target, 1] - state[Z])
        if leg > 0.0 and left_to_go == left_to_go:
            progress += min(max(1.0 - left_to_go / leg, 0.0), 1.0)
    return status, time, target, progress, max_tilt, max_speed, energy, path
