"""Starting from a known race line (`system.raceline.init`), and `system.control_points=auto`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial import cKDTree

from mdopt.errors import ConfigError
from mdopt_racecar.raceline import construction_for
from mdopt_racecar.raceline_file import offsets_along, read_raceline
from mdopt_racecar.system import RacecarEvaluator, RacecarSettings, setup
from mdopt_racecar.track import Track
from racecar_support import compose_config

MDOPT = str(Path(sys.executable).with_name("mdopt"))
TUM_HEADER = "# s_m; x_m; y_m; psi_rad; kappa_radpm; vx_mps; ax_mps2\n"


def known_line(track: Track, amplitude: float = 0.5) -> np.ndarray:
    """A line a smooth periodic offset (up to ``amplitude`` m) to the right of the centerline."""
    phase = 2 * np.pi * track.cs / track.clength
    shift = amplitude * (0.7 * np.sin(3 * phase) + 0.3 * np.cos(7 * phase + 1.0))
    return np.column_stack((track.cx + shift * track.nx, track.cy + shift * track.ny))


def write_tum(path: Path, points: np.ndarray) -> Path:
    """The TUM raceline format of the F1TENTH racetracks, every fifth point (about 0.5 m apart)."""
    points = points[::5]
    s = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))))
    rows = "".join(f"{a:.4f}; {x:.5f}; {y:.5f}; 0.0; 0.0; 5.0; 0.0\n" for a, (x, y) in zip(s, points.tolist()))
    path.write_text("#\n#\n" + TUM_HEADER + rows)
    return path


def distance_to(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance from each point to the closed polyline ``line`` (densified to 2 mm: 1 mm too far at most)."""
    closed = np.vstack((line, line[:1]))
    steps = np.maximum(1, np.ceil(np.hypot(*np.diff(closed, axis=0).T) / 0.002).astype(int))
    dense = np.vstack([a + np.linspace(0, 1, k, endpoint=False)[:, None] * (b - a)
                       for a, b, k in zip(closed[:-1], closed[1:], steps)])
    return cKDTree(dense).query(points)[0]


@pytest.mark.parametrize("track_name", ["spielberg", "silverstone"])
@pytest.mark.parametrize("construction", ["offset", "paper"])
def test_the_first_candidate_follows_the_given_line(tmp_path, track_name, construction):
    track = Track.named(track_name)
    given = known_line(track)
    path = write_tum(tmp_path / "raceline.csv", given)
    config = compose_config(f"track={track_name}", f"system.raceline.init={path}",
                            f"system.raceline.construction={construction}")
    first = setup(config).space.initial()
    evaluator = RacecarEvaluator(RacecarSettings.from_config(config))
    line = evaluator.race_line(first)
    if construction == "offset":
        assert distance_to(np.column_stack((line.px, line.py)), given).max() < 0.05
    else:  # the paper's spline only passes through its control points (its last is the first's repeat),
        # which sit on the file's polyline
        assert distance_to(line.control_points[:-1], given[::5]).max() < 2e-3
    assert np.max(np.abs(first["offsets"])) > 0.3  # it did move off the centerline


def test_offsets_beyond_the_bounds_are_clipped_with_one_warning(tmp_path, capsys):
    track = Track.named("spielberg")
    path = write_tum(tmp_path / "wide.csv", known_line(track, amplitude=0.9))  # up to 0.82 of the half-width
    config = compose_config(f"system.raceline.init={path}")
    offsets = setup(config).space.initial()["offsets"]
    assert offsets.max() == 0.5 and offsets.min() == -0.5
    setup(compose_config(f"system.raceline.init={path}"))  # set up again (as the CLI does): no second warning
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"mdopt: warning: race line {path}: ")
    assert "initial offsets clipped to the bounds" in err[0]


def test_any_xy_csv_reads_and_projects_exactly_onto_the_control_points(tmp_path):
    track = Track.named("monza")
    construction = construction_for("offset", track, 110)
    wanted = np.random.default_rng(0).uniform(-0.5, 0.5, 110)
    points = construction.anchors + (wanted * construction.half_widths)[:, None] * construction.normals
    path = tmp_path / "line.csv"
    path.write_text("x, y\n" + "".join(f"{x!r}, {y!r}\n" for x, y in points.tolist()))
    x, y = read_raceline(path)
    assert np.allclose(offsets_along(construction, x, y), wanted, atol=1e-9)  # the polygon through them
    headerless = tmp_path / "bare.csv"
    headerless.write_text("".join(f"{x!r},{y!r},7\n" for x, y in points.tolist()))
    assert np.allclose(read_raceline(headerless, scale=2.0)[0], 2 * points[:, 0])


@pytest.mark.parametrize(("text", "message"), [
    (None, "race line file not found: "),
    ("# x_m; y_m\n1; 2\n3; 4\n", "2 point(s); a race line needs at least 4 rows of x, y"),
    ("# s_m; x_m; y_m\n0; 1; 2\n1; 1; oops\n", "line 3: not a number in '1; 1; oops'"),
    ("# x_m, y_m\n1, 2\n3\n", "line 3: expected at least 2 ','-separated values, got 1"),
])
def test_bad_raceline_files_are_named_in_one_line(tmp_path, text, message):
    path = tmp_path / "line.csv"
    if text is not None:
        path.write_text(text)
    with pytest.raises(ConfigError) as error:
        read_raceline(path)
    assert message in str(error.value) and str(path) in str(error.value) and "\n" not in str(error.value)


def test_a_line_elsewhere_is_refused(tmp_path):
    track = Track.named("spielberg")
    path = write_tum(tmp_path / "far.csv", known_line(track) + 50.0)
    with pytest.raises(ConfigError, match=r"does not pass near control point 0 at .*\(same frame and track.scale\)\?$"):
        setup(compose_config(f"system.raceline.init={path}"))


@pytest.mark.slow
@pytest.mark.e2e
def test_cli_auto_control_points_start_from_a_file_and_record_the_count(tmp_path):
    track = Track.named("spielberg")
    path = write_tum(tmp_path / "raceline.csv", known_line(track))
    done = subprocess.run([MDOPT, "system=racecar", "system.control_points=auto", "system.raceline.max_spacing=5",
                           f"system.raceline.init={path}", "budget=8", "tracking=none", "executor=serial"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    (history,) = (tmp_path / "outputs").glob("**/history.csv")
    config_path = history.parent / "config.yaml"
    config = yaml.safe_load(config_path.read_text())
    assert config["system"]["control_points"] == 69  # ceil(343 m / 5 m)
    best = yaml.safe_load((config_path.parent / "best.yaml").read_text())
    assert len(best["params"]["decision"]["offsets"]) == 69


@pytest.mark.e2e
def test_cli_unreadable_raceline_file_is_one_line_and_exit_2(tmp_path):
    done = subprocess.run([MDOPT, "system=racecar", f"system.raceline.init={tmp_path / 'missing.csv'}", "budget=8",
                           "tracking=none"], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 2
    assert done.stderr.strip() == f"mdopt: error: race line file not found: {tmp_path / 'missing.csv'}"
    assert not (tmp_path / "outputs").exists() or not list((tmp_path / "outputs").glob("**/history.csv"))


def test_paper2021_builds_the_papers_spline_through_the_files_own_points_unless_told_otherwise(tmp_path):
    track = Track.named("spielberg")
    step = 4  # a file with points every 0.4 m, like the F1TENTH maps
    rows = np.column_stack((track.cx[::step], track.cy[::step]))
    path = tmp_path / "centerline.csv"
    path.write_text("# x_m, y_m, w_tr_right_m, w_tr_left_m\n" + "".join(f"{x!r}, {y!r}, 1.1, 1.1\n"
                                                                        for x, y in rows.tolist()))
    evaluator = RacecarEvaluator(RacecarSettings.from_config(compose_config(f"track.path={path}",
                                                                            "system.profile=paper2021")))
    assert evaluator.construction.name == "paper"
    indices = np.linspace(0, len(rows) - 1, 100, dtype=int)
    assert np.array_equal(evaluator.construction.indices, indices)
    p = np.random.default_rng(5).uniform(-0.5, 0.5, 100)
    line = evaluator.race_line({"offsets": p, "v_min": 1.0, "v_max": 6.0})
    on_file = rows[indices] + (1.1 * p)[:, None] * evaluator.construction.normals
    assert np.max(np.abs(line.control_points - on_file)) < 1e-9
    # Through them (the last excepted), to within the sagitta of the 1000 samples' chords.
    assert distance_to(on_file[:-1], np.column_stack((line.px, line.py))).max() < 0.02
    chosen = RacecarSettings.from_config(compose_config("system.profile=paper2021",
                                                        "system.raceline.construction=offset"))
    assert chosen.raceline.construction == "offset"
    assert RacecarSettings.from_config(compose_config()).raceline.construction == "offset"


def test_a_catalogue_race_line_from_track_raceline_is_the_init_when_none_is_given(tmp_path):
    from dataclasses import replace

    from mdopt_racecar.system import _offsets_entry

    track = Track.named("spielberg")
    path = write_tum(tmp_path / "Spielberg_raceline.csv", known_line(track))
    settings = RacecarSettings.from_config(compose_config())
    fetched = replace(settings, track=replace(settings.track, raceline=str(path)))  # as track.raceline resolves it
    construction = construction_for("offset", track, 100)
    entry = _offsets_entry({"lower": -0.5, "upper": 0.5, "init": 0.0}, fetched, construction)
    x, y = read_raceline(path)
    assert np.allclose(entry["init"], np.clip(offsets_along(construction, x, y), -0.5, 0.5))
    assert _offsets_entry({"init": 0.0}, settings, construction)["init"] == 0.0  # neither: the centerline
