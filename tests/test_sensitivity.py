"""``mdopt sensitivity``: the noise study and SALib's indices, on real runs of the quadratic test systems."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from mdopt.run import run
from mdopt.sensitivity.command import main


def table(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture
def bounded_run(make_config, tmp_path) -> Path:
    """A short run of the quadratic whose candidates are infeasible once ``mass`` passes 0.8."""
    run_dir = tmp_path / "run"
    run(make_config(system__name="bounded", budget=16), run_dir)
    return run_dir


def study(run_dir: Path, out: Path, *extra: str) -> int:
    return main([str(run_dir), "--progress", "none", "--out", str(out), *extra])


def test_success_falls_as_sigma_grows_and_only_where_the_limit_is(bounded_run, tmp_path):
    assert study(bounded_run, tmp_path / "out", "--scales", "0.001,0.3,1", "--trials", "40") == 0
    rows = {(r["subspace"], float(r["sigma"])): r for r in table(tmp_path / "out" / "sensitivity.csv")}
    assert {s for s, _ in rows} == {"all", "physical", "decision", "control"}
    success = {key: float(r["success_rate"]) for key, r in rows.items()}
    for subspace in ("all", "physical"):  # mass, the only parameter with a limit, is physical
        assert success[subspace, 0.001] == 1.0
        assert success[subspace, 0.001] >= success[subspace, 0.3] >= success[subspace, 1.0]
        assert success[subspace, 1.0] < 0.9
    for subspace in ("decision", "control"):  # perturbing these never moves mass
        assert all(success[subspace, sigma] == 1.0 for sigma in (0.001, 0.3, 1.0))
    # the objective's quartiles are over the feasible trials, and grow with the noise
    assert float(rows["all", 0.001]["objective_median"]) < float(rows["all", 1.0]["objective_median"])
    assert (tmp_path / "out" / "sensitivity.png").stat().st_size > 10_000


@pytest.mark.slow
def test_the_same_table_serial_and_on_two_local_workers(bounded_run, tmp_path):
    arguments = ("--scales", "0.01,0.5", "--trials", "12")
    assert study(bounded_run, tmp_path / "serial", *arguments, "executor=serial") == 0
    assert study(bounded_run, tmp_path / "local", *arguments, "executor=local", "executor.processes=2") == 0
    for name in ("sensitivity.csv", "gaussian_trials.csv"):
        assert table(tmp_path / "serial" / name) == table(tmp_path / "local" / name)


def test_an_interrupted_study_resumes_to_the_same_table(bounded_run, tmp_path):
    arguments = ("--scales", "0.01,0.5", "--trials", "10")
    assert study(bounded_run, tmp_path / "whole", *arguments) == 0
    assert study(bounded_run, tmp_path / "cut", *arguments) == 0
    trials = tmp_path / "cut" / "gaussian_trials.csv"
    lines = trials.read_text().splitlines(keepends=True)
    trials.write_text("".join(lines[:30]) + lines[30][:7])  # as a kill leaves it: 29 rows, then half of one
    (tmp_path / "cut" / "sensitivity.csv").unlink()
    assert study(bounded_run, tmp_path / "cut", *arguments) == 0
    assert table(tmp_path / "cut" / "sensitivity.csv") == table(tmp_path / "whole" / "sensitivity.csv")
    assert trials.read_text() == (tmp_path / "whole" / "gaussian_trials.csv").read_text()


def test_a_different_study_in_the_same_directory_is_refused(bounded_run, tmp_path, capsys):
    assert study(bounded_run, tmp_path / "out", "--scales", "0.01", "--trials", "3") == 0
    assert study(bounded_run, tmp_path / "out", "--scales", "0.02", "--trials", "3") == 2
    assert "holds a different study" in capsys.readouterr().err


@pytest.fixture
def quadratic_run(make_config, tmp_path) -> Path:
    run_dir = tmp_path / "run"
    run(make_config(budget=16), run_dir)
    return run_dir


def test_sobol_finds_the_domain_that_dominates(quadratic_run, tmp_path):
    # The quadratic's gain ranges to 10 against 1 for the others: its squared distance is nearly all of the loss.
    assert study(quadratic_run, tmp_path / "out", "--method", "sobol", "--budget", "700") == 0
    rows = {r["group"]: {k: float(v) for k, v in r.items() if k != "group"} for r in table(tmp_path / "out" / "sobol.csv")}
    assert set(rows) == {"physical", "decision", "control"}
    assert rows["control"]["ST"] > 0.9 and rows["control"]["S1"] > 0.8
    assert all(rows[g]["ST"] < 0.1 for g in ("physical", "decision"))
    assert all(r["ST_conf"] > 0 for r in rows.values())
    assert len(table(tmp_path / "out" / "sobol_trials.csv")) == 128 * 5  # N (G + 2), N a power of two within the budget
    assert (tmp_path / "out" / "sobol.png").stat().st_size > 10_000


def test_morris_by_parameter_ranks_the_gain_first(quadratic_run, tmp_path):
    assert study(quadratic_run, tmp_path / "out", "--method", "morris", "--groups", "parameter", "--budget", "200") == 0
    rows = {r["group"]: float(r["mu_star"]) for r in table(tmp_path / "out" / "morris.csv")}
    assert set(rows) == {"mass", "line", "gain"}  # the 3-vector is one group
    assert rows["gain"] > 10 * max(rows["mass"], rows["line"])


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--method", "fourier"], "invalid choice: 'fourier' (choose from 'gaussian', 'sobol', 'morris')"),
        (["--scales", "0.1,0"], "every sigma in --scales must be a positive number, got 0.0"),
        (["--scales=-1e-3"], "positive number, got -0.001"),
        (["--trials", "0"], "--trials must be a positive integer, got 0"),
        (["--method", "sobol", "--budget", "5"], "--budget 5 is too small for sobol over 3 groups"),
        (["optimizer=pso"], "cannot override 'optimizer=pso' in a study"),
        (["executor=nope"], "unknown executor 'nope'; choose one of: local, ray, serial"),
        (["--method", "sobol", "--groups", "domain"], "invalid choice: 'domain' (choose from 'subspace', 'parameter')"),
    ],
)
def test_bad_settings_give_one_line_and_exit_2(quadratic_run, tmp_path, capsys, arguments, message):
    assert study(quadratic_run, tmp_path / "out", *arguments) == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1, error


def test_a_directory_without_a_run_gives_one_line(tmp_path, capsys):
    assert study(tmp_path, tmp_path / "out") == 2
    assert capsys.readouterr().err == f"mdopt: error: no mdopt run in '{tmp_path}' (expected config.yaml and best.yaml there)\n"


def test_a_run_without_a_feasible_candidate_gives_one_line(make_config, tmp_path, capsys):
    from mdopt import EvaluationError

    with pytest.raises(EvaluationError):  # every evaluation of "broken" raises; the run stops
        run(make_config(system__name="broken", budget=16), tmp_path / "run")
    assert study(tmp_path / "run", tmp_path / "out") == 2
    assert "found no feasible candidate: there is no optimum to study" in capsys.readouterr().err


def test_a_run_with_a_choice_and_two_objectives_is_studied_on_its_own_objective(make_config, tmp_path, capsys):
    params = {**make_config()["system"]["params"], "mode": {"subspace": "decision", "choices": [0.0, 0.25, 1.0]}}
    run(make_config(budget=16, system__params=params, objectives=["objective", "distance:maximize"]),
        tmp_path / "run")
    capsys.readouterr()
    assert study(tmp_path / "run", tmp_path / "noise", "--scales", "0.01,0.5", "--trials", "6") == 0
    error = capsys.readouterr().err
    assert error.startswith("mdopt sensitivity: note: the run had objectives [objective,distance]; ") and \
        "measures the system's own objective and feasibility\n" in error, error
    assert len(table(tmp_path / "noise" / "sensitivity.csv")) == 8
    trials = table(tmp_path / "noise" / "gaussian_trials.csv")
    assert len(trials) == 48 and all(r["feasible"] == "true" for r in trials)
    assert study(tmp_path / "run", tmp_path / "sobol", "--method", "sobol", "--budget", "64") == 0
    assert {r["group"] for r in table(tmp_path / "sobol" / "sobol.csv")} == {"physical", "decision", "control"}
