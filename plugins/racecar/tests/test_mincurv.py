"""The minimum-curvature baseline: the QP against TUM's opt_min_curv, the line's geometry, the command."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from mdopt import ConfigError
from mdopt_racecar.mincurv import MinCurvSettings, node_derivatives, optimise, qp_step, reference
from mdopt_racecar.mincurv_command import race_line
from mdopt_racecar.mincurv_outputs import GAINS, TUM_HEADER, read_run_gains, table_rows, write_tum_csv
from mdopt_racecar.raceline import RaceLineLimits
from mdopt_racecar.speed_profile import FrictionSpeed
from mdopt_racecar.track import load_track, track_names

MDOPT = str(Path(sys.executable).with_name("mdopt"))
SPEED = FrictionSpeed(a_lat=8.0, a_accel=6.0, a_brake=8.0, v_max=15.0, v_min=0.5)


def mdopt(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([MDOPT, *args], cwd=cwd, capture_output=True, text=True, timeout=600)


def test_node_derivatives_are_those_of_the_periodic_cubic_spline():
    from scipy.interpolate import CubicSpline

    t = np.arange(40)
    p = np.sin(2 * np.pi * t / 40) + 0.3 * np.cos(6 * np.pi * t / 40)
    spline = CubicSpline(np.arange(41), np.append(p, p[0]), bc_type="periodic")
    first, second = node_derivatives(p)
    assert np.allclose(first, spline(t, 1), atol=1e-12)
    assert np.allclose(second, spline(t, 2), atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("name", track_names())
def test_the_settled_line_is_what_tums_opt_min_curv_also_settles_on(name):
    # A single step from the centerline cannot be compared: opt_min_curv hands quadprog
    # (which minimises 1/2 a'Ha + f'a) the Hessian H of sum(kappa^2) = a'Ha + f'a, so its
    # step minimises a model with half the curvature of the true one. Where the iteration
    # settles, the step is zero in both; there both must agree to 1 cm (spacing 1 m keeps
    # TUM's dense 4n x 4n inverse quick).
    tph = pytest.importorskip("trajectory_planning_helpers", reason="python3 dev.py installs it for the tests")
    settings = MinCurvSettings(step=1.0, tolerance=0.002, max_iterations=40)
    line = optimise(load_track(name), settings).line
    path = np.column_stack((line.cx, line.cy))
    _, _, a, normals = tph.calc_splines.calc_splines(path=np.vstack((path, path[:1])), use_dist_scaling=False)
    reftrack = np.column_stack((path, line.w_right, line.w_left))
    theirs, _ = tph.opt_min_curv.opt_min_curv(reftrack, normals, a, settings.kappa_max, 2 * settings.keep)
    ours = qp_step(line.cx, line.cy, line.w_right, line.w_left, settings)
    assert np.allclose(ours.normals, normals, atol=1e-9)
    assert np.max(np.abs(theirs - ours.alpha)) < 0.01
    assert np.max(np.abs(theirs)) < 0.01


@pytest.mark.parametrize("name", ["spielberg", "monza"])
def test_the_line_stays_inside_and_is_less_curved_than_the_centerline(name):
    track = load_track(name)
    settings = MinCurvSettings(step=0.5)
    result = optimise(track, settings)
    assert result.converged and result.iterations >= settings.min_iterations
    line = race_line(result, track, SPEED)
    assert line.validate(RaceLineLimits(margin=settings.keep - 0.02)) == ""
    assert np.sum(line.pkappa**2) * line.spacing < 0.75 * np.sum(track.ckappa**2) * track.spacing
    assert np.max(np.abs(line.pkappa)) <= settings.kappa_max
    assert abs(line.plength - track.clength) < 0.1 * track.clength


def test_a_track_narrower_than_car_and_margins_is_one_clear_error():
    track = load_track("spielberg")
    with pytest.raises(ConfigError, match=r"narrower than the car's width and two margins \(2\.31 m\)"):
        optimise(track, MinCurvSettings(margin=1.0))
    with pytest.raises(ConfigError, match="kappa_max"):
        qp = reference(track, 1.0)
        qp_step(qp.cx, qp.cy, qp.w_right, qp.w_left, MinCurvSettings(kappa_max=0.05, step=1.0))


@pytest.mark.parametrize(("field", "value"), [("margin", -0.1), ("step", 0.0), ("kappa_max", float("nan")),
                                              ("min_iterations", 0)])
def test_bad_settings_name_the_setting(field, value):
    with pytest.raises(ConfigError, match=f"mincurv {field}"):
        MinCurvSettings(**{field: value})


def test_the_csv_is_tums_raceline_format(tmp_path):
    track = load_track("spielberg")
    line = race_line(optimise(track, MinCurvSettings(step=1.0)), track, SPEED)
    path = write_tum_csv(line, tmp_path / "mincurv.csv")
    assert path.read_text().splitlines()[0] == f"# {TUM_HEADER}"
    table = np.loadtxt(path, delimiter=";")
    s, x, y, psi, kappa, vx, ax = table.T
    assert np.allclose(s, line.ps, atol=1e-6) and np.allclose(vx, line.pv, atol=1e-6)
    # TUM's heading is zero northwards: the tangent is (-sin psi, cos psi).
    step = np.hypot(np.diff(x), np.diff(y))
    assert np.allclose(-np.sin(psi[:-1]) * step, np.diff(x), atol=2e-3)
    assert np.allclose(np.cos(psi[:-1]) * step, np.diff(y), atol=2e-3)
    assert np.allclose(vx[1:] ** 2, vx[:-1] ** 2 + 2 * ax[:-1] * line.spacing, atol=1e-4)


@pytest.mark.parametrize(("freeze", "label"), [
    (["physical", "decision"], "run's best, TwoPointsDE on control only (physical, decision frozen)"),
    ("physical", "run's best, TwoPointsDE on decision, control only (physical frozen)"),
])
def test_a_run_that_froze_subspaces_is_labelled_by_what_it_searched(tmp_path, freeze, label):
    (tmp_path / "best.yaml").write_text(yaml.safe_dump(
        {"objective": 66.3, "params": {"control": {"q1": 2.0, "q2": 0.1, "q3": 3.0, "q4": 0.2, "r": 9.0}}}))
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(
        {"optimizer": {"name": "TwoPointsDE"}, "controller": {"name": "lqr"}, "space": {"freeze": freeze}}))
    gains = read_run_gains(tmp_path)
    assert not gains.joint and gains.key == "run_best" and gains.label() == label
    (row,) = [r for r in table_rows({gains.key: gains.best}, {gains.key: gains.label()}) if r.startswith(label)]
    assert row.split()[-2:] == ["66.30", "-"]  # no paper figure beside a run that was not the joint optimum


def test_gains_are_read_robustly_and_a_run_without_them_is_one_error(tmp_path):
    (tmp_path / "best.yaml").write_text(yaml.safe_dump(
        {"objective": 63.1, "params": {"control": {"q1": 2.0, "q2": 0.1, "q3": 3.0, "q4": 0.2, "r": 9.0}}}))
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"optimizer": {"name": "CMA"}, "controller": {"name": "lqr"}}))
    gains = read_run_gains(tmp_path)
    assert gains.gains == {"q1": 2.0, "q2": 0.1, "q3": 3.0, "q4": 0.2, "r": 9.0} and gains.best == 63.1
    assert gains.key == "joint_optimum" and gains.label() == "joint optimum (CMA + LQR run)"
    (tmp_path / "best.yaml").write_text(yaml.safe_dump({"objective": 70.0, "params": {"control": {"lookahead": 1}}}))
    with pytest.raises(ConfigError, match="holds no LQR gains"):
        read_run_gains(tmp_path)
    # controller=any: a conditional whose best chose LQR keeps the gains as that option's sub-parameters.
    values = (2.0, 0.1, 3.0, 0.2, 9.0)
    chosen = {"controller_type": "lqr", **{f"controller_type.lqr.{g}": v for g, v in zip(GAINS, values)}}
    (tmp_path / "best.yaml").write_text(yaml.safe_dump({"objective": 61.5, "params": {"control": chosen}}))
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"optimizer": {"name": "CMA"}, "controller": {"name": "any"}}))
    gains = read_run_gains(tmp_path)
    assert gains.gains == dict(zip(GAINS, values))
    assert gains.label() == "joint optimum (CMA run with controller=any, LQR chosen)"


@pytest.mark.e2e  # the mdopt command in subprocesses
@pytest.mark.parametrize(("args", "message"), [
    (["track=nosuch"], "unknown track 'nosuch'"),
    (["track=spielberg", "--margin", "1.2"], "cannot be solved: the track is 2.20 m wide"),
    (["track=spielberg", "--gains-from", "nowhere"], "--gains-from: nowhere does not exist"),
    (["controller=stanley"], "always uses system=racecar and controller=lqr"),
    (["--margin", "wide"], "argument --margin: invalid float value: 'wide'"),
    (["--step", "-1"], "mincurv step must be a positive finite number, got -1.0"),
])
def test_bad_inputs_get_one_line_and_exit_2(tmp_path, args, message):
    done = mdopt(tmp_path, "racecar-mincurv", *args, "--out", str(tmp_path / "out"))
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and message in done.stderr, done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.slow
@pytest.mark.e2e
def test_the_command_writes_line_times_table_and_picture_with_a_runs_gains(tmp_path):
    run = mdopt(tmp_path, "system=racecar", "controller=lqr", "optimizer=cma", "budget=8", "num_workers=4",
                "tracking=none", "executor=serial", "system.laps=1", "hydra.run.dir=run")
    assert run.returncode == 0, run.stderr
    done = mdopt(tmp_path, "racecar-mincurv", "track=spielberg", "system.laps=1", "--step", "0.5",
                 "--gains-from", "run", "--out", "out")
    assert done.returncode == 0, done.stderr
    iterations = [line for line in done.stdout.splitlines() if line.startswith("QP iteration")]
    report = yaml.safe_load((tmp_path / "out" / "mincurv.yaml").read_text())
    assert len(iterations) == report["iterations"] >= 3
    times = report["times_s"]
    assert 20.0 < times["theoretical"] < 40.0 and report["laps"] == 1
    assert isinstance(times["lqr_default"], float) and times["lqr_default"] > times["theoretical"]
    best = yaml.safe_load((tmp_path / "run" / "best.yaml").read_text())
    assert "lqr_tuned" in times and times["joint_optimum"] == best["objective"]
    assert report["solver"].startswith("clarabel") and report["converged"]
    assert report["summed_squared_curvature"]["mincurv"] < report["summed_squared_curvature"]["centerline"]
    assert any("joint optimum" in row for row in report["table"])
    assert np.loadtxt(tmp_path / "out" / "mincurv.csv", delimiter=";").shape[1] == 7
    assert (tmp_path / "out" / "mincurv.png").stat().st_size > 20_000


@pytest.mark.slow
@pytest.mark.e2e
def test_the_command_started_with_sigint_ignored_stops_on_ctrl_c(tmp_path):
    import signal

    # Started as a script's background job or a test runner's worker is, with SIGINT ignored:
    # Ctrl-C must stop it all the same.
    process = subprocess.Popen([MDOPT, "racecar-mincurv", "track=spielberg", "--out", str(tmp_path / "out")],
                               cwd=tmp_path, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert process.stdout is not None
    while not (line := process.stdout.readline()).startswith("QP iteration") and line:
        pass
    process.send_signal(signal.SIGINT)
    _, error = process.communicate(timeout=120)
    assert process.returncode == 130, error
    assert error.splitlines() == ["mdopt racecar-mincurv: interrupted before its outputs were complete; "
                                  "run the command again"]
    assert not (tmp_path / "out" / "mincurv.yaml").exists()
