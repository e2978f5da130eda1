"""Logging a report to its sweep's MLflow parent run, from a child process that starts early.

Importing MLflow and opening its store take about 2.5 s of CPU, a quarter of the report of
the paper's 18-run sweep. The child does that while the report reads and draws, on the
other core, then logs the files it is handed once they are written. The report is logged
only when its runs are that whole sweep: a report of some of its jobs would replace the
sweep's own report there.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from ..errors import TrackingError
from .runs import Run


class ParentLog:
    """The child process logging one report; :meth:`finish` hands it the files, :meth:`cancel` stops it."""

    def __init__(self, parent: str, uri: str, runs: int) -> None:
        self.parent = parent
        self._child = subprocess.Popen(
            [sys.executable, "-m", __name__, uri, parent, str(runs)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )

    @classmethod
    def start(cls, runs: Sequence[Run]) -> ParentLog | None:
        """The child for these runs' parent run, or None if they do not share one."""
        parents = {(r.parent_run, r.tracking_uri) for r in runs}
        if len(parents) != 1:
            return None
        parent, uri = next(iter(parents))
        return cls(parent, uri, len(runs)) if parent and uri else None

    def finish(self, files: Sequence[Path]) -> str | None:
        """Log ``files`` under ``report/``; the parent run's id, or None if the runs are not its whole sweep."""
        out, err = self._child.communicate("\n".join(str(f) for f in files))
        if self._child.returncode != 0:
            lines = [line for line in err.splitlines() if line.strip()]
            raise TrackingError(f"the report is written, but logging it to MLflow run {self.parent} failed: "
                                f"{lines[-1] if lines else f'exit {self._child.returncode}'}")
        return out.strip() or None

    def cancel(self) -> None:
        if self._child.poll() is None:
            self._child.kill()
        self._child.communicate()


def _log(uri: str, parent: str, runs: int) -> None:
    """The child: connect, check the sweep is whole, wait for the file list on stdin, log it."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    experiment = client.get_run(parent).info.experiment_id
    jobs = client.search_runs([experiment], filter_string=f"tags.`mlflow.parentRunId` = '{parent}'")
    files = sys.stdin.read().splitlines()
    if len(jobs) != runs:
        return
    for path in files:
        client.log_artifact(parent, path, artifact_path="report")
    print(parent)


if __name__ == "__main__":
    try:
        _log(sys.argv[1], sys.argv[2], int(sys.argv[3]))
    except Exception as error:  # the parent reports the last line
        print(f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}", file=sys.stderr)
        sys.exit(1)
