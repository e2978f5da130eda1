"""``controller=any``: the controller type as a conditional parameter, each type with its own gains."""

from __future__ import annotations

import csv
import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mdopt import Conditional, SpaceError
from mdopt.testing import check_system, every_option
from mdopt_racecar.controllers.table import CONTROLLERS
from mdopt_racecar.plugin import RACECAR
from mdopt_racecar.system import CONTROLLER_TYPE, RacecarSettings, controller_for, setup
from racecar_support import compose_config

MDOPT = str(Path(sys.executable).with_name("mdopt"))


@pytest.mark.parametrize("profile", ["current", "paper2021"])
def test_each_option_searches_its_controllers_parameters_as_its_own_config_does(profile):
    profile_args = [f"system.profile={profile}"]
    space = setup(compose_config("controller=any", *profile_args)).space
    conditional = space[CONTROLLER_TYPE]
    assert isinstance(conditional, Conditional) and conditional.choices == tuple(CONTROLLERS)
    for name in CONTROLLERS:
        alone = setup(compose_config(f"controller={name}", *profile_args)).space
        subs = conditional.branches[name]
        own_names = [p for p in alone.names if p in CONTROLLERS[name].params]
        assert [s.name for s in subs] == [f"{CONTROLLER_TYPE}.{name}.{p}" for p in own_names]
        for sub in subs:
            own = alone[sub.name.rsplit(".", 1)[1]]
            assert dataclasses.replace(sub, name=own.name) == own  # the same bounds, initial value and scale


def test_every_candidate_gets_the_controller_it_chose():
    config = compose_config("controller=any", "controller.variant=paper")
    settings = RacecarSettings.from_config(config)
    space = setup(config).space
    for params in [space.initial(), *every_option(space)]:
        kind = CONTROLLERS[params[CONTROLLER_TYPE]]
        assert type(controller_for(settings, params)) is kind.config_type("paper")


def test_conformance_with_every_controller():
    check_system(RACECAR, compose_config("controller=any"), evaluations=4)


def test_a_controller_missing_from_the_choices_is_refused():
    config = compose_config("controller=any", "controller.params.controller_type.choices=[lqr,stanley]")
    with pytest.raises(SpaceError, match="expected each controller once: pure_pursuit, stanley, lqr"):
        setup(config)


@pytest.mark.e2e
@pytest.mark.slow
def test_controller_any_from_the_cli_records_the_option_and_the_winner_replays(tmp_path):
    args = ["system=racecar", "controller=any", "budget=12", "num_workers=6", "seed=2", "tracking=none",
            "progress=none", "controller.params.controller_type.lqr.q1.upper=5"]
    runs = {}
    for name, executor in {"serial": ["executor=serial"], "local": ["executor=local", "executor.processes=2"]}.items():
        cwd = tmp_path / name
        cwd.mkdir()
        done = subprocess.run([MDOPT, *args, *executor], cwd=cwd, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr
        (history,) = (cwd / "outputs").glob("**/history.csv")
        runs[name] = history.parent
    rows = [list(csv.DictReader(open(r / "history.csv"))) for r in runs.values()]
    assert [[{k: v for k, v in row.items() if k != "wall_time"} for row in run] for run in rows][0] == \
           [[{k: v for k, v in row.items() if k != "wall_time"} for row in run] for run in rows][1]
    for row in rows[0]:
        chosen = row[CONTROLLER_TYPE]
        for name, kind in CONTROLLERS.items():
            for p in kind.params:
                assert (row[f"{CONTROLLER_TYPE}.{name}.{p}"] != "") == (name == chosen)
        if chosen == "lqr":
            assert float(row[f"{CONTROLLER_TYPE}.lqr.q1"]) <= 5
    best = yaml.safe_load((runs["serial"] / "best.yaml").read_text())
    control = best["params"]["control"]
    assert control[CONTROLLER_TYPE] in CONTROLLERS
    replay = subprocess.run([MDOPT, "racecar-replay", str(runs["serial"]), "--out", str(tmp_path / "replay")],
                            capture_output=True, text=True, timeout=300)
    assert replay.returncode == 0, replay.stderr
    assert (tmp_path / "replay" / "race.png").is_file()
