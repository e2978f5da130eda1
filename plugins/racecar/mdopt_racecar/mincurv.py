"""The minimum-curvature race line (Heilmeier et al., 2019): a QP over lateral shifts, iterated.

The reference line's n points (uniform in arc length, closed) are joined by a periodic
cubic spline with a unit parameter per segment. Its second derivatives at the nodes are
linear in the points (the spline's tridiagonal system, circulant on a closed loop), and so
is the curvature once the first derivatives are frozen at the reference::

    kappa_i ~= (x'_i y''_i - y'_i x''_i) / (x'_i^2 + y'_i^2)^1.5

Moving point i by ``alpha_i`` along its right normal makes the curvature affine in alpha,
``kappa = k0 + E alpha``, and the QP minimises ``sum kappa_i^2`` subject to
``-left_i <= alpha_i <= right_i`` (the track less half the car and a margin) and
``|k0 + E alpha| <= kappa_max``. It is solved by Clarabel in a sparse form (see
:func:`qp_step`); TUM's trajectory-planning-helpers solves the dense form with quadprog.

Freezing x' and y' is a linearisation, so the method iterates (TUM's ``iqp_handler`` in
global_racetrajectory_optimization): shift the line, re-spline and resample it, measure the
widths again across the track at the new points and solve again. The first
``min_iterations - 1`` steps are damped to ``k / min_iterations`` of the solution, as
there, to keep early steps where the linearisation holds; it stops once an undamped step
moves no point by more than ``tolerance``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np
from scipy import sparse

from mdopt import ConfigError

from .track import Track
from .vehicle import VehicleParams

_CAR = VehicleParams()


@dataclass(frozen=True)
class MinCurvSettings:
    """The QP's settings; the car's width and curvature bound default to the gym's car."""

    width: float = _CAR.width  # m, the car's width: half of it is kept from each edge
    margin: float = 0.3  # m kept clear beyond that on each side (less, and LQR's errors reach the edges)
    kappa_max: float = math.tan(_CAR.s_max) / _CAR.wheelbase  # 1/m, full steering lock
    step: float = 0.25  # m between the QP's points (TUM's 3 m at full scale, about 1:12)
    min_iterations: int = 3  # TUM's iqp_iters_min
    max_iterations: int = 20
    tolerance: float = 0.01  # m: stop when no point moves further than this in an iteration

    def __post_init__(self) -> None:
        for name in ("width", "margin", "kappa_max", "step", "tolerance"):
            value = getattr(self, name)
            ok = isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
            if not ok or value < 0 or (value == 0 and name != "margin"):
                need = "non-negative" if name == "margin" else "positive"
                raise ConfigError(f"mincurv {name} must be a {need} finite number, got {value!r}")
        for name in ("min_iterations", "max_iterations"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
                raise ConfigError(f"mincurv {name} must be an integer >= 1, got {value!r}")
        if self.max_iterations < self.min_iterations:
            raise ConfigError(f"mincurv max_iterations ({self.max_iterations}) must be at least "
                              f"min_iterations ({self.min_iterations})")

    @property
    def keep(self) -> float:
        """Metres the line's centre keeps from each edge."""
        return 0.5 * self.width + self.margin


@dataclass(frozen=True, eq=False)
class QPStep:
    """One QP solve: the shifts (m, positive right) and what it took."""

    alpha: np.ndarray
    normals: np.ndarray  # (n, 2), unit, pointing right
    seconds: float
    curvature_error: float  # largest |kappa| change of the linearisation when re-made at the solution


@dataclass(frozen=True, eq=False)
class MinCurvResult:
    """The settled line, as points at the QP's spacing with the widths left either side."""

    line: Track  # the final reference: points, heading, curvature and the widths carried along
    iterations: int
    converged: bool
    last_shift: float  # m, the largest shift of the last iteration
    qp_seconds: float  # summed solver time


def _cyclic(n: int, offsets: dict[int, float]) -> sparse.csc_matrix:
    """The n x n circulant matrix with ``offsets[k]`` on the k-th (wrapped) diagonal."""
    rows = np.arange(n)
    pieces = [sparse.csc_matrix((np.full(n, v), (rows, (rows + k) % n)), shape=(n, n)) for k, v in offsets.items()]
    return sum(pieces[1:], pieces[0]).tocsc()


def node_derivatives(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives at the nodes of the closed unit-parameter cubic spline through p.

    The second derivatives m solve the spline's continuity conditions
    ``m[i-1] + 4 m[i] + m[i+1] = 6 (p[i-1] - 2 p[i] + p[i+1])``, a circulant system solved
    by FFT; the first derivative at the start of segment i is
    ``p[i+1] - p[i] - (2 m[i] + m[i+1]) / 6``.
    """
    n = len(p)
    waves = np.cos(2.0 * np.pi * np.arange(n) / n)
    m = np.real(np.fft.ifft(np.fft.fft(p) * 6.0 * (2.0 * waves - 2.0) / (4.0 + 2.0 * waves)))
    ahead, m_ahead = np.roll(p, -1), np.roll(m, -1)
    return ahead - p - (2.0 * m + m_ahead) / 6.0, m


def _curvature(dx: np.ndarray, dy: np.ndarray, mx: np.ndarray, my: np.ndarray) -> np.ndarray:
    return (dx * my - dy * mx) / np.hypot(dx, dy) ** 3


def qp_step(x: np.ndarray, y: np.ndarray, right: np.ndarray, left: np.ndarray, settings: MinCurvSettings) -> QPStep:
    """Solve the linearised minimum-curvature QP once around the closed line (x, y).

    The variables are the shifts and the nodal second derivatives of the shifted line,
    tied by the spline's (sparse) continuity conditions, so the problem stays sparse and
    Clarabel's time grows about linearly with n, where the dense form (the second derivatives
    eliminated, as trajectory-planning-helpers does) costs O(n^3).
    """
    import clarabel

    n = len(x)
    if n < 4:
        raise ConfigError(f"the minimum-curvature QP needs at least 4 points, got {n}")
    hi, lo = right - settings.keep, left - settings.keep  # alpha in [-lo, hi]
    narrow = int(np.argmin(hi + lo))
    if hi[narrow] + lo[narrow] < 0:
        raise ConfigError(
            f"the minimum-curvature QP cannot be solved: the track is {right[narrow] + left[narrow]:.2f} m wide "
            f"at s={narrow * settings.step:.1f} m, narrower than the car's width and two margins "
            f"({2 * settings.keep:.2f} m)")
    dx, dy = node_derivatives(x)[0], node_derivatives(y)[0]
    speed = np.hypot(dx, dy)
    nx, ny = dy / speed, -dx / speed
    # Curvature with the first derivatives frozen: kappa = a * my - b * mx, linear in (mx, my).
    a, b = dx / speed**3, dy / speed**3
    zero, eye = sparse.csc_matrix((n, n)), sparse.identity(n, format="csc")
    spline = _cyclic(n, {-1: 1.0, 0: 4.0, 1: 1.0})
    second = _cyclic(n, {-1: 6.0, 0: -12.0, 1: 6.0})
    kappa = sparse.hstack((zero, sparse.diags(-b), sparse.diags(a))).tocsc()
    # z = [alpha, mx, my]: spline(mx) = second(x + nx alpha), likewise y.
    equalities = sparse.vstack((
        sparse.hstack((-second @ sparse.diags(nx), spline, zero)),
        sparse.hstack((-second @ sparse.diags(ny), zero, spline)),
    ))
    shift = sparse.hstack((eye, zero, zero))
    constraints = sparse.vstack((equalities, shift, -shift, kappa, -kappa)).tocsc()
    limits = np.concatenate((second @ x, second @ y, hi, lo, np.full(2 * n, settings.kappa_max)))
    objective = sparse.triu(2.0 * (kappa.T @ kappa)).tocsc()  # sum kappa^2 = 1/2 z' P z
    options = clarabel.DefaultSettings()
    options.verbose = False
    cones = [clarabel.ZeroConeT(2 * n), clarabel.NonnegativeConeT(4 * n)]
    start = time.perf_counter()
    solution = clarabel.DefaultSolver(objective, np.zeros(3 * n), constraints, limits, cones, options).solve()
    seconds = time.perf_counter() - start
    if str(solution.status) not in ("Solved", "AlmostSolved"):
        raise ConfigError(f"the minimum-curvature QP cannot be solved (Clarabel: {solution.status}); "
                          f"try a larger kappa_max than {settings.kappa_max:g} 1/m or a smaller margin")
    z = np.asarray(solution.x)
    alpha = z[:n]
    linear = a * z[2 * n:] - b * z[n:2 * n]
    (dx1, mx1), (dy1, my1) = node_derivatives(x + alpha * nx), node_derivatives(y + alpha * ny)
    error = float(np.max(np.abs(_curvature(dx1, dy1, mx1, my1) - linear)))
    return QPStep(alpha, np.column_stack((nx, ny)), seconds, error)


def reference(track: Track, step: float) -> Track:
    """The track's centerline resampled at the QP's spacing, widths alongside."""
    return Track.from_centerline(track.cx, track.cy, track.w_right, track.w_left, name=track.name, spacing=step)


def widths_around(track: Track, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Room to the right and left of points, measured across the track where they project onto it.

    TUM's iteration carries the widths along with the shifts instead; measuring them again
    keeps the bounds true to the track in hairpins, where the line's normals turn away
    from the centerline's (and measured across the track they are never too generous).
    """
    _, s, offset = track.project(x, y)
    ring = np.append(track.cs, track.clength)
    right = np.interp(s, ring, np.append(track.w_right, track.w_right[0])) - offset
    left = np.interp(s, ring, np.append(track.w_left, track.w_left[0])) + offset
    return right, left


def optimise(track: Track, settings: MinCurvSettings = MinCurvSettings(),
             progress: Callable[[int, QPStep, float], None] | None = None) -> MinCurvResult:
    """Iterate the QP from the centerline until the line settles; ``progress`` hears each iteration."""
    line = reference(track, settings.step)
    total, shift, converged = 0.0, math.inf, False
    for iteration in range(1, settings.max_iterations + 1):
        solved = qp_step(line.cx, line.cy, line.w_right, line.w_left, settings)
        total += solved.seconds
        alpha = solved.alpha * min(1.0, iteration / settings.min_iterations)
        shift = float(np.max(np.abs(alpha)))
        if progress is not None:
            progress(iteration, solved, shift)
        x = line.cx + alpha * solved.normals[:, 0]
        y = line.cy + alpha * solved.normals[:, 1]
        right, left = widths_around(track, x, y)
        line = Track.from_centerline(x, y, right, left, name=track.name, spacing=settings.step,
                                     source=f"the minimum-curvature line of {track.name}")
        if iteration >= settings.min_iterations and shift <= settings.tolerance:
            converged = True
            break
    return MinCurvResult(line, iteration, converged, shift, total)
