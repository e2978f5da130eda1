"""The curvature speed map's smoothing: the paper's edge padding exactly, and the default window."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import spalde, splprep

from mdopt.errors import ConfigError
from mdopt_racecar.speed_profile import CurvatureSpeed, curvature_speed_profile, window_points
from mdopt_racecar.track import Track

V_MIN, V_MAX = 1.2, 9.0


def paper_sampling_curvature() -> tuple[np.ndarray, float]:
    """Curvature at the paper's 1000 samples of its race line: a periodic quintic spline through
    100 points of the Spielberg centerline, evaluated at np.arange(0, 1, 1/1000) of its parameter;
    and the mean spacing of those samples."""
    track = Track.named("spielberg")
    idx = np.linspace(0, track.n_points - 1, 100, dtype=int)
    tck, _ = splprep([track.cx[idx], track.cy[idx]], s=0, k=5, per=True, quiet=2)
    u = np.arange(0, 1.0, 1 / 1000)
    dx, dy = (np.asarray(d) for d in spalde(u, tck))
    kappa = (dx[:, 1] * dy[:, 2] - dy[:, 1] * dx[:, 2]) / (dx[:, 1] ** 2 + dy[:, 1] ** 2) ** 1.5
    return kappa, track.clength / 1000


def paper_map(curvature: np.ndarray, min_vel: float, max_vel: float) -> np.ndarray:
    """The paper's interpolate_velocity(method='sigmoid'), written out from its description."""
    f = 2.0 - 2.0 / (1.0 + np.exp(-10.0 * np.abs(curvature)))
    vel = min_vel + f * (max_vel - min_vel)
    padded = np.hstack((vel[0] * np.ones(50), vel, vel[-1] * np.ones(50)))
    return np.convolve(padded, np.ones(50) / 50, mode="same")[50:-50]


def test_pad_edges_reproduce_the_papers_map_on_its_1000_samples():
    kappa, ds = paper_sampling_curvature()
    assert len(kappa) == 1000 and np.abs(kappa).max() > 0.3  # real corners, not a flat test
    expected = paper_map(kappa, V_MIN, V_MAX)
    by_lap = curvature_speed_profile(kappa, ds, CurvatureSpeed(V_MIN, V_MAX, window=0.05, edges="pad"))
    assert np.allclose(by_lap, expected, rtol=1e-12, atol=1e-12)
    in_metres = CurvatureSpeed(V_MIN, V_MAX, window=50 * ds, window_unit="m", edges="pad")
    assert np.allclose(curvature_speed_profile(kappa, ds, in_metres), expected, rtol=1e-12, atol=1e-12)
    # The start-line jump the padding leaves, which the default wrap-around removes.
    wrapped = curvature_speed_profile(kappa, ds, CurvatureSpeed(V_MIN, V_MAX, window=0.05))
    assert abs(wrapped[0] - wrapped[-1]) < abs(expected[0] - expected[-1])


def test_an_even_padded_window_reaches_one_sample_further_back():
    """np.convolve(mode='same') with a kernel of 4: sample i averages i-2 .. i+1."""
    kappa = np.zeros(40)
    kappa[20] = 50.0  # one sharp sample: its speed is about V_MIN, the rest V_MAX
    v = curvature_speed_profile(kappa, 1.0, CurvatureSpeed(V_MIN, V_MAX, window=4.0, window_unit="m", edges="pad"))
    slow = np.flatnonzero(v < V_MAX - 1e-9)
    assert slow.tolist() == [19, 20, 21, 22]


def test_the_default_window_is_five_percent_of_the_lap_and_wraps():
    n, ds = 2000, 0.1
    kappa = np.zeros(n)
    kappa[3] = 50.0  # at the start line
    params = CurvatureSpeed(V_MIN, V_MAX)
    assert (params.window, params.window_unit, params.edges) == (0.05, "lap", "wrap")
    v = curvature_speed_profile(kappa, ds, params)
    slow = np.flatnonzero(v < V_MAX - 1e-9)
    assert len(slow) == window_points(0.05 * n * ds, ds, n) == 101
    assert {0, 3, n - 1, n - 47} <= set(slow.tolist())  # centred on sample 3, across the seam


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"window_unit": "km"}, r"CurvatureSpeed.window_unit 'km' is unknown; choose one of: lap, m"),
        ({"edges": "mirror"}, r"CurvatureSpeed.edges 'mirror' is unknown; choose one of: wrap, pad"),
        ({"window": 2.0}, r"CurvatureSpeed.window 2.0 is a fraction of the lap and must be at most 1"),
        ({"window": -1.0, "window_unit": "m"}, r"CurvatureSpeed.window must be a non-negative finite number"),
    ],
)
def test_bad_windows_are_named(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        CurvatureSpeed(V_MIN, V_MAX, **kwargs)
