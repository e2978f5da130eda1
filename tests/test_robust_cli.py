"""Robust runs through the `mdopt` command: SIGKILL and resume= give the uninterrupted run's files,
bad robust settings are one line and exit 2, and `mdopt evaluate` checks a run's best on held-out
scenarios (a table, a CSV, a histogram)."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
from support import kill_when, rows_in, run_dir
from support import history_without_times as history

pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("robust_cli")]

MDOPT = str(Path(sys.executable).with_name("mdopt"))
BUDGET, WORKERS = 96, 8
COMMON = ["system=uav_stub", f"budget={BUDGET}", f"num_workers={WORKERS}", "seed=11", "progress=none",
          "tracking=none", "robust.scenarios=3", "checkpoint_interval=0"]


def mdopt(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([MDOPT, *args], cwd=cwd, env={**os.environ, "HYDRA_FULL_ERROR": "0"}, text=True,
                          capture_output=True, timeout=300)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    cwd = tmp_path_factory.mktemp("reference")
    done = mdopt(cwd, *COMMON, "executor=serial")
    assert done.returncode == 0, done.stderr
    assert f"({BUDGET * 3} simulations: 3 scenarios each)" in done.stdout
    return run_dir(cwd)


def test_sigkill_then_resume_gives_the_uninterrupted_runs_history_and_scenarios(tmp_path, reference):
    process = subprocess.Popen([MDOPT, *COMMON, "executor=local", "executor.processes=2"], cwd=tmp_path,
                               env={**os.environ, "HYDRA_FULL_ERROR": "0"}, text=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    kill_when(process, lambda: rows_in(tmp_path) >= 5 * WORKERS, 240)
    directory = run_dir(tmp_path)
    assert rows_in(tmp_path) < BUDGET
    done = mdopt(tmp_path, *COMMON, f"resume={directory}")
    assert done.returncode == 0, done.stderr
    assert history(directory) == history(reference)
    for name in ("scenarios.csv", "best.yaml"):
        assert (directory / name).read_text() == (reference / name).read_text(), name


def test_a_changed_robust_setting_is_refused_on_resume(tmp_path, reference):
    done = mdopt(tmp_path, *COMMON, "robust.aggregate=worst", f"resume={reference}")
    assert done.returncode == 2 and "robust.aggregate: 'mean' -> 'worst'" in done.stderr


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["robust.scenarios=0"], "robust.scenarios must be an integer >= 1 or null, got 0"),
        (["robust.scenarios=2", "robust.distributions.gust=1"], "unknown scenario quantity 'gust'; choose one of: "
                                                               "mass_offset, wind_gust, gust_start, gust_duration"),
        (["robust.scenarios=2", "robust.cvar_alpha=0"], "robust.cvar_alpha must be in (0, 1], got 0"),
    ],
)
def test_bad_robust_settings_are_one_line_and_exit_2(tmp_path, overrides, message):
    done = mdopt(tmp_path, "system=uav_stub", "tracking=none", *overrides)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == f"mdopt: error: {message}" or message in done.stderr.strip().splitlines()[-1]
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr
    assert not (tmp_path / "outputs").exists()


def test_evaluate_re_evaluates_the_best_on_held_out_scenarios(tmp_path, reference):
    out = tmp_path / "evaluate"
    done = mdopt(tmp_path, "evaluate", str(reference), "--scenarios", "12", "--seed", "12345", "--out", str(out),
                 "executor=serial")
    assert done.returncode == 0, done.stderr
    assert "scenarios      12" in done.stdout and "success rate" in done.stdout
    with open(out / "evaluate_seed12345.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["scenario"]) for r in rows] == list(range(12))
    with open(reference / "scenarios.csv", newline="") as handle:
        trained = {r["wind_gust"] for r in csv.DictReader(handle)}
    assert not trained & {r["wind_gust"] for r in rows}  # held out: none of the run's own scenarios
    finished = sum(r["finished"] == "true" for r in rows)
    assert f"success rate   {finished / 12:.1%} ({finished} finished)" in done.stdout
    assert (out / "evaluate_seed12345.png").stat().st_size > 10_000
    again = mdopt(tmp_path, "evaluate", str(reference), "--scenarios", "12", "--out", str(tmp_path / "again"),
                  "executor=local", "executor.processes=2")
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "again" / "evaluate_seed12345.csv").read_text() == (out / "evaluate_seed12345.csv").read_text()


@pytest.mark.parametrize(("arguments", "message"),
                         [(["--scenarios", "0"], "--scenarios must be at least 1, got 0"),
                          (["--seed", "-1"], "--seed must be a non-negative integer, got -1")])
def test_evaluate_refuses_bad_arguments_in_one_line(tmp_path, reference, arguments, message):
    done = mdopt(tmp_path, "evaluate", str(reference), *arguments)
    assert done.returncode == 2 and done.stderr.strip() == f"mdopt: error: {message}"


def test_evaluate_is_in_the_help(tmp_path):
    done = mdopt(tmp_path, "--help")
    assert done.returncode == 0 and "  evaluate " in done.stdout
