"""The share of each option of a choice parameter per generation, per group, and its figure.

Generic over the search space: every free parameter with a finite set of options (a
:class:`mdopt.Choice`, or any parameter with ``choices``, such as a conditional parameter's
chosen option, and a choice among its sub-parameters) is one column of ``history.csv``, and
each generation's candidates, all of a group's seeds together, share its options; where a
sub-parameter is inactive its cell is empty, so its shares add up to the share it was active
in. A parameter frozen by ``space.freeze`` stays at its initial option, so it is left out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..settings import RunSettings
from ..space import SearchSpace
from .groups import Group

CHOICES = "choice_shares.png"


@dataclass(frozen=True)
class Shares:
    """One group's shares of one choice parameter's options, generation by generation."""

    parameter: str
    options: tuple[str, ...]
    #: Evaluations after each generation (the group's first run), the figure's x.
    evaluations: np.ndarray
    #: One row per option, one column per generation: the share of the generation's candidates.
    shares: np.ndarray


def choice_columns(space: SearchSpace, configs: Sequence[Mapping[str, Any]]) -> list[tuple[str, tuple[str, ...]]]:
    """(history column, option texts as history.csv writes them) of each choice parameter free in one of the
    ``configs`` at least."""
    frozen = set.intersection(*(set(RunSettings.from_config(c).freeze) for c in configs))
    found = []
    for top in space.parameters:
        for parameter in (top, *getattr(top, "subs", ())):  # a conditional's own sub-parameters too
            options = getattr(parameter, "choices", None)
            if options is not None and parameter.subspace.value not in frozen:
                # history.csv writes an option as its text, a boolean in lower case
                found.append((parameter.columns()[0], tuple(str(o).lower() if isinstance(o, bool) else str(o)
                                                            for o in options)))
    return found


def group_shares(group: Group, column: str, options: tuple[str, ...]) -> Shares:
    """Each generation's share of each option over the group's runs, cut to its shortest run (the options'
    texts matched without regard to case, as the report reads a choice elsewhere)."""
    runs = group.runs
    length = min(len(np.unique(r.history.generation)) for r in runs)
    counts = np.zeros((len(options), length))
    totals = np.zeros(length)
    for run in runs:
        generations = run.history.generation
        chosen = run.history.table.options(column, options)  # -1 where the cell is empty (an inactive branch)
        for g, generation in enumerate(np.unique(generations)[:length]):
            members = chosen[generations == generation]
            totals[g] += members.size
            counts[:, g] += [np.count_nonzero(members == k) for k in range(len(options))]
    first = runs[0].history.generation
    ends = np.array([np.flatnonzero(first == g)[-1] + 1 for g in np.unique(first)[:length]], dtype=float)
    return Shares(column, options, ends, counts / np.maximum(totals, 1))


def shares_figure(drawn: Sequence[tuple[str, Sequence[Shares]]], path: Path, columns: int = 3) -> Path:
    """Stacked shares: one row of panels per choice parameter, one panel per group (``columns`` a row)."""
    from .figures import PALETTE, pyplot

    plt = pyplot()
    parameters = [s.parameter for s in drawn[0][1]]
    wide = min(columns, len(drawn))
    rows_each = -(-len(drawn) // wide)
    height = 2.7 * rows_each * len(parameters) + 0.75
    figure, grid = plt.subplots(rows_each * len(parameters), wide, figsize=(3.6 * wide + 1.6, height), dpi=110,
                                squeeze=False, sharex=True, sharey=True)
    for p, parameter in enumerate(parameters):
        for g, (label, shares) in enumerate(drawn):
            axes = grid[p * rows_each + g // wide, g % wide]
            share = shares[p]
            axes.stackplot(share.evaluations, 100 * share.shares, labels=share.options,
                           colors=[PALETTE[i % len(PALETTE)] for i in range(len(share.options))], alpha=0.85)
            axes.set_title(label, fontsize=9)
            axes.set_ylim(0, 100)
            axes.set_xlim(share.evaluations[0], share.evaluations[-1])
            if g % wide == 0:
                axes.set_ylabel(f"{parameter} [% of generation]", fontsize=8)
            if p == len(parameters) - 1 and g // wide == rows_each - 1:
                axes.set_xlabel("evaluations", fontsize=9)
        for g in range(len(drawn), rows_each * wide):
            grid[p * rows_each + g // wide, g % wide].set_visible(False)
        handles, labels = grid[p * rows_each, 0].get_legend_handles_labels()
        grid[p * rows_each, wide - 1].legend(handles[::-1], labels[::-1], title=parameter, fontsize=8,
                                             title_fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                                             frameon=False)
    figure.suptitle("Share of each option per generation (all seeds of a group)", fontsize=11)
    figure.subplots_adjust(left=0.08, right=0.86, bottom=0.5 / height, top=1 - 0.75 / height, wspace=0.08,
                           hspace=0.35)
    figure.savefig(path, bbox_inches="tight")
    plt.close(figure)
    return path
