"""``scenarios.csv``: every scenario a robust run drew, one row each, with its drawn values.

A row per scenario of each set: the set (``round``: the generation, or 0 for
``robust.resample=run``), the scenario's number, its noise seed and each quantity's value.
The sets follow from the run seed alone, so a resumed run rewrites the rows up to its
checkpoint and appends from there: the file is the same as an uninterrupted run's.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..errors import StorageError
from ..loop import GenerationReport, LoopState, Observer
from ..outputs import atomic_write
from ..scenarios import Scenario, ScenarioSpace

SCENARIOS = "scenarios.csv"


def header(space: ScenarioSpace) -> list[str]:
    return ["round", "scenario", "seed", *space.names]


def rows(round_: int, scenarios: Iterable[Scenario]) -> list[list[Any]]:
    return [[round_, s.number, s.seed, *(value for _, value in s.values)] for s in scenarios]


def csv_text(table: Iterable[list[Any]]) -> bytes:
    text = io.StringIO()
    csv.writer(text).writerows(table)
    return text.getvalue().encode("utf-8")


class ScenarioLog(Observer):
    """Keeps ``scenarios.csv`` holding every set of scenarios the run has evaluated."""

    def __init__(self, path: Path, plan: Any, generations: int) -> None:
        self.path = path
        self.plan = plan  # a RobustPlan
        self.written = sorted({plan.round_of(g) for g in range(generations)})
        table = [header(plan.space)] + [row for r in self.written for row in rows(r, plan.scenarios(r))]
        atomic_write(path, csv_text(table))

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        round_ = self.plan.round_of(report.stats.generation)
        if round_ in self.written:
            return
        self.written.append(round_)
        try:
            with open(self.path, "ab") as handle:
                handle.write(csv_text(rows(round_, self.plan.scenarios(round_))))
        except OSError as error:
            raise StorageError.of(error, f"writing {self.path}") from None
