"""The paper's race-line construction (``system.raceline.construction=paper``).

As TunerCar's code built it (github.com/hzheng40/tunercar, branch sdcps, ``es/utils.py``:
``subsample`` and ``perturb``; called from ``es/worker.py`` with ``conf.num_ctrl`` points):

* control points on the track file's own points at ``np.linspace(0, k - 1, N, dtype=int)``;
* each moved along its *chord* normal, the right-hand perpendicular of the segment to the
  next control point (the last one's to the first), by ``offset`` times the half-width;
* a periodic quintic interpolating spline through them, ``splprep(k=5, per=True, s=0)``
  with its default (normalised chord-length) parameter;
* sampled at 1000 points evenly spaced in that parameter (``np.arange(0, 1, 1/1000)``),
  heading and curvature from the spline's derivatives.

``splprep(per=True)`` takes the last point as a repeat of the first, so, exactly as in the
paper's runs, the spline closes at control point 0 and the last control point's offset has
no effect. The samples are evenly spaced in the parameter, hence only nearly so in arc
length (the controllers take any spacing).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import splev, splprep

from mdopt import ConfigError

from .track import Track
from .track_geometry import Sampled, wrap_angle

#: Spline degree and samples of the paper's code.
DEGREE = 5
SAMPLES = 1000


class PaperConstruction:
    """The paper's construction for one track and control-point count (see the module docstring)."""

    name = "paper"

    def __init__(self, track: Track, count: int, *, samples: int = SAMPLES) -> None:
        points = track.source_points
        if not isinstance(count, (int, np.integer)) or not DEGREE + 2 <= count <= len(points):
            raise ConfigError(
                f"the paper's race line needs {DEGREE + 2} to {len(points)} control points on this track, got {count!r}"
            )
        self.track, self.count, self.samples = track, int(count), int(samples)
        self.indices = np.linspace(0, len(points) - 1, count, dtype=int)
        chosen = points[self.indices]
        self.anchors = np.ascontiguousarray(chosen[:, :2])
        chord = np.roll(self.anchors, -1, axis=0) - self.anchors
        self.normals = np.column_stack((chord[:, 1], -chord[:, 0])) / np.hypot(chord[:, 0], chord[:, 1])[:, None]
        self.half_widths = 0.5 * (chosen[:, 2] + chosen[:, 3])

    def geometry(self, offsets: np.ndarray) -> tuple[Sampled, np.ndarray]:
        """The paper's 1000 spline samples through ``offsets``, and the control points."""
        points = self.anchors + (offsets * self.half_widths)[:, None] * self.normals
        tck, _ = splprep([points[:, 0], points[:, 1]], k=DEGREE, s=0.0, per=1, quiet=1)
        u = np.arange(self.samples) / self.samples
        x, y = splev(u, tck)
        dx, dy = splev(u, tck, der=1)
        ddx, ddy = splev(u, tck, der=2)
        kappa = (dx * ddy - dy * ddx) / (dx * dx + dy * dy) ** 1.5
        x, y = np.asarray(x), np.asarray(y)
        length = float(np.sum(np.hypot(np.diff(np.append(x, x[0])), np.diff(np.append(y, y[0])))))
        sampled = Sampled(x=x, y=y, psi=wrap_angle(np.arctan2(dy, dx)), kappa=np.asarray(kappa), length=length, t=u)
        return sampled, points
