"""``mdopt report``: the paper's tables and figures from any runs of one system.

The steps read top to bottom: load the runs, check they are of one system, group them by
what differs between their configs, summarise each group, draw the figures (the core's and
the system's own), and write ``report.md``, ``report.html`` and ``best_parameters.csv``;
then log them to the MLflow parent run of the sweep the runs came from, if there is one.
"""

from __future__ import annotations

import csv
import math
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..outputs import HISTORY
from ..registry import registry
from ..threads import one_native_thread
from . import figures
from .analysis import WITHIN, Setups, Summary, best_run, series, summarise
from .document import Block, Heading, Image, Paragraph, Table, html_page, markdown
from .groups import Group, check_one_system, group_runs, paper_value
from .mlflow_runs import MLFLOW_PREFIX, load_experiment
from .records import GroupBest
from .runs import CONFIG, Run, read_run_dir, run_dirs

MARKDOWN = "report.md"
HTML = "report.html"
PARAMETERS = "best_parameters.csv"


@dataclass(frozen=True)
class Report:
    out_dir: Path
    files: tuple[Path, ...]
    groups: tuple[Group, ...]
    summaries: tuple[Summary, ...]
    #: The MLflow run the report was logged to, if any.
    logged_to: str | None


def report(sources: Sequence[str], out_dir: Path, tracking_uri: str | None = None) -> Report:
    with tempfile.TemporaryDirectory(prefix="mdopt-report-") as downloads:
        runs = load(sources, Path(downloads), tracking_uri)
        out_dir.mkdir(parents=True, exist_ok=True)
        return _write(runs, sources, out_dir)


def load(sources: Iterable[str], download_dir: Path, tracking_uri: str | None = None) -> list[Run]:
    """Every run the sources name; ConfigError if a source does not exist or none holds a run."""
    runs: list[Run] = []
    for source in sources:
        if source.startswith(MLFLOW_PREFIX):
            runs.extend(load_experiment(source[len(MLFLOW_PREFIX):], download_dir, tracking_uri))
            continue
        path = Path(source)
        if not path.exists():
            raise ConfigError(f"{source} does not exist; give run or sweep directories, or mlflow:EXPERIMENT")
        found = run_dirs(path)
        if not found:
            raise ConfigError(f"no runs found in {source} (no directory with {CONFIG} and {HISTORY})")
        runs.extend(read_run_dir(d) for d in found)
    return runs


def _write(runs: Sequence[Run], sources: Sequence[str], out_dir: Path) -> Report:
    system_name = check_one_system(runs)
    groups = group_runs(runs)
    summaries = [summarise(g) for g in groups]
    setups = Setups()
    setup = setups.setup(runs[0].config)
    with one_native_thread():  # BLAS threads spinning for each small covariance cost 3x the CPU
        drawn = [(g.label, [series(r, setups) for r in g.runs]) for g in groups]
    pictures = [
        Image(figures.convergence(drawn, out_dir / figures.CONVERGENCE, setup.objective_label),
              "Convergence against evaluations: best so far, and each generation's feasible mean ± std"),
        Image(figures.covariance_norm(drawn, out_dir / figures.COVARIANCE),
              "Norm of the covariance of each generation's candidates in the normalised space"),
        Image(figures.feasible_share(drawn, out_dir / figures.FEASIBLE), "Feasible share of each generation"),
    ]
    bests = [GroupBest(g.label, r.config, _flat_params(r.best), float(r.best.get("objective", math.nan)), *style)
             for g, style in zip(groups, figures.styles()) if (r := best_run(g)) is not None and r.best.get("params")]
    system = registry().system(system_name)
    if system.report_figures is not None and bests:
        pictures += [Image(Path(p), f"{system_name}: {Path(p).stem.replace('_', ' ')}")
                     for p in system.report_figures(bests, str(out_dir))]
    experiment = next((r.config["experiment"] for r in runs if r.config.get("experiment")), None)
    parameters_csv = _parameters_csv(groups, out_dir / PARAMETERS)
    blocks = _blocks(system_name, sources, runs, groups, summaries, experiment, setup.objective_label, pictures)
    title = f"mdopt report: {experiment['name'] if experiment else system_name}"
    (out_dir / MARKDOWN).write_text(markdown([Heading(title, 1), *blocks]), encoding="utf-8")
    (out_dir / HTML).write_text(html_page([Heading(title, 1), *blocks], title), encoding="utf-8")
    files = (out_dir / MARKDOWN, out_dir / HTML, parameters_csv, *(p.path for p in pictures))
    return Report(out_dir, files, tuple(groups), tuple(summaries), _log_to_parent(runs, files))


def _number(value: float, digits: int = 5) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def _paper(group: Group, experiment: Mapping[str, Any] | None) -> str:
    found = paper_value(group, experiment)
    if found is None:
        return "–"
    value, note = found
    return note if value is None else _number(value) + (f" ({note})" if note else "")


def _blocks(system: str, sources: Sequence[str], runs: Sequence[Run], groups: Sequence[Group],
            summaries: Sequence[Summary], experiment: Mapping[str, Any] | None, objective: str,
            pictures: Sequence[Image]) -> list[Block]:
    what = f"experiment {experiment['name']}, " if experiment else ""
    blocks: list[Block] = [Paragraph(
        f"{len(runs)} runs of {system} ({what}from {', '.join(sources)}) in {len(groups)} groups, "
        f"grouped by the settings that differ between their configs. Objective: {objective}, lower is better."
    )]
    header = ("group", "runs", "best per seed", "median", "mean ± std", "feasible",
              f"evaluations to within {100 * WITHIN:g} % of the group's best", "wall time per run [s]")
    has_paper = bool(experiment and experiment.get("paper"))
    if has_paper:
        header += ("paper",)
    rows = []
    for group, summary in zip(groups, summaries):
        seeds = " / ".join(f"{seed}: {_number(value)}" for seed, value in summary.best_by_seed)
        row = (group.label, str(len(group.runs)), seeds, _number(summary.median),
               f"{_number(summary.mean)} ± {_number(summary.std, 3)}", f"{100 * summary.feasible_share:.0f} %",
               f"{_number(summary.evaluations_to_best)} ({summary.runs_reaching}/{len(group.runs)} runs)",
               _number(summary.wall_time, 3))
        rows.append(row + ((_paper(group, experiment),) if has_paper else ()))
    blocks += [Heading("Results by group"), Table(header, tuple(rows))]
    if has_paper and experiment:
        blocks.append(Paragraph(f"paper: the figure of merit the paper reports ({experiment.get('objective', '')}), "
                                f"from the experiment config."))
    blocks += [Heading("Figures"), *pictures]
    blocks += [Heading("Best candidate of each group, by subspace"), _parameters_table(groups),
               Paragraph(f"Vectors are summarised; {PARAMETERS} beside this report holds every value.")]
    return blocks


def _flat_params(best: Mapping[str, Any]) -> dict[str, Any]:
    return {name: value for subspace in (best.get("params") or {}).values() for name, value in subspace.items()}


def _shown(value: Any) -> str:
    if isinstance(value, list):
        array = np.asarray(value, dtype=float)
        return f"{array.size} values in [{array.min():.3g}, {array.max():.3g}], mean {array.mean():.3g}"
    return _number(value, 4) if isinstance(value, float) else str(value)


def _parameters_table(groups: Sequence[Group]) -> Table:
    bests = [best_run(g) for g in groups]
    names: dict[tuple[str, str], None] = {}
    for run in bests:
        for subspace, values in ((run.best.get("params") or {}) if run else {}).items():
            for name in values:
                names[(subspace, name)] = None
    rows = []
    for subspace, name in names:
        cells = ["–" if run is None else _shown((run.best.get("params") or {}).get(subspace, {}).get(name, "–"))
                 for run in bests]
        rows.append((f"{name} ({subspace})", *cells))
    rows.append(("objective", *("no feasible candidate" if r is None else _number(r.best.get("objective"))
                                for r in bests)))
    return Table(("parameter", *(g.label for g in groups)), tuple(rows))


def _parameters_csv(groups: Sequence[Group], path: Path) -> Path:
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(("group", "run", "subspace", "parameter", "index", "value"))
        for group in groups:
            run = best_run(group)
            for subspace, values in ((run.best.get("params") or {}) if run else {}).items():
                for name, value in values.items():
                    for index, item in enumerate(value if isinstance(value, list) else [value]):
                        writer.writerow((group.label, run.name, subspace, name, index, item))  # type: ignore[union-attr]
    return path


def _log_to_parent(runs: Sequence[Run], files: Sequence[Path]) -> str | None:
    """Log the report to the sweep's MLflow parent run, when the runs are that whole sweep
    (a report of some of its jobs would replace the sweep's own report there)."""
    parents = {(r.parent_run, r.tracking_uri) for r in runs}
    if len(parents) != 1:
        return None
    parent, uri = next(iter(parents))
    if not parent or not uri:
        return None
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    experiment = client.get_run(parent).info.experiment_id
    jobs = client.search_runs([experiment], filter_string=f"tags.`mlflow.parentRunId` = '{parent}'")
    if len(jobs) != len(runs):
        return None
    for path in files:
        client.log_artifact(parent, str(path), artifact_path="report")
    return parent
