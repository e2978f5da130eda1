"""The path a controller follows, and the nearest-point search on a closed polyline.

A path is a closed line resampled uniformly by arc length (first point not repeated).
:class:`RacePath` checks and packs it into one (8, n) float64 array whose rows the
kernels read by the ``P_*`` constants. The search kernels work on any packed closed line
whose first four rows are x, y and the unit tangent (the rollout packs the track
centerline the same way).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from mdopt import ConfigError

from ..per_step import per_step

# Rows shared by every packed closed line (race line or track centerline), so one
# search kernel serves both: position and unit tangent.
LINE_X = 0
LINE_Y = 1
LINE_TX = 2
LINE_TY = 3

# Rows of RacePath.packed.
P_X = LINE_X
P_Y = LINE_Y
P_COS = LINE_TX  # cos and sin of the heading: the tangent
P_SIN = LINE_TY
P_PSI = 4  # heading, rad, CCW from +x
P_KAPPA = 5  # curvature, 1/m, positive turning left
P_S = 6  # arc length from the first point, m
P_V = 7  # speed profile, m/s
N_PATH_ROWS = 8


@per_step
def wrap_angle(a):
    """Angle wrapped to (-pi, pi]."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)


@per_step
def nearest_full(line, x, y):
    """Index of the line point nearest to (x, y), by a full scan (to start the local search)."""
    best_i = 0
    best = math.inf
    for i in range(line.shape[1]):
        d = (line[LINE_X, i] - x) ** 2 + (line[LINE_Y, i] - y) ** 2
        if d < best:
            best = d
            best_i = i
    return best_i


@per_step
def nearest_local(line, inv_spacing, i0, x, y):
    """Index of the line point nearest to (x, y), searched locally from the previous index i0.

    Jumps by the projection of (x, y) on i0's tangent (exact for a uniformly spaced
    straight line), checks both neighbours and descends along the line while the
    distance falls, so the cost barely grows with the car's speed.
    """
    n = line.shape[1]
    t = ((x - line[LINE_X, i0]) * line[LINE_TX, i0] + (y - line[LINE_Y, i0]) * line[LINE_TY, i0]) * inv_spacing
    if not abs(t) < 0.25 * n:  # far off (or NaN): no jump
        t = 0.0
    i = i0 + int(math.floor(t + 0.5))
    if i >= n:
        i -= n
    elif i < 0:
        i += n
    best = (line[LINE_X, i] - x) ** 2 + (line[LINE_Y, i] - y) ** 2
    j = i + 1 if i + 1 < n else 0
    d = (line[LINE_X, j] - x) ** 2 + (line[LINE_Y, j] - y) ** 2
    direction = 1
    if d >= best:
        j = i - 1 if i > 0 else n - 1
        d = (line[LINE_X, j] - x) ** 2 + (line[LINE_Y, j] - y) ** 2
        direction = -1
        if d >= best:
            return i
    for _ in range(n):
        best = d
        i = j
        j += direction
        if j >= n:
            j = 0
        elif j < 0:
            j = n - 1
        d = (line[LINE_X, j] - x) ** 2 + (line[LINE_Y, j] - y) ** 2
        if d >= best:
            break
    return i


def check_closed_line(kind: str, arrays: dict[str, np.ndarray], length: float) -> None:
    """Raise a ConfigError unless the arrays describe one closed line of the given length."""
    sizes = {name: a.shape for name, a in arrays.items()}
    n = next(iter(arrays.values())).shape[0]
    if any(len(s) != 1 or s[0] != n for s in sizes.values()):
        raise ConfigError(f"{kind} arrays must be 1-D of one length, got shapes {sizes}")
    if n < 4:
        raise ConfigError(f"{kind} needs at least 4 points, got {n}")
    for name, a in arrays.items():
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"{kind} array {name} contains NaN or infinite values")
    if not (math.isfinite(length) and length > 0.0):
        raise ConfigError(f"{kind} length must be > 0, got {length!r}")


@njit(cache=True)
def _pack(px, py, ppsi, pkappa, ps, pv, length, packed):  # type: ignore[no-untyped-def]
    # RacePath's work on arrays of one length, in one pass: the packed rows (P_*), the longest
    # chord (closing one included, as math.hypot of the differences to the next point), and
    # whether all that RacePath's checks ask holds: every value and the length finite, the
    # length positive, ps from 0 rising strictly below the length. Returns (holds, chord).
    n = px.shape[0]
    holds = math.isfinite(length) and length > 0.0 and ps[0] == 0.0 and ps[n - 1] < length
    longest = 0.0
    for i in range(n):
        psi = ppsi[i]
        packed[P_X, i] = px[i]
        packed[P_Y, i] = py[i]
        packed[P_COS, i] = math.cos(psi)
        packed[P_SIN, i] = math.sin(psi)
        packed[P_PSI, i] = psi
        packed[P_KAPPA, i] = pkappa[i]
        packed[P_S, i] = ps[i]
        packed[P_V, i] = pv[i]
        j = i + 1 if i + 1 < n else 0
        longest = max(longest, math.hypot(px[j] - px[i], py[j] - py[i]))
        if not (math.isfinite(px[i]) and math.isfinite(py[i]) and math.isfinite(psi)
                and math.isfinite(pkappa[i]) and math.isfinite(ps[i]) and math.isfinite(pv[i])):
            holds = False
        if i > 0 and not ps[i] > ps[i - 1]:
            holds = False
    return holds, longest


class PathView(NamedTuple):
    """A race path as the rollout kernel reads it: the packed rows and their spacing."""

    rows: np.ndarray  # (N_PATH_ROWS, n), rows P_*
    inv_spacing: float  # points per metre
    max_chord: float  # longest segment, m, the closing one included


@dataclass(frozen=True, eq=False)
class RacePath:
    """The race line the controllers follow: positions, heading, curvature, arc length, speed.

    Every field array is a float64, C-contiguous, read-only copy. ``packed`` (rows ``P_*``),
    ``max_chord`` (longest segment, closing one included) and ``inv_spacing`` (points per
    metre) are derived once, on construction, for the kernels.
    """

    px: np.ndarray
    py: np.ndarray
    ppsi: np.ndarray
    pkappa: np.ndarray
    ps: np.ndarray
    pv: np.ndarray
    plength: float
    packed: np.ndarray = field(init=False, repr=False)
    max_chord: float = field(init=False, repr=False)
    inv_spacing: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        names = ("px", "py", "ppsi", "pkappa", "ps", "pv")
        arrays = {name: read_only(getattr(self, name)) for name in names}
        length = float(self.plength)
        n = arrays["px"].shape[0] if arrays["px"].ndim == 1 else 0
        shaped = n >= 4 and all(a.shape == (n,) for a in arrays.values())
        packed = np.empty((N_PATH_ROWS, n))
        holds, longest = _pack(*arrays.values(), length, packed) if shaped else (False, 0.0)
        if not holds:  # say what is wrong; the usual case skips the checks one by one
            check_closed_line("race line", arrays, length)
            if np.any(np.diff(arrays["ps"]) <= 0.0) or arrays["ps"][0] != 0.0 or arrays["ps"][-1] >= length:
                raise ConfigError("race line ps must start at 0 and increase strictly below plength")
        for name in names:
            object.__setattr__(self, name, arrays[name])
        object.__setattr__(self, "plength", length)
        object.__setattr__(self, "packed", packed)
        object.__setattr__(self, "max_chord", float(longest))
        object.__setattr__(self, "inv_spacing", n / length)

    @property
    def view(self) -> PathView:
        """The path as the rollout kernel takes it."""
        return PathView(self.packed, self.inv_spacing, self.max_chord)


def read_only(value: object) -> np.ndarray:
    """A float64, C-contiguous copy of ``value`` that cannot be written to."""
    array = np.array(value, dtype=np.float64, order="C")
    array.flags.writeable = False
    return array
