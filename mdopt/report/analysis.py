"""The numbers of a report: each run's per-generation series and each group's summary.

Everything comes from ``history.csv``. The covariance norm of a generation is recomputed
in the normalised space of the run's own search space (set up again from its config), as
the loop computes it while running (:func:`mdopt.stats.covariance_norm`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..conditional import Conditional
from ..registry import registry
from ..space import SearchSpace
from ..system import SystemSetup
from ..stats import covariance_norm
from .fronts import hypervolumes, run_goals
from .groups import Group
from .runs import Run

#: Within this share of the group's final best, a run has "arrived".
WITHIN = 0.01
_NOT_SPACE = ("optimizer", "seed", "executor", "tracking", "budget", "num_workers", "progress", "resume",
              "checkpoint_interval", "experiment", "max_failure_rate", "penalty", "hydra")


@dataclass(frozen=True)
class Series:
    """One run's generations: evaluations so far, feasible mean and std, best so far, shares."""

    evaluations: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    best: np.ndarray
    feasible_share: np.ndarray
    cov_norm: np.ndarray
    #: The front's hypervolume after each generation, for a run with several objectives (else NaN).
    hypervolume: np.ndarray


@dataclass(frozen=True)
class Summary:
    """One group's table row."""

    best_by_seed: tuple[tuple[Any, float], ...]
    median: float
    mean: float
    std: float
    feasible_share: float
    #: Median over the group's runs of the evaluations each took to come within 1 % of the group's best.
    evaluations_to_best: float
    runs_reaching: int
    wall_time: float


class Setups:
    """Systems set up again from run configs, once per distinct set-up (optimiser and seed aside)."""

    def __init__(self) -> None:
        self._cache: dict[str, SystemSetup] = {}

    def setup(self, config: Mapping[str, Any]) -> SystemSetup:
        key = json.dumps({k: v for k, v in config.items() if k not in _NOT_SPACE}, sort_keys=True, default=str)
        if key not in self._cache:
            system = registry().system(str(config["system"]["name"]))
            self._cache[key] = system.setup(dict(config))
        return self._cache[key]


def unit_points(run: Run, space: SearchSpace) -> np.ndarray:
    """Every evaluation's candidate in the unit box, one row each (frozen parameters included:
    they are constant, so they leave the covariance norm as the loop computes it)."""
    columns = run.history.columns
    blocks = []
    for parameter in space.parameters:
        names = parameter.columns()
        if isinstance(parameter, Conditional):  # row by row: which cells it reads depends on the option
            rows = [_conditional_values(parameter, columns, i) for i in range(len(run.history))]
            blocks.append(np.array([parameter.encode(r) for r in rows], dtype=float).reshape(len(rows), -1))
            continue
        if len(names) > 1:  # a vector maps column-wise
            values = np.array([np.fromiter(map(float, columns[n]), float, len(columns[n])) for n in names])
            blocks.append(parameter.unit(values.T))
            continue
        cells = columns[names[0]]
        blocks.append(np.array([parameter.unit(_cell(parameter, c))[0] for c in cells], dtype=float)[:, None])
    return np.hstack(blocks) if blocks else np.empty((len(run.history), 0))


def _conditional_values(parameter: Conditional, columns: Mapping[str, Any], row: int) -> dict[str, Any]:
    """The option in row ``row`` and its sub-parameters' values (the other options' cells are empty)."""
    option = _cell(parameter, columns[parameter.name][row])
    values: dict[str, Any] = {parameter.name: option}
    for sub in parameter.branches[option]:
        cells = [columns[name][row] for name in sub.columns()]
        values[sub.name] = np.array(cells, dtype=float) if len(cells) > 1 else _cell(sub, cells[0])
    return values


def _cell(parameter: Any, text: str) -> Any:
    choices = getattr(parameter, "choices", None)
    if choices is not None:
        return next(c for c in choices if str(c).lower() == text.lower())
    return float(text)


def series(run: Run, setups: Setups) -> Series:
    history = run.history
    generations = np.unique(history.generation)
    setup = setups.setup(run.config)
    points = unit_points(run, setup.space)
    feasible_objectives = np.where(history.feasible, history.objective, np.inf)
    best_so_far = np.minimum.accumulate(feasible_objectives) if len(history) else feasible_objectives
    rows = []
    for generation in generations:
        members = history.generation == generation
        values = history.objective[members & history.feasible]
        last = np.flatnonzero(members)[-1]
        rows.append((
            last + 1,
            values.mean() if values.size else math.nan,
            values.std() if values.size else math.nan,
            best_so_far[last] if np.isfinite(best_so_far[last]) else math.nan,
            values.size / members.sum(),
            covariance_norm(points[members]),
        ))
    table = np.array(rows, dtype=float).reshape(-1, 6)
    goals = run_goals(run, setup.metrics)
    volumes = hypervolumes(run, goals) if goals is not None else np.full(len(generations), math.nan)
    return Series(*(table[:, i] for i in range(6)), volumes)


def evaluations_to(run: Run, threshold: float) -> int | None:
    """The number of evaluations after which the run's best was at most ``threshold``."""
    feasible = np.where(run.history.feasible, run.history.objective, np.inf)
    reached = np.flatnonzero(np.minimum.accumulate(feasible) <= threshold) if feasible.size else []
    return int(reached[0]) + 1 if len(reached) else None


def run_best(run: Run) -> float:
    feasible = run.history.objective[run.history.feasible]
    return float(feasible.min()) if feasible.size else math.nan


def summarise(group: Group) -> Summary:
    bests = np.array([run_best(r) for r in group.runs])
    found = bests[np.isfinite(bests)]
    final = float(found.min()) if found.size else math.nan
    reached = []
    if found.size:
        threshold = final + WITHIN * abs(final)
        reached = [n for n in (evaluations_to(r, threshold) for r in group.runs) if n is not None]
    total = sum(len(r.history) for r in group.runs)
    feasible = sum(int(r.history.feasible.sum()) for r in group.runs)
    return Summary(
        best_by_seed=tuple((r.seed, float(b)) for r, b in zip(group.runs, bests)),
        median=float(np.median(found)) if found.size else math.nan,
        mean=float(found.mean()) if found.size else math.nan,
        std=float(found.std()) if found.size else math.nan,
        feasible_share=feasible / total if total else math.nan,
        evaluations_to_best=float(np.median(reached)) if reached else math.nan,
        runs_reaching=len(reached),
        wall_time=float(np.median([r.wall_time for r in group.runs])),
    )


def best_run(group: Group) -> Run | None:
    """The group's run with the best feasible objective (None if no run found one)."""
    found = [(run_best(r), i) for i, r in enumerate(group.runs) if math.isfinite(run_best(r))]
    return group.runs[min(found)[1]] if found else None
