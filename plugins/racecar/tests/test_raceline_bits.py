"""The jitted preparation of a race line repeats, to the bit, the arithmetic it replaced.

An evaluation's results must not move when its preparation gets faster (tests/test_golden.py
pins a whole run); each kernel here is compared bit for bit with the plain numpy, scipy or
Python formulation it stands for, on random candidates, lines that leave the track among them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import splev, splprep

from mdopt.errors import ConfigError
from mdopt_racecar.controllers import RacePath
from mdopt_racecar.raceline import RaceLine, _excess_and_step, construction_for
from mdopt_racecar.raceline_offset import OffsetConstruction, _shifted
from mdopt_racecar.raceline_paper import DEGREE, PaperConstruction, _samples
from mdopt_racecar.speed_profile import (
    CurvatureSpeed,
    curvature_factor,
    curvature_speed_profile,
    padded_moving_average,
    periodic_moving_average,
)
from mdopt_racecar.track import Track
from mdopt_racecar.track_geometry import closed_arc_length, closed_chords

SPEED = CurvatureSpeed(v_min=1.5, v_max=8.0)


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


@pytest.fixture(scope="module")
def spielberg() -> Track:
    return Track.named("spielberg")


def random_offsets(seed: int, scale: float, count: int = 100) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.5, 0.5, count) * scale


def test_the_papers_samples_are_splevs(spielberg):
    construction = PaperConstruction(spielberg, 100)
    for seed, scale in enumerate((0.2, 1.0, 3.0)):
        points = construction.anchors + (random_offsets(seed, scale) * construction.half_widths)[:, None] * \
            construction.normals
        tck, _ = splprep([points[:, 0], points[:, 1]], k=DEGREE, s=0.0, per=1, quiet=1)
        u = np.arange(1000) / 1000
        expected = [*splev(u, tck), *splev(u, tck, der=1), *splev(u, tck, der=2)]
        assert same_bits(_samples(tck[0], tck[1][0], tck[1][1], u), np.array(expected))


def test_the_offset_spline_is_its_formula_in_plain_python(spielberg):
    construction = OffsetConstruction(spielberg, 100)
    base, weights = construction.base, construction._weights
    shift = random_offsets(3, 1.0) * construction.half_widths
    m2 = construction._operator @ shift
    moved = _shifted(shift, m2, construction._seg, weights, construction._h, base.cx, base.cy, base.cpsi,
                     base.ckappa, construction._dkappa, base.nx, base.ny, base.spacing)
    knots = base.cs[np.round(np.arange(100) * (base.n_points / 100)).astype(int)]
    for j in np.random.default_rng(4).choice(base.n_points, 300, replace=False):
        i = int(construction._seg[j])
        i1 = (i + 1) % 100
        hh = float(construction._h[i])
        a = float((knots[i] + hh - base.cs[j]) / hh)  # the weight as the construction derived it
        b = 1.0 - a
        d, m = shift, m2
        dj = a * d[i] + b * d[i1] + ((a * a * a - a) * m[i] + (b * b * b - b) * m[i1]) * hh * hh / 6.0
        d1 = (d[i1] - d[i]) / hh - (3.0 * a * a - 1.0) / 6.0 * hh * m[i] + (3.0 * b * b - 1.0) / 6.0 * hh * m[i1]
        d2 = a * m[i] + b * m[i1]
        k = base.ckappa[j]
        fold = 1.0 + k * dj
        q = math.sqrt(fold * fold + d1 * d1)
        expected = [base.cx[j] + dj * base.nx[j], base.cy[j] + dj * base.ny[j], base.cpsi[j] - math.atan2(d1, fold),
                    (k * fold * fold - fold * d2 + d1 * (construction._dkappa[j] * dj + 2.0 * k * d1)) / (q * q * q),
                    q * base.spacing]
        assert same_bits(moved[:, j], np.array(expected)), f"sample {j}"


def test_chords_and_arc_length_are_numpys(spielberg):
    line = RaceLine.build(spielberg, random_offsets(5, 1.0), speed=SPEED)
    x, y = line.px, line.py
    chords = np.hypot(np.diff(np.append(x, x[0])), np.diff(np.append(y, y[0])))
    assert same_bits(closed_chords(x, y), chords)
    s, length = closed_arc_length(x, y)
    assert same_bits(s, np.concatenate(([0.0], np.cumsum(chords[:-1]))))
    assert length == float(s[-1] + chords[-1])


@pytest.mark.parametrize("kind", ["offset", "paper"])
def test_the_packed_rows_are_libms_and_numpys(spielberg, kind):
    # RacePath packs in one jitted pass: the heading's cosine and sine as libm's (Python's math module
    # calls the same; numpy's did too, on this machine, before), the longest chord as numpy's hypot and max.
    construction = construction_for(kind, spielberg, 100)
    for seed, scale in enumerate((0.5, 2.0)):
        line = RaceLine.build(spielberg, random_offsets(seed, scale), speed=SPEED, construction=construction)
        cos, sin = [math.cos(a) for a in line.ppsi], [math.sin(a) for a in line.ppsi]
        rows = (line.px, line.py, cos, sin, line.ppsi, line.pkappa, line.ps, line.pv)
        assert same_bits(line.packed, np.stack(rows))
        x, y = line.px, line.py
        assert line.max_chord == float(np.max(np.hypot(np.diff(np.append(x, x[0])), np.diff(np.append(y, y[0])))))


@pytest.mark.parametrize("kind", ["offset", "paper"])
@pytest.mark.parametrize("margin", [0.0, 0.15])
def test_the_corridor_check_is_np_interps_arithmetic(spielberg, kind, margin):
    construction = construction_for(kind, spielberg, 100)
    track = spielberg
    for seed, scale in enumerate((0.5, 2.0, 4.0)):
        line = RaceLine.build(track, random_offsets(seed, scale), speed=SPEED, construction=construction)
        _, s, offset = track.project_path(line.px, line.py)
        ring = np.append(track.cs, track.clength)
        right = np.interp(s, ring, np.append(track.w_right, track.w_right[0])) - margin
        left = np.interp(s, ring, np.append(track.w_left, track.w_left[0])) - margin
        step = np.diff(np.append(s, s[0]))
        step = np.mod(step + 0.5 * track.clength, track.clength) - 0.5 * track.clength
        excess, got_step = _excess_and_step(s, offset, track.cs, track.clength, track.w_right, track.w_left, margin)
        assert np.array_equal(excess, np.maximum(offset - right, -offset - left))  # zeros may differ in sign only
        assert same_bits(got_step, step)


def test_the_speed_maps_are_numpys(spielberg):
    kappa = RaceLine.build(spielberg, random_offsets(6, 1.0), speed=SPEED).pkappa
    raw = SPEED.v_min + curvature_factor(kappa, SPEED.gain) * (SPEED.v_max - SPEED.v_min)
    for points in (2, 51, 171):
        total = np.concatenate(([0.0], np.cumsum(np.concatenate((np.full(points, raw[0]), raw,
                                                                 np.full(points, raw[-1]))))))
        start = np.arange(len(raw)) + points - points // 2
        assert same_bits(padded_moving_average(raw, points), (total[start + points] - total[start]) / points)
    for points in (3, 171):
        half = points // 2
        padded = np.concatenate((raw[len(raw) - half:], raw, raw[:half]))
        total = np.concatenate(([0.0], np.cumsum(padded)))
        assert same_bits(periodic_moving_average(raw, points), (total[points:] - total[:-points]) / points)
    assert same_bits(curvature_speed_profile(kappa, 0.1, CurvatureSpeed(1.5, 8.0, window=0.0)), raw)


@pytest.mark.parametrize(("change", "message"), [
    ({"px": np.full(40, np.nan)}, "race line array px contains NaN or infinite values"),
    ({"ps": np.arange(40)[::-1] * 0.1}, "ps must start at 0 and increase strictly below plength"),
    ({"ps": np.arange(40) * 0.2}, "ps must start at 0 and increase strictly below plength"),
    ({"pv": np.ones(39)}, "race line arrays must be 1-D of one length"),
    ({"plength": math.inf}, "race line length must be > 0"),
])
def test_a_malformed_race_path_is_still_refused_by_name(change, message):
    # The one-pass check of a well-formed path must leave every refusal to the checks one by one.
    n = 40
    arrays = {"px": np.cos(np.arange(n) / n * 2 * np.pi), "py": np.sin(np.arange(n) / n * 2 * np.pi),
              "ppsi": np.zeros(n), "pkappa": np.ones(n), "ps": np.arange(n) * 0.1, "pv": np.ones(n), "plength": 4.0}
    RacePath(**arrays)  # well formed
    with pytest.raises(ConfigError, match=message):
        RacePath(**{**arrays, **change})
