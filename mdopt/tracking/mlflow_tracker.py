"""MLflow tracking: one MLflow run per optimisation, metrics logged in batches.

The default store is ``sqlite:///<launch dir>/mlflow.db``, so every run and every sweep job
started from one directory lands in one store that ``mlflow ui`` there shows. Metrics are
buffered and sent in one ``log_batch`` call at most once a second (and at the end): the
loop can run thousands of evaluations a second, and the history file already holds every
row, so nothing is lost if the process dies between two flushes. Once writing them costs
more than ``OFFLOAD_SHARE`` of the run's time (a fast evaluator with small generations),
the batches go to a child process that writes them (:mod:`.metric_writer`), and the loop
no longer waits for the store. :func:`check` tries a tracking URI before the run starts:
MLflow itself retries an unreachable server for minutes.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import ConfigError, TrackingError
from ..loop import GenerationReport, LoopState
from ..stats import GenerationStats
from .base import RunInfo, Tracker
from .metric_writer import MetricWriter, Point
from .store import ensure_sqlite_store, sqlite_path

_FLUSH_SECONDS = 1.0
OFFLOAD_SHARE = 0.05  # of the run's time spent writing metrics, beyond which a child process writes them
_BATCH = 100  # MLflow's limit of params per log_batch call
_PARAM_VALUE_LIMIT = 6000
CONNECT_TIMEOUT = 10.0  # seconds for a tracking server to answer before the run is refused


def default_uri(launch_dir: Path) -> str:
    return f"sqlite:///{(launch_dir / 'mlflow.db').resolve()}"


class MlflowTracker(Tracker):
    """``artifact_root``, if given, is where new experiments keep their artifacts (the
    default store keeps them beside ``mlflow.db``, not in whatever directory is current).

    ``start`` opens the run in a thread: MLflow's client and store cost the head about two
    seconds of imports (MLflow's, SQLAlchemy's models), and the loop's first generations need
    not wait for them; their metrics wait in the buffer meanwhile.
    """

    def __init__(self, uri: str, artifact_root: Path | None = None) -> None:
        self.uri = uri
        self.artifact_root = artifact_root
        self.location = uri
        self._client: Any = None
        self._opening: threading.Thread | None = None
        self._failure: BaseException | None = None
        self._pending: list[Point] = []
        self._already: set[int] = set()
        self._last_flush = time.monotonic()
        # Seconds this process spent writing metrics since the first write (which also pays
        # SQLAlchemy's one-off set-up, so it is not counted), to judge their share of the time.
        self._spent = 0.0
        self._counting_since: float | None = None
        self._writer: MetricWriter | None = None
        self.run_id: str | None = None
        self.experiment_id: str | None = None

    def start(self, info: RunInfo) -> None:
        self._opening = threading.Thread(target=self._open, args=(info,), name="mdopt-mlflow-open", daemon=True)
        self._opening.start()

    def opened(self, wait: bool = True) -> bool:
        opening = self._opening
        if opening is not None:
            if not wait and opening.is_alive():
                return False
            opening.join()
            self._opening = None
            if self._failure is not None:
                raise self._failure
        return self.run_id is not None

    def _open(self, info: RunInfo) -> None:
        try:
            from mlflow.entities import Param, RunTag
            from mlflow.tracking import MlflowClient

            self._client = client = MlflowClient(tracking_uri=self.uri)
            self.experiment_id = self._experiment(info.experiment)
            if info.resume_id is not None:
                client.update_run(info.resume_id, status="RUNNING")
                self.run_id = info.resume_id
                return
            run = client.create_run(self.experiment_id, run_name=info.run_name, tags=dict(info.tags))
            params = [Param(k, str(v)[:_PARAM_VALUE_LIMIT]) for k, v in info.params.items()]
            for start in range(0, len(params), _BATCH):
                client.log_batch(run.info.run_id, params=params[start : start + _BATCH])
            client.log_batch(run.info.run_id, tags=[RunTag("mdopt.run_name", info.run_name)])
            self.run_id = run.info.run_id
        except Exception as error:  # raised in the loop's thread, by opened
            lines = [line for line in str(error).splitlines() if line.strip()] or [type(error).__name__]
            self._failure = TrackingError(
                f"cannot open the run in the MLflow store {self.uri}: {lines[0]}; "
                "repair or move the store, choose another with tracking.uri=..., or run with tracking=none")

    def _experiment(self, name: str) -> str:
        found = self._client.get_experiment_by_name(name)
        if found is not None:
            return found.experiment_id
        location = None if self.artifact_root is None else (self.artifact_root / name).resolve().as_uri()
        try:
            return self._client.create_experiment(name, artifact_location=location)
        except Exception:  # another sweep job created it a moment ago
            found = self._client.get_experiment_by_name(name)
            if found is None:
                raise
            return found.experiment_id

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        self._buffer(report.stats)
        if time.monotonic() - self._last_flush >= _FLUSH_SECONDS and self.opened(wait=False):
            self.flush()
            since = self._counting_since
            if self._writer is None and since is not None and self._spent > OFFLOAD_SHARE * (time.monotonic() - since):
                self._writer = MetricWriter(self.uri, self.run_id)  # type: ignore[arg-type]  # set once flushed

    def catch_up(self, stats: Sequence[GenerationStats]) -> None:
        # The store says which generations arrived before the interruption; results are
        # deterministic, so a generation that is run again is not logged twice.
        if not self.opened():
            return
        self._already = {m.step for m in self._client.get_metric_history(self.run_id, "evaluations")}
        for generation in stats:
            self._buffer(generation)
        self.flush()

    @property
    def offloaded(self) -> bool:
        """Whether metrics now go to the writer process."""
        return self._writer is not None

    def _buffer(self, stats: GenerationStats) -> None:
        if stats.generation in self._already:
            return
        stamp = int(time.time() * 1000)
        self._pending.extend((k, float(v), stamp, stats.generation) for k, v in stats.metrics().items())

    def flush(self) -> None:
        if self.run_id is None or not self._pending:
            return
        started = time.monotonic()
        if self._writer is not None:
            self._writer.send(self._pending)
        else:
            from mlflow.entities import Metric

            metrics = [Metric(*point) for point in self._pending]
            for start in range(0, len(metrics), 1000):  # MLflow's limit of metrics per call
                self._client.log_batch(self.run_id, metrics=metrics[start : start + 1000])
        self._pending = []
        self._last_flush = time.monotonic()
        if self._counting_since is None:
            self._counting_since = self._last_flush
        else:
            self._spent += self._last_flush - started

    def finish(self, status: str, artifacts: Sequence[Path] = ()) -> None:
        if not self.opened():
            return
        try:
            self.flush()
            if self._writer is not None and not self._writer.close():
                print("mdopt: some per-generation metrics may be missing from MLflow (see above)", file=sys.stderr)
            self._writer = None
            for path in artifacts:
                if path.exists():
                    self._client.log_artifact(self.run_id, str(path))
        finally:
            self._client.set_terminated(self.run_id, status=status)


def _uri(settings: Mapping[str, Any]) -> str | None:
    uri = settings.get("uri")
    if uri is not None and (not isinstance(uri, str) or not uri):
        raise ConfigError(f"tracking.uri must be a tracking URI string, got {uri!r}")
    return uri


def check(settings: Mapping[str, Any]) -> None:
    """Refuse a tracking URI of a scheme MLflow does not know, or a server that does not answer.

    Nothing is created: a database or file store is made by the run itself.
    """
    from urllib.parse import urlsplit

    uri = _uri(settings)
    if uri is None:
        return
    timeout = settings.get("connect_timeout")
    if timeout is None:
        timeout = CONNECT_TIMEOUT
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or timeout <= 0:
        raise ConfigError(f"tracking.connect_timeout must be a positive number of seconds, got {timeout!r}")
    from mlflow.exceptions import MlflowException
    from mlflow.tracking._tracking_service.utils import _tracking_store_registry as stores

    try:
        stores.get_store_builder(uri)
    except MlflowException:
        schemes = ", ".join(sorted(s for s in getattr(stores, "_registry", {}) if s))
        raise ConfigError(
            f"tracking.uri {uri!r} has a scheme MLflow does not know; use one of: {schemes} (or leave it unset)"
        ) from None
    if urlsplit(uri).scheme in ("http", "https"):
        from ..errors import NetworkError
        from ..network import http_unreachable

        problem = http_unreachable(f"{uri.rstrip('/')}/health", timeout)
        if problem is not None:
            raise NetworkError(
                f"cannot reach the MLflow tracking server at tracking.uri={uri}: {problem}; "
                "check that the server is running and the address, or leave tracking.uri unset for mlflow.db here"
            )


def build(settings: Mapping[str, Any], launch_dir: Path) -> MlflowTracker:
    uri = _uri(settings)
    artifact_root = launch_dir / "mlruns" if uri is None else None
    uri = uri or default_uri(launch_dir)
    database = sqlite_path(uri)
    if database is not None:
        ensure_sqlite_store(database, artifact_root or Path("mlruns"))  # MLflow's own default: ./mlruns
    return MlflowTracker(uri, artifact_root=artifact_root)
