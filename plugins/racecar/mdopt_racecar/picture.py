"""Replaying a candidate: its trajectory as CSV and the picture of the paper's figures.

The picture shows the track boundaries and centerline, the race line with its control
points, and the driven path coloured by speed.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from .raceline import RaceLine
from .rollout import RolloutResult
from .track import Track

TRAJECTORY = "trajectory.csv"
PICTURE = "race.png"
COLUMNS = ("t", "x", "y", "psi", "v", "beta", "delta", "steer_vel", "accel", "steer_cmd", "speed_cmd")


def replay(settings: Any, params: Any) -> tuple[RaceLine, RolloutResult]:
    """Simulate ``params`` again, recording the whole trajectory."""
    from .system import RacecarEvaluator, controller_for, vehicle_for

    evaluator = RacecarEvaluator(settings)
    line = evaluator.race_line(params)
    result = evaluator.rollout.run(line, controller_for(settings, params), vehicle_for(params), record=True)
    return line, result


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


def speed_path(figure: Any, axes: Any, x: np.ndarray, y: np.ndarray, v: np.ndarray, bar_label: str,
               **style: Any) -> None:
    """The path through (x, y) coloured by the speed v of each segment's start, with a colour bar."""
    from matplotlib.collections import LineCollection

    points = np.column_stack([x, y])
    segments = np.stack([points[:-1], points[1:]], axis=1)
    speeds = LineCollection(segments, cmap="viridis", zorder=4, **style)
    speeds.set_array(v[: len(segments)])
    axes.add_collection(speeds)
    figure.colorbar(speeds, ax=axes, label=bar_label, shrink=0.8)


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
    figure, axes = track_figure(line.track)
    axes.plot(np.append(line.px, line.px[0]), np.append(line.py, line.py[0]), color="tab:blue", lw=0.8,
              label="race line")
    axes.scatter(line.control_points[:, 0], line.control_points[:, 1], s=6, color="tab:orange", zorder=3,
                 label="control points")
    trajectory = result.trajectory
    if trajectory is not None and len(trajectory.t) > 1:
        speed_path(figure, axes, trajectory.x, trajectory.y, trajectory.v, "speed [m/s]", linewidths=2.0)
    return save_figure(figure, axes, path, title)


def describe(result: RolloutResult) -> str:
    if result.finished and result.total_time is not None:
        laps = ", ".join(f"{t:.2f}" for t in result.lap_times)
        return f"{result.total_time:.2f} s (laps {laps})"
    return f"{result.status} at {100 * result.progress:.0f}% of the laps"


def best_artifacts(settings: Any, params: Any, out_dir: str | Path) -> list[str]:
    """Replay a run's best candidate into ``out_dir``: the trajectory CSV and the picture."""
    out = Path(out_dir)
    line, result = replay(settings, params)
    csv_path = write_trajectory(result, out / TRAJECTORY)
    title = f"{line.track.name} · {settings.controller} · {describe(result)}"  # the track driven, not its group
    picture = draw(line, result, out / PICTURE, title)
    return [str(csv_path), str(picture)]
