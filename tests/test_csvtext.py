"""csv_bytes and csv_columns write exactly what csv.writer writes, whatever the cells (history.csv's bytes are pinned)."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from mdopt.csvtext import csv_bytes, csv_columns


def _reference(rows) -> bytes:
    text = io.StringIO()
    csv.writer(text).writerows(rows)
    return text.getvalue().encode("utf-8")


def _floats(rng: np.random.Generator, n: int) -> list[float]:
    """Floats of every magnitude: random bit patterns, log-uniform over 1e-12..1e20, short decimals, edges."""
    bits = rng.integers(0, 2**64, n, dtype=np.uint64).view(np.float64)
    spread = 10 ** rng.uniform(-12, 20, n) * rng.choice([-1.0, 1.0], n)
    short = np.round(rng.uniform(-1000, 1000, n), 3)
    edges = [0.0, -0.0, 1e-4, np.nextafter(1e-4, 0), 1e15, np.nextafter(1e16, 0), 1e16, 5e-324, 10.00001,
             1.7976931348623157e308, np.nan, np.inf, -np.inf, 0.1, 1 / 3, 100.0]
    return np.concatenate([bits, spread, short, edges]).tolist()


def test_floats_of_every_magnitude_are_written_as_csv_writes_them():
    values = _floats(np.random.default_rng(0), 20_000)
    rows = [values[i : i + 97] for i in range(0, len(values), 97)]
    assert csv_bytes(rows) == _reference(rows)


@pytest.mark.parametrize("cell", [
    "", "true", "plain text", "a,b", 'say "hi"', "two\nlines", "cr\r", " lead", "é ünï", None, True, False, 7,
    -(2**70), np.float64(0.1), np.int64(3), np.float32(0.1), 1.5,
])
def test_every_kind_of_cell_is_written_as_csv_writes_it(cell):
    rows = [[cell], [0, cell, 0.25, cell], [cell, cell], []]
    assert csv_bytes(rows) == _reference(rows)


def test_a_history_like_generation_matches():
    rng = np.random.default_rng(1)
    rows = [[3, i, *rng.uniform(-0.3, 0.3, 100).tolist(), 4.2, 6.0, "true", "false", "", float(i) * 1e-6,
             np.nan, 2**31 + i, 0.0051] for i in range(24)]
    rows.append([4, 24, *[0.0] * 100, np.nan, 99999.0, "false", "true", 'ValueError: bad "x", again', np.inf, 1e300,
                 1, 1e-7])
    assert csv_bytes(rows) == _reference(rows)
    assert csv_bytes([]) == b""


def test_an_array_in_a_row_is_written_as_its_elements():
    values = np.array(_floats(np.random.default_rng(2), 20_000))
    matrix = values[: 97 * (values.size // 97)].reshape(-1, 97)
    rows = [[i, row, "x", float(row[0]), row[:3]] for i, row in enumerate(matrix)]  # rows of a matrix: views
    rows += [[np.array([]), None], [np.array([])], [np.arange(3)], [np.float32(0.1) * np.ones(2), np.nan]]
    expanded = [[v for cell in row for v in (cell.astype(float).tolist() if isinstance(cell, np.ndarray) else [cell])]
                for row in rows]
    assert csv_bytes(rows) == _reference(expanded)


def _rows_of(columns) -> list[list]:
    """The rows a table given column by column stands for (a matrix's elements as Python floats)."""
    expanded = [c.astype(float).T.tolist() if isinstance(c, np.ndarray) and c.ndim == 2 else [list(c)] for c in columns]
    return [[cell for block in expanded for cell in (column[i] for column in block)] for i in range(len(columns[0]))]


def test_columns_of_floats_of_every_magnitude_are_written_as_csv_writes_them():
    values = np.array(_floats(np.random.default_rng(3), 20_000))
    rows = values.size // 97
    matrix = values[: 97 * rows].reshape(rows, 97)
    rng = np.random.default_rng(4)
    columns = [list(range(rows)), matrix, rng.permutation(values)[:rows].tolist(),  # a column of floats
               rng.uniform(-9, 9, (rows, 3)).astype(np.float32), ["x"] * rows, matrix[:, ::-2]]  # a strided view
    assert csv_columns(columns) == _reference(_rows_of(columns)) == csv_bytes(_rows_of(columns))


@pytest.mark.parametrize("cell", [
    "", "true", "plain text", "a,b", 'say "hi"', "two\nlines", "cr\r", " lead", "é ünï", None, True, False, 7,
    -(2**70), 2**63, np.float64(0.1), np.int64(3), np.float32(0.1), 1.5, 1e-5, np.nan,
])
def test_every_kind_of_cell_in_a_column_is_written_as_csv_writes_it(cell):
    tables = [
        [[cell, cell, cell]],  # a lone column: an empty cell is marked
        [[cell, 1, cell], [0.25, 1e-7, 3.0], np.zeros((3, 0)), [cell] * 3],  # a mixed column; a matrix of no columns
        [[cell] * 3, [1, 2, 3], [cell] * 3, np.ones((3, 2))],
    ]
    for columns in tables:
        assert csv_columns(columns) == _reference(_rows_of(columns))


def test_a_history_like_generation_given_as_columns_matches():
    rng = np.random.default_rng(5)
    matrix = rng.normal(0.0, 1e-3, (25, 100))  # about one element in ten below 1e-4: rows to mend
    matrix[24] = 0.0
    columns = [[3] * 24 + [4], list(range(25)), matrix, [4.2] * 24 + [np.nan], [6.0] * 24 + [99999.0],
               ["true"] * 24 + ["false"], ["false"] * 24 + ["true"], [""] * 24 + ['ValueError: bad "x", again'],
               [float(i) * 1e-6 for i in range(25)], [2**31 + i for i in range(25)], [0.0051] * 24 + [1e-7]]
    assert csv_columns(columns) == _reference(_rows_of(columns))


def test_tables_with_no_rows_or_no_cells():
    assert csv_columns([]) == b""
    assert csv_columns([[], np.zeros((0, 4))]) == b""
    assert csv_columns([np.zeros((2, 0))]) == _reference([[], []]) == b"\r\n\r\n"
    lone = np.array([[1e-5, 0.5], [2.0, np.nan]])  # a lone matrix, with rows to mend
    assert csv_columns([lone]) == _reference(lone.tolist())
