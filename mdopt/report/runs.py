"""Finished or interrupted runs read back from their directories for a report.

A run directory is one with ``config.yaml`` and ``history.csv``; a sweep directory holds
several. (``mlflow_runs`` downloads a tracked run's files and reads them the same way.)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import ConfigError
from ..history_table import HistoryTable, read_table
from ..outputs import BEST, HISTORY
from ..sweep import read_sweep

CONFIG = "config.yaml"
_REPORT_DIR = "report"


@dataclass(frozen=True)
class History:
    """A run's ``history.csv``: one entry per evaluation, in evaluation order."""

    generation: np.ndarray
    objective: np.ndarray
    feasible: np.ndarray
    #: Every column by name, typed (parameters included), for what the fixed fields leave out.
    table: HistoryTable

    def __len__(self) -> int:
        return int(self.generation.size)


@dataclass(frozen=True)
class Run:
    """One run: where it came from, its resolved config, its history and best candidate."""

    name: str
    source: str
    config: Mapping[str, Any]
    history: History
    best: Mapping[str, Any]
    #: Seconds from start to end of the run (MLflow's times, or its files' modification times).
    wall_time: float
    #: The MLflow run of the sweep it belongs to, if any.
    parent_run: str | None
    tracking_uri: str | None

    @property
    def system(self) -> str:
        return str((self.config.get("system") or {}).get("name"))

    @property
    def seed(self) -> Any:
        return self.config.get("seed")


def read_history(path: Path) -> History:
    table = read_table(path)
    for needed in ("generation", "objective", "feasible"):
        if needed not in table:
            raise ConfigError(f"{path} has no column {needed!r}; is it an mdopt history?")
    return History(
        generation=table.numbers("generation").astype(int),
        objective=table.numbers("objective"),
        feasible=table.flags("feasible"),
        table=table,
    )


def _yaml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        return {}
    # libyaml's loader where PyYAML has it: a race-car config and best.yaml load about ten times faster.
    document = yaml.load(path.read_text(encoding="utf-8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    return document if isinstance(document, dict) else {}


def read_run_dir(directory: Path, wall_time: float | None = None, parent_run: str | None = None,
                 tracking_uri: str | None = None, name: str | None = None) -> Run:
    """A run from its directory; ``wall_time`` defaults to the files' modification times."""
    history_path, config_path = directory / HISTORY, directory / CONFIG
    if wall_time is None:
        wall_time = max(history_path.stat().st_mtime - config_path.stat().st_mtime, 0.0)
    if parent_run is None:
        sweep = read_sweep(directory.parent) or {}
        parent_run, tracking_uri = sweep.get("parent_run_id"), sweep.get("tracking_uri")
    return Run(
        name=name or directory.name, source=str(directory), config=_yaml(config_path),
        history=read_history(history_path), best=_yaml(directory / BEST), wall_time=float(wall_time),
        parent_run=parent_run, tracking_uri=tracking_uri,
    )


def _is_run_dir(path: Path) -> bool:
    return (path / HISTORY).is_file() and (path / CONFIG).is_file()


def run_dirs(path: Path) -> list[Path]:
    """``path`` itself if it is a run directory, else every run directory below it, sorted."""
    if _is_run_dir(path):
        return [path]
    found = [h.parent for h in path.rglob(HISTORY) if _is_run_dir(h.parent) and _REPORT_DIR not in h.parts]
    return sorted(found, key=lambda p: (len(p.parts), natural_key(str(p))))


def natural_key(text: str) -> list[Any]:
    """Sort key that puts ``2_x`` before ``10_x``."""
    import re

    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", text)]
