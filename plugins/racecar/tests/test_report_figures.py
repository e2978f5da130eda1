"""The race car's figures in `mdopt report`: each group's best car replayed on its track."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mdopt import GroupBest
from mdopt_racecar.report_figures import SLIP, TRAJECTORIES, _replayed

MDOPT = str(Path(sys.executable).with_name("mdopt"))


def mdopt(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([MDOPT, *args], cwd=cwd, capture_output=True, text=True, timeout=600)


@pytest.mark.e2e
@pytest.mark.slow
def test_report_draws_each_groups_best_trajectory_and_slip_angle(tmp_path):
    done = mdopt(tmp_path, "-m", "system=racecar", "controller=pure_pursuit,lqr", "budget=12", "num_workers=6",
                 "executor=serial", "tracking=none", "progress=none", "hydra.sweep.dir=sweep")
    assert done.returncode == 0, done.stderr
    done = mdopt(tmp_path, "report", "sweep")
    assert done.returncode == 0, done.stderr
    out = tmp_path / "sweep" / "report"
    for name in (TRAJECTORIES, SLIP):
        assert (out / name).read_bytes()[:4] == b"\x89PNG"
        assert f"]({name})" in (out / "report.md").read_text()
    assert (out / "report.html").read_text().count("data:image/png;base64,") == 5
    for job in sorted(p for p in (tmp_path / "sweep").iterdir() if (p / "best.yaml").is_file()):
        best = yaml.safe_load((job / "best.yaml").read_text())
        config = yaml.safe_load((job / "config.yaml").read_text())
        params = {k: v for subspace in best["params"].values() for k, v in subspace.items()}
        _, replayed = _replayed(GroupBest(job.name, config, params, best["objective"], "#000000", "-"))
        assert replayed.total_time == pytest.approx(best["objective"])  # the same car, driven again
