"""Starting from a known race line (``system.raceline.init=FILE``): read it, and turn it into offsets.

Two formats load: a TUM-format race line (the F1TENTH racetracks' ``NAME_raceline.csv``),
``;``-separated with a ``#`` comment header naming ``s_m; x_m; y_m; psi_rad; kappa_radpm;
vx_mps; ax_mps2``, and any x,y CSV (``,`` or ``;``, a header naming ``x_m, y_m`` or
``x, y``, or no header and x, y in the first two columns).

:func:`offsets_along` projects the line onto each control point's normal: the offset is
where the line crosses that normal (the crossing nearest the control point), in units of
the half-width, so the construction's line passes through the same points.
:func:`initial_offsets` does both for a file and clips the offsets to their bounds: it is
what ``system.raceline.init`` (or a catalogue's race line, ``track.raceline``) feeds.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from mdopt import ConfigError

from .raceline import Construction
from .track_csv import is_number, read_text

MIN_POINTS = 4
#: How far (in half-widths) from a control point a crossing may be and still count as on the track.
REACH = 3.0


def _columns(header: list[str]) -> tuple[int, int]:
    names = ["".join(name.split()).lower() for name in header]
    for x, y in (("x_m", "y_m"), ("x", "y")):
        if x in names and y in names:
            return names.index(x), names.index(y)
    return 0, 1


def read_raceline(path: str | Path, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """The x and y of a race line file (see the module docstring), times ``scale``."""
    source = str(path)
    text = read_text(path, "race line")
    header: list[str] = []
    rows: list[tuple[float, float]] = []
    columns = (0, 1)
    separator = ";" if ";" in text else ","
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        fields = stripped.lstrip("#").split(separator)
        if stripped.startswith("#") or (not rows and not is_number(fields[0])):
            if not rows:
                header = fields
                columns = _columns(header)
            continue
        if len(fields) <= max(columns):
            raise ConfigError(f"{source}, line {number}: expected at least {max(columns) + 1} "
                              f"{separator!r}-separated values, got {len(fields)}")
        try:
            point = (float(fields[columns[0]]), float(fields[columns[1]]))
        except ValueError:
            raise ConfigError(f"{source}, line {number}: not a number in {stripped!r}") from None
        if not all(math.isfinite(v) for v in point):
            raise ConfigError(f"{source}, line {number}: non-finite value in {stripped!r}")
        rows.append(point)
    if len(rows) < MIN_POINTS:
        raise ConfigError(f"{source}: {len(rows)} point(s); a race line needs at least {MIN_POINTS} rows of x, y")
    data = np.array(rows) * scale
    return data[:, 0].copy(), data[:, 1].copy()


def offsets_along(construction: Construction, x: np.ndarray, y: np.ndarray, *, source: str = "race line") -> np.ndarray:
    """The offsets whose control points lie on the closed polyline (x, y), unclipped."""
    px, py = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    anchors, normals = construction.anchors, construction.normals
    # Coordinates of every vertex in each control point's frame: across (along the normal)
    # and along (perpendicular to it); a segment crosses the normal where `along` changes sign.
    rel_x, rel_y = px[None, :] - anchors[:, :1], py[None, :] - anchors[:, 1:]
    nx, ny = normals[:, :1], normals[:, 1:]
    along = rel_x * -ny + rel_y * nx
    across = rel_x * nx + rel_y * ny
    along_next, across_next = np.roll(along, -1, axis=1), np.roll(across, -1, axis=1)
    crosses = (along <= 0) != (along_next <= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = along / (along - along_next)
    at = np.where(crosses, across + t * (across_next - across), np.inf)
    nearest = np.argmin(np.abs(at), axis=1)
    shift = at[np.arange(len(anchors)), nearest]
    reach = REACH * construction.half_widths
    far = np.flatnonzero(~(np.abs(shift) <= reach))
    if far.size:
        i = int(far[0])
        raise ConfigError(
            f"{source} does not pass near control point {i} at ({anchors[i, 0]:.2f}, {anchors[i, 1]:.2f}); "
            f"is it a line on this track (same frame and track.scale)?"
        )
    return shift / construction.half_widths


def initial_offsets(construction: Construction, path: str | Path, *, scale: float = 1.0, lower: Any = -np.inf,
                    upper: Any = np.inf) -> tuple[np.ndarray, str]:
    """The offsets that follow the race line file ``path``, clipped to [lower, upper], and a
    warning ("" if none) saying how many had to be clipped."""
    x, y = read_raceline(path, scale)
    wanted = offsets_along(construction, x, y, source=f"race line {path}")
    count = construction.count
    init = np.clip(wanted, np.broadcast_to(np.asarray(lower, dtype=float), (count,)),
                   np.broadcast_to(np.asarray(upper, dtype=float), (count,)))
    clipped = int(np.count_nonzero(init != wanted))
    if not clipped:
        return init, ""
    worst = float(np.max(np.abs(init - wanted)))
    return init, (f"race line {path}: {clipped} of {count} initial offsets clipped to the bounds "
                  f"(by up to {worst:.2f} half-widths)")
