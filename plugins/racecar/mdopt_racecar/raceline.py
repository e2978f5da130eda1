"""The race line: the decision subspace, N lateral offsets turned into a smooth closed path with speeds.

Control point i sits on centerline sample ``round(i n / N)`` (so the control points are
evenly spaced along the centerline, to within half a sample) and is shifted along the
right-pointing normal by ``offsets[i] * (w_right + w_left) / 2`` of that sample. With the
paper's ``offsets[i]`` in [-0.5, 0.5] the shift reaches half the half-width either side;
all zeros give the centerline's own samples. A periodic quintic interpolating spline
(the paper's choice; chord-length parameter) through the control points is resampled at
uniform arc length, with heading and curvature from its analytic derivatives.

Building raises only for malformed input (a wrong shape, NaN). A bad candidate builds
fine, and :meth:`RaceLine.validate` says in a reason string whether the line leaves the
track, runs backwards (which is how a loop or a self-intersection shows up) or bends
absurdly, so the evaluator can mark it infeasible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from numbers import Real

import numpy as np
from numba import njit
from scipy.interpolate import splev, splprep

from mdopt import ConfigError

from .speed_profile import SpeedParams, speed_profile
from .track import DEFAULT_SPACING, Track
from .track_geometry import resample_closed

#: Control points per lap in the paper's code: 100 on Spielberg (110 on Monza).
DEFAULT_CONTROL_POINTS = 100
DEGREE = 5


@dataclass(frozen=True)
class RaceLineLimits:
    """What :meth:`RaceLine.validate` accepts."""

    margin: float = 0.0  # m the line must keep clear of each boundary (half the car's width, say)
    max_curvature: float = 2.0  # 1/m; anything tighter (radius below 0.5 m) is taken as a broken spline

    def __post_init__(self) -> None:
        if not (isinstance(self.margin, Real) and math.isfinite(self.margin) and self.margin >= 0):
            raise ConfigError(f"RaceLineLimits.margin must be a non-negative number of metres, got {self.margin!r}")
        if not (isinstance(self.max_curvature, Real) and self.max_curvature > 0):
            raise ConfigError(f"RaceLineLimits.max_curvature must be positive (1/m), got {self.max_curvature!r}")


@njit(cache=True)
def _horner(breaks, centers, derivs, t, nu):  # type: ignore[no-untyped-def]
    # derivs[nu][k, j] is the k-th Taylor coefficient of the nu-th derivative of piece j.
    coef = derivs[nu]
    top = coef.shape[0] - 1
    pieces = breaks.shape[0] - 1
    out = np.empty((t.shape[0], 2))
    j = 0
    for q in range(t.shape[0]):
        if t[q] < breaks[j] or t[q] >= breaks[j + 1]:  # t is usually sorted: walk, else search
            j = min(max(np.searchsorted(breaks, t[q], side="right") - 1, 0), pieces - 1)
        d = t[q] - centers[j]
        x, y = coef[top, j, 0], coef[top, j, 1]
        for k in range(top - 1, -1, -1):
            x = x * d + coef[k, j, 0]
            y = y * d + coef[k, j, 1]
        out[q, 0], out[q, 1] = x, y
    return out


class _Piecewise:
    """A piecewise polynomial plane curve, evaluated with a jitted Horner's rule.

    ``coef[k, j]`` is the k-th Taylor coefficient of piece j about ``centers[j]``; the
    piece spans ``breaks[j]`` to ``breaks[j + 1]``. This is several times faster on a few
    thousand points than calling the B-spline itself.
    """

    def __init__(self, breaks: np.ndarray, centers: np.ndarray, coef: np.ndarray) -> None:
        self.breaks, self.centers = breaks, centers
        degree = coef.shape[0] - 1
        derivs = []
        for nu in range(3):
            scale = np.array([math.factorial(k) / math.factorial(k - nu) for k in range(nu, degree + 1)])
            derivs.append(np.ascontiguousarray(coef[nu:] * scale[:, None, None]))
        self.derivs = tuple(derivs)

    def __call__(self, t: np.ndarray, nu: int) -> np.ndarray:
        return _horner(self.breaks, self.centers, self.derivs, np.ascontiguousarray(t, dtype=np.float64), nu)


def control_indices(track: Track, n: int) -> np.ndarray:
    """The centerline samples the n control points sit on."""
    return np.round(np.arange(n) * (track.n_points / n)).astype(np.int64) % track.n_points


def _spline(points: np.ndarray) -> tuple[_Piecewise, float]:
    """The periodic quintic interpolating spline through closed-loop points, and its period."""
    closed = np.vstack((points, points[:1]))
    chord = np.maximum(np.hypot(*np.diff(closed, axis=0).T), 1e-9)
    u = np.concatenate(([0.0], np.cumsum(chord)))
    # FITPACK's periodic interpolation (s=0) is the same spline as make_interp_spline's
    # periodic one, without its dense LAPACK solves, which cost milliseconds when BLAS
    # threads compete with other workers.
    tck, _ = splprep([closed[:, 0], closed[:, 1]], u=u, k=DEGREE, s=0.0, per=1, quiet=1)
    # Taylor coefficients about each piece's midpoint, clear of the knots where the
    # fifth derivative jumps.
    mid = 0.5 * (u[:-1] + u[1:])
    coef = np.stack([np.column_stack(splev(mid, tck, der=nu)) / math.factorial(nu) for nu in range(DEGREE + 1)])
    return _Piecewise(u, mid, coef), float(u[-1])


@dataclass(frozen=True, eq=False, repr=False)
class RaceLine:
    """A closed race line sampled uniformly by arc length, with a target speed at each point.

    ``px, py`` (m), ``ppsi`` (rad, wrapped to (-pi, pi]), ``pkappa`` (1/m, positive left),
    ``ps`` (arc length, ``ps[0] = 0`` at control point 0), ``pv`` (m/s); ``plength`` closes
    the lap. ``control_points`` (N, 2) and ``offsets`` (N,) are what it was built from.
    """

    px: np.ndarray
    py: np.ndarray
    ppsi: np.ndarray
    pkappa: np.ndarray
    ps: np.ndarray
    pv: np.ndarray
    plength: float
    control_points: np.ndarray
    offsets: np.ndarray
    track: Track = field(repr=False)

    def __post_init__(self) -> None:
        for key in ("px", "py", "ppsi", "pkappa", "ps", "pv", "control_points", "offsets"):
            array = np.array(getattr(self, key), dtype=np.float64, order="C")  # own copy: made read-only
            array.flags.writeable = False
            object.__setattr__(self, key, array)
        object.__setattr__(self, "plength", float(self.plength))

    @classmethod
    def build(cls, track: Track, offsets: np.ndarray, *, speed: SpeedParams,
              spacing: float = DEFAULT_SPACING) -> "RaceLine":
        """The race line through ``len(offsets)`` control points, with the speed profile ``speed``."""
        p = np.asarray(offsets, dtype=float)
        if p.ndim != 1 or len(p) <= DEGREE or len(p) > track.n_points // 2:
            raise ConfigError(
                f"race line offsets must be a 1-D array of {DEGREE + 1} to {track.n_points // 2} values, "
                f"got shape {p.shape}"
            )
        if not np.all(np.isfinite(p)):
            raise ConfigError("race line offsets must be finite numbers")
        if not (isinstance(spacing, Real) and math.isfinite(spacing) and spacing > 0):
            raise ConfigError(f"race line spacing must be a positive number of metres, got {spacing!r}")
        idx = control_indices(track, len(p))
        shift = p * 0.5 * (track.w_right[idx] + track.w_left[idx])
        points = np.column_stack((track.cx[idx] + shift * track.nx[idx], track.cy[idx] + shift * track.ny[idx]))
        curve, period = _spline(points)
        line = resample_closed(curve, period, spacing)
        n = len(line.x)
        ds = line.length / n
        return cls(
            px=line.x, py=line.y, ppsi=line.psi, pkappa=line.kappa, ps=np.arange(n) * ds,
            pv=speed_profile(line.kappa, ds, speed), plength=line.length, control_points=points, offsets=p, track=track,
        )

    def __repr__(self) -> str:
        return f"RaceLine({len(self.offsets)} control points, {len(self.px)} points, {self.plength:.1f} m)"

    @property
    def spacing(self) -> float:
        """Arc length between consecutive points, m."""
        return self.plength / len(self.px)

    def with_speed(self, speed: SpeedParams) -> "RaceLine":
        """The same line with another speed profile (the geometry is reused)."""
        return replace(self, pv=speed_profile(self.pkappa, self.spacing, speed))

    def validate(self, limits: RaceLineLimits = RaceLineLimits()) -> str:
        """Why this line cannot be raced, or "" if it can."""
        if not (np.all(np.isfinite(self.px)) and np.all(np.isfinite(self.py)) and np.all(np.isfinite(self.pkappa))):
            return "race line has non-finite points"
        worst = int(np.argmax(np.abs(self.pkappa)))
        if abs(self.pkappa[worst]) > limits.max_curvature:
            return (f"race line curvature {abs(self.pkappa[worst]):.2f} 1/m at s={self.ps[worst]:.1f} m "
                    f"exceeds {limits.max_curvature:g} 1/m")
        track = self.track
        _, s, offset = track.project_path(self.px, self.py)
        ring_s = np.append(track.cs, track.clength)
        right = np.interp(s, ring_s, np.append(track.w_right, track.w_right[0])) - limits.margin
        left = np.interp(s, ring_s, np.append(track.w_left, track.w_left[0])) - limits.margin
        excess = np.maximum(offset - right, -offset - left)
        out = int(np.argmax(excess))
        if excess[out] > 0:
            side = "right" if offset[out] > 0 else "left"
            return (f"race line leaves the track on the {side} at s={self.ps[out]:.1f} m "
                    f"(offset {abs(offset[out]):.2f} m, limit {abs(offset[out]) - excess[out]:.2f} m)")
        # Inside a track whose corridor does not overlap itself, a line that always moves
        # forward along the centerline cannot cross itself; one that ever moves back can.
        step = np.diff(np.append(s, s[0]))
        step = np.mod(step + 0.5 * track.clength, track.clength) - 0.5 * track.clength
        back = int(np.argmin(step))
        if step[back] <= 0:
            return f"race line runs backwards (loops or crosses itself) at s={self.ps[back]:.1f} m"
        laps = float(np.sum(step)) / track.clength
        if abs(laps - 1.0) > 0.5:
            return f"race line goes round the track {laps:.0f} times instead of once"
        return ""

    @property
    def is_valid(self) -> bool:
        """Whether :meth:`validate` with the default limits finds nothing wrong."""
        return self.validate() == ""
