"""Closed-loop laps: controller, actuation and dynamics stepped together in one numba loop.

The car starts at rest on the race line's first point with its heading. Each step the
controller gives [steering angle, speed], the actuation turns them into raw inputs (the
steering command optionally delayed), the model integrates one dt, and the car is checked
against the track. It stops after ``laps`` laps, a collision, or the time limit.

Laps are counted from progress along the track centerline: the unwrapped arc-length
coordinate of the car's projection, relative to the start, which falls when driving
backwards; lap k ends when the net progress crosses k * clength, interpolated within the
step. A collision is any corner of the car's footprint outside [-w_left, w_right] of its
nearest centerline point (lateral offset positive right). The lateral acceleration
reported is v * psi_dot.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from numbers import Integral, Real

import numpy as np
from numba import njit
from numba.extending import is_jitted

from mdopt import ConfigError, PluginError

from .actuation import (
    PROF_DT, PROF_INTEGRATOR, PROF_K, PROF_K_REVERSE, PROF_MODEL, PROF_STEER_DELAY, PROF_V_KIN, SimProfile, actuate,
)
from .controllers import ControllerConfig, RacePath
from .controllers._config import StepKernel
from .controllers._path import P_PSI, P_X, P_Y, nearest_full, nearest_local
from .controllers.table import CONFIG_TYPES
from .drift_params import DriftParams
from .drift_step import std_step_scalars
from .dynamics import step_scalars, wrap_yaw
from .models import STD, model_code
from .per_step import per_step
from .track import T_NX, T_NY, T_S, T_TX, T_TY, T_WL, T_WR, T_X, T_Y, Track
from .vehicle import A_MAX, LENGTH, LF, LR, SV_MAX, V_MAX, V_MIN, WIDTH, VehicleParams

FINISHED, COLLISION, TIMEOUT, DIVERGED = 0, 1, 2, 3
STATUS_NAMES = ("finished", "collision", "timeout", "diverged")

# Columns of the recorded inputs: raw inputs as applied, then the controller's commands.
IN_STEER_VEL, IN_ACCEL, IN_STEER_CMD, IN_SPEED_CMD = range(4)


@per_step
def _offside(track, inv_spacing, idx, x, y, psi, half_length, half_width):
    """True if a footprint corner is off the track; idx holds each corner's nearest index."""
    c = math.cos(psi)
    s = math.sin(psi)
    for k in range(4):
        lon = half_length if k < 2 else -half_length
        lat = half_width if k % 2 == 0 else -half_width
        px = x + c * lon - s * lat
        py = y + s * lon + c * lat
        j = nearest_local(track, inv_spacing, idx[k], px, py)
        idx[k] = j
        e = (px - track[T_X, j]) * track[T_NX, j] + (py - track[T_Y, j]) * track[T_NY, j]
        if e > track[T_WR, j] or e < -track[T_WL, j]:
            return True
    return False


@per_step
def _arc_coordinate(track, j, x, y):
    return track[T_S, j] + (x - track[T_X, j]) * track[T_TX, j] + (y - track[T_Y, j]) * track[T_TY, j]


def _closed_loop(step: StepKernel) -> Callable[..., tuple]:
    """The rollout kernel's Python function around one controller's ``step``, not yet compiled."""

    def rollout_kernel(p, q, prof, path, track, ctrl, max_steps, laps, states, inputs, start, noise):
        """Run one closed-loop evaluation; returns (status, total_time, lap_times, progress,
        steps, max_abs_beta, max_lat_accel, mean_speed).

        ``p`` is the car (``VehicleParams.as_array``), ``q`` the drift model's
        ``DriftParams.as_array`` when ``prof`` picks it (else unread), ``prof`` the simulator
        (``SimProfile.as_array``), ``path`` a ``PathView``, ``track`` a ``TrackView`` and
        ``ctrl`` the ``KernelInputs`` of the controller whose ``step`` the kernel was made for.
        It records when ``states`` has rows: then it fills ``states`` (max_steps+1, 7; the
        drift model's wheel speeds are not kept) and ``inputs`` (max_steps, 4) row by row.
        ``start`` is the start pose's offset from the race line's first point, [lateral (left
        positive), heading]; ``noise`` (empty, or one value a step) is added to every steering
        command (a scenario's actuator noise).
        """
        record = states.shape[0] > 0
        integrator = int(prof[PROF_INTEGRATOR])
        k_fwd = prof[PROF_K]
        k_rev = prof[PROF_K_REVERSE]
        v_kin = prof[PROF_V_KIN]
        delay = int(prof[PROF_STEER_DELAY])
        dt = prof[PROF_DT]
        drift = int(prof[PROF_MODEL]) == STD
        lf = p[LF]
        wb = lf + p[LR]
        sv_max, a_max, v_max, v_min = p[SV_MAX], p[A_MAX], p[V_MAX], p[V_MIN]
        half_length = 0.5 * p[LENGTH]
        half_width = 0.5 * p[WIDTH]
        track_rows, track_inv_ds, clength = track

        # Unpacked once, before the loop: taking the arrays from the tuples at every step
        # measured a few per cent slower (with LQR).
        path_rows, path_inv_ds, path_chord = path
        params, gains, gain_dv, lead = ctrl  # lead: where it measures from, ahead of the centre of gravity

        psi0 = path_rows[P_PSI, 0]
        x = path_rows[P_X, 0] - start[0] * math.sin(psi0)
        y = path_rows[P_Y, 0] + start[0] * math.cos(psi0)
        delta, v = 0.0, 0.0
        psi, yaw_rate, beta = wrap_yaw(psi0 + start[1]), 0.0, 0.0
        noisy = noise.shape[0] > 0
        omega_f, omega_r = 0.0, 0.0  # the drift model's wheel speeds
        i_path = nearest_full(path_rows, x + lead * math.cos(psi), y + lead * math.sin(psi))
        memory = np.zeros(2)  # for a controller that remembers the previous step (the paper's LQR)
        i_c = nearest_full(track_rows, x, y)
        corners = np.full(4, i_c)
        s_prev = _arc_coordinate(track_rows, i_c, x, y)
        half_lap = 0.5 * clength
        progress = 0.0
        delay_buf = np.zeros(max(delay, 1))
        head = 0
        lap_times = np.full(laps, np.nan)
        lap_count = 0
        last_cross = 0.0
        total_time = np.nan
        max_beta = 0.0
        max_lat = 0.0
        sum_v = 0.0
        if record:
            states[0, 0], states[0, 1], states[0, 2], states[0, 3] = x, y, delta, v
            states[0, 4], states[0, 5], states[0, 6] = psi, yaw_rate, beta
        status = TIMEOUT
        steps = 0
        if _offside(track_rows, track_inv_ds, corners, x, y, psi, half_length, half_width):
            status = COLLISION
            max_steps = 0
        while steps < max_steps:
            steer_cmd, speed_cmd, i_path = step(params, gains, gain_dv, path_rows, path_inv_ds, path_chord, i_path,
                                                x, y, psi, v, yaw_rate, beta, lf, wb, dt, memory)
            if noisy:
                steer_cmd += noise[steps]
            if delay > 0:  # ring buffer: answers the command of `delay` steps ago, 0 until full
                applied = delay_buf[head]
                delay_buf[head] = steer_cmd
                head = head + 1 if head + 1 < delay else 0
            else:
                applied = steer_cmd
            sv, accel = actuate(applied, speed_cmd, delta, v, sv_max, a_max, v_max, v_min, k_fwd, k_rev)
            if record:
                inputs[steps, 0], inputs[steps, 1], inputs[steps, 2], inputs[steps, 3] = sv, accel, steer_cmd, speed_cmd
            if drift:
                x, y, delta, v, psi, yaw_rate, beta, omega_f, omega_r = std_step_scalars(
                    x, y, delta, v, psi, yaw_rate, beta, omega_f, omega_r, sv, accel, p, q, dt
                )
            else:
                x, y, delta, v, psi, yaw_rate, beta = step_scalars(
                    x, y, delta, v, psi, yaw_rate, beta, sv, accel, p, v_kin, dt, integrator
                )
            steps += 1
            if record:
                states[steps, 0], states[steps, 1], states[steps, 2], states[steps, 3] = x, y, delta, v
                states[steps, 4], states[steps, 5], states[steps, 6] = psi, yaw_rate, beta
            if not math.isfinite(x + y + delta + v + psi + yaw_rate + beta + omega_f + omega_r):
                status = DIVERGED
                break
            max_beta = max(max_beta, abs(beta))
            max_lat = max(max_lat, abs(v * yaw_rate))
            sum_v += v

            i_c = nearest_local(track_rows, track_inv_ds, i_c, x, y)
            s_now = _arc_coordinate(track_rows, i_c, x, y)
            ds = s_now - s_prev
            if ds > half_lap:
                ds -= clength
            elif ds < -half_lap:
                ds += clength
            s_prev = s_now
            before = progress
            progress += ds

            if _offside(track_rows, track_inv_ds, corners, x, y, psi, half_length, half_width):
                status = COLLISION
                break
            while lap_count < laps and progress >= (lap_count + 1) * clength:
                t_cross = (steps - 1 + ((lap_count + 1) * clength - before) / (progress - before)) * dt
                lap_times[lap_count] = t_cross - last_cross
                last_cross = t_cross
                lap_count += 1
            if lap_count == laps:
                status = FINISHED
                total_time = last_cross
                break
        fraction = 1.0 if status == FINISHED else min(max(progress / (laps * clength), 0.0), 1.0)
        mean_speed = sum_v / steps if steps > 0 else 0.0
        return status, total_time, lap_times, fraction, steps, max_beta, max_lat, mean_speed

    return rollout_kernel


@functools.lru_cache(maxsize=None)
def kernel_for(step: StepKernel) -> Callable[..., tuple]:
    """The rollout kernel for a controller's ``step``: compiled, or loaded from numba's cache,
    on its first call, so a process compiles only the controllers it drives.

    The kernel closes over the step, and numba's cache keys a closure on its cells' pickled
    contents: a ``register_jitable`` step pickles as its module and name, the same in every
    process. An ``@njit`` step would pickle with a uuid drawn anew in each process, so every
    process would compile its kernel again; it is refused.
    """
    if is_jitted(step):
        raise PluginError(f"{step.__name__}: a controller's step must be a numba register_jitable function, "
                          "not an @njit one (numba cannot cache a kernel closing over a dispatcher)")
    kernel = _closed_loop(step)
    kernel.__qualname__ = f"rollout_kernel_{step.__module__.rpartition('.')[2]}_{step.__name__}"  # its cache file
    return njit(cache=True)(kernel)


_NO_NOISE = np.zeros(0)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A recorded rollout: N+1 states from t = 0, and the N inputs applied between them."""

    t: np.ndarray
    states: np.ndarray  # (N+1, 7): x, y, delta, v, psi, psi_dot, beta
    inputs: np.ndarray  # (N, 4): steer_vel, accel (raw, before the model's limits), steer_cmd, speed_cmd

    x = property(lambda self: self.states[:, 0])
    y = property(lambda self: self.states[:, 1])
    delta = property(lambda self: self.states[:, 2])
    v = property(lambda self: self.states[:, 3])
    psi = property(lambda self: self.states[:, 4])
    yaw_rate = property(lambda self: self.states[:, 5])
    beta = property(lambda self: self.states[:, 6])
    steer_vel = property(lambda self: self.inputs[:, IN_STEER_VEL])
    accel = property(lambda self: self.inputs[:, IN_ACCEL])
    steer_cmd = property(lambda self: self.inputs[:, IN_STEER_CMD])
    speed_cmd = property(lambda self: self.inputs[:, IN_SPEED_CMD])


def check_length(time_limit: object, laps: object) -> None:
    """Refuse a time limit or a number of laps no rollout can drive, naming the value."""
    if isinstance(time_limit, bool) or not isinstance(time_limit, Real) or not (
        math.isfinite(time_limit) and time_limit > 0
    ):
        raise ConfigError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
    if isinstance(laps, bool) or not isinstance(laps, Integral) or laps < 1:
        raise ConfigError(f"laps must be an integer >= 1, got {laps!r}")


@dataclass(frozen=True)
class RolloutResult:
    """The outcome of one closed-loop evaluation.

    ``total_time`` is the interpolated time of all laps, None unless finished;
    ``progress`` is the net centerline progress as a fraction of all laps, in [0, 1];
    ``max_lat_accel`` is the largest |v * psi_dot|.
    """

    status: str
    total_time: float | None
    lap_times: tuple[float, ...]
    progress: float
    steps: int
    sim_time: float
    max_abs_beta: float
    max_lat_accel: float
    mean_speed: float
    trajectory: Trajectory | None = field(default=None, repr=False)

    @property
    def finished(self) -> bool:
        return self.status == "finished"

    @property
    def crashed(self) -> bool:
        """Collided, or the state stopped being finite."""
        return self.status in ("collision", "diverged")


class Rollout:
    """Closed-loop evaluations on one track: holds the packed track, profile and limits.

    >>> result = Rollout(track).run(race_path, PurePursuit(lookahead=1.2))  # doctest: +SKIP
    """

    def __init__(self, track: Track, *, profile: SimProfile | str = "current",
                 time_limit: float = 240.0, laps: int = 2) -> None:
        if not isinstance(track, Track):
            raise ConfigError(f"track must be a Track, got {type(track).__name__}")
        self.track = track
        self.profile = profile if isinstance(profile, SimProfile) else SimProfile.named(profile)
        check_length(time_limit, laps)
        self.time_limit = float(time_limit)
        self.laps = int(laps)
        self.max_steps = int(math.ceil(self.time_limit / self.profile.dt - 1e-9))

    def run(self, path: RacePath, controller: ControllerConfig,
            vehicle: VehicleParams | None = None, *, record: bool = False,
            drift: DriftParams | None = None, start: tuple[float, float] = (0.0, 0.0),
            noise: np.ndarray | None = None) -> RolloutResult:
        """Drive ``laps`` laps of the path (a RaceLine, say) with ``controller`` on ``vehicle`` (default car).

        With the profile's ``std`` model, ``drift`` gives the wheels and tyres (default: the
        F1TENTH set for ``vehicle``, its tyres carrying the vehicle's mu and stiffnesses).
        ``start`` offsets the start pose (lateral metres, heading radians) and ``noise`` (at
        least ``max_steps`` values, radians) is added to the steering commands: a scenario's.
        """
        if not isinstance(path, RacePath):
            raise ConfigError(f"path must be a RacePath (a RaceLine is one), got {type(path).__name__}")
        vehicle = VehicleParams() if vehicle is None else vehicle
        if not isinstance(vehicle, VehicleParams):
            raise ConfigError(f"vehicle must be a VehicleParams, got {type(vehicle).__name__}")
        if not isinstance(controller, CONFIG_TYPES):
            names = ", ".join(kind.__name__ for kind in CONFIG_TYPES)
            raise ConfigError(f"controller must be one of {names}, got {type(controller).__name__}")
        if drift is not None and not isinstance(drift, DriftParams):
            raise ConfigError(f"drift must be a DriftParams or None, got {type(drift).__name__}")
        if model_code(self.profile.model) == STD:
            q = (DriftParams.f1tenth(vehicle) if drift is None else drift).as_array()
        else:
            q = np.zeros(0)
        ctrl = controller.kernel_inputs(vehicle, self.profile)
        rows = self.max_steps if record else 0
        states = np.zeros((rows + 1 if record else 0, 7))
        inputs = np.zeros((rows, 4))
        kernel = kernel_for(type(controller).step)
        out = kernel(vehicle.as_array(), q, self.profile.as_array(), path.view, self.track.view, ctrl,
                     self.max_steps, self.laps, states, inputs, np.asarray(start, dtype=float),
                     _NO_NOISE if noise is None else np.asarray(noise, dtype=float))
        status, total, lap_times, fraction, steps, max_beta, max_lat, mean_speed = out
        trajectory = None
        if record:
            t = np.arange(steps + 1) * self.profile.dt
            trajectory = Trajectory(t=t, states=states[: steps + 1].copy(), inputs=inputs[:steps].copy())
        return RolloutResult(
            status=STATUS_NAMES[status],
            total_time=float(total) if status == FINISHED else None,
            lap_times=tuple(float(t) for t in lap_times if not math.isnan(t)),
            progress=float(fraction),
            steps=int(steps),
            sim_time=steps * self.profile.dt,
            max_abs_beta=float(max_beta),
            max_lat_accel=float(max_lat),
            mean_speed=float(mean_speed),
            trajectory=trajectory,
        )


def simulate_lap(path: RacePath, track: Track, controller: ControllerConfig,
                 vehicle: VehicleParams | None = None, *, profile: SimProfile | str = "current",
                 time_limit: float = 240.0, laps: int = 2, record: bool = False) -> RolloutResult:
    """One closed-loop evaluation; build a :class:`Rollout` instead to reuse a packed track."""
    return Rollout(track, profile=profile, time_limit=time_limit, laps=laps).run(
        path, controller, vehicle, record=record
    )
