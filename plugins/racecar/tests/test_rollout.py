"""Closed-loop laps on test stadiums: finishing, lap timing, collisions, driving backwards."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from mdopt.errors import ConfigError, PluginError
from mdopt_racecar.actuation import SimProfile
from mdopt_racecar.controllers import LQR, PurePursuit, RacePath, Stanley
from mdopt_racecar.controllers.pure_pursuit import pure_pursuit_step
from mdopt_racecar.rollout import Rollout, RolloutResult, kernel_for, simulate_lap
from mdopt_racecar.track import Track
from mdopt_racecar.vehicle import VehicleParams

HALF_WIDTH = 1.1  # a 2.2 m wide track
CAR = VehicleParams()


def stadium(clockwise: bool = True, straight: float = 10.0, radius: float = 3.0, spacing: float = 0.1,
            w_right: float = HALF_WIDTH, w_left: float = HALF_WIDTH):
    """A stadium track (two straights, two half circles), and its centerline's curvature."""
    length = 2 * straight + 2 * math.pi * radius
    n = int(round(length / spacing))
    s = np.arange(n) * (length / n)
    x, y, psi, kappa = (np.empty(n) for _ in range(4))
    x0, y0, h0, s0 = -straight / 2, -radius, 0.0, 0.0  # laid out counterclockwise
    for piece, k in [(straight, 0.0), (math.pi * radius, 1 / radius)] * 2:
        on = (s >= s0) & (s < s0 + piece)
        d = s[on] - s0
        psi[on], kappa[on] = h0 + k * d, k
        h1 = h0 + k * piece
        if k == 0.0:
            x[on], y[on] = x0 + d * math.cos(h0), y0 + d * math.sin(h0)
            x0, y0 = x0 + piece * math.cos(h0), y0 + piece * math.sin(h0)
        else:
            x[on], y[on] = x0 + (np.sin(psi[on]) - math.sin(h0)) / k, y0 - (np.cos(psi[on]) - math.cos(h0)) / k
            x0, y0 = x0 + (math.sin(h1) - math.sin(h0)) / k, y0 - (math.cos(h1) - math.cos(h0)) / k
        h0, s0 = h1, s0 + piece
    if clockwise:  # mirror: same arc length, opposite turning
        y, psi, kappa = -y, -psi, -kappa
    psi = np.arctan2(np.sin(psi), np.cos(psi))
    track = Track(name="stadium", cx=x, cy=y, cs=s, clength=length, cpsi=psi, ckappa=kappa, w_right=np.full(n, w_right),
                  w_left=np.full(n, w_left), nx=np.sin(psi), ny=-np.cos(psi))
    return track, kappa


def speed_profile(kappa: np.ndarray, spacing: float, v_top: float, a_lat: float, a_long: float = 3.0) -> np.ndarray:
    v = np.minimum(v_top, np.sqrt(a_lat / np.maximum(np.abs(kappa), 1e-9)))
    for _ in range(2):  # forward pass limits acceleration, backward pass braking
        for i in range(len(v)):
            v[(i + 1) % len(v)] = min(v[(i + 1) % len(v)], math.sqrt(v[i] ** 2 + 2 * a_long * spacing))
        for i in range(len(v) - 1, -1, -1):
            v[i - 1] = min(v[i - 1], math.sqrt(v[i] ** 2 + 2 * a_long * spacing))
    return v


def centerline_path(track: Track, kappa: np.ndarray, pv: np.ndarray, roll: int = 0, offset: float = 0.0,
                    reverse: bool = False) -> RacePath:
    """The centerline as a race line: started ``roll`` points on, shifted ``offset`` m right, or reversed."""
    order = np.roll(np.arange(len(track.cx)), -roll)
    if reverse:
        order = order[::-1]
    psi = track.cpsi[order] + (math.pi if reverse else 0.0)
    return RacePath(px=track.cx[order] + offset * track.nx[order], py=track.cy[order] + offset * track.ny[order],
                    ppsi=np.arctan2(np.sin(psi), np.cos(psi)), pkappa=-kappa[order] if reverse else kappa[order],
                    ps=track.cs.copy(), pv=pv[order], plength=track.clength)


def moderate(clockwise: bool = True) -> tuple[Track, RacePath]:
    track, kappa = stadium(clockwise)
    pv = speed_profile(kappa, track.clength / len(kappa), v_top=5.0, a_lat=3.0)
    return track, centerline_path(track, kappa, pv)


CONTROLLERS = [PurePursuit(lookahead=1.0), Stanley(k=2.0, softening=1.0), LQR(q1=1.0, q2=0.0, q3=1.0, q4=0.0, r=1.0)]


@pytest.mark.parametrize("controller", CONTROLLERS, ids=lambda c: type(c).__name__)
@pytest.mark.parametrize("clockwise", [True, False], ids=["cw", "ccw"])
def test_each_controller_drives_two_laps(controller, clockwise: bool) -> None:
    track, path = moderate(clockwise)
    result = Rollout(track).run(path, controller)
    assert result.status == "finished" and result.finished and not result.crashed
    assert len(result.lap_times) == 2 and result.progress == 1.0
    assert result.total_time == pytest.approx(sum(result.lap_times), rel=1e-12)
    assert 18.0 < result.total_time < 26.0  # 77.7 m at 3-5 m/s
    assert result.steps == math.ceil(result.total_time / 0.01 - 1e-9)
    assert result.lap_times[1] < result.lap_times[0]  # the first starts from rest
    assert 3.0 < result.mean_speed < 4.0 and result.max_abs_beta < 0.1 and result.max_lat_accel < 8.0


_CACHED = """
import json, numpy as np
from mdopt_racecar.controllers import PaperLQR, PurePursuit
from mdopt_racecar.raceline import RaceLine
from mdopt_racecar.rollout import Rollout, kernel_for
from mdopt_racecar.speed_profile import CurvatureSpeed
from mdopt_racecar.track import Track
track = Track.named("spielberg")
line = RaceLine.build(track, np.zeros(20), speed=CurvatureSpeed(v_min=1.5, v_max=6.0))
stats = {}
for controller in (PurePursuit(), PaperLQR()):
    assert Rollout(track, time_limit=1.0).run(line, controller).status == "timeout"
    kernel = kernel_for(type(controller).step)
    stats[type(controller).__name__] = [sum(kernel.stats.cache_hits.values()), sum(kernel.stats.cache_misses.values())]
print(json.dumps(stats))
"""


def test_a_second_process_loads_each_rollout_kernel_from_numba_s_cache() -> None:
    """The kernels close over their controller's step, and numba keys such a closure on its cells."""
    def counts() -> dict[str, list[int]]:
        done = subprocess.run([sys.executable, "-c", _CACHED], capture_output=True, text=True, timeout=300, check=True)
        return json.loads(done.stdout.strip().splitlines()[-1])

    counts()  # compiles and saves them if the cache does not have them yet
    assert counts() == {"PurePursuit": [1, 0], "PaperLQR": [1, 0]}  # [hits, misses]: loaded, not compiled


def test_a_step_compiled_with_njit_is_refused() -> None:
    with pytest.raises(PluginError, match="pure_pursuit_step: a controller's step must be a numba register_jitable"):
        kernel_for(pure_pursuit_step)


def test_paper2021_profile_drives_two_laps_too() -> None:
    track, path = moderate()
    current = simulate_lap(path, track, PurePursuit(1.0))
    old = simulate_lap(path, track, PurePursuit(1.0), profile="paper2021")
    assert old.finished and current.finished
    assert old.total_time > current.total_time  # its speed gain is 5x lower


def test_lap_times_are_interpolated_crossings_of_centerline_progress() -> None:
    track, kappa = stadium()
    path = centerline_path(track, kappa, np.full(len(kappa), 3.0), roll=77)  # start away from cs = 0
    result = Rollout(track).run(path, Stanley(), record=True)
    assert result.finished
    traj = result.trajectory
    # Recompute the progress from the trajectory with full scans and find the crossings.
    x, y = traj.x, traj.y
    i = np.argmin((x[:, None] - track.cx[None, :]) ** 2 + (y[:, None] - track.cy[None, :]) ** 2, axis=1)
    s = track.cs[i] + (x - track.cx[i]) * -track.ny[i] + (y - track.cy[i]) * track.nx[i]
    ds = np.diff(s)
    ds = (ds + track.clength / 2) % track.clength - track.clength / 2
    progress = np.concatenate([[0.0], np.cumsum(ds)])
    crossings = []
    for lap in (1, 2):
        k = int(np.argmax(progress >= lap * track.clength))
        frac = (lap * track.clength - progress[k - 1]) / (progress[k] - progress[k - 1])
        crossings.append(traj.t[k - 1] + frac * 0.01)
    assert result.total_time == pytest.approx(crossings[1], abs=1e-9)
    assert result.lap_times[0] == pytest.approx(crossings[0], abs=1e-9)
    assert result.lap_times[0] % 0.01 > 1e-6  # interpolated, not a step boundary
    # At a steady 3 m/s a lap of the centerline takes about its length / 3 (the car runs a
    # few centimetres wide of it in the turns).
    assert result.lap_times[1] == pytest.approx(track.clength / 3.0, rel=0.03)


def test_recorded_trajectory_and_summary_agree() -> None:
    track, path = moderate()
    plain = Rollout(track).run(path, LQR())
    result = Rollout(track).run(path, LQR(), record=True)
    assert plain.trajectory is None and result.total_time == plain.total_time
    traj = result.trajectory
    assert traj.states.shape == (result.steps + 1, 7) and traj.inputs.shape == (result.steps, 4)
    np.testing.assert_allclose(traj.t, np.arange(result.steps + 1) * 0.01)
    start = [path.px[0], path.py[0], 0.0, 0.0, path.ppsi[0] % (2 * math.pi), 0.0, 0.0]  # on the line, at rest
    np.testing.assert_array_equal(traj.states[0], start)
    assert set(np.unique(np.abs(traj.steer_vel))) <= {0.0, CAR.sv_max}  # bang-bang steering
    assert result.max_abs_beta == pytest.approx(np.max(np.abs(traj.beta[1:])))
    assert result.max_lat_accel == pytest.approx(np.max(np.abs(traj.v[1:] * traj.yaw_rate[1:])))
    assert result.mean_speed == pytest.approx(np.mean(traj.v[1:]))
    np.testing.assert_allclose(traj.speed_cmd[:3], path.pv[0])


def test_steering_command_is_delayed_two_steps() -> None:
    track, kappa = stadium()
    path = centerline_path(track, kappa, np.full(len(kappa), 2.0), roll=120)  # start inside a turn
    delayed = Rollout(track, time_limit=0.05).run(path, PurePursuit(1.0), record=True).trajectory
    prompt = Rollout(track, profile=SimProfile("nodelay", steer_delay_steps=0), time_limit=0.05).run(
        path, PurePursuit(1.0), record=True).trajectory
    assert abs(delayed.steer_cmd[0]) > 0.05
    assert prompt.delta[1] != 0.0
    assert delayed.delta[1] == delayed.delta[2] == 0.0 and delayed.delta[3] != 0.0


@pytest.mark.parametrize(
    ("offset", "status"),
    [(0.335, "timeout"), (0.355, "collision"), (-1.535, "timeout"), (-1.555, "collision")],
)
def test_collision_when_a_corner_leaves_the_track(offset: float, status: str) -> None:
    # 0.5 m of track to the right, 1.7 m to the left. Shifted `offset` m right of the
    # centerline, the car's corners sit at offset +- width / 2 = offset +- 0.155 m.
    track, kappa = stadium(w_right=0.5, w_left=1.7)
    path = centerline_path(track, kappa, np.full(len(kappa), 1.0), offset=offset)
    result = Rollout(track, time_limit=0.05).run(path, PurePursuit(1.0))
    assert result.status == status
    assert result.steps == (5 if status == "timeout" else 0)


def test_bad_settings_crash() -> None:
    track, kappa = stadium()
    spacing = track.clength / len(kappa)
    moderate_path = centerline_path(track, kappa, speed_profile(kappa, spacing, 5.0, 3.0))
    too_fast = centerline_path(track, kappa, speed_profile(kappa, spacing, 12.0, 50.0, 8.0))
    for path, controller in [(moderate_path, PurePursuit(lookahead=6.0)), (too_fast, PurePursuit(1.0)),
                             (too_fast, Stanley()), (too_fast, LQR())]:
        result = Rollout(track).run(path, controller)
        assert result.status == "collision" and result.crashed, controller
        assert result.total_time is None and result.lap_times == () and 0.0 < result.progress < 0.5


def test_driving_backwards_counts_no_laps() -> None:
    track, kappa = stadium()
    path = centerline_path(track, kappa, np.full(len(kappa), 3.0), reverse=True)
    result = Rollout(track, time_limit=40.0).run(path, PurePursuit(1.0), record=True)
    distance = np.sum(np.hypot(np.diff(result.trajectory.x), np.diff(result.trajectory.y)))
    assert distance > 2.5 * track.clength  # it did drive more than two laps, the wrong way
    assert result.status == "timeout" and result.lap_times == () and result.progress == 0.0


def test_result_type_and_argument_validation() -> None:
    track, path = moderate()
    assert isinstance(simulate_lap(path, track, PurePursuit(), time_limit=1.0), RolloutResult)
    with pytest.raises(ConfigError, match="time_limit"):
        Rollout(track, time_limit=0.0)
    with pytest.raises(ConfigError, match="laps"):
        Rollout(track, laps=0)
    with pytest.raises(ConfigError, match="choose one of: current, paper2021"):
        Rollout(track, profile="fast")
    with pytest.raises(ConfigError, match="controller must be"):
        Rollout(track).run(path, "pure_pursuit")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="vehicle must be"):
        Rollout(track).run(path, PurePursuit(), {"m": 3.0})  # type: ignore[arg-type]


def test_track_validation() -> None:
    track, _ = stadium()
    names = ("name", "cx", "cy", "cs", "clength", "cpsi", "ckappa", "w_right", "w_left", "nx", "ny")
    fields = {name: getattr(track, name) for name in names}
    with pytest.raises(ConfigError, match="normals must point right"):
        Track(**fields | {"nx": -track.nx, "ny": -track.ny})
    with pytest.raises(ConfigError, match="widths"):
        Track(**fields | {"w_left": np.zeros_like(track.w_left)})
    with pytest.raises(ConfigError, match="expected"):
        Track(**fields | {"cx": track.cx[:-2]})
    with pytest.raises(ConfigError, match="cs must start at 0"):
        Track(**fields | {"cs": track.cs + 0.5})
    with pytest.raises(ConfigError, match="NaN"):
        Track(**fields | {"cy": np.where(np.arange(len(track.cy)) == 3, np.nan, track.cy)})
    with pytest.raises(ConfigError, match="track must be a Track"):
        Rollout(fields)  # type: ignore[arg-type]
    path = centerline_path(track, track.ckappa, np.full(len(track.cx), 3.0))
    arrays = {name: getattr(path, name) for name in ("px", "py", "ppsi", "pkappa", "ps", "pv", "plength")}
    with pytest.raises(ConfigError, match="path must be a RacePath"):
        Rollout(track).run(arrays, PurePursuit())  # type: ignore[arg-type]
    packed = track.packed
    assert packed.shape == (9, len(track.cx)) and track.inv_spacing == len(track.cx) / track.clength
    assert np.array_equal(packed[2], -track.ny) and np.array_equal(packed[3], track.nx)  # the unit tangent
