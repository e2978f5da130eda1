"""The paper's Stanley and LQR against straightforward reimplementations of its code's formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from mdopt.errors import ConfigError
from mdopt_racecar.controllers import LQR, PaperLQR, PaperStanley, RacePath, Stanley
from mdopt_racecar.controllers.paper import front_errors, paper_lqr_gain, paper_lqr_step, paper_stanley_step
from mdopt_racecar.controllers.stanley import stanley_step

WB, DT = 0.3302, 0.01


def reference_gain(v: float, q: np.ndarray, r: float, iterations: int = 50, eps: float = 1e-3) -> np.ndarray:
    """The paper's solve_lqr on its update_matrix, with dense matrices and a pseudo-inverse."""
    a = np.zeros((4, 4))
    a[0, 0], a[0, 1], a[1, 2], a[2, 2], a[2, 3] = 1.0, DT, v, 1.0, DT
    b = np.zeros((4, 1))
    b[3, 0] = v / WB
    big_q, big_r = np.diag(q), np.array([[r]])
    p, count, diff = big_q, 0, math.inf
    while count < iterations and diff > eps:
        count += 1
        nxt = a.T @ p @ a - (a.T @ p @ b) @ np.linalg.pinv(big_r + b.T @ p @ b) @ (b.T @ p @ a) + big_q
        diff = abs(np.max(nxt - p))
        p = nxt
    return (np.linalg.pinv(b.T @ p @ b + big_r) @ (b.T @ p @ a))[0]


@pytest.mark.parametrize("v", [0.0, 0.5, 3.0, 8.0, 14.0])
@pytest.mark.parametrize(("q", "r"), [((1.0, 0.0, 1.0, 0.0), 1.0), ((6.5, 0.25, 9.0, 0.4), 30.0), ((0.1, 0.0, 0.0, 0.0), 1.0)])
def test_the_per_step_gain_is_the_papers_truncated_recursion(v, q, r):
    got = paper_lqr_gain(v, np.array(q), r, WB, DT, 50, 1e-3)
    assert np.allclose(got, reference_gain(v, np.array(q), r), rtol=1e-9, atol=1e-12)


def test_the_truncated_recursion_is_not_the_riccati_solution():
    """Why the paper's LQR is its own variant: at low speed 50 steps from P = Q stop well short."""
    v, q, r = 2.0, np.array([1.0, 0.0, 1.0, 0.0]), 1.0
    a = np.array([[1, DT, 0, 0], [0, 0, v, 0], [0, 0, 1, DT], [0, 0, 0, 0]], dtype=float)
    b = np.array([[0], [0], [0], [v / WB]])
    x = scipy.linalg.solve_discrete_are(a, b, np.diag(q), np.array([[r]]))
    exact = np.linalg.solve(b.T @ x @ b + r, b.T @ x @ a)[0]
    got = paper_lqr_gain(v, q, r, WB, DT, 50, 1e-3)
    assert np.max(np.abs(got - exact)) > 0.2 * np.max(np.abs(exact))  # about 31 % at 2 m/s
    assert np.allclose(paper_lqr_gain(v, q, r, WB, DT, 100000, 0.0), exact, rtol=1e-6)


def straight_path(n: int = 400, spacing: float = 0.1, speed: float = 4.0) -> RacePath:
    """A long straight along +x (closed far away, so the seam never matters here)."""
    s = np.arange(n) * spacing
    return RacePath(px=s - 10.0, py=np.zeros(n), ppsi=np.zeros(n), pkappa=np.full(n, 0.2), ps=s,
                    pv=np.full(n, speed), plength=n * spacing + 5.0)


def test_errors_are_measured_one_wheelbase_ahead_along_the_cars_right():
    path = straight_path()
    psi = 0.2
    e_f, theta_e, seg, i = front_errors(path.packed, path.inv_spacing, 100, 0.03, -0.3, psi, WB)
    fy = -0.3 + WB * math.sin(psi)
    fx = 0.03 + WB * math.cos(psi)
    assert e_f == pytest.approx(-fy * math.cos(psi))  # offset (0, fy) from the line, on the car's right axis
    assert theta_e == pytest.approx(-psi)
    assert path.px[seg] <= fx <= path.px[seg + 1] and i in (seg, seg + 1)


def test_papers_stanley_has_no_softening():
    path = straight_path()
    packed, inv = path.packed, path.inv_spacing
    steer, speed, _ = paper_stanley_step(packed, inv, 100, 0.0, -0.2, 0.0, 0.0, WB, 7.5)
    assert steer == pytest.approx(math.pi / 2) and speed == 4.0  # atan2(k e, 0) at rest
    steer, _, _ = paper_stanley_step(packed, inv, 100, 0.0, -0.2, 0.0, 3.0, WB, 7.5)
    assert steer == pytest.approx(math.atan2(7.5 * 0.2, 3.0))
    ours, _, _ = stanley_step(packed, inv, 100, 0.0, -0.2, 0.0, 3.0, 0.15875, 7.5, 1.0)
    assert ours == pytest.approx(math.atan2(7.5 * 0.2, 4.0))


def test_papers_lqr_differences_the_errors_between_steps():
    path = straight_path()
    q = np.array([2.0, 0.1, 3.0, 0.2])
    memory = np.zeros(2)
    v = 5.0
    k = paper_lqr_gain(v, q, 4.0, WB, DT, 50, 1e-3)
    steer1, _, i = paper_lqr_step(path.packed, path.inv_spacing, 100, 0.0, -0.2, 0.05, v, WB, DT, q, 4.0, 50, 1e-3,
                                  memory)
    e1, t1, _, _ = front_errors(path.packed, path.inv_spacing, 100, 0.0, -0.2, 0.05, WB)
    assert steer1 == pytest.approx(k @ [e1, e1 / DT, t1, t1 / DT] + 0.2 * WB)
    assert tuple(memory) == (e1, t1)
    steer2, _, _ = paper_lqr_step(path.packed, path.inv_spacing, i, 0.05, -0.19, 0.04, v, WB, DT, q, 4.0, 50, 1e-3,
                                  memory)
    e2, t2, _, _ = front_errors(path.packed, path.inv_spacing, i, 0.05, -0.19, 0.04, WB)
    assert steer2 == pytest.approx(k @ [e2, (e2 - e1) / DT, t2, (t2 - t1) / DT] + 0.2 * WB)


def test_paper_controller_parameters_are_checked():
    with pytest.raises(ConfigError, match="PaperStanley.k must be >= 0"):
        PaperStanley(k=-1.0)
    with pytest.raises(ConfigError, match="PaperLQR.r must be > 0"):
        PaperLQR(r=0.0)
    with pytest.raises(ConfigError, match="PaperLQR.iterations must be an integer >= 1, got 0"):
        PaperLQR(iterations=0)
    assert PaperLQR().params_array().tolist() == [1.0, 0.0, 1.0, 0.0, 1.0, 50.0, 1e-3]
    assert PaperStanley.step is not Stanley.step and PaperLQR.step is not LQR.step
