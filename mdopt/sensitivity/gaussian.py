"""The paper's sensitivity study: Gaussian noise around the optimum, in the normalised space.

TunerCar's ``benchmark/sensitivity.py`` (hzheng40/tunercar, branch sdcps) perturbs the
optimiser's recommendation in the normalised parameter space with zero-mean Gaussian noise
of one standard deviation per invocation (``--noise_scale``, 0.1 by default), 100 times
(``--num_jostle``) with a generator seeded 12345 each time, optionally in one portion of the
vector only (``--portion``: all, physical, path, control), and its ``visualize`` plots the
success rate (the share without a collision) against the standard deviation on a log axis.
Here the centre is the run's best feasible candidate; each point is clipped to the box;
success is feasibility; and one study sweeps the standard deviation over ``scales`` for all
free parameters and for each subspace alone. As there, trial ``t`` draws the same standard
normal vector at every scale (and here for every subspace too), seeded by the study's seed
and ``t`` only, so that the curves differ by the scale and the subspace, not by fresh noise.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..space import SearchSpace
from .trials import Design, Trial

#: 13 standard deviations from 1e-4 to 1e-1, log-spaced.
DEFAULT_SCALES = tuple(float(s) for s in np.logspace(-4, -1, 13))
#: Perturbed copies per scale and subspace (the paper's ``--num_jostle``).
DEFAULT_TRIALS = 100
ALL = "all"
TABLE_COLUMNS = ("subspace", "sigma", "trials", "feasible", "success_rate", "objective_q25", "objective_median",
                 "objective_q75")


@dataclass(frozen=True)
class NoiseStudy:
    """The study's settings, checked."""

    scales: tuple[float, ...] = DEFAULT_SCALES
    trials: int = DEFAULT_TRIALS
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.scales:
            raise ConfigError("--scales lists no standard deviation")
        bad = [s for s in self.scales if not (math.isfinite(s) and s > 0)]
        if bad:
            raise ConfigError(f"every sigma in --scales must be a positive number, got {bad[0]!r}")
        if self.trials < 1:
            raise ConfigError(f"--trials must be a positive integer, got {self.trials!r}")


@dataclass(frozen=True)
class Row:
    """One line of ``sensitivity.csv``: a subspace perturbed at one standard deviation."""

    subspace: str
    sigma: float
    trials: int
    feasible: int
    success_rate: float
    objective_q25: float
    objective_median: float
    objective_q75: float


def groups(space: SearchSpace) -> list[tuple[str, np.ndarray]]:
    """``all`` and each subspace with free parameters, with the mask of their coordinates."""
    owners = np.array([p.subspace.value for p in space.free for _ in range(p.width)])
    found = [ALL, *dict.fromkeys(owners.tolist())]
    return [(name, np.ones(owners.size, bool) if name == ALL else owners == name) for name in found]


def design(study: NoiseStudy, space: SearchSpace, center: np.ndarray) -> Design:
    """Point ``(g * len(scales) + s) * trials + t``: trial ``t`` at scale ``s`` for group ``g``."""
    dimension = center.size
    noise = np.stack([np.random.default_rng([study.seed, t]).standard_normal(dimension) for t in range(study.trials)])
    points = [
        np.clip(center + sigma * noise * mask, 0.0, 1.0)
        for _, mask in groups(space)
        for sigma in study.scales
    ]
    identity = {"method": "gaussian", "seed": study.seed, "scales": list(study.scales), "trials": study.trials,
                "center": center.tolist()}
    return Design(np.concatenate(points), identity)


def summarise(study: NoiseStudy, space: SearchSpace, trials: list[Trial]) -> list[Row]:
    """Per group and scale: the share of feasible trials and the quartiles of their objective."""
    rows = []
    per_scale = study.trials
    for g, (name, _) in enumerate(groups(space)):
        for s, sigma in enumerate(study.scales):
            start = (g * len(study.scales) + s) * per_scale
            chunk = trials[start : start + per_scale]
            feasible = np.array([t.objective for t in chunk if t.feasible])
            q25, median, q75 = np.quantile(feasible, [0.25, 0.5, 0.75]) if feasible.size else (math.nan,) * 3
            rows.append(Row(name, sigma, len(chunk), int(feasible.size), feasible.size / len(chunk),
                            float(q25), float(median), float(q75)))
    return rows


def write_table(rows: list[Row], path: Path) -> Path:
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(TABLE_COLUMNS)
        writer.writerows([getattr(row, column) for column in TABLE_COLUMNS] for row in rows)
    return path
