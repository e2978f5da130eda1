"""csv_bytes writes exactly what csv.writer writes, whatever the cells (history.csv's bytes are pinned)."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from mdopt.csvtext import csv_bytes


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
