"""The race car's figures in `mdopt report`: each group's best car replayed on its track."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_module
from omegaconf import OmegaConf

from mdopt import GroupBest
from mdopt.cli import register_search_path
from mdopt.report.build import report
from mdopt.run import run
from mdopt_racecar.report_figures import SLIP, TRAJECTORIES, _replayed


def _config(controller: str) -> dict:
    register_search_path()
    with initialize_config_module(config_module="mdopt.conf", version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "system=racecar", f"controller={controller}", "budget=12", "num_workers=6", "executor=serial",
            "tracking=none", "progress=none", "seed=0"])
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


@pytest.mark.slow
def test_report_draws_each_groups_best_trajectory_and_slip_angle(tmp_path):
    results = [run(_config(c), tmp_path / "sweep" / f"{i}_controller-{c}") for i, c in
               enumerate(("pure_pursuit", "lqr"))]
    done = report([str(tmp_path / "sweep")], tmp_path / "out")
    assert [g.label for g in done.groups] == ["controller=pure_pursuit", "controller=lqr"]
    for name in (TRAJECTORIES, SLIP):
        assert (tmp_path / "out" / name).read_bytes()[:4] == b"\x89PNG"
        assert f"]({name})" in (tmp_path / "out" / "report.md").read_text()
    assert (tmp_path / "out" / "report.html").read_text().count("data:image/png;base64,") == 5
    from mdopt.report.analysis import best_run
    from mdopt.report.build import _flat_params

    for group, result in zip(done.groups, results):
        best = best_run(group)
        _, replayed = _replayed(GroupBest(group.label, best.config, _flat_params(best.best), 0.0))
        assert replayed.total_time == pytest.approx(result.best.outcome.objective)  # the same car, driven again
