"""The numbers of a report: each run's per-generation series and each group's summary.

Everything comes from ``history.csv``. The covariance norm of a generation is recomputed
in the normalised space of the run's own search space (set up again from its config), as
the loop computes it while running (:func:`mdopt.stats.covariance_norm`), for all the
generations of a run at once.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..conditional import Conditional
from ..errors import ConfigError
from ..history_table import HistoryTable
from ..parameters import Choice, Float, FloatVector, Integer
from ..registry import registry
from ..space import SearchSpace
from ..system import SystemSetup
from ..stats import covariance_norms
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
    table = run.history.table
    blocks = [_unit_block(parameter, table) for parameter in space.parameters]
    return np.hstack(blocks) if blocks else np.empty((len(table), 0))


def _unit_block(parameter: Any, table: HistoryTable) -> np.ndarray:
    """One parameter's unit coordinates for every row, a column at a time (a history has thousands)."""
    if isinstance(parameter, Conditional):
        return _conditional_block(parameter, table)
    if isinstance(parameter, FloatVector):
        return parameter.unit(np.column_stack([table.numbers(c) for c in parameter.columns()]))
    return _unit_column(parameter, table)[:, None]


def _unit_column(parameter: Float | Integer | Choice, table: HistoryTable) -> np.ndarray:
    """``parameter.unit`` (which takes one value) on its whole column: the same formulas."""
    if isinstance(parameter, Choice):
        return (table.options(parameter.name, parameter.choices) + 0.5) / len(parameter.choices)
    values = table.numbers(parameter.name)
    if isinstance(parameter, Integer):
        return (values - parameter.lower + 0.5) / (parameter.upper - parameter.lower + 1)
    if parameter.log:
        lower, upper = math.log(parameter.lower), math.log(parameter.upper)
        return (np.log(values) - lower) / (upper - lower)
    return (values - parameter.lower) / (parameter.upper - parameter.lower)


def _conditional_block(parameter: Conditional, table: HistoryTable) -> np.ndarray:
    """Row by row, joined from each row's option and its sub-parameters' coordinates (the other
    options' cells are empty), each sub-parameter's coordinates taken a column at a time."""
    chosen = table.options(parameter.name, parameter.choices)
    if (chosen < 0).any():
        raise ConfigError(f"{table.path}: column {parameter.name!r} has an empty cell; every row needs its option")
    subs = {sub.name: _unit_block(sub, table) for sub in parameter.subs}
    rows = []
    for row, index in enumerate(chosen):
        option = parameter.choices[index]
        active = [subs[sub.name][row] for sub in parameter.branches[option]]
        rows.append(parameter.join(option, np.concatenate(active) if active else np.empty(0)))
    return np.array(rows, dtype=float).reshape(len(chosen), parameter.width)


def series(run: Run, setups: Setups) -> Series:
    history = run.history
    generations = np.unique(history.generation)
    setup = setups.setup(run.config)
    norms = covariance_norms(unit_points(run, setup.space), history.generation)
    feasible_objectives = np.where(history.feasible, history.objective, np.inf)
    best_so_far = np.minimum.accumulate(feasible_objectives) if len(history) else feasible_objectives
    rows = []
    for generation, norm in zip(generations, norms):
        members = history.generation == generation
        values = history.objective[members & history.feasible]
        last = np.flatnonzero(members)[-1]
        rows.append((
            last + 1,
            values.mean() if values.size else math.nan,
            values.std() if values.size else math.nan,
            best_so_far[last] if np.isfinite(best_so_far[last]) else math.nan,
            values.size / members.sum(),
            norm,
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
