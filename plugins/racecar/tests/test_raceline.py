"""Race lines from lateral offsets, their validity checks, and the speed profiles along them."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from mdopt.errors import ConfigError
from scipy.interpolate import splev, splprep

from mdopt_racecar.raceline import DEFAULT_CONTROL_POINTS, RaceLine, RaceLineLimits, RaceLineSettings, construction_for
from mdopt_racecar.raceline_offset import OffsetConstruction
from mdopt_racecar.raceline_paper import PaperConstruction
from mdopt_racecar.speed_profile import (
    CurvatureSpeed,
    FrictionSpeed,
    curvature_factor,
    curvature_speed_profile,
    friction_speed_profile,
    periodic_moving_average,
    speed_profile,
    window_points,
)
from mdopt_racecar.track import Track, load_track_csv
from mdopt_racecar.track_geometry import wrap_angle

SPEED = CurvatureSpeed(v_min=2.0, v_max=7.0)


def ring(radius: float, n: int = 2000, width: float = 1.1) -> Track:
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return Track.from_centerline(radius * np.cos(th), radius * np.sin(th), np.full(n, width), np.full(n, width),
                                 name="ring")


@pytest.fixture(scope="module")
def ellipse() -> Track:
    th = np.linspace(0.0, 2 * np.pi, 1500, endpoint=False)
    return Track.from_centerline(20 * np.cos(-th), 12 * np.sin(-th), np.full(1500, 1.0), np.full(1500, 1.4),
                                 name="ellipse")


@pytest.fixture(scope="module")
def spielberg() -> Track:
    return Track.named("spielberg")


def deviation(line: RaceLine, track: Track) -> np.ndarray:
    return track.project(line.px, line.py)[2]


# --- geometry -------------------------------------------------------------------------------

def exact(track: Track, count: int) -> OffsetConstruction:
    return OffsetConstruction(track, count, smoothing=0.0)


def test_zero_offsets_give_the_centerline_itself(ellipse):
    line = RaceLine.build(ellipse, np.zeros(DEFAULT_CONTROL_POINTS), speed=SPEED, construction=exact(ellipse, 100))
    assert np.max(np.abs(deviation(line, ellipse))) < 1e-6
    assert line.plength == pytest.approx(ellipse.clength, rel=1e-5)  # the polyline's length
    assert line.is_valid


@pytest.mark.parametrize("name", ["spielberg", "silverstone", "monza"])
def test_zero_offsets_give_the_lightly_smoothed_centerline_whatever_the_count(name):
    # The paper's spline through 100 control points cut these hairpins by 0.27-0.68 m; the
    # offset construction follows the centerline, smoothed by 0.5 m, whatever the count.
    track = Track.named(name)
    lines = [RaceLine.build(track, np.zeros(n), speed=SPEED) for n in (20, 100, 137)]
    for line in lines:
        assert np.max(np.abs(deviation(line, track))) < 0.08
        assert line.validate(RaceLineLimits(margin=0.9)) == ""
        # Smoothing a clean corner shrinks its radius a little (by about smoothing^2 / 2R).
        assert np.max(np.abs(line.pkappa)) <= 1.05 * np.max(np.abs(track.ckappa))
    assert np.max(np.abs(lines[0].px - lines[2].px)) < 1e-9


def test_offsets_shift_control_points_along_the_right_normal(ellipse):
    p = np.random.default_rng(1).uniform(-0.5, 0.5, 80)
    construction = exact(ellipse, 80)
    line = RaceLine.build(ellipse, p, speed=SPEED, construction=construction)
    idx = np.round(np.arange(80) * (ellipse.n_points / 80)).astype(int)
    half = 0.5 * (ellipse.w_right[idx] + ellipse.w_left[idx])  # 1.2 m here: the widths differ
    shift = p * half
    expected = np.column_stack((ellipse.cx[idx] + shift * ellipse.nx[idx], ellipse.cy[idx] + shift * ellipse.ny[idx]))
    assert np.max(np.abs(line.control_points - expected)) < 1e-12
    assert np.allclose(np.diff(ellipse.cs[idx]), ellipse.clength / 80, atol=ellipse.spacing)  # evenly spaced
    assert np.array_equal(line.offsets, p)
    # Positive is to the right: the lateral offset of each control point is +p * half-width.
    assert np.allclose(ellipse.project(*line.control_points.T)[2], p * half, atol=1e-4)


@pytest.mark.parametrize("construction", ["offset", "paper"])
def test_the_line_passes_through_its_control_points(spielberg, construction):
    p = np.random.default_rng(2).uniform(-0.5, 0.5, 100)
    line = RaceLine.build(spielberg, p, speed=SPEED, construction=construction_for(construction, spielberg, 100))
    cp = line.control_points
    nearest = np.min(np.hypot(line.px[:, None] - cp[:, 0], line.py[:, None] - cp[:, 1]), axis=0)
    # Within half a sample: 0.05 m for the offset line, half of ~0.34 m for the paper's 1000
    # samples; the paper's last control point is splprep(per=True)'s repeat of the first.
    through = nearest if construction == "offset" else nearest[:-1]
    assert through.max() < (0.0501 if construction == "offset" else 0.25)
    assert np.hypot(line.px[0] - cp[0, 0], line.py[0] - cp[0, 1]) < 1e-9 and line.ps[0] == 0.0


def test_the_papers_spline_interpolates_the_files_own_points_moved_along_the_chord_normal(tmp_path):
    # A centerline file with 1234 irregularly spaced points, as maps give them.
    rng = np.random.default_rng(3)
    th = np.sort(rng.uniform(0, 2 * np.pi, 1234))
    x, y = 30 * np.cos(th), 18 * np.sin(th)
    csv = tmp_path / "oval.csv"
    csv.write_text("# x_m, y_m, w_tr_right_m, w_tr_left_m\n" + "".join(f"{a!r}, {b!r}, 1.1, 1.1\n" for a, b in zip(x.tolist(), y.tolist())))
    track = load_track_csv(csv)
    paper = PaperConstruction(track, 100)
    idx = np.linspace(0, 1233, 100, dtype=int)  # es/utils.py: subsample
    assert np.array_equal(paper.indices, idx)
    chord = np.roll(np.column_stack((x[idx], y[idx])), -1, axis=0) - np.column_stack((x[idx], y[idx]))
    normal = np.column_stack((chord[:, 1], -chord[:, 0])) / np.hypot(*chord.T)[:, None]
    p = rng.uniform(-0.5, 0.5, 100)
    cp = np.column_stack((x[idx], y[idx])) + (1.1 * p)[:, None] * normal
    line = RaceLine.build(track, p, speed=SPEED, construction=paper)
    assert np.max(np.abs(line.control_points - cp)) < 1e-12
    assert len(line.px) == 1000
    # The spline at its own knots is the control points (all but the last, splprep's repeat).
    tck, u = splprep([cp[:, 0], cp[:, 1]], k=5, s=0, per=True, quiet=1)
    assert np.max(np.abs(np.column_stack(splev(u[:-1], tck)) - cp[:-1])) < 1e-9
    assert np.allclose(np.column_stack((line.px, line.py)), np.column_stack(splev(np.arange(1000) / 1000, tck)))


def test_uniform_spacing_and_heading_from_the_offsets(spielberg):
    line = RaceLine.build(spielberg, np.random.default_rng(4).uniform(-0.5, 0.5, 100), speed=SPEED)
    chords = np.hypot(np.diff(np.append(line.px, line.px[0])), np.diff(np.append(line.py, line.py[0])))
    assert np.max(np.abs(chords - line.spacing)) < 1e-3 and line.spacing == pytest.approx(0.1, abs=0.005)
    assert np.allclose(np.diff(line.ps), line.spacing, atol=1e-3) and line.ps[-1] < line.plength
    chord_heading = np.arctan2(np.diff(np.append(line.py, line.py[0])), np.diff(np.append(line.px, line.px[0])))
    assert np.max(np.abs(wrap_angle(chord_heading - line.ppsi - 0.5 * line.pkappa * line.spacing))) < 2e-3
    turn = np.sum(wrap_angle(np.diff(np.append(line.ppsi, line.ppsi[0]))))
    assert turn == pytest.approx(-2 * np.pi, abs=1e-6)  # clockwise like its track
    # Curvature is the heading's rate of change along the line.
    rate = wrap_angle(np.diff(np.append(line.ppsi, line.ppsi[0]))) / chords
    assert np.max(np.abs(rate - 0.5 * (line.pkappa + np.roll(line.pkappa, -1)))) < 0.02


def test_circle_race_line_curvature():
    track = ring(8.0)
    line = RaceLine.build(track, np.zeros(60), speed=SPEED, construction=exact(track, 60))
    assert np.allclose(line.pkappa, 1 / 8.0, rtol=1e-6)
    # A counterclockwise ring's right normal points outwards: +0.4 of the 1.1 m half-width widens it.
    wide = RaceLine.build(track, np.full(60, 0.4), speed=SPEED, construction=exact(track, 60))
    assert np.allclose(wide.pkappa, 1 / (8.0 + 0.44), rtol=1e-5)
    assert wide.plength == pytest.approx(2 * np.pi * 8.44, rel=1e-5)


def test_auto_control_points_by_arc_length(spielberg):
    settings = RaceLineSettings(control_points="auto", max_spacing=3.5)
    assert settings.count(spielberg) == math.ceil(343.0 / 3.5) == 98
    assert RaceLineSettings(control_points="auto", max_spacing=2.0).count(spielberg) == 172
    assert settings.construction_on(spielberg).count == 98
    with pytest.raises(ConfigError, match="system.control_points must be an integer >= 6 or auto, got 'many'"):
        RaceLineSettings(control_points="many")
    with pytest.raises(ConfigError, match="unknown system.raceline.construction 'spline'; choose one of: offset, paper"):
        RaceLineSettings(construction="spline")


def test_arrays_read_only_and_shaped(spielberg):
    line = RaceLine.build(spielberg, np.zeros(100), speed=SPEED)
    for name in ("px", "py", "ppsi", "pkappa", "ps", "pv"):
        a = getattr(line, name)
        assert a.dtype == np.float64 and a.shape == line.px.shape and not a.flags.writeable
    assert line.control_points.shape == (100, 2)


# --- validity -------------------------------------------------------------------------------

def test_lines_off_the_track_are_invalid_with_a_reason(spielberg):
    wide = RaceLine.build(spielberg, np.full(100, 1.1), speed=SPEED)  # 1.21 m to the right
    reason = wide.validate()
    assert reason.startswith("race line leaves the track on the right at s=") and "limit 1.10 m" in reason
    assert not wide.is_valid
    edge = RaceLine.build(spielberg, np.full(100, -0.5), speed=SPEED)
    assert edge.is_valid
    assert "leaves the track on the left" in edge.validate(RaceLineLimits(margin=0.6))


def test_absurd_curvature_is_invalid(spielberg):
    zigzag = np.where(np.arange(200) % 2 == 0, 1.0, -1.0)  # +-1.1 m every 1.7 m
    reason = RaceLine.build(spielberg, zigzag, speed=SPEED).validate(RaceLineLimits(max_curvature=2.0))
    assert reason.startswith("race line curvature") and "exceeds 2 1/m" in reason


def test_a_line_that_loops_back_is_invalid(ellipse):
    base = RaceLine.build(ellipse, np.zeros(100), speed=SPEED)
    # Splice a small loop (radius 0.3 m) into the line: inside the track, but crossing itself.
    k, r = 200, 0.3
    th = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    cx, cy, psi = base.px[k], base.py[k], base.ppsi[k]
    loop_x = cx + r * (np.cos(psi) * np.sin(th) - np.sin(psi) * (1 - np.cos(th)))
    loop_y = cy + r * (np.sin(psi) * np.sin(th) + np.cos(psi) * (1 - np.cos(th)))
    px = np.concatenate((base.px[:k], loop_x, base.px[k:]))
    py = np.concatenate((base.py[:k], loop_y, base.py[k:]))
    n = len(px)
    looped = RaceLine(px=px, py=py, ppsi=np.zeros(n), pkappa=np.zeros(n), ps=np.arange(n) * 0.1, pv=np.ones(n),
                      plength=n * 0.1, control_points=base.control_points, offsets=base.offsets, track=ellipse)
    assert "runs backwards (loops or crosses itself)" in looped.validate()


def test_bad_offsets_raise(spielberg):
    construction = construction_for("offset", spielberg, 100)
    with pytest.raises(ConfigError, match="1-D array of 100 values, got shape"):
        RaceLine.build(spielberg, np.zeros((10, 2)), speed=SPEED, construction=construction)
    with pytest.raises(ConfigError, match="1-D array of 100 values, got shape"):
        RaceLine.build(spielberg, np.zeros(99), speed=SPEED, construction=construction)
    with pytest.raises(ConfigError, match="an integer from 3 to"):
        RaceLine.build(spielberg, np.zeros(2), speed=SPEED)
    with pytest.raises(ConfigError, match="finite"):
        RaceLine.build(spielberg, np.full(100, np.nan), speed=SPEED, construction=construction)


@pytest.mark.parametrize("kind", ["offset", "paper"])
def test_build_is_fast(spielberg, kind):
    p = np.random.default_rng(5).uniform(-0.5, 0.5, 100)
    construction = construction_for(kind, spielberg, 100)
    RaceLine.build(spielberg, p, speed=SPEED, construction=construction).validate()  # compile
    best = math.inf
    for _ in range(20):
        start = time.perf_counter()
        RaceLine.build(spielberg, p, speed=SPEED, construction=construction).validate()
        best = min(best, time.perf_counter() - start)
    assert best < 0.01  # about 0.6 ms (offset) and 0.8 ms (paper) on a loaded two-core machine


# --- speed profiles -------------------------------------------------------------------------

def test_curvature_map_is_the_papers():
    kappa = np.array([0.0, 0.05, 0.1, 0.5, 2.0, 10.0])
    f = curvature_factor(kappa)
    assert f[0] == 1.0 and np.all(np.diff(f) < 0) and f[-1] < 1e-40
    assert f[2] == pytest.approx(2 - 2 / (1 + math.exp(-1.0)))
    assert np.array_equal(curvature_factor(-kappa), f)
    v = curvature_speed_profile(kappa, 0.1, CurvatureSpeed(v_min=1.5, v_max=6.0, window=0.0))
    assert v[0] == 6.0 and v[-1] == pytest.approx(1.5) and np.all(np.diff(v) < 0)


def test_curvature_profile_on_a_straight_is_v_max_and_in_a_hairpin_near_v_min():
    kappa = np.zeros(1000)
    kappa[400:600] = -1 / 0.5  # a very tight 20 m long corner
    v = speed_profile(kappa, 0.1, CurvatureSpeed(v_min=1.5, v_max=6.0, window=2.0, window_unit="m"))
    assert np.all(v[:350] == pytest.approx(6.0)) and np.all(v[650:] == pytest.approx(6.0))
    assert v[500] == pytest.approx(1.5, abs=0.01)
    assert window_points(2.0, 0.1, 1000) == 21 and window_points(0.0, 0.1, 1000) == 1


def test_moving_average_wraps_around_the_lap():
    rng = np.random.default_rng(6)
    values = rng.uniform(0, 1, 500)
    values[:5] = 10.0  # a bump right at the seam
    smooth = periodic_moving_average(values, 31)
    for shift in (1, 17, 250):
        assert np.allclose(periodic_moving_average(np.roll(values, shift), 31), np.roll(smooth, shift))
    assert smooth.mean() == pytest.approx(values.mean())
    assert smooth[-1] > 2.0 and smooth[0] > 2.0  # the bump spreads both ways across the seam
    assert abs(smooth[0] - smooth[-1]) < abs(values[0] - values[-1])


def test_friction_profile_respects_its_limits(spielberg):
    line = RaceLine.build(spielberg, np.random.default_rng(7).uniform(-0.5, 0.5, 100), speed=SPEED)
    params = FrictionSpeed(a_lat=5.0, a_accel=3.0, a_brake=6.0, v_max=9.0, v_min=0.5)
    v = friction_speed_profile(line.pkappa, line.spacing, params)
    k, ds = np.abs(line.pkappa), line.spacing
    assert np.all(v <= 9.0) and np.all(v >= 0.5) and v.max() > 8.0
    assert np.all(v**2 * k <= 5.0 * (1 + 1e-9))
    nxt, k_i = np.roll(v, -1), k
    room = np.sqrt(np.maximum(0.0, 1 - (v**2 * k_i / 5.0) ** 2))
    assert np.all(nxt**2 <= v**2 + 2 * 3.0 * ds * room + 1e-9)  # forward, friction ellipse
    prev = np.roll(v, 1)
    room_next = np.sqrt(np.maximum(0.0, 1 - (v**2 * k / 5.0) ** 2))
    assert np.all(prev**2 <= v**2 + 2 * 6.0 * ds * room_next + 1e-9)  # backward
    # Periodic: where the lap starts makes no difference.
    shifted = friction_speed_profile(np.roll(line.pkappa, 1234), ds, params)
    assert np.allclose(shifted, np.roll(v, 1234))


def test_friction_profile_on_a_circle_is_the_grip_limit():
    params = FrictionSpeed(a_lat=4.0, a_accel=3.0, a_brake=5.0, v_max=9.0)
    v = friction_speed_profile(np.full(500, 1 / 4.0), 0.1, params)
    assert np.allclose(v, 4.0)


def test_speed_params_are_checked():
    with pytest.raises(ConfigError, match="CurvatureSpeed.v_max must be a non-negative finite number"):
        CurvatureSpeed(v_min=1.0, v_max=-2.0)
    with pytest.raises(ConfigError, match="FrictionSpeed.a_lat must be a positive"):
        FrictionSpeed(a_lat=0.0, a_accel=1.0, a_brake=1.0, v_max=5.0)
    with pytest.raises(ConfigError, match="v_min .* must not exceed v_max"):
        FrictionSpeed(a_lat=1.0, a_accel=1.0, a_brake=1.0, v_max=5.0, v_min=6.0)
    with pytest.raises(ConfigError, match="unknown speed profile"):
        speed_profile(np.zeros(10), 0.1, object())  # type: ignore[arg-type]


def test_with_speed_keeps_the_geometry(spielberg):
    line = RaceLine.build(spielberg, np.zeros(100), speed=SPEED)
    other = line.with_speed(FrictionSpeed(a_lat=5.0, a_accel=3.0, a_brake=6.0, v_max=9.0))
    assert other.px is line.px or np.array_equal(other.px, line.px)
    assert not np.allclose(other.pv, line.pv)
    assert np.allclose(line.pv, curvature_speed_profile(line.pkappa, line.spacing, SPEED))
