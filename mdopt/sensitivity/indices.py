"""Global sensitivity over the whole box with SALib: which domain buys the objective.

The free coordinates are grouped (by subspace, or one group per parameter, so a vector such
as the race line's offsets counts as one), and SALib samples the unit box and estimates each
group's indices from the loss of every sample: the objective where feasible, else the
penalty the optimiser would have been told. ``sobol`` gives each group's first-order and
total Sobol' index with confidence intervals (Saltelli's scheme, ``N (G + 2)`` evaluations
for ``G`` groups); ``morris`` gives the mean of the elementary effects' absolute values
(``mu_star``, with its interval) and their mean (``mu``), ``N (G + 1)`` evaluations.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..space import SearchSpace
from .trials import Design, Trial

METHODS = ("sobol", "morris")
GROUPINGS = ("subspace", "parameter")
#: Evaluations of a global study unless ``--budget`` says otherwise.
DEFAULT_BUDGET = 2048
_MORRIS_LEVELS = 4
_RESAMPLES = 200
_CONFIDENCE = 0.95
TITLES = {"sobol": "Sobol' indices", "morris": "Morris elementary effects"}
COLUMNS = {
    "sobol": ("group", "S1", "S1_conf", "ST", "ST_conf"),
    # SALib gives no sigma (the effects' spread) for groups: its elementary effects are per coordinate.
    "morris": ("group", "mu_star", "mu_star_conf", "mu"),
}


@dataclass(frozen=True)
class GlobalStudy:
    """The settings of a SALib study, checked."""

    method: str
    budget: int = DEFAULT_BUDGET
    grouping: str = "subspace"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"unknown method {self.method!r}; choose one of: gaussian, {', '.join(METHODS)}")
        if isinstance(self.budget, bool) or not isinstance(self.budget, int) or self.budget < 1:
            raise ConfigError(f"--budget must be a positive integer, got {self.budget!r}")
        if self.grouping not in GROUPINGS:
            raise ConfigError(f"unknown grouping {self.grouping!r}; choose one of: {', '.join(GROUPINGS)}")

    def base_samples(self, groups: int) -> int:
        """SALib's ``N`` for this budget: a power of two for Sobol' (its sequence needs one)."""
        per = groups + 2 if self.method == "sobol" else groups + 1
        most = self.budget // per
        if most < 2:
            raise ConfigError(f"--budget {self.budget} is too small for {self.method} over {groups} groups; "
                              f"it needs at least {2 * per}")
        return 2 ** int(math.log2(most)) if self.method == "sobol" else most


def problem(space: SearchSpace, grouping: str) -> dict[str, Any]:
    """SALib's description of the free unit box, each coordinate named and given its group."""
    names, owners = [], []
    for p in space.free:
        names += p.columns()
        owners += [p.subspace.value if grouping == "subspace" else p.name] * p.width
    return {"num_vars": len(names), "names": names, "bounds": [[0.0, 1.0]] * len(names), "groups": owners}


def group_names(description: dict[str, Any]) -> list[str]:
    return list(dict.fromkeys(description["groups"]))


def design(study: GlobalStudy, space: SearchSpace) -> Design:
    """SALib's sample of the box, for ``study.budget`` evaluations at most."""
    description = problem(space, study.grouping)
    n = study.base_samples(len(group_names(description)))
    if study.method == "sobol":
        from SALib.sample import sobol

        points = sobol.sample(description, n, calc_second_order=False, seed=study.seed)
    else:
        from SALib.sample import morris

        points = morris.sample(description, n, num_levels=_MORRIS_LEVELS, seed=study.seed)
    identity = {"method": study.method, "seed": study.seed, "budget": study.budget, "grouping": study.grouping,
                "base_samples": n, "space": description["names"]}
    return Design(np.asarray(points, dtype=float), identity)


def analyse(study: GlobalStudy, space: SearchSpace, points: np.ndarray, trials: list[Trial]) -> list[dict[str, Any]]:
    """One row per group: its indices and their confidence intervals."""
    description = problem(space, study.grouping)
    losses = np.array([t.loss for t in trials], dtype=float)
    if np.ptp(losses) == 0:
        raise ConfigError(f"every one of the {losses.size} samples has the same loss {losses[0]:g}: "
                          "no index can be estimated; give a larger --budget")
    if study.method == "sobol":
        from SALib.analyze import sobol

        found = sobol.analyze(description, losses, calc_second_order=False, num_resamples=_RESAMPLES,
                              conf_level=_CONFIDENCE, seed=study.seed)
    else:
        from SALib.analyze import morris

        found = morris.analyze(description, points, losses, num_resamples=_RESAMPLES, conf_level=_CONFIDENCE,
                               num_levels=_MORRIS_LEVELS, seed=study.seed)
    columns = COLUMNS[study.method]
    return [
        {"group": name, **{c: float(np.asarray(found[c])[i]) for c in columns[1:]}}
        for i, name in enumerate(group_names(description))
    ]


def write_table(method: str, rows: list[dict[str, Any]], path: Path) -> Path:
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS[method])
        writer.writeheader()
        writer.writerows(rows)
    return path
