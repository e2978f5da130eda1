"""The Pareto fronts of runs with several objectives, read back from their histories.

A run's goals come from its config as the run read them (:class:`mdopt.objectives.Goals`).
Each generation's feasible evaluations within every constraint are merged into a
:class:`mdopt.pareto.Front` in history order, as the judge merged them while running, so a
run's hypervolume per generation is the one it logged, with its own reference point
(``hypervolume_reference``, else its first feasible generation's worst). A group's front is
the non-dominated set of every feasible evaluation of its seeds together.
"""

from __future__ import annotations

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
    values, kept = judged(run.history.table, goals)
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
    #: Every feasible evaluation's objectives (own units), of every seed: the front's and the dominated.
    points: np.ndarray
    #: Per seed: the size of its run's own front and its hypervolume at the end (its own reference).
    by_seed: tuple[tuple[Any, int, float], ...]


def group_front(group: Group, goals: Goals, volumes: Sequence[float]) -> GroupFront:
    """The group's front; ``volumes``: each run's final hypervolume (its :func:`hypervolumes`' last)."""
    signs = np.array(goals.signs)
    points, sizes, candidates = [], [], []
    for run in group.runs:
        values, kept = judged(run.history.table, goals)
        found = np.flatnonzero(kept)
        own = found[non_dominated(values[found] * signs)] if found.size else found
        points.append(values[found])
        sizes.append(int(own.size))
        # A candidate its own run dominates is dominated in the group too: only the runs' fronts compete.
        indices = run.history.table.numbers("index").astype(int)
        candidates += [Member(run.seed, int(run.history.generation[i]), int(indices[i]), tuple(map(float, values[i])))
                       for i in own]
    pooled = np.array([m.values for m in candidates], dtype=float).reshape(-1, len(goals.names))
    front = [candidates[i] for i in non_dominated(pooled * signs)] if candidates else []
    front.sort(key=lambda m: (m.values[0] * signs[0], str(m.seed), m.index))
    return GroupFront(goals, tuple(front), np.vstack(points),
                      tuple((r.seed, n, float(v)) for r, n, v in zip(group.runs, sizes, volumes)))
