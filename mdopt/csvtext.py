"""CSV text byte for byte as ``csv.writer`` writes it (the excel dialect), its floats formatted in bulk.

A Python float's shortest exact text (``repr``, what ``csv`` writes) costs about 0.5 µs; a
race-car history row has 122 cells, so formatting the rows was the largest part of the
head's own work. orjson writes the same shortest digits about fifteen times faster for a
whole list at once; only its notation differs, outside [1e-4, 1e16), where Python switches
to an exponent (``1e-05``, orjson ``0.00001``): those few floats, and NaN and the
infinities, are formatted by ``repr``. Every other cell is written as ``csv`` writes it:
``None`` empty, anything else by ``str`` (a float's ``str`` is its ``repr``), quoted when it
holds a comma, a quote or a line break.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import orjson

# orjson's notation equals repr's for zero and for these magnitudes (tests/test_csvtext.py);
# outside them it writes an exponent or 0.0000..., which is what csv_bytes looks for
_LOW, _HIGH = 1e-4, 1e16
_QUOTED = (",", '"', "\r", "\n")


def _cell(value: Any) -> bytes:
    if value is None:
        return b""
    text = str(value)
    if any(c in text for c in _QUOTED):
        text = '"' + text.replace('"', '""') + '"'
    return text.encode("utf-8")


def csv_bytes(rows: Iterable[Sequence[Any]]) -> bytes:
    """The rows as ``csv.writer(...).writerows(rows)`` writes them, encoded as UTF-8."""
    rows = list(rows)
    cells = [value for row in rows for value in row]
    others = [i for i, value in enumerate(cells) if type(value) is not float]
    # Every cell through orjson at once, those that are not floats as 0.0, then mended.
    floats = cells.copy()
    for i in others:
        floats[i] = 0.0
    text = orjson.dumps(floats)
    out = text[1:-1].split(b",") if floats else []
    for i in others:
        out[i] = _cell(cells[i])
    if b"e" in text or b"n" in text or b"0.0000" in text:  # an exponent, a NaN or an infinity (null), or a tiny one
        magnitude = np.abs(np.array(floats))
        for i in np.flatnonzero(~((magnitude == 0.0) | ((magnitude >= _LOW) & (magnitude < _HIGH)))).tolist():
            out[i] = repr(floats[i]).encode()  # NaN and the infinities fail both comparisons too
    lines, start = [], 0
    for row in rows:
        end = start + len(row)
        line = b",".join(out[start:end])
        lines.append(b'""' if line == b"" and len(row) == 1 else line)  # as csv marks a lone empty field
        start = end
    return b"".join(line + b"\r\n" for line in lines)
