"""The Pareto fronts of a report's multi-objective groups in one figure.

Two objectives: one plane, each group's front as a staircase of markers in the group's
colour (and its own marker shape, so the groups part without colour too) over its
dominated feasible candidates, faint. Three or more: a scatter matrix of the fronts' members
(the dominated omitted, they would hide the fronts), each objective's members as a
histogram on the diagonal.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..objectives import OBJECTIVE
from .figures import pyplot
from .fronts import GroupFront

FRONTS = "pareto_fronts.png"
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<")


def fronts(drawn: Sequence[tuple[str, GroupFront, str, str]], path: Path, objective_label: str) -> Path:
    """``drawn``: (group label, its front, colour, line style) per multi-objective group, in report order;
    ``objective_label`` names the system's own objective on its axis."""
    plt = pyplot()
    goals = drawn[0][1].goals
    n = len(goals.names)

    def _label(k: int) -> str:
        objective = goals.objectives[k]
        name = objective_label if objective.name == OBJECTIVE else objective.name
        return f"{name}, {objective.direction[:-1]}ed"

    if n == 2:
        figure, axes = plt.subplots(figsize=(8.0, 5.6), dpi=110)
        for k, (label, front, colour, style) in enumerate(drawn):
            _plane(axes, front, colour, style, MARKERS[k % len(MARKERS)], label)
        axes.set_xlabel(_label(0))
        axes.set_ylabel(_label(1))
        axes.grid(alpha=0.3)
        axes.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8, frameon=False,
                    title="group (members on its front)", title_fontsize=8)
        axes.set_title("Pareto front of each group (all its seeds); faint: dominated feasible candidates",
                       fontsize=10)
    else:
        figure = _matrix(plt, drawn, n, _label)
    figure.tight_layout()
    figure.savefig(path, bbox_inches="tight")
    plt.close(figure)
    return path


def _plane(axes, front: GroupFront, colour, style, marker, label):  # type: ignore[no-untyped-def]
    """One group's front as a staircase of markers over its feasible candidates, faint."""
    axes.scatter(front.points[:, 0], front.points[:, 1], s=7, color=colour, alpha=0.25, linewidths=0)
    members = np.array([m.values for m in front.members], dtype=float).reshape(-1, 2)
    axes.step(members[:, 0], members[:, 1], where="post", color=colour, ls=style, lw=1.2, alpha=0.9)
    axes.scatter(members[:, 0], members[:, 1], s=26, color=colour, marker=marker, zorder=3,
                 edgecolors="white", linewidths=0.5, label=f"{label} ({len(members)})")


def _matrix(plt, drawn, n, label):  # type: ignore[no-untyped-def]
    """The fronts' members pairwise in an ``n`` by ``n`` grid, each objective's as a histogram on the diagonal."""
    figure, grid = plt.subplots(n, n, figsize=(2.5 * n + 2.0, 2.5 * n), dpi=100, squeeze=False)
    for k, (group, front, colour, _) in enumerate(drawn):
        members = np.array([m.values for m in front.members], dtype=float).reshape(-1, n)
        for y in range(n):
            for x in range(n):
                if x == y:
                    grid[y, x].hist(members[:, x], bins=15, histtype="step", color=colour, lw=1.4)
                else:
                    grid[y, x].scatter(members[:, x], members[:, y], s=14, color=colour,
                                       marker=MARKERS[k % len(MARKERS)], label=f"{group} ({len(members)})",
                                       linewidths=0, alpha=0.8)
    for y in range(n):
        for x in range(n):
            grid[y, x].tick_params(labelsize=7)
            grid[y, x].grid(alpha=0.3)
            if y == n - 1:
                grid[y, x].set_xlabel(label(x), fontsize=8)
            if x == 0:
                grid[y, x].set_ylabel(label(y) if y else "members", fontsize=8)
    handles, labels = grid[1, 0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=8, frameon=False,
                  title="group (members on its front)", title_fontsize=8)
    figure.suptitle("Pareto front of each group (all its seeds), pairwise; diagonal: members per value", fontsize=10)
    return figure
