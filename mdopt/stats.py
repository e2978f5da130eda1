"""Per-generation statistics: how the search is doing and whether it is converging."""

from __future__ import annotations

import math
from collections.abc import Sequence
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .system import Outcome


@dataclass(frozen=True)
class GenerationStats:
    """One generation's summary.

    ``mean``/``std``/``min`` cover the generation's feasible candidates (NaN if none);
    ``best`` is the best feasible objective of the run so far (NaN until there is one);
    ``cov_norm`` is the Frobenius norm of the covariance of the generation's candidates in
    the normalised space (every free coordinate mapped to [0, 1] by its bounds): it shrinks
    as the population contracts, the convergence figure of the paper.
    """

    generation: int
    evaluations: int
    best: float
    mean: float
    std: float
    min: float
    n_feasible: int
    n_infeasible: int
    n_failed: int
    cov_norm: float
    elapsed: float
    #: Metrics of runs with several objectives (``hypervolume``, ``pareto_size``).
    extra: Mapping[str, float] = field(default_factory=dict)

    def metrics(self) -> dict[str, float]:
        """The values logged to a tracker, by name."""
        return {
            "best": self.best,
            "mean": self.mean,
            "std": self.std,
            "min": self.min,
            "n_infeasible": float(self.n_infeasible),
            "n_failed": float(self.n_failed),
            "cov_norm": self.cov_norm,
            "evaluations": float(self.evaluations),
            **self.extra,
        }


def covariance_norm(points: np.ndarray) -> float:
    """Frobenius norm of the sample covariance of the rows of ``points`` (NaN for < 2 rows).

    The covariance is XᵀX / (n - 1) for the n centred rows X, and ‖XᵀX‖ = ‖XXᵀ‖ (the same
    singular values), so the smaller product is formed: a generation of 24 in 106 dimensions
    takes a 24 × 24 product instead of 106 × 106, a quarter of the work (the same norm to
    about 1e-15, not to the last bit).
    """
    count, dimension = np.shape(points)
    if count < 2:
        return math.nan
    centred = points - points.mean(axis=0)
    product = centred @ centred.T if count < dimension else centred.T @ centred
    return float(np.linalg.norm(product)) / (count - 1)


def covariance_norms(points: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """:func:`covariance_norm` of the rows of each label (each generation of a history), for the
    labels in sorted order: the generations of one size at once, each from its n × n product XXᵀ."""
    order = np.argsort(labels, kind="stable")
    _, starts, counts = np.unique(labels[order], return_index=True, return_counts=True)
    norms = np.full(starts.size, math.nan)
    for size in np.unique(counts[counts >= 2]):
        which = np.flatnonzero(counts == size)
        block = points[order[starts[which][:, None] + np.arange(size)]]
        centred = block - block.mean(axis=1, keepdims=True)
        gram = centred @ centred.transpose(0, 2, 1)
        norms[which] = np.sqrt(np.square(gram).sum(axis=(1, 2))) / (size - 1)
    return norms


def summarise(
    generation: int, evaluations: int, best: float, outcomes: Sequence[Outcome], unit_points: np.ndarray,
    elapsed: float,
) -> GenerationStats:
    feasible = np.array([o.objective for o in outcomes if o.feasible], dtype=float)
    return GenerationStats(
        generation=generation,
        evaluations=evaluations,
        best=best,
        mean=float(feasible.mean()) if feasible.size else math.nan,
        std=float(feasible.std()) if feasible.size else math.nan,
        min=float(feasible.min()) if feasible.size else math.nan,
        n_feasible=int(feasible.size),
        n_infeasible=len(outcomes) - int(feasible.size),
        n_failed=sum(o.failed for o in outcomes),
        cov_norm=covariance_norm(unit_points),
        elapsed=elapsed,
    )
