"""The plugin side of the contract: registration, config package, setup and its validation."""

from __future__ import annotations

import importlib.resources
import pickle
import tomllib
from pathlib import Path
from typing import Any

import pytest

from mdopt import Subspace, System
from mdopt.errors import ConfigError, SpaceError
from mdopt.testing import check_system
from mdopt_uav_stub import plugin
from mdopt_uav_stub.settings import PARAMETER_NAMES

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def test_the_hook_registers_one_system() -> None:
    registered: list[System] = []
    plugin.register_systems(registered.append)
    assert [s.name for s in registered] == ["uav_stub"]
    assert registered[0].summary and registered[0].config_package == "mdopt_uav_stub.conf"


def test_the_entry_point_names_the_plugin_module() -> None:
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    assert project["entry-points"]["mdopt"] == {"uav_stub": "mdopt_uav_stub.plugin"}


def test_the_config_package_holds_the_system_file() -> None:
    found = importlib.resources.files("mdopt_uav_stub.conf").joinpath("system", "uav_stub.yaml")
    assert found.is_file()


def test_conformance(config: dict[str, Any]) -> None:
    check_system(plugin.SYSTEM, config, evaluations=8)


def test_setup_builds_the_space_and_a_picklable_factory(system_setup: Any) -> None:
    space = system_setup.space
    assert space.names == PARAMETER_NAMES
    assert {name for name in space.names if space[name].subspace is Subspace.PHYSICAL} == {"mass", "arm_length"}
    assert {name for name in space.names if space[name].subspace is Subspace.DECISION} == {
        "cruise_speed", "acceptance_radius"}
    assert system_setup.objective_label == "course time [s]"
    assert pickle.loads(pickle.dumps(system_setup.make_evaluator))().evaluate is not None


def test_freezing_a_subspace_leaves_the_others(system_setup: Any) -> None:
    assert {p.name for p in system_setup.space.freeze(["physical"]).free} == set(PARAMETER_NAMES) - {
        "mass", "arm_length"}


def test_a_missing_parameter_is_named(config: dict[str, Any]) -> None:
    del config["system"]["params"]["kd_att"]
    with pytest.raises(SpaceError, match="missing kd_att"):
        plugin.setup(config)


def test_an_unknown_parameter_is_named(config: dict[str, Any]) -> None:
    config["system"]["params"]["wing_span"] = {"subspace": "physical", "lower": 0.1, "upper": 1.0}
    with pytest.raises(SpaceError, match="unknown wing_span"):
        plugin.setup(config)


def test_a_parameter_must_be_a_positive_real(config: dict[str, Any]) -> None:
    config["system"]["params"]["kp_pos"] = {"subspace": "control", "choices": [1.0, 2.0]}
    with pytest.raises(SpaceError, match="'kp_pos'.*real scalar"):
        plugin.setup(config)
    config["system"]["params"]["kp_pos"] = {"subspace": "control", "lower": 0.0, "upper": 2.0, "init": 1.0}
    with pytest.raises(SpaceError, match="'kp_pos'.*positive"):
        plugin.setup(config)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"time_limit": -1}, "system.time_limit must be positive"),
        ({"max_tilt_command_deg": 85}, "max_tilt_command_deg = 85 must be below"),
        ({"technology": {"warp_drive": 1.0}}, "unknown key.*warp_drive.*valid: body_mass"),
        ({"technology": {"gravity": "lots"}}, "system.technology.gravity must be a number"),
        ({"shaped_penalty": "yes"}, "shaped_penalty must be true or false"),
    ],
)
def test_bad_settings_are_refused(make_config: Any, changes: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        plugin.setup(make_config(**changes))


def test_a_waypoint_outside_the_box_is_refused(config: dict[str, Any]) -> None:
    config["system"]["course"]["waypoints"][2] = [30.0, 5.0]
    with pytest.raises(ConfigError, match=r"waypoints\[2\] = \[30, 5\] is outside the box"):
        plugin.setup(config)


def test_hydra_composes_the_system_group_with_overrides() -> None:
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    with initialize_config_module(config_module="mdopt_uav_stub.conf", version_base="1.3"):
        cfg = compose(overrides=["+system=uav_stub", "system.params.mass.upper=3", "system.time_limit=40"])
    config = OmegaConf.to_container(cfg, resolve=True)
    setup = plugin.setup({**config, "seed": 0})
    assert setup.space["mass"].upper == 3.0
    assert setup.make_evaluator().settings.limits.time_limit == 40.0


def _choice_config() -> dict[str, Any]:
    from mdopt import compose_config

    return compose_config(["system=uav_stub", "uav_position=choice"])


def test_conformance_with_the_position_loop_a_conditional_parameter() -> None:
    config = _choice_config()
    space = plugin.setup(config).space
    assert "kp_pos" not in space.names and space.names[-1] == "position_loop"
    assert space["position_loop"].choices == ("pd", "damped")
    check_system(plugin.SYSTEM, config, evaluations=4)  # the initial point, then damped, then random points


def test_the_damped_loop_is_critically_damped_at_its_bandwidth(make_candidate: Any) -> None:
    from mdopt_uav_stub.evaluator import position_gains

    space = plugin.setup(_choice_config()).space
    values = {**space.initial().values, "position_loop": "damped", "position_loop.damped.bandwidth": 2.0}
    del values["position_loop.pd.kp"], values["position_loop.pd.kd"]
    assert position_gains(space.params(values)) == {"kp_pos": 4.0, "kd_pos": 4.0}
    assert position_gains(space.initial()) == {"kp_pos": 2.0, "kd_pos": 2.0}  # pd's initial gains


def test_a_position_loop_with_other_options_or_gains_is_refused() -> None:
    config = _choice_config()
    config["uav_position"]["params"]["position_loop"]["damped"] = {"omega": {"lower": 1.0, "upper": 2.0}}
    with pytest.raises(SpaceError, match="expected the options and gains pd: kp, kd; damped: bandwidth"):
        plugin.setup(config)
