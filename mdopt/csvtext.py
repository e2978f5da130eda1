"""CSV text byte for byte as ``csv.writer`` writes it (the excel dialect), its floats formatted in bulk.

A Python float's shortest exact text (``repr``, what ``csv`` writes) costs about 0.5 µs; a
race-car history row has 122 cells, so formatting the rows was the largest part of the
head's own work. orjson writes the same shortest digits about fifteen times faster for a
whole list at once; only its notation differs, outside [1e-4, 1e16), where Python switches
to an exponent (``1e-05``, orjson ``0.00001``): those few floats, and NaN and the
infinities, are formatted by ``repr``. Every other cell is written as ``csv`` writes it:
``None`` empty, anything else by ``str`` (a float's ``str`` is its ``repr``), quoted when it
holds a comma, a quote or a line break. A NumPy array in a row stands for its elements, as
floats, each a cell (orjson writes a float64 array's digits as it writes the floats'): so a
history's parameter block goes from a generation's array to text with no Python float made.

No Python code runs per float cell: consecutive rows of one layout (the type of every cell,
``map(type, row)`` at C speed) share its cut into runs of consecutive floats, arrays and the
other cells; a run of floats or an array is one orjson call, and only the other cells are
formatted one by one.

:func:`csv_columns` writes the same text from a table given column by column, as a history
holds a generation: a float matrix is one orjson call a row, the cells to mend found from its
values for all its rows at once; a column of floats or of integers is one call for all its
cells; and each row is one join of its cells' texts.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from itertools import groupby
from typing import Any

import numpy as np
import orjson

# orjson's notation equals repr's for zero and for magnitudes in [1e-4, 1e16) (tests/test_csvtext.py);
# outside them it writes an exponent or 0.0000..., and NaN and the infinities as null: these marks
_MARKS = (b"e", b"n", b"0.0000")
_ORJSON_AS_REPR = (1e-4, 1e16)  # the magnitudes, besides zero, whose text orjson writes as repr does
_FLOATS, _ARRAY, _OTHER = range(3)
Runs = tuple[tuple[int, int, int], ...]  # (start, end, what) of each run of a row's cells


def _cell(value: Any) -> bytes:
    kind = type(value)
    if kind is int:  # digits and a sign, never quoted
        return b"%d" % value
    if value is None:
        return b""
    text = value if kind is str else str(value)
    if '"' in text or "," in text or "\n" in text or "\r" in text:
        text = '"' + text.replace('"', '""') + '"'
    return text.encode("utf-8")


def _runs(kinds: tuple[type, ...]) -> Runs:
    """The layout's runs of floats (exactly ``float``: a subclass is written by ``str``), its arrays (one
    each) and its runs of other cells."""
    runs: list[tuple[int, int, int]] = []
    for i, kind in enumerate(kinds):
        what = _FLOATS if kind is float else _ARRAY if kind is np.ndarray else _OTHER
        if runs and runs[-1][2] == what != _ARRAY:
            runs[-1] = (runs[-1][0], i + 1, what)
        else:
            runs.append((i, i + 1, what))
    return tuple(runs)


def _suspect(text: bytes) -> bool:
    """Whether orjson's text may differ from ``repr``'s: an exponent, a NaN or an infinity (null), a tiny one."""
    return b"e" in text or b"n" in text or b"0.0000" in text


def _mended(text: bytes, values: Sequence[float] | np.ndarray) -> bytes:
    """One row's run of floats, orjson's ``text`` of it with ``repr``'s for every cell that holds a mark of _suspect.

    ``repr`` is always right, so a cell marked needlessly (``10.00001``) costs only time.
    """
    if not _suspect(text):
        return text
    cells = text.split(b",")
    for mark in _MARKS:
        at = text.find(mark)
        while at >= 0:
            i = text.count(b",", 0, at)
            cells[i] = repr(float(values[i])).encode()
            at = text.find(mark, at + 1)
    return b",".join(cells)


def _kinds(row: Sequence[Any]) -> tuple[type, ...]:
    return tuple(map(type, row))


def csv_bytes(rows: Iterable[Sequence[Any]]) -> bytes:
    """The rows as ``csv.writer(...).writerows(rows)`` writes them, encoded as UTF-8."""
    layouts: dict[tuple[type, ...], Runs] = {}
    lines: list[bytes] = []
    for kinds, group in groupby(rows, key=_kinds):  # a row of the layout before is compared, not hashed
        runs = layouts.get(kinds) or layouts.setdefault(kinds, _runs(kinds))
        for row in group:
            cells: list[bytes] = []
            for start, end, what in runs:
                if what == _FLOATS:
                    run = row[start:end]
                    cells.append(_mended(orjson.dumps(run)[1:-1], run))
                elif what == _ARRAY:
                    array = np.ascontiguousarray(row[start], dtype=np.float64).reshape(1, -1)
                    if array.size:
                        cells += _matrix_cells(array)  # a one-row matrix
                else:
                    cells += [_cell(value) for value in row[start:end]]
            line = b",".join(cells)
            # as csv marks a lone empty field (a run of floats or an array is never empty text)
            lines.append(b'""' if line == b"" and len(cells) == 1 else line)
    return b"".join(line + b"\r\n" for line in lines)


def _matrix_cells(matrix: np.ndarray) -> list[bytes | memoryview]:
    """Each row of a 2-D array as the text of its elements (as floats), one orjson call a row.

    Which elements orjson writes otherwise than ``repr`` is known from their values, for the
    whole array at once, so only the rows that hold one are split and mended.
    """
    array = np.ascontiguousarray(matrix, dtype=np.float64)
    option = orjson.OPT_SERIALIZE_NUMPY
    lines: list[bytes | memoryview] = [memoryview(orjson.dumps(row, option=option))[1:-1] for row in array]
    with np.errstate(invalid="ignore"):
        magnitude = np.abs(array)
        unlike = ~(((magnitude >= _ORJSON_AS_REPR[0]) & (magnitude < _ORJSON_AS_REPR[1])) | (array == 0.0))
    for i in np.flatnonzero(unlike.any(axis=1)):
        cells = bytes(lines[i]).split(b",")
        for j in np.flatnonzero(unlike[i]):
            cells[j] = repr(float(array[i, j])).encode()
        lines[i] = b",".join(cells)
    return lines


def _column_cells(values: Sequence[Any]) -> list[bytes]:
    """The text of each of a column's values: one orjson call when all are exactly floats, or all exactly ints."""
    kinds = set(map(type, values))
    if kinds in ({float}, {int}):
        try:
            text = orjson.dumps(values)[1:-1]
        except orjson.JSONEncodeError:  # an int beyond 64 bits
            return [_cell(value) for value in values]
        return (_mended(text, values) if kinds == {float} else text).split(b",")
    return [_cell(value) for value in values]


def csv_columns(columns: Sequence[np.ndarray | Sequence[Any]]) -> bytes:
    """The table as ``csv_bytes`` writes its rows, given as columns of equal length: a 2-D array stands for
    its columns (its elements written as floats), any other sequence is one column of cells."""
    matrix = [isinstance(column, np.ndarray) and column.ndim == 2 for column in columns]
    texts = [
        _matrix_cells(column) if is_matrix else _column_cells(column)
        for column, is_matrix in zip(columns, matrix, strict=True)
        if not (is_matrix and column.shape[1] == 0)  # no cells
    ]
    if not texts:  # rows without cells, if any
        return b"\r\n" * (len(columns[0]) if columns else 0)
    if not texts[0]:
        return b""
    if len(texts) == 1:  # as csv marks a lone empty field
        lines = [b'""' if cell == b"" else cell for cell in texts[0]]
    else:
        lines = [b",".join(cells) for cells in zip(*texts, strict=True)]
    return b"\r\n".join(lines) + b"\r\n"
