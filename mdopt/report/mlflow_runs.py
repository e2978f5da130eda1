"""``mlflow:EXPERIMENT``: read an experiment's runs back through the MLflow client."""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from ..outputs import BEST, HISTORY
from .runs import CONFIG, Run, read_run_dir

MLFLOW_PREFIX = "mlflow:"
PARENT_TAG = "mlflow.parentRunId"
ROLE_TAG = "mdopt.role"


def tracking_uri(given: str | None) -> str:
    """The store to read: ``--tracking-uri``, else MLflow's environment variable, else mdopt's default."""
    import os

    from ..tracking.mlflow_tracker import default_uri

    return given or os.environ.get("MLFLOW_TRACKING_URI") or default_uri(Path.cwd())


def load_experiment(name: str, download_dir: Path, given_uri: str | None) -> list[Run]:
    """Every optimisation run of experiment ``name`` (not the sweeps' parent runs), downloaded."""
    from mlflow.tracking import MlflowClient

    uri = tracking_uri(given_uri)
    client = MlflowClient(tracking_uri=uri)
    experiment = client.get_experiment_by_name(name)
    if experiment is None:
        names = sorted(e.name for e in client.search_experiments())
        raise ConfigError(f"unknown mlflow experiment {name!r} in {uri}; experiments: {', '.join(names) or '(none)'}")
    found = [r for r in client.search_runs([experiment.experiment_id], max_results=50000)
             if r.data.tags.get(ROLE_TAG) != "sweep"]
    if not found:
        raise ConfigError(f"no runs found in mlflow experiment {name!r} ({uri})")
    runs = []
    for record in sorted(found, key=lambda r: r.info.start_time or 0):
        run_id = record.info.run_id
        target = download_dir / run_id
        target.mkdir(parents=True, exist_ok=True)
        for artifact in (CONFIG, HISTORY, BEST):
            try:
                client.download_artifacts(run_id, artifact, str(target))
            except Exception:  # a run that failed before writing it
                pass
        if not (target / HISTORY).is_file() or not (target / CONFIG).is_file():
            continue
        end = record.info.end_time or record.info.start_time
        runs.append(read_run_dir(
            target, wall_time=max((end - record.info.start_time) / 1000.0, 0.0),
            parent_run=record.data.tags.get(PARENT_TAG), tracking_uri=uri,
            name=record.data.tags.get("mdopt.run_name") or record.info.run_name or run_id,
        ))
    if not runs:
        raise ConfigError(f"no run of mlflow experiment {name!r} has {HISTORY} and {CONFIG} artifacts")
    return runs
