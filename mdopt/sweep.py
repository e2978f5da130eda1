"""Sweeps (``mdopt -m``): job directory names, and the MLflow parent run that holds the jobs.

A sweep's job directories are named ``<job number>_<slug of the job's overrides>``; the slug
keeps letters, digits, ``.``, ``_`` and ``-`` only, so the name is one shell word and a value
``resume=`` accepts. When the sweep is tracked in MLflow, a Hydra callback opens one parent
run before the first job and writes its id into ``sweep.yaml`` in the sweep directory; each
job's run names it as its parent (MLflow's nested runs), and ``mdopt report`` logs the
sweep's report to it.
"""

from __future__ import annotations

import atexit
import re
from pathlib import Path
from typing import Any

import yaml
from hydra.experimental.callback import Callback

SWEEP_FILE = "sweep.yaml"
_SLUG_LENGTH = 100
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def slug(text: Any) -> str:
    """``text`` as a safe directory-name fragment: unsafe characters become ``-``, at most 100 long."""
    return _UNSAFE.sub("-", str(text)).strip("-")[:_SLUG_LENGTH]


def per_candidate(simulations: Any, scenarios: Any) -> int:
    """The budget (candidates) that spends ``simulations`` at ``scenarios`` per candidate (null: one)."""
    return max(1, int(simulations) // int(scenarios or 1))


def register_resolvers() -> None:
    """Make ``${mdopt_slug:...}`` (the sweep's ``subdir`` uses it) and ``${mdopt_per_candidate:...}``
    (an experiment comparing runs at the same number of simulations) available to configs."""
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver("mdopt_slug"):
        OmegaConf.register_new_resolver("mdopt_slug", slug)
    if not OmegaConf.has_resolver("mdopt_per_candidate"):
        OmegaConf.register_new_resolver("mdopt_per_candidate", per_candidate)


def read_sweep(directory: Path) -> dict[str, Any] | None:
    """The sweep file of ``directory`` (a sweep directory), or None if it has none."""
    path = directory / SWEEP_FILE
    if not path.is_file():
        return None
    document = yaml.safe_load(path.read_text(encoding="utf-8"))
    return document if isinstance(document, dict) else None


def parent_run_id(run_dir: Path) -> str | None:
    """The MLflow parent run of a sweep job in ``run_dir``, if its sweep opened one."""
    sweep = read_sweep(run_dir.parent)
    return None if sweep is None else sweep.get("parent_run_id")


class SweepParentRun(Callback):
    """A Hydra callback: opens the sweep's MLflow parent run before the jobs and closes it after."""

    def __init__(self) -> None:
        super().__init__()
        self._tracker: Any = None

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        from omegaconf import OmegaConf

        tracking = OmegaConf.to_container(config.tracking, resolve=True)
        if not isinstance(tracking, dict) or tracking.get("name") != "mlflow":
            return
        from .tracking.base import RunInfo
        from .tracking.mlflow_tracker import build

        sweep_dir = Path(config.hydra.sweep.dir)
        experiment = OmegaConf.select(config, "experiment.name", default=None)
        tracker = build(tracking, Path.cwd())
        tags = {"mdopt.role": "sweep", "sweep_dir": str(sweep_dir.resolve())}
        if experiment:
            tags["experiment"] = str(experiment)
        tracker.start(RunInfo(
            experiment=str(tracking.get("experiment") or config.system.name), run_name=sweep_dir.name,
            params={"overrides": " ".join(config.hydra.overrides.task)}, tags=tags,
        ))
        tracker.opened()  # its id goes into the sweep's file, for the jobs to nest under
        sweep_dir.mkdir(parents=True, exist_ok=True)
        document = {"experiment": experiment, "tracking_uri": tracker.uri, "parent_run_id": tracker.run_id}
        (sweep_dir / SWEEP_FILE).write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
        self._tracker = tracker
        # A job that fails or is interrupted exits the process without on_multirun_end.
        atexit.register(self._close, "FAILED")

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        self._close("FINISHED")

    def _close(self, status: str) -> None:
        if self._tracker is not None:
            tracker, self._tracker = self._tracker, None
            tracker.finish(status)
