"""Plane-curve helpers shared by tracks and race lines.

Arc-length resampling of a parametric closed curve, self-intersection of a closed
polyline, signed area, angle wrapping, and jitted kernels for the chords of a closed
polyline and the projection of an ordered path onto one. Nothing here knows what a track is.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

#: ``curve(t, nu)`` returns the ``nu``-th derivative of a plane curve at parameters ``t``, shape (m, 2).
Curve = Callable[[np.ndarray, int], np.ndarray]


@dataclass(frozen=True, eq=False)
class Sampled:
    """A closed curve sampled uniformly by arc length (first point not repeated)."""

    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray  # heading, rad, CCW from +x, wrapped to (-pi, pi]
    kappa: np.ndarray  # curvature, 1/m, positive turning left
    length: float  # closed length, m
    t: np.ndarray  # curve parameter of each sample


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


def point_count(length: float, spacing: float) -> int:
    """How many uniform samples of about ``spacing`` a closed curve of ``length`` gets."""
    return max(4, int(round(length / spacing)))


def resample_closed(curve: Curve, period: float, spacing: float) -> Sampled:
    """Sample a periodic curve on ``[0, period)`` at uniform arc length, heading and curvature exact.

    Arc length is integrated with Simpson's rule on a grid twice as fine as the output, and
    the parameter at each target arc length is found by cubic Hermite interpolation of t(s)
    (its slope dt/ds = 1/|r'| is known at the nodes), so the output spacing is uniform to
    far below a millimetre without a root-finding loop.
    """
    nodes = point_count(period, spacing)  # the parameter is close to arc length for our curves
    t = np.linspace(0.0, period, 2 * nodes + 1)
    speed = np.hypot(*curve(t, 1).T)
    h = t[1] - t[0]
    pieces = (h / 3.0) * (speed[0:-1:2] + 4.0 * speed[1::2] + speed[2::2])
    s_nodes = np.concatenate(([0.0], np.cumsum(pieces)))
    t_nodes, v_nodes = t[::2], speed[::2]
    length = float(s_nodes[-1])

    n = point_count(length, spacing)
    s = np.arange(n) * (length / n)
    k = np.clip(np.searchsorted(s_nodes, s, side="right") - 1, 0, len(s_nodes) - 2)
    ds = s_nodes[k + 1] - s_nodes[k]
    u = (s - s_nodes[k]) / ds
    # Hermite basis on t(s), slopes dt/ds = 1/|r'| scaled to the interval.
    h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
    h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
    tq = h00 * t_nodes[k] + h10 * ds / v_nodes[k] + h01 * t_nodes[k + 1] + h11 * ds / v_nodes[k + 1]

    r, d1, d2 = curve(tq, 0), curve(tq, 1), curve(tq, 2)
    speed_q = np.hypot(d1[:, 0], d1[:, 1])
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed_q**3
    psi = wrap_angle(np.arctan2(d1[:, 1], d1[:, 0]))
    return Sampled(x=r[:, 0].copy(), y=r[:, 1].copy(), psi=psi, kappa=kappa, length=length, t=tq)


@njit(cache=True)
def fast_mod(y, period):  # type: ignore[no-untyped-def]
    """``y % period`` (period > 0) for jitted code, without the slow ``fmod`` when y already lies
    in [0, period), where the remainder is y itself: the same bits, but for the sign of a zero."""
    return y if 0.0 <= y < period else y % period


@njit(cache=True)
def closed_chords(x, y):  # type: ignore[no-untyped-def]
    """Length of each segment of a closed polyline, the closing one last: ``hypot`` of the
    differences to the next point, as ``np.hypot(np.diff(np.append(x, x[0])), ...)`` gives them."""
    n = x.shape[0]
    out = np.empty(n)
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        out[i] = math.hypot(x[j] - x[i], y[j] - y[i])
    return out


@njit(cache=True)
def closed_arc_length(x, y):  # type: ignore[no-untyped-def]
    """(length along the closed polyline at each point, from 0; the closed length), summed in
    order as ``np.cumsum`` of :func:`closed_chords` sums them."""
    chords = closed_chords(x, y)
    n = x.shape[0]
    s = np.empty(n)
    s[0] = 0.0
    for i in range(1, n):
        s[i] = s[i - 1] + chords[i - 1]
    return s, s[n - 1] + chords[n - 1]


def signed_area(x: np.ndarray, y: np.ndarray) -> float:
    """Shoelace area of a closed polygon: positive when it runs counterclockwise."""
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _orient(ax, ay, bx, by, cx, cy):  # type: ignore[no-untyped-def]
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def self_intersection(x: np.ndarray, y: np.ndarray) -> tuple[int, int] | None:
    """The first pair of crossing segments of a closed polyline, or None if it is simple.

    Two segments can only cross if their midpoints lie within the longest segment's length
    of each other, so a KD-tree pair query on the midpoints gives all candidates in
    O(n log n); the candidates are then tested together with orientation signs.
    """
    n = len(x)
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    mid = np.column_stack(((x + x2) * 0.5, (y + y2) * 0.5))
    reach = float(np.max(np.hypot(x2 - x, y2 - y))) * (1.0 + 1e-9)
    pairs = cKDTree(mid).query_pairs(reach, output_type="ndarray")
    if len(pairs) == 0:
        return None
    i, j = pairs[:, 0], pairs[:, 1]
    gap = np.abs(i - j)
    keep = (gap != 1) & (gap != n - 1)  # neighbours share an endpoint
    i, j = i[keep], j[keep]
    d1 = _orient(x[i], y[i], x2[i], y2[i], x[j], y[j])
    d2 = _orient(x[i], y[i], x2[i], y2[i], x2[j], y2[j])
    d3 = _orient(x[j], y[j], x2[j], y2[j], x[i], y[i])
    d4 = _orient(x[j], y[j], x2[j], y2[j], x2[i], y2[i])
    cross = (d1 * d2 <= 0) & (d3 * d4 <= 0) & ~((d1 == 0) & (d2 == 0))
    if not np.any(cross):
        return None
    first = int(np.argmax(cross))
    a, b = int(i[first]), int(j[first])
    return (min(a, b), max(a, b))


@njit(cache=True)
def _nearest_segment(cx, cy, start, qx, qy):  # type: ignore[no-untyped-def]
    # Projection onto the segment from vertex `start` to the next: (t, squared distance, offset right).
    end = start + 1 if start + 1 < cx.shape[0] else 0
    ex, ey = cx[end] - cx[start], cy[end] - cy[start]
    rx, ry = qx - cx[start], qy - cy[start]
    t = min(1.0, max(0.0, (rx * ex + ry * ey) / (ex * ex + ey * ey)))
    dx, dy = rx - t * ex, ry - t * ey
    return t, dx * dx + dy * dy, (dx * ey - dy * ex) / math.sqrt(ex * ex + ey * ey)


@njit(cache=True)
def walk_projection(cx, cy, cs, length, qx, qy, window):  # type: ignore[no-untyped-def]
    """Project an ordered path onto a closed polyline: (segment index, s, offset right) per point.

    The first point is matched against every vertex; each later one by walking from the
    previous match towards the nearer neighbour while the distance falls, at most
    ``window`` vertices, which follows a path that moves a little at a time along the
    polyline and never jumps to a distant part of it that happens to be close.
    """
    n, m = cx.shape[0], qx.shape[0]
    spacing = length / n
    index = np.empty(m, np.int64)
    s = np.empty(m)
    offset = np.empty(m)
    prev = -1
    for k in range(m):
        x, y = qx[k], qy[k]
        if prev < 0:
            best, best_d = 0, np.inf
            for v in range(n):
                d = (cx[v] - x) ** 2 + (cy[v] - y) ** 2
                if d < best_d:
                    best, best_d = v, d
        else:
            best = prev
            best_d = (cx[best] - x) ** 2 + (cy[best] - y) ** 2
            for direction in (1, -1):
                moved = False
                for _ in range(window):
                    v = best + direction  # wrapped by hand: an integer % is slow in a loop this short
                    if v == n:
                        v = 0
                    elif v < 0:
                        v = n - 1
                    d = (cx[v] - x) ** 2 + (cy[v] - y) ** 2
                    if d >= best_d:
                        break
                    best, best_d, moved = v, d, True
                if moved:
                    break
        prev = best
        before = best - 1 if best > 0 else n - 1
        t0, d0, o0 = _nearest_segment(cx, cy, before, x, y)
        t1, d1, o1 = _nearest_segment(cx, cy, best, x, y)
        if d1 <= d0:
            index[k], s[k], offset[k] = best, cs[best] + t1 * spacing, o1
        else:
            index[k], s[k], offset[k] = before, cs[before] + t0 * spacing, o0
        if s[k] >= length:
            s[k] -= length
    return index, s, offset
