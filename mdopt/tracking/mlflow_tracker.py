"""MLflow tracking: one MLflow run per optimisation, metrics logged in batches.

The default store is ``sqlite:///<launch dir>/mlflow.db``, so every run and every sweep job
started from one directory lands in one store that ``mlflow ui`` there shows. Metrics are
buffered and handed over at most once a second (and at the end) to the tracker's thread,
which writes each batch in one ``log_batch`` call while the loop goes on: the loop can run
thousands of evaluations a second, and the history file already holds every row, so nothing
is lost if the process dies between two batches. Once writing them costs more than
``OFFLOAD_SHARE`` of the run's time (a fast evaluator with small generations: the thread
then holds the GIL the loop needs), the batches go to a child process that writes them
(:mod:`.metric_writer`). :func:`check` tries a tracking URI before the run starts: MLflow
itself retries an unreachable server for minutes.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import ConfigError, MdoptError, TrackingError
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

    The store is written by a thread of the tracker's own, so the loop never waits for it:
    ``start`` has it open the run (MLflow's client and store cost the head about two seconds
    of imports, MLflow's and SQLAlchemy's models, and a first run's SQLite store another
    second of migrations, under the lock of :mod:`.store`), then it writes each batch of metrics the
    loop hands over. Batches wait in the buffer until the run is open. What the thread meets
    (a store that cannot be opened, a write refused) is raised in the loop's thread.
    """

    def __init__(self, uri: str, artifact_root: Path | None = None) -> None:
        self.uri = uri
        self.artifact_root = artifact_root
        self.location = uri
        self._client: Any = None
        self._thread: threading.Thread | None = None
        self._open_done = threading.Event()
        self._batches: queue.SimpleQueue[list[Point] | None] = queue.SimpleQueue()
        self._failure: MdoptError | None = None
        self._pending: list[Point] = []
        self._already: set[int] = set()
        self._last_flush = time.monotonic()
        # CPU seconds the thread spent writing metrics since the first write (which also pays
        # SQLAlchemy's one-off set-up, so it is not counted), to judge their share of the run's
        # time: the thread holds the GIL the loop needs while it computes.
        self._spent = 0.0
        self._counting_since: float | None = None
        self._writer: MetricWriter | None = None
        self.run_id: str | None = None
        self.experiment_id: str | None = None

    def start(self, info: RunInfo) -> None:
        self._thread = threading.Thread(target=self._serve, args=(info,), name="mdopt-mlflow", daemon=True)
        self._thread.start()

    def opened(self, wait: bool = True) -> bool:
        if self._thread is not None and wait:
            self._open_done.wait()
        self._raise_failure()
        return self._open_done.is_set() and self.run_id is not None

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        self._buffer(report.stats)
        if time.monotonic() - self._last_flush >= _FLUSH_SECONDS and self.opened(wait=False):
            self.flush()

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
        """Hand the buffered metrics to the thread, once the run is open; returns at once."""
        if self.run_id is None or not self._pending:
            return
        self._batches.put(self._pending)
        self._pending = []
        self._last_flush = time.monotonic()

    def finish(self, status: str, artifacts: Sequence[Path] = ()) -> None:
        if self._thread is None:
            return
        self._open_done.wait()
        self.flush()
        self._batches.put(None)
        self._thread.join()
        self._thread = None
        failure, self._failure = self._failure, None  # what the thread met, unless it was raised already
        if self.run_id is not None:
            try:
                try:
                    for path in artifacts:
                        if path.exists():
                            self._client.log_artifact(self.run_id, str(path))
                finally:
                    self._client.set_terminated(self.run_id, status=status)
            except Exception as error:  # as for the opening; the thread's own failure, if any, is said first
                failure = failure or TrackingError(
                    f"the MLflow store {self.uri} refused to close run {self.run_id}: {_first_line(error)}")
        if failure is not None:
            raise failure

    def _raise_failure(self) -> None:
        failure, self._failure = self._failure, None
        if failure is not None:
            raise failure

    # -- the tracker's thread ---------------------------------------------------------------

    def _serve(self, info: RunInfo) -> None:
        try:
            database = sqlite_path(self.uri)
            if database is not None:  # a first run's store: seconds of MLflow's migrations, off the loop's path
                ensure_sqlite_store(database, self.artifact_root or Path("mlruns"))  # MLflow's default: ./mlruns
            self._open(info)
        except MdoptError as error:  # already one line naming the store (a read-only directory, say)
            self._failure = error
            return
        except Exception as error:  # whatever MLflow or SQLAlchemy raise: said in the loop's thread, in one line
            self._failure = TrackingError(
                f"cannot open the run in the MLflow store {self.uri}: {_first_line(error)}; "
                "repair or move the store, choose another with tracking.uri=..., or run with tracking=none")
            return
        finally:
            self._open_done.set()
        try:
            while (batch := self._batches.get()) is not None:
                self._write(batch)
        except Exception as error:  # as for the opening
            self._failure = TrackingError(
                f"the MLflow store {self.uri} refused the metrics of run {self.run_id}: {_first_line(error)}")
        finally:
            if self._writer is not None and not self._writer.close():
                print("mdopt: some per-generation metrics may be missing from MLflow (see above)", file=sys.stderr)

    def _open(self, info: RunInfo) -> None:
        from mlflow.entities import Param, RunTag
        from mlflow.tracking import MlflowClient

        self._client = client = MlflowClient(tracking_uri=self.uri)
        self.experiment_id = self._experiment(info.experiment)
        resume_id = info.resume_id
        if resume_id is None and info.resuming:
            resume_id = self._run_of(info.tags["run_dir"])
        if resume_id is not None:
            client.update_run(resume_id, status="RUNNING")
            self.run_id = resume_id
            return
        run = client.create_run(self.experiment_id, run_name=info.run_name, tags=dict(info.tags))
        params = [Param(k, str(v)[:_PARAM_VALUE_LIMIT]) for k, v in info.params.items()]
        for start in range(0, len(params), _BATCH):
            client.log_batch(run.info.run_id, params=params[start : start + _BATCH])
        client.log_batch(run.info.run_id, tags=[RunTag("mdopt.run_name", info.run_name)])
        self.run_id = run.info.run_id

    def _run_of(self, run_dir: str) -> str | None:
        """The latest run of the experiment that ``run_dir`` opened, if it opened one."""
        quotable = "'" not in run_dir and "\\" not in run_dir  # else no filter: look through them all
        runs = self._client.search_runs([self.experiment_id], f"tags.run_dir = '{run_dir}'" if quotable else "",
                                        order_by=["attributes.start_time DESC"], max_results=1 if quotable else 50_000)
        return next((r.info.run_id for r in runs if r.data.tags.get("run_dir") == run_dir), None)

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

    def _write(self, batch: list[Point]) -> None:
        if self._writer is not None:
            self._writer.send(batch)
            return
        from mlflow.entities import Metric

        started = time.thread_time()  # this thread's CPU: its wall time would count its waits for the GIL
        metrics = [Metric(*point) for point in batch]
        for start in range(0, len(metrics), 1000):  # MLflow's limit of metrics per call
            self._client.log_batch(self.run_id, metrics=metrics[start : start + 1000])
        now = time.monotonic()
        if self._counting_since is None:
            self._counting_since = now
            return
        self._spent += time.thread_time() - started
        if self._spent > OFFLOAD_SHARE * (now - self._counting_since):
            self._writer = MetricWriter(self.uri, self.run_id)  # type: ignore[arg-type]  # open by now


def _first_line(error: BaseException) -> str:
    lines = [line for line in str(error).splitlines() if line.strip()]
    return lines[0] if lines else type(error).__name__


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
    return MlflowTracker(uri or default_uri(launch_dir), artifact_root=artifact_root)
