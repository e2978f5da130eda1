"""``mdopt report``: real runs of the quadratic test system (in-process) and of uav_stub (CLI
subprocesses with a real SQLite MLflow store), read back from directories and from MLflow."""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mlflow.tracking import MlflowClient
from support import history_rows

from mdopt.report.build import report
from mdopt.run import run

# On one worker under dev.py's -n, so the module's sweep is made once.
pytestmark = pytest.mark.xdist_group("report")

MDOPT = str(Path(sys.executable).with_name("mdopt"))


def mdopt(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([MDOPT, *args], cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory, make_config):
    """Four quadratic runs laid out as a sweep: CMA and PSO, seeds 0 and 1; and their results.

    Made once for the module: the tests that use it only read it (each reports elsewhere).
    """
    root = tmp_path_factory.mktemp("sweep")
    results = {}
    for number, (optimizer, seed) in enumerate([("CMA", 0), ("CMA", 1), ("PSO", 0), ("PSO", 1)]):
        config = make_config(optimizer__name=optimizer, seed=seed, budget=64)
        results[(optimizer, seed)] = run(config, root / f"{number}_optimizer-{optimizer}_seed-{seed}")
    return root, results


def test_groups_by_what_differs_and_summarises_each(sweep, tmp_path):
    root, results = sweep
    done = report([str(root)], tmp_path / "out")
    assert [g.label for g in done.groups] == ["optimizer=CMA", "optimizer=PSO"]
    for group, summary in zip(done.groups, done.summaries):
        optimizer = group.label.split("=")[1]
        bests = [results[(optimizer, seed)].best.outcome.objective for seed in (0, 1)]
        assert [s for s, _ in summary.best_by_seed] == [0, 1]
        assert [v for _, v in summary.best_by_seed] == bests
        assert summary.median == pytest.approx(np.median(bests))
        assert summary.mean == pytest.approx(np.mean(bests)) and summary.std == pytest.approx(np.std(bests))
        assert summary.feasible_share == 1.0  # the quadratic bowl has no infeasible region
        reach = [next(i + 1 for i, r in enumerate(history_rows(res.run_dir))
                      if float(r["objective"]) <= min(bests) * 1.01) for res in
                 (results[(optimizer, 0)], results[(optimizer, 1)]) if res.best.outcome.objective <= min(bests) * 1.01]
        assert summary.evaluations_to_best == pytest.approx(np.median(reach)) and summary.runs_reaching == len(reach)
    text = (tmp_path / "out" / "report.md").read_text()
    assert "| optimizer=CMA | 2 |" in text and "![" in text


def test_run_directories_are_read_in_job_order_whatever_order_they_are_named(sweep, tmp_path):
    # a shell's glob of a sweep of 10+ jobs names 10_... before 2_...; twice-named runs count once
    root, _ = sweep
    named = [str(root / name) for name in sorted(p.name for p in root.iterdir() if p.is_dir())[::-1]]
    done = report([*named, str(root)], tmp_path / "out")
    assert [g.label for g in done.groups] == ["optimizer=CMA", "optimizer=PSO"]
    assert sum(len(g.runs) for g in done.groups) == 4
    assert [s for s, _ in done.summaries[0].best_by_seed] == [0, 1]
    assert f"from {named[0]}, {named[1]}, {named[2]} and 2 more)" in (tmp_path / "out" / "report.md").read_text()


def test_covariance_norm_is_the_loops_own(sweep):
    from mdopt.report.analysis import Setups, series
    from mdopt.report.runs import read_run_dir

    root, results = sweep
    result = results[("PSO", 1)]
    drawn = series(read_run_dir(result.run_dir), Setups())
    assert drawn.cov_norm == pytest.approx([s.cov_norm for s in result.stats], rel=1e-9)
    assert drawn.best == pytest.approx([s.best for s in result.stats])
    assert list(drawn.evaluations) == [s.evaluations for s in result.stats]


def test_figures_html_and_the_full_vectors_beside(sweep, tmp_path):
    root, results = sweep
    tmp_path = tmp_path / "out"
    report([str(root)], tmp_path)
    for name in ("convergence.png", "covariance_norm.png", "feasible_share.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    page = (tmp_path / "report.html").read_text()
    assert page.count("src='data:image/png;base64,") == 3 and "src='http" not in page
    with open(tmp_path / "best_parameters.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    line = [r for r in rows if r["group"] == "optimizer=CMA" and r["parameter"] == "line"]
    best = min((results[("CMA", s)] for s in (0, 1)), key=lambda r: r.best.outcome.objective)
    assert [float(r["value"]) for r in line] == pytest.approx(list(best.best.candidate.params["line"]))
    assert "3 values in [" in (tmp_path / "report.md").read_text()  # the vector summarised in the table


def test_paper_figures_come_from_the_experiment_config(tmp_path, make_config):
    experiment = {"name": "toy", "objective": "distance", "paper": [
        {"match": {"optimizer.name": "CMA", "optimizer.popsize": 6}, "value": 1.5},
        {"match": {"optimizer.name": "PSO"}, "value": None, "note": "no feasible solution"}]}
    for number, (optimizer, popsize) in enumerate([("CMA", 6), ("CMA", 12), ("PSO", None)]):
        config = make_config(optimizer__name=optimizer, optimizer__popsize=popsize, experiment=experiment)
        run(config, tmp_path / "sweep" / str(number))
    done = report([str(tmp_path / "sweep")], tmp_path / "out")
    assert [g.label for g in done.groups] == [
        "optimizer=CMA, optimizer.popsize=6", "optimizer=CMA, optimizer.popsize=12", "optimizer=PSO, optimizer.popsize=None"]
    rows = [line for line in (tmp_path / "out" / "report.md").read_text().splitlines() if line.startswith("| optimizer")]
    assert rows[0].endswith("| 1.5 |") and rows[1].endswith("| – |") and rows[2].endswith("| no feasible solution |")


@pytest.mark.e2e
def test_no_runs_and_mixed_systems_are_one_line_exit_2(tmp_path):
    (tmp_path / "empty").mkdir()
    done = mdopt(tmp_path, "report", "empty")
    assert done.returncode == 2 and done.stderr.strip().count("\n") == 0
    assert "no runs found in empty" in done.stderr
    done = mdopt(tmp_path, "report", "nowhere")
    assert done.returncode == 2 and "nowhere does not exist" in done.stderr
    for name, system in (("a", "quadratic"), ("b", "uav_stub")):
        (tmp_path / "mixed" / name).mkdir(parents=True)
        (tmp_path / "mixed" / name / "config.yaml").write_text(yaml.safe_dump({"system": {"name": system}}))
        (tmp_path / "mixed" / name / "history.csv").write_text("generation,index,objective,feasible\n0,0,1.0,true\n")
    done = mdopt(tmp_path, "report", "mixed")
    assert done.returncode == 2 and done.stderr.strip().count("\n") == 0
    assert "runs of different systems mixed (quadratic: a; uav_stub: b)" in done.stderr


@pytest.mark.e2e
def test_unknown_mlflow_experiment_is_one_line_exit_2(tmp_path):
    MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}").create_experiment("there")
    done = mdopt(tmp_path, "report", "mlflow:missing")
    assert done.returncode == 2 and done.stderr.strip().count("\n") == 0
    assert "unknown mlflow experiment 'missing'" in done.stderr and "there" in done.stderr


@pytest.mark.e2e
@pytest.mark.slow
def test_uav_stub_sweep_from_its_directory_and_from_mlflow(tmp_path):
    done = mdopt(tmp_path, "-m", "system=uav_stub", "optimizer=cma,pso", "seed=0,1", "budget=48",
                 "executor=serial", "progress=none")
    assert done.returncode == 0, done.stderr
    (sweep,) = (tmp_path / "multirun" / "uav_stub").iterdir()
    done = mdopt(tmp_path, "report", str(sweep))
    assert done.returncode == 0, done.stderr
    parent = yaml.safe_load((sweep / "sweep.yaml").read_text())["parent_run_id"]
    assert f"logged to MLflow run {parent}" in done.stdout
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    logged = {Path(a.path).name for a in client.list_artifacts(parent, "report")}
    assert {"report.md", "report.html", "convergence.png", "best_parameters.csv"} <= logged
    from_dirs = (sweep / "report" / "report.md").read_text()
    some = sorted(p for p in sweep.iterdir() if (p / "history.csv").is_file())[:2]
    done = mdopt(tmp_path, "report", *map(str, some), "--out", "some")
    assert done.returncode == 0 and "logged to" not in done.stdout  # not the whole sweep: not its report
    done = mdopt(tmp_path, "report", "mlflow:uav_stub", "--out", "from_mlflow")
    assert done.returncode == 0, done.stderr
    from_mlflow = (tmp_path / "from_mlflow" / "report.md").read_text()

    def results(text: str) -> list[str]:  # the table's numbers, without the wall times, which are measured apart
        return ["|".join(line.split("|")[:8]) for line in text.splitlines() if line.startswith("| optimizer=")]

    assert results(from_dirs) == results(from_mlflow) and len(results(from_dirs)) == 2
    assert math.isfinite(float(results(from_dirs)[0].split("|")[4]))
    # a parent run the store does not have: the report is written all the same, and the failure is one line
    document = yaml.safe_load((sweep / "sweep.yaml").read_text())
    (sweep / "sweep.yaml").write_text(yaml.safe_dump({**document, "parent_run_id": "0" * 32}))
    done = mdopt(tmp_path, "report", str(sweep), "--out", "unlogged")
    assert done.returncode == 2 and done.stderr.strip().count("\n") == 0, done.stderr
    assert f"the report is written, but logging it to MLflow run {'0' * 32} failed: MlflowException" in done.stderr
    assert (tmp_path / "unlogged" / "report.md").is_file()
