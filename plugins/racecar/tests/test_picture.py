"""race.png: the figure follows the track's shape, shows speed by colour with a colour bar,
zooms into the slowest corners and names the lap times (checked on the figure's artists)."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.collections import LineCollection

from mdopt import compose_config
from mdopt_racecar.picture import describe, race_figure, slowest_corners
from mdopt_racecar.system import RacecarEvaluator, RacecarSettings, setup


def _config(track: str, *overrides: str) -> dict:
    return compose_config(["system=racecar", f"track={track}", *overrides])


@pytest.fixture(scope="module", params=["spielberg", "monza"])
def replayed(request):
    """The initial candidate (on the centerline) replayed on a short and a long track."""
    config = _config(request.param)
    return RacecarEvaluator(RacecarSettings.from_config(config)).replay(setup(config).space.initial())


def test_the_map_has_the_track_s_aspect_and_fills_the_figure_s_width(replayed):
    line, result = replayed
    figure = race_figure(line, result, "title")
    figure.canvas.draw()
    track_map = figure.axes[0]
    box = track_map.get_window_extent()
    (x0, x1), (y0, y1) = track_map.get_xlim(), track_map.get_ylim()
    right, left = line.track.boundaries()
    edges = np.vstack([right, left])
    assert x0 <= edges[:, 0].min() and edges[:, 0].max() <= x1 and y0 <= edges[:, 1].min() and edges[:, 1].max() <= y1
    assert box.height / box.width == pytest.approx((y1 - y0) / (x1 - x0), rel=0.02)  # equal scales
    assert box.width > 0.7 * figure.bbox.width  # not a third of it blank
    assert box.height > 0.5 * figure.bbox.height


def test_speed_is_a_thick_coloured_line_with_a_colour_bar_and_lap_times(replayed):
    line, result = replayed
    assert result.finished
    figure = race_figure(line, result, "title")
    track_map = figure.axes[0]
    (path,) = [c for c in track_map.collections if isinstance(c, LineCollection)]
    assert min(path.get_linewidths()) >= 2.5
    assert np.allclose(path.get_array(), result.trajectory.v[:-1])
    assert any(axes.get_ylabel() == "speed [m/s]" for axes in figure.axes)
    legend = track_map.get_legend()
    text = legend.get_title().get_text()
    for number, lap in enumerate(result.lap_times, 1):
        assert f"lap {number}: {lap:.2f} s" in text
    assert f"total: {result.total_time:.2f} s" in text


def test_the_zooms_show_the_slowest_corners_of_the_last_lap(replayed):
    line, result = replayed
    corners = slowest_corners(line, result)
    trajectory = result.trajectory
    last_lap = trajectory.t >= trajectory.t[-1] - result.lap_times[-1]
    assert len(corners) == 3
    assert corners[0].speed == pytest.approx(trajectory.v[last_lap].min())
    assert [c.speed for c in corners] == sorted(c.speed for c in corners)
    figure = race_figure(line, result, "title")
    zooms = [axes for axes in figure.axes if ": slowest " in axes.get_title()]
    assert len(zooms) == 3
    for corner, zoom in zip(corners, zooms):
        (x0, x1), (y0, y1) = zoom.get_xlim(), zoom.get_ylim()
        assert x0 < corner.x < x1 and y0 < corner.y < y1 and x1 - x0 < 0.3 * line.track.clength
        assert zoom.get_title().startswith(f"{corner.label}: slowest {corner.speed:.1f} m/s")
    marked = {p.get_gid() for p in figure.axes[0].patches}
    assert {"zoom-A", "zoom-B", "zoom-C"} <= marked
    (x0, x1), (y0, y1) = figure.axes[0].get_xlim(), figure.axes[0].get_ylim()
    for corner in corners:  # each square whole on the map, none cut by its edge
        h = corner.half_size
        assert x0 <= corner.x - h and corner.x + h <= x1 and y0 <= corner.y - h and corner.y + h <= y1


def test_a_run_that_did_not_finish_is_zoomed_where_it_ended():
    config = _config("spielberg", "bounds=relaxed")
    params = setup(config).space.initial()
    params.values.update(v_min=8.0, v_max=20.0, lookahead=0.3)  # far too fast for the first corner
    line, result = RacecarEvaluator(RacecarSettings.from_config(config)).replay(params)
    assert not result.finished and not result.lap_times
    (end,) = slowest_corners(line, result)
    assert (end.x, end.y) == (result.trajectory.x[-1], result.trajectory.y[-1])
    figure = race_figure(line, result, "title")
    assert figure.axes[0].get_legend().get_title().get_text() == describe(result)
    (zoom,) = [axes for axes in figure.axes if axes.get_title().startswith("A: ")]
    assert zoom.get_title() == f"A: {result.status} here at {result.trajectory.v[-1]:.1f} m/s"


def test_a_zoom_draws_only_the_path_near_it_and_looks_as_with_the_whole_path(replayed):
    line, result = replayed
    trajectory = result.trajectory
    points = np.column_stack([trajectory.x, trajectory.y])
    whole = np.stack([points[:-1], points[1:]], axis=1)
    pictures = []
    for given in ("near", "whole"):
        figure = race_figure(line, result, "title")
        zooms = [axes for axes in figure.axes if axes.get_title()[:3] in ("A: ", "B: ", "C: ")]
        assert len(zooms) == 3
        for zoom in zooms:
            (path,) = [c for c in zoom.collections if isinstance(c, LineCollection)]
            assert 0 < len(path.get_segments()) < len(whole) / 4
            if given == "whole":  # every segment, as the zooms drew before they chose
                path.set_segments(whole)
                path.set_array(trajectory.v[:-1])
        figure.canvas.draw()  # once: constrained layout moves the axes again on a second draw
        pictures.append(np.asarray(figure.canvas.buffer_rgba()).copy())
    assert np.array_equal(*pictures)
