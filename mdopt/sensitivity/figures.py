"""The studies' pictures: success rate against noise (the paper's figure) and the global indices as bars."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .gaussian import Row

#: Okabe and Ito's colour-blind-safe palette.
PALETTE = ("#000000", "#E69F00", "#56B4E9", "#009E73", "#D55E00", "#CC79A7", "#0072B2", "#F0E442")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def noise_figure(rows: Sequence[Row], path: Path, title: str, objective_label: str) -> Path:
    """Left: share of feasible trials against sigma; right: their objective's median and quartiles."""
    plt = _pyplot()
    figure, (success, objective) = plt.subplots(1, 2, figsize=(11, 4.2), dpi=110)
    names = list(dict.fromkeys(r.subspace for r in rows))
    for colour, name in zip(PALETTE, names):
        mine = [r for r in rows if r.subspace == name]
        sigma = np.array([r.sigma for r in mine])
        style = {"color": colour, "marker": "o", "ms": 4, "lw": 2.2 if name == "all" else 1.5, "label": name,
                 "zorder": 3 if name == "all" else 2}
        success.plot(sigma, [r.success_rate for r in mine], **style)
        objective.plot(sigma, [r.objective_median for r in mine], **style)
        objective.fill_between(sigma, [r.objective_q25 for r in mine], [r.objective_q75 for r in mine],
                               color=colour, alpha=0.15, lw=0)
    success.set_ylabel("success rate (feasible share)")
    success.set_ylim(-0.03, 1.03)
    objective.set_ylabel(f"{objective_label}, feasible trials\n(median, quartiles shaded)")
    for axes in (success, objective):
        axes.set_xscale("log")
        axes.set_xlabel("noise standard deviation σ (normalised space)")
        axes.grid(alpha=0.3, which="both")
    success.legend(title="perturbed")
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


def index_figure(method: str, rows: Sequence[dict[str, Any]], path: Path, title: str) -> Path:
    """Each group's indices as bars with their confidence intervals."""
    plt = _pyplot()
    bars = [("S1", "S1_conf", "first order"), ("ST", "ST_conf", "total")] if method == "sobol" else \
        [("mu_star", "mu_star_conf", "μ* (mean |elementary effect|)")]
    groups = [r["group"] for r in rows]
    figure, axes = plt.subplots(figsize=(max(5.0, 1.1 * len(groups) + 3), 4), dpi=110)
    width = 0.8 / len(bars)
    position = np.arange(len(groups))
    for k, ((key, conf, label), colour) in enumerate(zip(bars, PALETTE[1:])):
        axes.bar(position + (k - (len(bars) - 1) / 2) * width, [r[key] for r in rows], width,
                 yerr=[r[conf] for r in rows], capsize=4, color=colour, label=label)
    axes.set_xticks(position, groups)
    axes.set_xlabel("group of parameters")
    axes.set_ylabel("Sobol' index" if method == "sobol" else "μ* of the loss")
    axes.axhline(0.0, color="black", lw=0.8)
    axes.grid(alpha=0.3, axis="y")
    axes.legend()
    axes.set_title(title)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path
