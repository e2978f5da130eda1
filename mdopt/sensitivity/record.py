"""Logging a study into the run's own MLflow run, found again by the run directory it was tagged with.

The run's ``tracking`` config says which store; with the default store (``mlflow.db`` in
the directory the run was launched from, which is not recorded), the study looks for
``mlflow.db`` in the current directory and in the run directory's ancestors. The run keeps
its status: the study only adds artifacts (under ``sensitivity/``) and metrics.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from .source import RunSource

ARTIFACT_PATH = "sensitivity"


def log_to_run(source: RunSource, artifacts: Sequence[Path], metrics: Mapping[str, Sequence[float]]) -> str | None:
    """Add ``artifacts`` and ``metrics`` (name -> one value per step) to the run's MLflow run; its id, or None."""
    tracking = source.prepared.config.get("tracking") or {}
    if tracking.get("name") != "mlflow":
        return None
    from mlflow.entities import Metric
    from mlflow.tracking import MlflowClient

    from ..tracking.mlflow_tracker import default_uri

    directory = str(source.run_dir.resolve())
    experiment = str(tracking.get("experiment") or source.prepared.system.name)
    uris = [tracking["uri"]] if tracking.get("uri") else [
        default_uri(d) for d in (Path.cwd(), *source.run_dir.resolve().parents) if (d / "mlflow.db").is_file()
    ]
    for uri in dict.fromkeys(uris):
        client = MlflowClient(tracking_uri=uri)
        found = client.get_experiment_by_name(experiment)
        if found is None:
            continue
        runs = client.search_runs([found.experiment_id], filter_string=f"tags.run_dir = '{directory}'", max_results=1)
        if not runs:
            continue
        run_id = runs[0].info.run_id
        for path in artifacts:
            client.log_artifact(run_id, str(path), artifact_path=ARTIFACT_PATH)
        stamp = int(time.time() * 1000)
        points = [Metric(name, float(v), stamp, step) for name, values in metrics.items() for step, v in enumerate(values)]
        for start in range(0, len(points), 1000):  # MLflow's limit of metrics per call
            client.log_batch(run_id, metrics=points[start : start + 1000])
        return run_id
    return None
