"""Reading centerline CSV files: the F1TENTH racetracks format and the TUM racetrack-database format.

Both are comma-separated with a header naming the columns::

    # x_m, y_m, w_tr_right_m, w_tr_left_m
    0.0, 0.0, 1.1, 1.1
    ...

The first point is not repeated at the end (if it is, it is dropped). F1TENTH files are at
car scale, TUM files in real-circuit metres; either way the caller picks a ``scale``.
"""

from __future__ import annotations

import math
from numbers import Real
from pathlib import Path

import numpy as np

from mdopt import ConfigError

COLUMNS = ("x_m", "y_m", "w_tr_right_m", "w_tr_left_m")
MIN_POINTS = 4


def _header(line: str, source: str) -> list[int]:
    """Column indices of x, y and the two widths, from a header line."""
    names = ["".join(field.split()) for field in line.lstrip("#").split(",")]
    missing = [name for name in COLUMNS if name not in names]
    if missing:
        raise ConfigError(
            f"{source}: header {line.strip()!r} lacks column(s) {', '.join(missing)}; "
            f"expected '# {', '.join(COLUMNS)}'"
        )
    return [names.index(name) for name in COLUMNS]


def is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_text(path: str | Path, kind: str) -> str:
    """The text of a file, or a one-line ConfigError naming it as a ``kind`` file."""
    try:
        return Path(path).read_text()
    except FileNotFoundError:
        raise ConfigError(f"{kind} file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read {kind} file {path}: {exc}") from None


def read_centerline_csv(path: str | Path, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Points and widths of a centerline file, times ``scale``: (x, y, w_right, w_left)."""
    source = str(path)
    if not (isinstance(scale, Real) and not isinstance(scale, bool) and math.isfinite(scale) and scale > 0):
        raise ConfigError(f"track scale must be a positive number, got {scale!r} (for {source})")
    text = read_text(path, "track")
    lines = [(k + 1, line) for k, line in enumerate(text.splitlines()) if line.strip()]
    if not lines:
        raise ConfigError(f"{source}: the file is empty; expected a header '# {', '.join(COLUMNS)}' and rows")
    first = lines[0][1]
    if not first.lstrip().startswith("#") and all(is_number(f) for f in first.split(",")):
        raise ConfigError(f"{source}: missing header; the first line must be '# {', '.join(COLUMNS)}'")
    columns = _header(first, source)
    width = max(columns) + 1

    rows = []
    for number, line in lines[1:]:
        if line.lstrip().startswith("#"):
            continue
        fields = line.split(",")
        if len(fields) < width:
            raise ConfigError(f"{source}, line {number}: expected {width} comma-separated values, got {len(fields)}")
        try:
            values = [float(fields[c]) for c in columns]
        except ValueError:
            raise ConfigError(f"{source}, line {number}: not a number in {line.strip()!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"{source}, line {number}: non-finite value in {line.strip()!r}")
        if values[2] <= 0.0 or values[3] <= 0.0:
            raise ConfigError(
                f"{source}, line {number}: track widths must be positive, got {values[2]:g} and {values[3]:g}"
            )
        rows.append(values)

    data = np.array(rows, dtype=float).reshape(-1, 4) * scale
    data = _drop_repeats(data)
    if len(data) < MIN_POINTS:
        raise ConfigError(f"{source}: {len(data)} distinct point(s); a closed track needs at least {MIN_POINTS}")
    return data[:, 0].copy(), data[:, 1].copy(), data[:, 2].copy(), data[:, 3].copy()


def _drop_repeats(data: np.ndarray) -> np.ndarray:
    """Without consecutive duplicate points, nor a last point repeating the first."""
    if len(data) < 2:
        return data
    step = np.hypot(np.diff(data[:, 0]), np.diff(data[:, 1]))
    positive = step[step > 0]
    tol = 1e-6 * (float(np.median(positive)) if positive.size else 1.0)
    keep = np.concatenate(([True], step > tol))
    data = data[keep]
    if len(data) > 1 and math.hypot(data[-1, 0] - data[0, 0], data[-1, 1] - data[0, 1]) <= tol:
        data = data[:-1]
    return data
