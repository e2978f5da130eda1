"""Golden histories: a small uav_stub run and a small race-car run, pinned row by row.

A refactor must leave them unchanged. A change meant to alter results (a new default of a
system, say) regenerates them, and the diff of ``tests/golden/*.csv`` shows what moved:

    MDOPT_REGENERATE_GOLDEN=1 .venv/bin/python -m pytest tests/test_golden.py -q

The runs are composed by Hydra from the shipped configs, as the CLI composes them, and run
serially with a fixed seed; every column of ``history.csv`` but the wall time is compared:
text and integers exactly, floats to a relative 1e-9. Their last digits move with the numeric
libraries underneath, not with mdopt: a fresh install on 2026-12-21 (numpy 2.4.6, llvmlite
0.50, nevergrad 1.0.12) differs from the files in the 13th digit at most (the race car's lap
times, through the compiled simulator; uav_stub's CMA candidates, through the linear algebra),
while a change of mdopt's results moves far more than that.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import pytest

from mdopt import compose_config
from mdopt.run import run
from support import history_without_times

GOLDEN = Path(__file__).with_name("golden")
REGENERATE = os.environ.get("MDOPT_REGENERATE_GOLDEN") == "1"
RELATIVE = 1e-9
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
        assert len(row) == len(want) and all(map(same_cell, row, want)), (
            f"row {number} of {name}'s history differs from {golden.name}: "
            + ", ".join(f"{column} {got} against {cell}" for column, got, cell in zip(rows[0], row, want)
                        if not same_cell(got, cell)))


def same_cell(got: str, want: str) -> bool:
    """Equal text, or floats within :data:`RELATIVE` of each other (integers and text exactly)."""
    if got == want:
        return True
    try:
        a, b = float(got), float(want)
    except ValueError:
        return False
    floats = not (got.lstrip("-").isdigit() and want.lstrip("-").isdigit())
    return floats and math.isclose(a, b, rel_tol=RELATIVE, abs_tol=1e-300)


def test_a_cell_matches_to_the_last_digits_only_where_it_is_a_float():
    assert same_cell("140.51116770624017", "140.51116770623932") and same_cell("true", "true")
    assert not same_cell("140.511167", "140.511168") and not same_cell("3", "4")
    assert not same_cell("100000000001", "100000000000") and not same_cell("pd", "pid") and not same_cell("", "0.0")
