"""``mdopt report PATH... [--out DIR]``: the command line of :func:`mdopt.report.build.report`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..cli import EXIT_INTERRUPTED, EXIT_USAGE
from ..errors import MdoptError
from ..interrupts import interruptible
from .mlflow_runs import MLFLOW_PREFIX


def default_out(source: str) -> Path:
    """``PATH/report`` for a directory; ``report-EXPERIMENT`` in the current directory for MLflow."""
    if source.startswith(MLFLOW_PREFIX):
        return Path(f"report-{source[len(MLFLOW_PREFIX):]}")
    return Path(source) / "report"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="mdopt report",
        description="Tables and figures comparing runs, grouped by what differs between their configs.",
    )
    parser.add_argument("paths", nargs="+", metavar="PATH",
                        help="a sweep directory, run directories, or mlflow:EXPERIMENT")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: the first PATH/report)")
    parser.add_argument("--tracking-uri", default=None,
                        help="the MLflow store for mlflow:EXPERIMENT (default: $MLFLOW_TRACKING_URI, "
                             "else sqlite:///mlflow.db here)")
    args = parser.parse_args(argv)
    from .build import MARKDOWN, report

    out = args.out or default_out(args.paths[0])
    try:
        with interruptible():  # a report of many runs takes a while: Ctrl-C must stop it
            done = report(args.paths, out, args.tracking_uri)
    except MdoptError as error:
        print(f"mdopt report: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"mdopt report: interrupted; {out} may hold part of a report, run the command again", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"mdopt report: {sum(len(g.runs) for g in done.groups)} runs in {len(done.groups)} groups; "
          f"{done.out_dir / MARKDOWN}")
    if done.logged_to:
        print(f"  logged to MLflow run {done.logged_to}")
    return 0
