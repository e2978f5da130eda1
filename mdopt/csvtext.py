"""CSV text byte for byte as ``csv.writer`` writes it (the excel dialect), its floats formatted in bulk.

A Python float's shortest exact text (``repr``, what ``csv`` writes) costs about 0.5 µs; a
race-car history row has 122 cells, so formatting the rows was the largest part of the
head's own work. orjson writes the same shortest digits about fifteen times faster for a
whole list at once; only its notation differs, outside [1e-4, 1e16), where Python switches
to an exponent (``1e-05``, orjson ``0.00001``): those few floats, and NaN and the
infinities, are formatted by ``repr``. Every other cell is written as ``csv`` writes it:
``None`` empty, anything else by ``str`` (a float's ``str`` is its ``repr``), quoted when it
holds a comma, a quote or a line break.

No Python code runs per float cell: consecutive rows of one layout (the type of every cell,
``map(type, row)`` at C speed) share its cut into runs of consecutive floats and the cells
between them; a run of floats is one orjson call (the 106 parameters of a race-car row and
its objective and loss are one run), and only the other cells are formatted one by one.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from itertools import groupby
from typing import Any

import orjson

# orjson's notation equals repr's for zero and for magnitudes in [1e-4, 1e16) (tests/test_csvtext.py);
# outside them it writes an exponent or 0.0000..., and NaN and the infinities as null: these marks
_MARKS = (b"e", b"n", b"0.0000")
Runs = tuple[tuple[int, int, bool], ...]  # (start, end, all floats) of each run of a row's cells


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
    """The layout's runs of floats (exactly ``float``: a subclass is written by ``str``) and of other cells."""
    runs: list[tuple[int, int, bool]] = []
    for i, kind in enumerate(kinds):
        floats = kind is float
        if runs and runs[-1][2] == floats:
            runs[-1] = (runs[-1][0], i + 1, floats)
        else:
            runs.append((i, i + 1, floats))
    return tuple(runs)


def _suspect(text: bytes) -> bool:
    """Whether orjson's text may differ from ``repr``'s: an exponent, a NaN or an infinity (null), a tiny one."""
    return b"e" in text or b"n" in text or b"0.0000" in text


def _mended(text: bytes, values: Sequence[float]) -> bytes:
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
            cells[i] = repr(values[i]).encode()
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
            for start, end, floats in runs:
                if floats:
                    run = row[start:end]
                    cells.append(_mended(orjson.dumps(run)[1:-1], run))
                else:
                    cells += [_cell(value) for value in row[start:end]]
            line = b",".join(cells)
            lines.append(b'""' if line == b"" and len(row) == 1 else line)  # as csv marks a lone empty field
    return b"".join(line + b"\r\n" for line in lines)
