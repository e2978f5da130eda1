"""``mdopt report`` on runs with several objectives (uav_stub, in-process) and with choice parameters
(the quadratic test system, and uav_stub's conditional position loop): the fronts, the hypervolume
per generation, the shares of each option, and Ctrl-C on a report started with SIGINT ignored (a CLI
subprocess)."""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from mdopt import compose_config
from mdopt.pareto import non_dominated
from mdopt.report.analysis import Setups, series
from mdopt.report.build import report
from mdopt.report.choices import choice_columns
from mdopt.report.runs import read_run_dir
from mdopt.run import run

MDOPT = str(Path(sys.executable).with_name("mdopt"))


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def uav(run_dir: Path, *overrides: str):  # type: ignore[no-untyped-def]
    config = compose_config(["system=uav_stub", "budget=48", "num_workers=8", "executor=serial", "tracking=none",
                             "progress=none", *overrides])
    return run(config, run_dir)


@pytest.fixture(scope="module")
def fronts(tmp_path_factory):
    """Four uav_stub runs: two seeds minimising time and energy, one with three objectives and a constraint,
    one plain."""
    root = tmp_path_factory.mktemp("fronts")
    results = [uav(root / "0", "objectives=[objective,energy]", "seed=0"),
               uav(root / "1", "objectives=[objective,energy]", "seed=1"),
               uav(root / "2", "objectives=[objective,energy,max_tilt_deg]", "constraints.max_tilt_deg.upper=40"),
               uav(root / "3")]
    return root, results


def test_each_multi_objective_group_gets_its_front_and_the_plain_one_its_best(fronts, tmp_path):
    root, results = fronts
    done = report([str(root)], tmp_path)
    two, three, plain = done.fronts
    assert plain is None and two.goals.names == ("objective", "energy") and len(three.goals.names) == 3
    for result, (seed, size, volume) in zip(results[:2], two.by_seed):
        assert size == len(rows(result.run_dir / "pareto.csv"))
        assert volume == pytest.approx(result.stats[-1].extra["hypervolume"], rel=1e-12)
    # The group's front: the seeds' fronts together, less what the other seed dominates.
    both = [(seed, row) for seed, r in enumerate(results[:2]) for row in rows(r.run_dir / "pareto.csv")]
    points = np.array([[float(row["objective"]), float(row["energy"])] for _, row in both])
    expected = sorted((both[i][0], int(both[i][1]["index"])) for i in non_dominated(points))
    assert sorted((m.seed, m.index) for m in two.members) == expected
    assert [m.values[0] for m in two.members] == sorted(m.values[0] for m in two.members)
    text = (tmp_path / "report.md").read_text()
    labels = [g.label for g in done.groups]
    assert labels[1].startswith("constraints.max_tilt_deg.upper=40, ")
    assert labels[2] == "constraints=None, objectives=None"
    results_table = text.split("## Results by group")[1].split("##")[0]
    assert all((f"| {label} |" in results_table) == (k == 2) for k, label in enumerate(labels))
    assert f"| {labels[0]} | 2 | objective (minimize), energy (minimize) | {len(expected)} |" in text
    assert f"### Front of {labels[1]}" in text
    for name in ("pareto_fronts.png", "pareto_fronts_2.png", "hypervolume.png"):
        assert (tmp_path / name).stat().st_size > 20_000
    assert (tmp_path / "report.html").read_text().count("src='data:image/png;base64,") == 6


def test_the_hypervolume_per_generation_is_the_one_the_run_logged(fronts):
    root, results = fronts
    setups = Setups()
    for result in results[:3]:
        drawn = series(read_run_dir(result.run_dir), setups)
        assert drawn.hypervolume == pytest.approx([s.extra["hypervolume"] for s in result.stats], rel=1e-12)
    assert np.isnan(series(read_run_dir(results[3].run_dir), setups).hypervolume).all()


def with_choices(make_config, **changes):  # type: ignore[no-untyped-def]
    params = {**make_config()["system"]["params"], "mode": {"subspace": "decision", "choices": [0.0, 0.25, 1.0]},
              "flag": {"subspace": "control", "choices": [True, False]}}
    return make_config(system__params=params, budget=48, **changes)


def test_the_share_of_each_option_per_generation(make_config, tmp_path):
    for number, (optimizer, seed) in enumerate([("CMA", 0), ("CMA", 1), ("RandomSearch", 0)]):
        run(with_choices(make_config, optimizer__name=optimizer, seed=seed), tmp_path / "sweep" / str(number))
    done = report([str(tmp_path / "sweep")], tmp_path / "out")
    assert (tmp_path / "out" / "choice_shares.png").stat().st_size > 20_000
    from mdopt.report.choices import group_shares

    cma = done.groups[0]
    shares = group_shares(cma, "mode", ("0.0", "0.25", "1.0"))
    histories = [rows(Path(r.source) / "history.csv") for r in cma.runs]
    for generation in (0, 5):
        cells = [row["mode"] for h in histories for row in h if row["generation"] == str(generation)]
        assert list(shares.shares[:, generation]) == [cells.count(o) / len(cells) for o in ("0.0", "0.25", "1.0")]
    assert list(shares.evaluations) == [8 * (g + 1) for g in range(6)]
    assert "Share of each option of mode, flag per generation" in (tmp_path / "out" / "report.md").read_text()
    frozen = read_run_dir(tmp_path / "sweep" / "0").config | {"space": {"freeze": ["control"]}}
    assert [c for c, _ in choice_columns(Setups().setup(frozen).space, [frozen])] == ["mode"]
    assert choice_columns(Setups().setup(frozen).space, [frozen, cma.runs[0].config])[1] == ("flag", ("true", "false"))


def test_the_shares_cover_a_conditional_parameters_chosen_option(tmp_path):
    """uav_stub's ``uav_position=choice``: a conditional whose chosen option is a plain column of history.csv."""
    for seed in (0, 1):
        uav(tmp_path / "sweep" / str(seed), "uav_position=choice", f"seed={seed}")
    done = report([str(tmp_path / "sweep")], tmp_path / "out")
    (group,) = done.groups
    space = Setups().setup(group.runs[0].config).space
    assert ("position_loop", ("pd", "damped")) in choice_columns(space, [group.runs[0].config])
    from mdopt.report.choices import group_shares

    shares = group_shares(group, "position_loop", ("pd", "damped"))
    assert np.allclose(shares.shares.sum(axis=0), 1.0)
    assert (tmp_path / "out" / "choice_shares.png").stat().st_size > 20_000


@pytest.mark.e2e
@pytest.mark.slow
def test_a_report_started_with_sigint_ignored_stops_on_ctrl_c(fronts, tmp_path):
    root, results = fronts
    for copy in range(40):  # copies of a real run: a report long enough to interrupt
        shutil.copytree(results[0].run_dir, tmp_path / "sweep" / f"{copy}_seed-{copy}")
    out = tmp_path / "out"
    process = subprocess.Popen([MDOPT, "report", str(tmp_path / "sweep"), "--out", str(out)], text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, env={**os.environ},
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.monotonic() + 120
    while not out.is_dir() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)  # the output directory is made once the runs are read, inside the interruptible part
    process.send_signal(signal.SIGINT)
    _, error = process.communicate(timeout=60)
    assert process.returncode == 130, error
    assert error.splitlines() == [f"mdopt report: interrupted; {out} may hold part of a report, run the command again"]
