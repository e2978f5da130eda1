"""convergence.png: a generation without a feasible candidate is marked, and every
generation's feasible share is drawn (checked on the figure's own artists)."""

from __future__ import annotations

import math

import numpy as np

from mdopt.plot import FEASIBLE_SHARE, NO_FEASIBLE, convergence_figure
from mdopt.stats import GenerationStats


def _generation(number: int, feasible: int, size: int = 8, best: float = 1.0) -> GenerationStats:
    mean = math.nan if feasible == 0 else 2.0 + number
    return GenerationStats(
        generation=number, evaluations=size * (number + 1), best=best, mean=mean,
        std=math.nan if feasible == 0 else 0.5, min=mean, n_feasible=feasible, n_infeasible=size - feasible,
        n_failed=0, cov_norm=0.1, elapsed=float(number),
    )


def _spans(axes) -> list[tuple[float, float]]:
    return sorted((p.get_x(), p.get_x() + p.get_width()) for p in axes.patches if p.get_gid() == NO_FEASIBLE)


def test_generations_without_a_feasible_candidate_are_shaded_named_and_their_share_is_drawn():
    feasible = [0, 6, 8, 0, 0, 4]
    stats = [_generation(g, f, best=math.nan if g == 0 else 1.0) for g, f in enumerate(feasible)]
    figure = convergence_figure(stats, "title", "objective")
    objective, share = figure.axes
    # generation 0 alone and generations 3-4 together, on both panels
    assert _spans(objective) == _spans(share) == [(-0.5, 0.5), (2.5, 4.5)]
    labels = objective.get_legend_handles_labels()[1]
    assert labels.count("no feasible candidate") == 1
    (bars,) = [c for c in share.collections if c.get_gid() == FEASIBLE_SHARE]
    boxes = [(*path.vertices.min(axis=0), *path.vertices.max(axis=0)) for path in bars.get_paths()]
    assert [tuple(round(v, 6) for v in box) for box in boxes] == [
        (g - 0.4, 0.0, g + 0.4, round(100 * f / 8, 6)) for g, f in enumerate(feasible)]
    (crosses,) = [line for line in share.lines if line.get_marker() == "x"]
    assert list(crosses.get_xdata()) == [0, 3, 4] and not np.any(crosses.get_ydata())
    assert share.get_ylabel() == "feasible [%]"


def test_a_run_feasible_throughout_has_no_marks():
    figure = convergence_figure([_generation(g, 8) for g in range(4)], "title", "objective")
    assert all(not _spans(axes) for axes in figure.axes)
    assert "no feasible candidate" not in figure.axes[0].get_legend_handles_labels()[1]
