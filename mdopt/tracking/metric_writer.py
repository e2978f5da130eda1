"""A child process that writes metric batches into an MLflow store, off the loop's process.

MLflow's SQLite store spends about 50 µs of Python per metric point (SQLAlchemy's ORM).
A loop running thousands of evaluations a second with small generations logs thousands of
points a second, and that work, in a thread, would hold the GIL the loop needs. So, once
metric logging costs the loop more than a small share of its time, the tracker hands it to
this process: the loop gives a batch to a feeder thread (which only pickles it into the
child's stdin) and goes on; the child logs it. The child is ``python -m`` this module, in
a session of its own (Ctrl-C is the run's to handle), so it never re-imports the user's
script. It exits at the end of its input, which is also what it sees when the run's
process dies; its exit code says whether every batch was written.
"""

from __future__ import annotations

import pickle
import queue
import subprocess
import sys
import threading

Point = tuple[str, float, int, int]  # key, value, timestamp in ms, step
_PER_CALL = 1000  # MLflow's limit of metrics per log_batch call
_CLOSE_TIMEOUT = 300.0  # seconds the child may take to write what is left


class MetricWriter:
    """Writes batches of metric points to ``run_id`` from a child process, in order."""

    def __init__(self, uri: str, run_id: str) -> None:
        self._process = subprocess.Popen(
            [sys.executable, "-m", __name__, uri, run_id], stdin=subprocess.PIPE, start_new_session=True
        )
        self._batches: queue.SimpleQueue[list[Point] | None] = queue.SimpleQueue()
        self._feeder = threading.Thread(target=self._feed, name="mdopt-metric-feeder", daemon=True)
        self._feeder.start()

    def _feed(self) -> None:
        stream = self._process.stdin
        assert stream is not None  # Popen with stdin=PIPE
        try:
            while (batch := self._batches.get()) is not None:
                pickle.dump(batch, stream, protocol=pickle.HIGHEST_PROTOCOL)
                stream.flush()
        except OSError:  # the child died; close() reports it
            pass
        finally:
            try:
                stream.close()
            except OSError:
                pass

    def send(self, batch: list[Point]) -> None:
        """Queue ``batch``; returns at once."""
        self._batches.put(batch)

    def close(self) -> bool:
        """Wait until every batch is written; False if the child failed (it said why on stderr)."""
        self._batches.put(None)
        self._feeder.join(_CLOSE_TIMEOUT)
        try:
            return self._process.wait(_CLOSE_TIMEOUT) == 0
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
            return False


def _write(uri: str, run_id: str) -> None:
    from mlflow.entities import Metric
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    stream = sys.stdin.buffer
    while True:
        try:
            batch: list[Point] = pickle.load(stream)
        except EOFError:  # the end of the run, or its process is gone
            return
        metrics = [Metric(key, value, stamp, step) for key, value, stamp, step in batch]
        for start in range(0, len(metrics), _PER_CALL):
            client.log_batch(run_id, metrics=metrics[start : start + _PER_CALL])


if __name__ == "__main__":
    try:
        _write(*sys.argv[1:3])
    except Exception as error:
        print(f"mdopt: MLflow metric writer: {type(error).__name__}: {error}", file=sys.stderr)
        sys.exit(1)
