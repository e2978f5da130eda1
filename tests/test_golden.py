"""Golden histories: a small uav_stub run and a small race-car run, pinned row by row.

A refactor must leave them unchanged. A change meant to alter results (a new default of a
system, say) regenerates them, and the diff of ``tests/golden/*.csv`` shows what moved:

    MDOPT_REGENERATE_GOLDEN=1 .venv/bin/python -m pytest tests/test_golden.py -q

The runs are composed by Hydra from the shipped configs, as the CLI composes them, and run
serially with a fixed seed; every column of ``history.csv`` but the wall time is compared.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest

from mdopt import compose_config
from mdopt.run import run
from support import history_without_times

GOLDEN = Path(__file__).with_name("golden")
REGENERATE = os.environ.get("MDOPT_REGENERATE_GOLDEN") == "1"
_COMMON = ["executor=serial", "tracking=none", "progress=none", "seed=3"]
RUNS = {
    "uav_stub": ["system=uav_stub", "optimizer=cma", "budget=24", "num_workers=8", *_COMMON],
    "racecar": ["system=racecar", "optimizer=twopointsde", "track=spielberg", "budget=12", "num_workers=6",
                *_COMMON],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(RUNS))
def test_history_matches_the_golden_file(tmp_path, name):
    run(compose_config(RUNS[name]), tmp_path / "run")
    rows = history_without_times(tmp_path / "run")
    golden = GOLDEN / f"{name}.csv"
    if REGENERATE:
        GOLDEN.mkdir(exist_ok=True)
        with open(golden, "w", newline="") as handle:
            csv.writer(handle).writerows(rows)
    with open(golden, newline="") as handle:
        expected = list(csv.reader(handle))
    assert rows[0] == expected[0], "the history's columns changed"
    for number, (row, want) in enumerate(zip(rows[1:], expected[1:], strict=True), start=1):
        assert row == want, f"row {number} of {name}'s history differs from {golden.name}"
