"""``mdopt report``: the paper's tables and figures from any runs of one system.

The steps read top to bottom: load the runs, check they are of one system, group them by
what differs between their configs, summarise each group, draw the figures (the core's and
the system's own), and write ``report.md``, ``report.html`` and ``best_parameters.csv``;
then log them to the MLflow parent run of the sweep the runs came from, if there is one
(from a child process started first, :mod:`.parent_log`).
"""

from __future__ import annotations

import csv
import math
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..outputs import HISTORY
from ..registry import registry
from ..space import SearchSpace
from ..threads import one_native_thread
from . import choices, figures, front_figures
from .analysis import WITHIN, Setups, Summary, best_run, series, summarise
from .fronts import GroupFront, group_front, run_goals
from .document import Block, Heading, Image, Paragraph, Table, html_page, markdown
from .groups import Group, check_one_system, group_runs, paper_value
from .mlflow_runs import MLFLOW_PREFIX, load_experiment
from .parent_log import ParentLog
from .records import GroupBest
from .runs import CONFIG, Run, natural_key, read_run_dir, run_dirs

MARKDOWN = "report.md"
HTML = "report.html"
PARAMETERS = "best_parameters.csv"


@dataclass(frozen=True)
class Report:
    out_dir: Path
    files: tuple[Path, ...]
    groups: tuple[Group, ...]
    summaries: tuple[Summary, ...]
    #: Each group's Pareto front, None for a group with one objective.
    fronts: tuple[GroupFront | None, ...]
    #: The MLflow run the report was logged to, if any.
    logged_to: str | None


def report(sources: Sequence[str], out_dir: Path, tracking_uri: str | None = None) -> Report:
    with tempfile.TemporaryDirectory(prefix="mdopt-report-") as downloads:
        runs = load(sources, Path(downloads), tracking_uri)
        out_dir.mkdir(parents=True, exist_ok=True)
        return _write(runs, sources, out_dir)


def load(sources: Iterable[str], download_dir: Path, tracking_uri: str | None = None) -> list[Run]:
    """Every run the sources name; ConfigError if a source does not exist or none holds a run.

    Run directories are read in natural order of their paths whatever order the sources came
    in (a shell's glob puts job 10 before job 2), each once; MLflow's runs follow, as listed.
    """
    tracked: list[Run] = []
    directories: dict[Path, None] = {}
    for source in sources:
        if source.startswith(MLFLOW_PREFIX):
            tracked.extend(load_experiment(source[len(MLFLOW_PREFIX):], download_dir, tracking_uri))
            continue
        path = Path(source)
        if not path.exists():
            raise ConfigError(f"{source} does not exist; give run or sweep directories, or mlflow:EXPERIMENT")
        found = run_dirs(path)
        if not found:
            raise ConfigError(f"no runs found in {source} (no directory with {CONFIG} and {HISTORY})")
        directories.update(dict.fromkeys(found))
    ordered = sorted(directories, key=lambda p: natural_key(str(p)))
    # pyarrow parses a history without the GIL, so threads read several at once, one a core
    with ThreadPoolExecutor(max_workers=max(1, min(len(ordered), os.cpu_count() or 1))) as pool:
        return list(pool.map(read_run_dir, ordered)) + tracked


def _write(runs: Sequence[Run], sources: Sequence[str], out_dir: Path) -> Report:
    system_name = check_one_system(runs)
    log = ParentLog.start(runs)  # MLflow loads in a child meanwhile
    try:
        written = _drawn(runs, sources, out_dir, system_name)
    except BaseException:
        if log is not None:
            log.cancel()
        raise
    return replace(written, logged_to=log.finish(written.files)) if log is not None else written


def _drawn(runs: Sequence[Run], sources: Sequence[str], out_dir: Path, system_name: str) -> Report:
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
    fronts = [None if (goals := run_goals(g.runs[0], setups.setup(g.runs[0].config).metrics)) is None
              else group_front(g, goals, [s.hypervolume[-1] if s.hypervolume.size else math.nan for s in drawn_runs])
              for g, (_, drawn_runs) in zip(groups, drawn)]
    pictures += _front_pictures(groups, fronts, drawn, out_dir, setup.objective_label)
    pictures += _choice_pictures(groups, setup.space, out_dir)
    bests = [GroupBest(g.label, r.config, _flat_params(r.best), float(r.best.get("objective", math.nan)), *style)
             for g, style in zip(groups, figures.styles()) if (r := best_run(g)) is not None and r.best.get("params")]
    system = registry().system(system_name)
    if system.report_figures is not None and bests:
        pictures += [Image(Path(p), f"{system_name}: {Path(p).stem.replace('_', ' ')}")
                     for p in system.report_figures(bests, str(out_dir))]
    experiment = next((r.config["experiment"] for r in runs if r.config.get("experiment")), None)
    parameters_csv = _parameters_csv(groups, out_dir / PARAMETERS)
    blocks = _blocks(system_name, sources, runs, groups, summaries, fronts, experiment, setup.objective_label,
                     pictures)
    title = f"mdopt report: {experiment['name'] if experiment else system_name}"
    (out_dir / MARKDOWN).write_text(markdown([Heading(title, 1), *blocks]), encoding="utf-8")
    (out_dir / HTML).write_text(html_page([Heading(title, 1), *blocks], title), encoding="utf-8")
    files = (out_dir / MARKDOWN, out_dir / HTML, parameters_csv, *(p.path for p in pictures))
    return Report(out_dir, files, tuple(groups), tuple(summaries), tuple(fronts), None)


def _front_pictures(groups: Sequence[Group], fronts: Sequence[GroupFront | None],
                    drawn: Sequence[tuple[str, Sequence[Any]]], out_dir: Path, objective: str) -> list[Image]:
    """The fronts (one figure per set of objectives the groups optimised) and the hypervolume per generation."""
    by_goals: dict[tuple[str, ...], list[tuple[str, GroupFront, str, str]]] = {}
    for group, front, style in zip(groups, fronts, figures.styles()):
        if front is not None:
            by_goals.setdefault(front.goals.names, []).append((group.label, front, *style))
    pictures = []
    for k, (names, members) in enumerate(by_goals.items()):
        path = out_dir / (front_figures.FRONTS if k == 0 else front_figures.FRONTS.replace(".png", f"_{k + 1}.png"))
        pictures.append(Image(front_figures.fronts(members, path, objective),
                              f"Pareto front of each group: {', '.join(names)}"))
    if pictures:
        pictures.append(Image(figures.hypervolume(drawn, out_dir / figures.HYPERVOLUME),
                              "Hypervolume of each run's front per generation, with the run's own reference point"))
    return pictures


def _choice_pictures(groups: Sequence[Group], space: SearchSpace, out_dir: Path) -> list[Image]:
    """The share of each option of every free choice parameter per generation, if the space has one."""
    columns = choices.choice_columns(space, [g.runs[0].config for g in groups])
    shown = [g for g in groups if all(c in r.history.table for r in g.runs for c, _ in columns)]
    if not columns or not shown:
        return []
    drawn = [(g.label, [choices.group_shares(g, c, options) for c, options in columns]) for g in shown]
    return [Image(choices.shares_figure(drawn, out_dir / choices.CHOICES),
                  f"Share of each option of {', '.join(c for c, _ in columns)} per generation")]


def _number(value: float, digits: int = 5) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def _paper(group: Group, experiment: Mapping[str, Any] | None) -> str:
    found = paper_value(group, experiment)
    if found is None:
        return "–"
    value, note = found
    return note if value is None else _number(value) + (f" ({note})" if note else "")


def _listed(sources: Sequence[str], shown: int = 3) -> str:
    more = len(sources) - shown
    return ", ".join(sources[:shown]) + (f" and {more} more" if more > 0 else "")


def _blocks(system: str, sources: Sequence[str], runs: Sequence[Run], groups: Sequence[Group],
            summaries: Sequence[Summary], fronts: Sequence[GroupFront | None], experiment: Mapping[str, Any] | None,
            objective: str, pictures: Sequence[Image]) -> list[Block]:
    what = f"experiment {experiment['name']}, " if experiment else ""
    several = " Groups with several objectives are compared by their Pareto fronts." if any(fronts) else ""
    blocks: list[Block] = [Paragraph(
        f"{len(runs)} runs of {system} ({what}from {_listed(sources)}) in {len(groups)} groups, "
        f"grouped by the settings that differ between their configs. Objective: {objective}, lower is better."
        f"{several}"
    )]
    header = ("group", "runs", "best per seed", "median", "mean ± std", "feasible",
              f"evaluations to within {100 * WITHIN:g} % of the group's best", "wall time per run [s]")
    has_paper = bool(experiment and experiment.get("paper"))
    if has_paper:
        header += ("paper",)
    rows = []
    for group, summary, front in zip(groups, summaries, fronts):
        if front is not None:
            continue
        seeds = " / ".join(f"{seed}: {_number(value)}" for seed, value in summary.best_by_seed)
        row = (group.label, str(len(group.runs)), seeds, _number(summary.median),
               f"{_number(summary.mean)} ± {_number(summary.std, 3)}", f"{100 * summary.feasible_share:.0f} %",
               f"{_number(summary.evaluations_to_best)} ({summary.runs_reaching}/{len(group.runs)} runs)",
               _number(summary.wall_time, 3))
        rows.append(row + ((_paper(group, experiment),) if has_paper else ()))
    if rows:
        blocks += [Heading("Results by group"), Table(header, tuple(rows))]
    if has_paper and experiment and rows:
        blocks.append(Paragraph(f"paper: the figure of merit the paper reports ({experiment.get('objective', '')}), "
                                f"from the experiment config."))
    blocks += _front_blocks(groups, summaries, fronts)
    blocks += [Heading("Figures"), *pictures]
    blocks += [Heading("Best candidate of each group, by subspace"), _parameters_table(groups),
               Paragraph(f"Vectors are summarised; {PARAMETERS} beside this report holds every value.")]
    if any(f is not None for f in fronts):
        blocks.append(Paragraph("A group with several objectives shows the candidate with the best system "
                                "objective here; the members of each run's front are in its pareto.csv."))
    return blocks


def _front_blocks(groups: Sequence[Group], summaries: Sequence[Summary],
                  fronts: Sequence[GroupFront | None]) -> list[Block]:
    """For the groups with several objectives: each front's size, and its members' objectives."""
    multi = [(g, s, f) for g, s, f in zip(groups, summaries, fronts) if f is not None]
    if not multi:
        return []
    rows = []
    for group, summary, front in multi:
        rows.append((group.label, str(len(group.runs)), ", ".join(f"{o.name} ({o.direction})" for o in
                                                                  front.goals.objectives),
                     str(len(front.members)), " / ".join(f"{seed}: {size}" for seed, size, _ in front.by_seed),
                     " / ".join(f"{seed}: {_number(volume, 4)}" for seed, _, volume in front.by_seed),
                     f"{100 * summary.feasible_share:.0f} %", _number(summary.wall_time, 3)))
    blocks: list[Block] = [
        Heading("Pareto fronts by group"),
        Table(("group", "runs", "objectives", "front (all seeds)", "front per seed", "hypervolume per seed",
               "feasible", "wall time per run [s]"), tuple(rows)),
        Paragraph("A group's front: its seeds' feasible candidates (within every constraint) that no other beats in "
                  "every objective. Each run's hypervolume is at its end, from its own reference point "
                  "(hypervolume_reference, else its first feasible generation's worst), as MLflow logged it."),
    ]
    for group, _, front in multi:
        header = ("member", "seed", "generation", "index", *front.goals.names)
        members = tuple((str(k), str(m.seed), str(m.generation), str(m.index), *(_number(v, 6) for v in m.values))
                        for k, m in enumerate(front.members))
        blocks += [Heading(f"Front of {group.label}", 3), Table(header, members)]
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
