"""What ``mdopt racecar-mincurv`` reads and writes: a run's LQR gains, the TUM raceline CSV,
the comparison table and the picture.

``mincurv.csv`` is in the TUM raceline format of global_racetrajectory_optimization
(``# s_m; x_m; y_m; psi_rad; kappa_radpm; vx_mps; ax_mps2``, semicolon-separated), where
``psi_rad`` is TUM's heading: zero pointing north (+y), counterclockwise positive, so
mdopt's heading (zero along +x) less pi/2.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mdopt import ConfigError, Subspace

from .picture import save_figure, speed_path, track_figure
from .raceline import RaceLine
from .track_geometry import wrap_angle

CSV = "mincurv.csv"
YAML = "mincurv.yaml"
PICTURE = "mincurv.png"
TUM_HEADER = "s_m; x_m; y_m; psi_rad; kappa_radpm; vx_mps; ax_mps2"
GAINS = ("q1", "q2", "q3", "q4", "r")
#: The paper's table on Spielberg, seconds for two laps (Zheng et al.).
PAPER_SPIELBERG = {"theoretical": 67.80, "lqr_default": 73.64, "lqr_tuned": 69.34, "joint_optimum": 62.93}

#: The search space's domains, in mdopt's order; a joint optimum searched all of them.
SUBSPACES = tuple(s.value for s in Subspace)


@dataclass(frozen=True)
class RunGains:
    """The LQR gains of a run's best candidate, that candidate's own time, and what the run optimised."""

    gains: dict[str, float]
    source: str
    #: The run's best objective (seconds for its laps), if its best.yaml has one.
    best: float | None
    #: The subspaces it searched, from its config's ``space.freeze``; the joint optimum searched all three.
    searched: tuple[str, ...]
    optimizer: str
    controller: str

    @property
    def joint(self) -> bool:
        return set(self.searched) == set(SUBSPACES)

    @property
    def key(self) -> str:
        """The comparison table's row for the run's best: the paper's joint optimum only if it was one."""
        return "joint_optimum" if self.joint else "run_best"

    def label(self) -> str:
        """What the run's best is, from what it optimised: ``joint optimum (CMA + LQR run)``, or
        ``run's best, CMA on control only (physical, decision frozen)``."""
        optimizer = self.optimizer or "its optimiser"
        # A run that searched the controller type too (controller=any) chose LQR, or it would have no gains.
        searched_type = self.controller not in ("", "lqr")
        chosen = f"controller={self.controller}, LQR chosen"
        if self.joint:
            return f"joint optimum ({optimizer} run with {chosen})" if searched_type else \
                f"joint optimum ({optimizer} + LQR run)"
        frozen = ", ".join(s for s in SUBSPACES if s not in self.searched)
        return (f"run's best, {optimizer} on {', '.join(self.searched) or 'nothing'} only ({frozen} frozen"
                f"{'; ' + chosen if searched_type else ''})")


def _find(document: Any, names: tuple[str, ...]) -> dict[str, float]:
    """The first mapping, searched depth first, that holds every one of ``names``: as such, or as the
    sub-parameters of a conditional's ``lqr`` option (``controller_type.lqr.q1`` of ``controller=any``)."""
    if isinstance(document, Mapping):
        keys = {name: [k for k in document if k == name or str(k).endswith(f".lqr.{name}")] for name in names}
        if all(keys.values()):
            return {name: float(document[found[0]]) for name, found in keys.items()}
        for value in document.values():
            found = _find(value, names)
            if found:
                return found
    return {}


def read_run_gains(run: Path) -> RunGains:
    """The LQR gains in ``run``'s best.yaml (or ``run`` itself if it is a file)."""
    best_path = run / "best.yaml" if run.is_dir() else run
    if not best_path.is_file():
        raise ConfigError(f"--gains-from: {best_path} does not exist; give a run directory with a best.yaml")
    try:
        best = yaml.safe_load(best_path.read_text()) or {}
        gains = _find(best.get("params", best), GAINS) if isinstance(best, Mapping) else {}
    except (yaml.YAMLError, TypeError, ValueError) as error:
        raise ConfigError(f"--gains-from: cannot read {best_path}: {str(error).splitlines()[0]}") from None
    if not gains:
        raise ConfigError(f"--gains-from: {best_path} holds no LQR gains ({', '.join(GAINS)}); "
                          "give a run made with controller=lqr (or controller=any whose best chose LQR)")
    config_path = best_path.parent / "config.yaml"
    config = (yaml.safe_load(config_path.read_text()) if config_path.is_file() else None) or {}
    freeze = (config.get("space") or {}).get("freeze") or []
    frozen = {freeze} if isinstance(freeze, str) else set(freeze)
    objective = best.get("objective")
    return RunGains(gains, str(best_path.parent), None if objective is None else float(objective),
                    tuple(s for s in SUBSPACES if s not in frozen),
                    str((config.get("optimizer") or {}).get("name", "")),
                    str((config.get("controller") or {}).get("name", "")))


def lap_time(line: RaceLine) -> float:
    """Seconds for one flying lap at the line's speeds (each segment at the mean of its ends)."""
    v = line.pv
    return float(np.sum(2.0 * line.spacing / (v + np.roll(v, -1))))


def write_tum_csv(line: RaceLine, path: Path) -> Path:
    """The line in TUM's raceline format: one row per point, the lap not closed."""
    v = line.pv
    ax = (np.roll(v, -1) ** 2 - v**2) / (2.0 * line.spacing)
    psi = wrap_angle(line.ppsi - 0.5 * math.pi)
    table = np.column_stack((line.ps, line.px, line.py, psi, line.pkappa, v, ax))
    np.savetxt(path, table, delimiter="; ", fmt="%.7f", header=TUM_HEADER, comments="# ")
    return path


def table_rows(times: Mapping[str, float | str | None], labels: Mapping[str, str]) -> list[str]:
    """The comparison table as text lines, the paper's figure beside each row that has one."""
    width = max(31, *map(len, labels.values()))
    lines = [f"{'':{width}} {'mdopt':>30} {'paper':>7}"]
    for key, label in labels.items():
        value = times.get(key)
        shown = f"{value:.2f}" if isinstance(value, float) else str(value if value is not None else "-")
        paper = f"{PAPER_SPIELBERG[key]:.2f}" if key in PAPER_SPIELBERG else "-"
        lines.append(f"{label:{width}} {shown:>30} {paper:>7}")
    lines.append("(paper: Spielberg, seconds for two laps)")
    return lines


def write_yaml(document: dict[str, Any], path: Path) -> Path:
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def draw(line: RaceLine, path: Path, title: str) -> Path:
    """Track edges, centerline, and the line coloured by its speed profile."""
    figure, axes = track_figure(line.track)
    x, y, v = (np.append(a, a[0]) for a in (line.px, line.py, line.pv))
    speed_path(figure, axes, x, y, v, "speed profile [m/s]", linewidths=2.2, label="minimum-curvature line")
    return save_figure(figure, axes, path, title)
