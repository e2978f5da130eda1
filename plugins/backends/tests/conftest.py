"""A small mixed search space and a loop that drives an optimiser on a bowl in the unit box."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import mdopt

SPACE = mdopt.SearchSpace(
    [
        mdopt.Float("mass", "physical", 1.0, 3.0, init=2.0),
        mdopt.Float("gain", "control", 0.01, 10.0, log=True),
        mdopt.Integer("laps", "decision", 1, 5, init=2),
        mdopt.Choice("mode", "decision", ("slow", "fast", "safe")),
        mdopt.FloatVector("line", "decision", 3, -1.0, 1.0, init=0.0),
    ]
)


def _drive(optimizer: mdopt.Optimizer, generations: int, batch: int) -> list[list[Any]]:
    """Ask ``batch`` candidates, tell their losses, ``generations`` times: the rows seen.

    The loss is the squared distance to 0.25 of every free coordinate's range (choices too).
    """
    rows = []
    for _ in range(generations):
        proposals = [optimizer.ask() for _ in range(batch)]
        for proposal in proposals:
            optimizer.tell(proposal, float(np.sum((optimizer.space.unit(proposal.params) - 0.25) ** 2)))
            rows.append(optimizer.space.row(proposal.params))
    return rows


# Helpers are handed out as fixtures: the repository's pytest runs with --import-mode=importlib.
@pytest.fixture
def space() -> mdopt.SearchSpace:
    return SPACE


@pytest.fixture
def drive() -> Any:
    """``drive(optimizer, generations, batch)``: the rows an ask/tell loop on the bowl sees."""
    return _drive
