"""The top-level settings: one home for each default and check, and conf/config.yaml agreeing with it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from mdopt import ConfigError
from mdopt.settings import GROUPS, RunSettings

CONFIG_YAML = Path(__file__).resolve().parents[1] / "conf" / "config.yaml"


def test_config_yaml_has_every_setting_with_its_default():
    shipped = yaml.safe_load(CONFIG_YAML.read_text())
    groups = [next(iter(d)) for d in shipped.pop("defaults") if isinstance(d, dict)]
    assert groups == list(GROUPS)
    assert set(shipped) - {"hydra"} | set(GROUPS) == RunSettings.keys()
    assert RunSettings.from_config({**shipped, **{g: {} for g in GROUPS}}) == RunSettings()


def test_a_config_without_the_settings_gets_the_defaults():
    settings = RunSettings.from_config({g: {} for g in GROUPS})
    assert settings == RunSettings() and settings.budget == 200 and settings.penalty == 99999.0
    assert RunSettings.from_config({**{g: {} for g in GROUPS}, "space": {"freeze": "physical"}}).freeze == ("physical",)


@pytest.mark.parametrize(("key", "value", "message"), [
    ("budget", 0, "budget must be a positive integer, got 0"),
    ("num_workers", 2.5, "num_workers must be a positive integer, got 2.5"),
    ("seed", -1, "seed must be a non-negative integer, got -1"),
    ("penalty", float("inf"), "penalty must be a finite number, got inf"),
    ("max_failure_rate", "half", "max_failure_rate must be in \\[0, 1\\], got 'half'"),
    ("progress", "loud", "unknown progress mode 'loud'; choose one of: auto, live, plain, none"),
    ("checkpoint_interval", -1, "checkpoint_interval must be a number of seconds >= 0, got -1"),
    ("resume", 3, "resume must be a run directory or null, got 3"),
    ("budgett", 10, "unknown setting\\(s\\) budgett"),
])
def test_a_bad_setting_is_named_with_its_value(key, value, message):
    with pytest.raises(ConfigError, match=f"^{message}"):
        RunSettings.from_config({**{g: {} for g in GROUPS}, key: value})


def test_a_missing_group_is_named():
    with pytest.raises(ConfigError, match="config group 'executor' is missing or not a table"):
        RunSettings.from_config({"system": {}, "optimizer": {}, "tracking": {}})


def test_settings_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        RunSettings().budget = 3  # type: ignore[misc]
