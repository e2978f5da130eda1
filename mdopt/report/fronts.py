"""The Pareto fronts of runs with several objectives, read back from their histories.

A run's goals come from its config as the run read them (:class:`mdopt.objectives.Goals`).
Each generation's feasible evaluations within every constraint are merged into a
:class:`mdopt.pareto.Front` in history order, as the judge merged them while running, so a
run's hypervolume per generation is the one it logged, with its own reference point
(``hypervolume_reference``, else its first feasible generation's worst). A group's front is
the non-dominated set of every feasible evaluation of its seeds together.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..objectives import Goals
from ..pareto import Front, non_dominated
from ..pareto_outputs import judged
from ..settings import RunSettings
from .groups import Group
from .runs import Run


def run_goals(run: Run, metrics: Sequence[str]) -> Goals | None:
    """The run's goals if it optimised several objectives (``metrics``: its system's declared ones), else None."""
    goals = Goals.from_settings(RunSettings.from_config(run.config), metrics)
    return goals if goals is not None and goals.multi else None


def hypervolumes(run: Run, goals: Goals) -> np.ndarray:
    """The run's front's hypervolume after each of its generations, as the run logged it."""
    values, kept = judged(run.history.columns, goals)
    signs = np.array(goals.signs)
    front = Front(None if goals.reference is None else np.array(goals.reference) * signs)
    volumes = []
    for generation in np.unique(run.history.generation):
        new = np.flatnonzero((run.history.generation == generation) & kept)
        front.update(list(new), values[new] * signs)
        volumes.append(front.hypervolume())
    return np.array(volumes, dtype=float)


@dataclass(frozen=True)
class Member:
    """One candidate on a group's front: which seed's run found it, where, and its objectives."""

    seed: Any
    generation: int
    index: int
    values: tuple[float, ...]


@dataclass(frozen=True)
class GroupFront:
    """A multi-objective group's front (its seeds' feasible evaluations together) and each seed's own."""

    goals: Goals
    #: The group's non-dominated members, best first by the first objective.
    members: tuple[Member, ...]
    #: Every feasible evaluation's objectives (own units), the front's and the dominated, for a figure.
    points: np.ndarray
    #: Per seed: the size of its run's own front and its hypervolume at the end (its own reference).
    by_seed: tuple[tuple[Any, int, float], ...]


def group_front(group: Group, goals: Goals) -> GroupFront:
    members: list[Member] = []
    by_seed = []
    for run in group.runs:
        values, kept = judged(run.history.columns, goals)
        found = np.flatnonzero(kept)
        own = non_dominated(values[found] * np.array(goals.signs)) if found.size else np.empty(0, int)
        volume = hypervolumes(run, goals)
        by_seed.append((run.seed, int(own.size), float(volume[-1]) if volume.size else math.nan))
        generations, indices = run.history.generation, run.history.columns.get("index")
        members += [Member(run.seed, int(generations[i]), int(indices[i]) if indices else int(i),
                           tuple(map(float, values[i]))) for i in found]
    points = np.array([m.values for m in members], dtype=float).reshape(-1, len(goals.names))
    signs = np.array(goals.signs)
    front = [members[i] for i in non_dominated(points * signs)] if members else []
    front.sort(key=lambda m: (m.values[0] * signs[0], str(m.seed), m.index))
    return GroupFront(goals, tuple(front), points, tuple(by_seed))
