"""The convergence plot: each generation's feasible objectives (mean and std) and the best so
far above, the share of feasible candidates per generation below.

A generation with no feasible candidate has no mean to draw: it is shaded and named in the
legend, so the gap in the curve is explained, and marked with a red cross at zero below.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .stats import GenerationStats

NO_FEASIBLE = "no-feasible"  # gid of the shading over a generation without a feasible candidate
FEASIBLE_SHARE = "feasible-share"  # gid of the bars of each generation's feasible share


def convergence_plot(stats: Sequence[GenerationStats], path: Path, title: str, ylabel: str) -> Path:
    import matplotlib.pyplot as plt

    figure = convergence_figure(stats, title, ylabel)
    figure.savefig(path)
    plt.close(figure)
    return path


def convergence_figure(stats: Sequence[GenerationStats], title: str, ylabel: str) -> Any:
    """The figure of ``convergence.png``: objective panel above, feasible-share panel below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    generation = np.array([s.generation for s in stats])
    mean = np.array([s.mean for s in stats])
    std = np.array([s.std for s in stats])
    best = np.array([s.best for s in stats])
    size = np.array([s.n_feasible + s.n_infeasible for s in stats])
    share = np.array([s.n_feasible for s in stats]) / np.maximum(size, 1)
    none = np.array([s.n_feasible == 0 for s in stats])
    figure, (axes, below) = plt.subplots(
        2, 1, figsize=(7, 5), dpi=110, sharex=True, gridspec_kw={"height_ratios": [3, 1]}, layout="constrained"
    )
    for start, stop in _runs(generation[none]):
        for panel in (axes, below):
            panel.axvspan(start - 0.5, stop + 0.5, color="tab:red", alpha=0.15, lw=0, gid=NO_FEASIBLE,
                          label="no feasible candidate" if start == generation[none][0] else None)
    axes.fill_between(generation, mean - std, mean + std, alpha=0.25, label="mean ± std (feasible)")
    axes.plot(generation, mean, lw=1.2, marker="." if len(stats) <= 60 else None, label="mean")
    axes.plot(generation, best, lw=2.0, color="black", label="best so far")
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    _bars(below, generation, 100 * share, width=0.8, color="tab:green", gid=FEASIBLE_SHARE)
    below.plot(generation[none], np.zeros(none.sum()), ls="none", marker="x", color="tab:red", clip_on=False)
    below.set_ylim(0, 105)
    below.set_ylabel("feasible [%]")
    below.set_xlabel("generation")
    below.xaxis.set_major_locator(MaxNLocator(integer=True))
    below.grid(alpha=0.3, axis="y")
    return figure


def _bars(axes: Any, x: np.ndarray, heights: np.ndarray, *, width: float, color: str, gid: str) -> None:
    """Bars from zero as one artist: as many Rectangle patches (one a generation) took a long
    run's plot 0.3 s to lay out and draw, and the picture is the same to the pixel."""
    from matplotlib.collections import PolyCollection

    left, right, zero = x - width / 2, x + width / 2, np.zeros_like(heights)
    corners = [(left, zero), (left, heights), (right, heights), (right, zero)]
    axes.add_collection(PolyCollection(np.stack([np.column_stack(c) for c in corners], axis=1),
                                       facecolors=color, linewidths=0, gid=gid))


def _runs(values: np.ndarray) -> list[tuple[int, int]]:
    """Consecutive integers in sorted ``values`` as (first, last) pairs: one shading for each."""
    runs: list[tuple[int, int]] = []
    for value in values.tolist():
        if runs and value == runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], value)
        else:
            runs.append((value, value))
    return runs
