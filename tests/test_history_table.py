"""history.csv read back typed (``mdopt.history_table``) and the report's unit box computed from it a
column at a time: against the loop's own statistics for a space of every kind of parameter."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mdopt.errors import ConfigError
from mdopt.history_table import read_table
from mdopt.report.analysis import Setups, series, unit_points
from mdopt.report.runs import read_run_dir
from mdopt.run import run
from mdopt.stats import covariance_norm, covariance_norms

EVERY_KIND = {
    "gain": {"subspace": "control", "lower": 0.01, "upper": 10.0, "log": True},
    "teeth": {"subspace": "physical", "lower": 3, "upper": 9, "integer": True},
    "tyre": {"subspace": "physical", "choices": ["soft", "NA", "hard"]},
    "lights": {"subspace": "decision", "choices": [True, False]},
    "ratio": {"subspace": "physical", "choices": [1, 2.5, 4]},
    "line": {"subspace": "decision", "size": 3, "lower": -1.0, "upper": 1.0},
    "loop": {
        "subspace": "control", "choices": ["pd", "damped", "off"],
        "pd": {"kp": {"lower": 0.5, "upper": 8.0, "log": True}, "mode": {"choices": ["fast", "slow"]}},
        "damped": {"w": {"lower": 1, "upper": 3, "integer": True}},
    },
}


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_cells_keep_their_types_and_only_the_writers_spellings_are_special(tmp_path):
    table = read_table(write(tmp_path / "h.csv", "generation,objective,feasible,tyre,gap,when\n"
                                                  "0,1.5,true,NA,,2021-01-01\n0,,false,null,,x\n1,inf,true,soft,,y\n"
                                                  "1,2.0,tr"))
    assert len(table) == 3 and table.names[:3] == ("generation", "objective", "feasible")  # the cut row is left out
    assert table.numbers("generation").tolist() == [0, 0, 1]
    assert np.array_equal(table.numbers("objective"), [1.5, np.nan, np.inf], equal_nan=True)
    assert table.flags("feasible").tolist() == [True, False, True]
    assert table.options("tyre", ["SOFT", "na", "null"]).tolist() == [1, 2, 0]  # not missing values
    assert np.isnan(table.numbers("gap")).all() and table.options("gap", ["a"]).tolist() == [-1, -1, -1]
    assert table.options("when", ["x", "y", "2021-01-01"]).tolist() == [2, 0, 1]  # not a date
    assert table.options("feasible", [False, True]).tolist() == [1, 0, 1]
    assert table.options("generation", ["1", 0]).tolist() == [1, 1, 0]


@pytest.mark.parametrize("text, message", [
    ("", r"h.csv cannot be read as a history: Empty CSV file"),
    ("a,b\n1,x\n", r"h.csv: column 'b' holds 'x', not a number"),
    ("a,b\n1,x\n", r"h.csv: column 'b' holds 'x', not one of its options: y, z"),
    ("a,b\n1,x\n", r"h.csv has no column 'c'; is it this run's history\?"),
])
def test_a_history_that_is_not_one_is_one_line_naming_the_file(tmp_path, text, message):
    table = None
    with pytest.raises(ConfigError, match=message) as raised:
        table = read_table(write(tmp_path / "h.csv", text))
        if "number" in message:
            table.numbers("b")
        elif "options" in message:
            table.options("b", ["y", "z"])
        else:
            table.numbers("c")
    assert "\n" not in str(raised.value)


def test_the_unit_box_of_every_kind_of_parameter_is_the_loops_own(tmp_path, make_config):
    config = make_config(system={"name": "quadratic", "params": EVERY_KIND}, optimizer__name="RandomSearch",
                         budget=96)
    result = run(config, tmp_path / "run")
    loaded = read_run_dir(result.run_dir)
    setups = Setups()
    drawn = series(loaded, setups)
    assert drawn.cov_norm == pytest.approx([s.cov_norm for s in result.stats], rel=1e-9)
    assert drawn.cov_norm.size == 12 and np.all(drawn.cov_norm > 0)
    header, *lines = (result.run_dir / "history.csv").read_text().splitlines()
    rows = [dict(zip(header.split(","), line.split(","))) for line in lines]
    assert {r["loop"] for r in rows} == {"pd", "damped", "off"} and {r["tyre"] for r in rows} == {"soft", "NA", "hard"}
    space = setups.setup(loaded.config).space
    assert unit_points(loaded, space).shape == (96, space.dimension)


def test_the_report_reads_a_history_python_csv_would_misread(tmp_path):
    # a quoted cell holding a comma and a row cut short by a kill: both read as the writer meant
    table = read_table(write(tmp_path / "h.csv", 'generation,objective,feasible,note\n0,1.0,true,"a, b"\n0,2.0,fa'))
    assert len(table) == 1 and table.options("note", ["a, b"]).tolist() == [0]


def test_the_covariance_norms_of_a_whole_history_are_each_generations_own():
    # generations of several sizes, out of order, one of a single row (NaN, as the loop's)
    rng = np.random.default_rng(3)
    labels = np.array([2] * 24 + [0] * 24 + [1] * 7 + [3] + [4] * 24)
    points = rng.random((labels.size, 106))
    expected = [covariance_norm(points[labels == g]) for g in range(5)]
    assert covariance_norms(points, labels) == pytest.approx(expected, rel=1e-12, nan_ok=True)


def test_a_column_whose_kind_shows_only_after_the_first_block_is_read_whole(tmp_path):
    # pyarrow infers a column's type block by block (1 MB): a sub-parameter empty at first, an integer
    # column that later holds floats, a choice of a number and a name must read as if seen at once
    rows = ["generation,objective,feasible,sub,count,choice"]
    rows += [f"{i // 24},1.5,true,{'' if i < 150_000 else 0.5},{1 if i < 150_000 else 1.5},"
             f"{1 if i < 150_000 else 'auto'}" for i in range(200_000)]
    table = read_table(write(tmp_path / "h.csv", "\n".join(rows) + "\n"))
    assert np.isnan(table.numbers("sub")[:150_000]).all() and (table.numbers("sub")[150_000:] == 0.5).all()
    assert table.numbers("count")[[0, -1]].tolist() == [1.0, 1.5]
    assert table.options("choice", [1, "auto"])[[0, -1]].tolist() == [0, 1]
