"""The report's figures: convergence, covariance norm and feasible share against evaluations.

Each group is one colour (the Okabe–Ito palette, safe for colour-blind readers; line styles
cycle after its eight colours): the median over the group's seeds as a line, the range
over seeds as a band. The x axis counts evaluations, so different population sizes compare.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from itertools import cycle
from pathlib import Path

import numpy as np

from .analysis import Series

CONVERGENCE = "convergence.png"
COVARIANCE = "covariance_norm.png"
FEASIBLE = "feasible_share.png"
HYPERVOLUME = "hypervolume.png"
#: Okabe & Ito's colour-blind-safe palette (black last, as the other lines are drawn over it).
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#F0E442", "#000000")
STYLES = ("-", "--", ":", "-.")


def styles() -> cycle:
    """(colour, line style) per group, in order."""
    return cycle([(c, s) for s in STYLES for c in PALETTE])


def _stack(runs: Sequence[Series], field: Callable[[Series], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """x (evaluations) and the runs' values, aligned by generation, cut to the shortest run."""
    length = min(len(r.evaluations) for r in runs)
    return runs[0].evaluations[:length], np.vstack([field(r)[:length] for r in runs])


def _over_seeds(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median, min and max over the runs (rows); NaN where no run has a value."""
    with warnings.catch_warnings():  # a generation without a feasible candidate in every seed
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmedian(values, axis=0), np.nanmin(values, axis=0), np.nanmax(values, axis=0)


def _band(axes, x, values, colour, style, label):  # type: ignore[no-untyped-def]
    median, low, high = _over_seeds(values)
    if values.shape[0] > 1:
        axes.fill_between(x, low, high, color=colour, alpha=0.18, lw=0)
    axes.plot(x, median, color=colour, ls=style, lw=1.6, label=label)


def pyplot():  # type: ignore[no-untyped-def]
    """matplotlib's pyplot on the file-only Agg backend, imported when a figure is drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _figure(panels: int, width: float = 7.5):  # type: ignore[no-untyped-def]
    plt = pyplot()
    figure, axes = plt.subplots(1, panels, figsize=(width * panels * 0.75 if panels > 1 else width, 4.6), dpi=110,
                                squeeze=False)
    return plt, figure, list(axes[0])


def _finish(plt, figure, axes, path: Path, title: str) -> Path:  # type: ignore[no-untyped-def]
    handles, labels = axes[0].get_legend_handles_labels()
    columns = 1 if len(labels) <= 8 else 2
    figure.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, ncols=columns,
                  title="median over seeds; band: their range", title_fontsize=8, frameon=False)
    figure.suptitle(title, fontsize=11)
    # Fixed margins, and the legend outside them: "tight" saving finds the box in one extra
    # pass, where tight_layout would take several (layout is most of a report's time).
    figure.subplots_adjust(left=0.08 if len(axes) > 1 else 0.11, right=0.98, bottom=0.12, top=0.86, wspace=0.22)
    figure.savefig(path, bbox_inches="tight")
    plt.close(figure)
    return path


def convergence(groups: Sequence[tuple[str, Sequence[Series]]], path: Path, ylabel: str) -> Path:
    """Best so far, and each generation's feasible mean ± std, against evaluations."""
    plt, figure, (best_axes, mean_axes) = _figure(2)
    for (label, runs), (colour, style) in zip(groups, styles()):
        x, best = _stack(runs, lambda s: s.best)
        _band(best_axes, x, best, colour, style, label)
        x, mean = _stack(runs, lambda s: s.mean)
        _, std = _stack(runs, lambda s: s.std)
        centre, spread = _over_seeds(mean)[0], _over_seeds(std)[0]
        mean_axes.fill_between(x, centre - spread, centre + spread, color=colour, alpha=0.15, lw=0)
        mean_axes.plot(x, centre, color=colour, ls=style, lw=1.2)
    best_axes.set_title("best so far", fontsize=10)
    mean_axes.set_title("each generation's feasible candidates: mean ± std", fontsize=10)
    for axes in (best_axes, mean_axes):
        axes.set_xlabel("evaluations")
        axes.set_ylabel(ylabel)
        axes.grid(alpha=0.3)
    return _finish(plt, figure, [best_axes, mean_axes], path, "Convergence")


def covariance_norm(groups: Sequence[tuple[str, Sequence[Series]]], path: Path) -> Path:
    """The Frobenius norm of each generation's candidates' covariance in the normalised space."""
    plt, figure, (axes,) = _figure(1)
    for (label, runs), (colour, style) in zip(groups, styles()):
        x, values = _stack(runs, lambda s: s.cov_norm)
        _band(axes, x, values, colour, style, label)
    axes.set_yscale("log")
    axes.set_xlabel("evaluations")
    axes.set_ylabel("‖covariance‖ of the generation (normalised space)")
    axes.grid(alpha=0.3)
    return _finish(plt, figure, [axes], path, "Convergence of the population")


def feasible_share(groups: Sequence[tuple[str, Sequence[Series]]], path: Path) -> Path:
    plt, figure, (axes,) = _figure(1)
    for (label, runs), (colour, style) in zip(groups, styles()):
        x, values = _stack(runs, lambda s: s.feasible_share)
        _band(axes, x, 100 * values, colour, style, label)
    axes.set_ylim(-2, 102)
    axes.set_xlabel("evaluations")
    axes.set_ylabel("feasible candidates of the generation [%]")
    axes.grid(alpha=0.3)
    return _finish(plt, figure, [axes], path, "Feasible share per generation")


def hypervolume(groups: Sequence[tuple[str, Sequence[Series]]], path: Path) -> Path:
    """The hypervolume of each run's front after each generation, with the run's own reference point."""
    plt, figure, (axes,) = _figure(1)
    for (label, runs), (colour, style) in zip(groups, styles()):
        x, values = _stack(runs, lambda s: s.hypervolume)
        if np.isfinite(values).any():
            _band(axes, x, values, colour, style, label)
    axes.set_xlabel("evaluations")
    axes.set_ylabel("hypervolume of the front so far")
    axes.grid(alpha=0.3)
    return _finish(plt, figure, [axes], path, "Hypervolume per generation (each run's own reference point)")
