"""A run with several objectives writes its Pareto front: ``pareto.csv``, ``best.yaml``, ``pareto.png``.

Members are numbered from 0 in the order of the first objective (best first), the number
``mdopt racecar-replay RUN_DIR --pareto K`` takes. ``pareto.csv`` and ``best.yaml`` are
replaced (atomically) whenever the front changes; ``best.yaml`` keeps the best by the first
objective at its top, as a single-objective run's, and lists the front under ``pareto``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .loop import Evaluation, GenerationReport, LoopState, Observer
from .objectives import Goals
from .csvtext import csv_bytes
from .history_table import HistoryTable, read_table
from .outputs import BEST, HISTORY, SafeDumper, atomic_write, best_document
from .pareto import Front, non_dominated
from .space import SearchSpace

PARETO_CSV = "pareto.csv"
PARETO_PNG = "pareto.png"


def ordered(front: Front) -> list[Evaluation]:
    """The front's members by their first objective (minimising sense), then by index."""
    order = sorted(range(len(front.members)), key=lambda i: (front.points[i, 0], front.members[i].candidate.index))
    return [front.members[i] for i in order]


def member_document(space: SearchSpace, goals: Goals, number: int, member: Evaluation) -> dict[str, Any]:
    candidate = member.candidate
    return {
        "member": number, "index": candidate.index, "generation": candidate.generation,
        "candidate_seed": candidate.seed, "objectives": dict(zip(goals.names, map(float, member.values))),
        "params": space.by_subspace(candidate.params),
    }


class ParetoWriter(Observer):
    """Keeps ``pareto.csv`` and ``best.yaml`` equal to the front so far, at most ``interval`` seconds
    behind, as the BestWriter it replaces."""

    def __init__(self, run_dir: Path, space: SearchSpace, goals: Goals, extra: dict[str, Any],
                 interval: float = 0.0) -> None:
        self.run_dir = run_dir
        self.space = space
        self.goals = goals
        self.extra = extra
        self.interval = interval
        self._written: list[int] | None = None
        self._pending: LoopState | None = None  # a state whose front the files are behind
        self._last = -math.inf

    def write(self, state: LoopState) -> None:
        members = ordered(state.front) if state.front is not None else []
        header = ["member", "generation", "index", "candidate_seed", *self.goals.names, *self.space.columns()]
        rows = [[k, m.candidate.generation, m.candidate.index, m.candidate.seed, *m.values,
                 *self.space.row(m.candidate.params)] for k, m in enumerate(members)]
        atomic_write(self.run_dir / PARETO_CSV, csv_bytes([header, *rows]))
        document = best_document(self.space, state.best, self.extra) if state.best is not None else dict(self.extra)
        document["pareto"] = [member_document(self.space, self.goals, k, m) for k, m in enumerate(members)]
        atomic_write(self.run_dir / BEST, yaml.dump(document, Dumper=SafeDumper, sort_keys=False).encode())
        self._written = [m.candidate.index for m in members]
        self._pending, self._last = None, time.monotonic()

    def flush(self) -> None:
        """Write the front if the files are behind it; the run calls this at its end."""
        if self._pending is not None:
            self.write(self._pending)

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        members = [] if state.front is None else [m.candidate.index for m in ordered(state.front)]
        if members != self._written:
            self._pending = state
        if time.monotonic() - self._last >= self.interval:
            self.flush()


def judged(table: HistoryTable, goals: Goals) -> tuple[np.ndarray, np.ndarray]:
    """Every evaluation's objectives (own units, a row each) from a run's history, and whether it
    is on the front's side: feasible, within every constraint, every objective known."""
    values = np.column_stack([table.numbers(name) for name in goals.names])
    kept = table.flags("feasible") & np.all(np.isfinite(values), axis=1)
    for constraint in goals.constraints:
        kept &= table.numbers(f"violation.{constraint.name}") == 0.0
    return values, kept


def feasible_points(run_dir: Path, goals: Goals) -> np.ndarray:
    """Every feasible evaluation's objectives (own units) from ``history.csv``: within every constraint too."""
    values, kept = judged(read_table(run_dir / HISTORY), goals)
    return values[kept]


def pareto_plot(run_dir: Path, goals: Goals, title: str) -> Path:
    """The front over every feasible candidate (faint): a plane for 2 objectives, a scatter matrix for more."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = feasible_points(run_dir, goals)
    front = points[non_dominated(points * np.array(goals.signs))] if len(points) else points
    front = front[np.argsort(front[:, 0] * goals.signs[0])] if len(front) else front
    labels = [f"{o.name} ({o.direction[:-1]}ed)" for o in goals.objectives]
    n = len(goals.names)
    if n == 2:
        figure, plane = plt.subplots(figsize=(7, 5), dpi=110)
        cells = {(0, 1): plane}
        plane.set_title(title)
    else:
        figure, grid = plt.subplots(n, n, figsize=(2.6 * n, 2.6 * n), dpi=100, squeeze=False)
        cells = {(x, y): grid[y, x] for y in range(n) for x in range(n) if x != y}
        for k in range(n):
            bins = np.histogram_bin_edges(points[:, k], bins=30)
            grid[k, k].hist(points[:, k], bins=bins, color="0.7")
            grid[k, k].hist(front[:, k], bins=bins, color="tab:red", alpha=0.8)
            grid[k, k].set_xlabel(labels[k], fontsize=8)
        figure.suptitle(f"{title}: front in red, {len(points)} feasible in grey")
    size = 10 if n == 2 else 8
    for (x, y), axis in cells.items():
        axis.scatter(points[:, x], points[:, y], s=8, color="0.45", alpha=0.4, label="feasible candidates", linewidths=0)
        if n == 2:
            axis.step(front[:, x], front[:, y], where="post", color="tab:red", linewidth=1, alpha=0.6)
        axis.scatter(front[:, x], front[:, y], s=22, color="tab:red", label=f"Pareto front ({len(front)})", zorder=3)
        axis.set_xlabel(labels[x], fontsize=size)
        axis.set_ylabel(labels[y], fontsize=size)
        axis.grid(alpha=0.3)
    if n == 2:
        plane.legend(loc="best")
    figure.tight_layout()
    path = run_dir / PARETO_PNG
    figure.savefig(path)
    plt.close(figure)
    return path
