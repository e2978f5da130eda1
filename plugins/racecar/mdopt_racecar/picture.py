"""A replayed candidate drawn and written: its trajectory as CSV and the picture of the paper's figures.

The picture shows the whole track at its own aspect ratio (asphalt, boundaries, centerline,
the planned race line with its control points) and the driven path coloured by speed with a
colour bar, the lap times, and zooms into the two or three slowest corners of the last lap.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .raceline import RaceLine
from .rollout import RolloutResult
from .track import Track

Window = tuple[tuple[float, float], tuple[float, float]]  # an axes' x and y limits, in metres

TRAJECTORY = "trajectory.csv"
PICTURE = "race.png"
COLUMNS = ("t", "x", "y", "psi", "v", "beta", "delta", "steer_vel", "accel", "steer_cmd", "speed_cmd")


def write_trajectory(result: RolloutResult, path: Path) -> Path:
    trajectory = result.trajectory
    if trajectory is None:
        raise ValueError("the rollout was not recorded")
    n = len(trajectory.t)
    inputs = np.full((n, 4), math.nan)
    inputs[: n - 1] = trajectory.inputs  # the last state has no input after it
    table = np.column_stack([trajectory.t, trajectory.x, trajectory.y, trajectory.psi, trajectory.v,
                             trajectory.beta, trajectory.delta, inputs])
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(COLUMNS)
        writer.writerows([repr(float(v)) for v in row] for row in table)
    return path


def track_figure(track: Track) -> tuple[Any, Any]:
    """A figure with the track's edges and its dashed centerline, to draw a line on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(9, 7), dpi=120)
    for edge in track.boundaries():
        closed = np.vstack([edge, edge[:1]])
        axes.plot(closed[:, 0], closed[:, 1], color="black", lw=1.0)
    axes.plot(np.append(track.cx, track.cx[0]), np.append(track.cy, track.cy[0]), color="0.6", lw=0.7, ls="--",
              label="centerline")
    return figure, axes


def speed_path(figure: Any, axes: Any, x: np.ndarray, y: np.ndarray, v: np.ndarray, bar_label: str | None,
               window: Window | None = None, **style: Any) -> Any:
    """The path through (x, y) coloured by the speed v of each segment's start, with a colour bar
    unless ``bar_label`` is None; the path's collection.

    With a ``window`` (the axes' limits, set by the caller) only the segments that reach into it
    are drawn, and the axes' limits are left alone: a zoom into a corner then draws hundreds of
    the path's thousands of segments.
    """
    from matplotlib.collections import LineCollection

    points = np.column_stack([x, y])
    segments = np.stack([points[:-1], points[1:]], axis=1)
    speed = v[: len(segments)]
    if window is not None:
        (x0, x1), (y0, y1) = window
        margin = _WINDOW_MARGIN * max(x1 - x0, y1 - y0)
        low, high = segments.min(axis=1), segments.max(axis=1)
        near = ((high[:, 0] >= x0 - margin) & (low[:, 0] <= x1 + margin)
                & (high[:, 1] >= y0 - margin) & (low[:, 1] <= y1 + margin))
        segments, speed = segments[near], speed[near]
    speeds = LineCollection(segments, cmap="viridis", zorder=4, **style)
    speeds.set_array(speed)
    axes.add_collection(speeds, autolim=window is None)
    if bar_label is not None:
        figure.colorbar(speeds, ax=axes, label=bar_label, shrink=0.8)
    return speeds


def save_figure(figure: Any, axes: Any, path: Path, title: str) -> Path:
    """Equal axes in metres, the title and legend; written to ``path`` and closed."""
    import matplotlib.pyplot as plt

    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_title(title)
    axes.legend(loc="best", fontsize=8)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


def draw(line: RaceLine, result: RolloutResult, path: Path, title: str) -> Path:
    import matplotlib.pyplot as plt

    figure = race_figure(line, result, title)
    figure.savefig(path)
    plt.close(figure)
    return path


@dataclass(frozen=True)
class Corner:
    """A point zoomed into (a slow corner, or where the car stopped): where, how fast, what it is,
    and half the side of the square shown."""

    label: str
    x: float
    y: float
    speed: float
    half_size: float
    caption: str


def slowest_corners(line: RaceLine, result: RolloutResult, count: int = 3) -> list[Corner]:
    """The ``count`` slowest points of the last lap driven, each at least a few zoom windows apart;
    for a run that did not finish, the one point where it ended.

    The last lap, not the first: the car starts from rest, and the start is no corner.
    """
    trajectory = result.trajectory
    if trajectory is None or len(trajectory.t) < 3:
        return []
    t, v = np.asarray(trajectory.t), np.asarray(trajectory.v)
    half_size = max(_ZOOM_MIN_HALF, _ZOOM_WIDTHS * float(np.mean(line.track.w_right + line.track.w_left)))
    if not result.finished or not result.lap_times:  # no lap to look at: show where it ended instead
        end = Corner("A", float(trajectory.x[-1]), float(trajectory.y[-1]), float(v[-1]), half_size,
                     f"{result.status} here at {v[-1]:.1f} m/s")
        return [end]
    last_lap = t >= t[-1] - result.lap_times[-1]
    corners: list[Corner] = []
    for i in np.flatnonzero(last_lap)[np.argsort(v[last_lap], kind="stable")]:
        x, y = float(trajectory.x[i]), float(trajectory.y[i])
        if all(math.hypot(x - c.x, y - c.y) > 3 * half_size for c in corners):
            corners.append(Corner("ABC"[len(corners)], x, y, float(v[i]), half_size, f"slowest {v[i]:.1f} m/s"))
            if len(corners) == count:
                break
    return corners


def race_figure(line: RaceLine, result: RolloutResult, title: str) -> Any:
    """The figure of ``race.png``: the whole track fitted to its own shape, the driven path
    coloured by speed with a colour bar, the lap times, and zooms into the slowest corners."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    track = line.track
    right, left = track.boundaries()
    corners = slowest_corners(line, result)
    (x0, x1), (y0, y1) = _extent(np.vstack([right, left]))
    for corner in corners:  # the zoom squares stay whole on the map
        x0, x1 = min(x0, corner.x - corner.half_size), max(x1, corner.x + corner.half_size)
        y0, y1 = min(y0, corner.y - corner.half_size), max(y1, corner.y + corner.half_size)
    map_width, map_height = _map_size((y1 - y0) / (x1 - x0))
    zoom_height = map_width / 3 if corners else 0.0
    figure = plt.figure(figsize=(map_width + 1.6, map_height + zoom_height + 0.9), dpi=110, layout="constrained")
    grid = figure.add_gridspec(2 if corners else 1, 3, height_ratios=[map_height, zoom_height] if corners else [1])
    axes = figure.add_subplot(grid[0, :])
    speeds = _draw_track(axes, line, result, right, left, _LINE_WIDTH, ((x0, x1), (y0, y1)))
    axes.set_xlim(x0, x1)
    axes.set_ylim(y0, y1)
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_title(title)
    axes.plot([track.cx[0]], [track.cy[0]], marker="s", color="black", ms=6, zorder=6, ls="none", label="start/finish")
    # The lap times head the legend, which matplotlib places where it hides the least of the track.
    laps = [f"lap {n}: {lap:.2f} s" for n, lap in enumerate(result.lap_times, 1)]
    total = [f"total: {result.total_time:.2f} s"] if result.total_time is not None else [describe(result)]
    legend = axes.legend(loc="best", fontsize=8, framealpha=0.9, title="\n".join(laps + total), title_fontsize=9)
    legend.set_gid("lap-times")
    if speeds is not None:
        figure.colorbar(speeds, ax=axes, label="speed [m/s]", shrink=0.9, pad=0.01)
    for column, corner in enumerate(corners):
        h = corner.half_size
        axes.add_patch(Rectangle((corner.x - h, corner.y - h), 2 * h, 2 * h, fill=False, lw=1.0, ec="crimson",
                                 zorder=7, gid=f"zoom-{corner.label}"))
        # The label goes in the square's corner towards the middle of the map, never off it.
        right_side, upper = corner.x < (x0 + x1) / 2, corner.y < (y0 + y1) / 2
        axes.text(corner.x + (h if right_side else -h), corner.y + (h if upper else -h), corner.label, color="crimson",
                  fontsize=10, weight="bold", ha="left" if right_side else "right", va="bottom" if upper else "top",
                  zorder=7)
        zoom = figure.add_subplot(grid[1, column])
        window = ((corner.x - h, corner.x + h), (corner.y - h, corner.y + h))
        _draw_track(zoom, line, result, right, left, 2 * _LINE_WIDTH, window, None if speeds is None else speeds.norm)
        zoom.plot([corner.x], [corner.y], marker="o", mfc="none", mec="crimson", ms=10, zorder=6)
        zoom.set_xlim(*window[0])
        zoom.set_ylim(*window[1])
        zoom.set_title(f"{corner.label}: {corner.caption}", fontsize=9, color="crimson")
        zoom.tick_params(labelsize=7)
    return figure


_MAP_WIDTH = 9.0  # inches of the whole-track map; its height follows the track's shape...
_MAP_HEIGHTS = (2.5, 11.0)  # ...within these, beyond which the width follows instead
_LINE_WIDTH = 3.0  # points: thick enough to read the speed colour at the track's scale
_ZOOM_MIN_HALF = 6.0  # metres: half the side of a corner's zoom, at least...
_ZOOM_WIDTHS = 3.0  # ...or this many track widths
# a segment is drawn in a window it comes this share of the window's side near: more than the
# round caps of the zooms' path (6 points on about 200 of a side) reach beyond its ends
_WINDOW_MARGIN = 0.05


def _map_size(aspect: float) -> tuple[float, float]:
    """Width and height in inches of a map whose height is ``aspect`` times its width."""
    height = float(np.clip(_MAP_WIDTH * aspect, *_MAP_HEIGHTS))
    return min(height / aspect, 1.5 * _MAP_WIDTH), height


def _extent(points: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
    """The points' bounding box with a small margin, in metres."""
    low, high = points.min(axis=0), points.max(axis=0)
    margin = 0.03 * float(max(high - low))
    return (low[0] - margin, high[0] + margin), (low[1] - margin, high[1] + margin)


def _draw_track(axes: Any, line: RaceLine, result: RolloutResult, right: np.ndarray, left: np.ndarray,
                width: float, window: Window, norm: Any = None) -> Any:
    """Asphalt, boundaries, centerline, race line and the driven path by speed, in axes whose limits will
    be ``window``; the path's collection."""
    from matplotlib.patches import Polygon

    track = line.track
    asphalt = np.vstack([right, right[:1], left[:1], left[::-1]])
    # add_artist, not add_patch: the caller sets the limits, and add_patch's update of them walks the
    # polygon's thousands of vertices one by one in Python (0.2 s an axes)
    axes.add_artist(Polygon(asphalt, closed=True, facecolor="0.9", edgecolor="none", zorder=0))
    for edge in (right, left):
        closed = np.vstack([edge, edge[:1]])
        axes.plot(closed[:, 0], closed[:, 1], color="black", lw=0.8, zorder=1)
    axes.plot(np.append(track.cx, track.cx[0]), np.append(track.cy, track.cy[0]), color="0.55", lw=0.6, ls="--",
              zorder=2, label="centerline")
    axes.plot(np.append(line.px, line.px[0]), np.append(line.py, line.py[0]), color="black", lw=0.6, ls=":",
              zorder=5, label="race line (planned)")
    axes.scatter(line.control_points[:, 0], line.control_points[:, 1], s=8, color="tab:orange", zorder=5,
                 label="control points")
    axes.set_aspect("equal")
    trajectory = result.trajectory
    if trajectory is None or len(trajectory.t) < 2:
        return None
    return speed_path(axes.figure, axes, trajectory.x, trajectory.y, np.asarray(trajectory.v), None, window,
                      linewidths=width, capstyle="round", norm=norm)


def describe(result: RolloutResult) -> str:
    if result.finished and result.total_time is not None:
        laps = ", ".join(f"{t:.2f}" for t in result.lap_times)
        return f"{result.total_time:.2f} s (laps {laps})"
    return f"{result.status} at {100 * result.progress:.0f}% of the laps"


def write_replay(line: RaceLine, result: RolloutResult, controller: str, out_dir: str | Path) -> list[str]:
    """A replayed candidate's trajectory CSV and picture, written into ``out_dir``."""
    out = Path(out_dir)
    csv_path = write_trajectory(result, out / TRAJECTORY)
    title = f"{line.track.name} · {controller} · {describe(result)}"  # the track driven, not its group
    picture = draw(line, result, out / PICTURE, title)
    return [str(csv_path), str(picture)]
