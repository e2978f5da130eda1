"""The race car's scenario space: what the real world changes about a car the optimiser designed.

For ``robust.scenarios=K`` (docs/racecar.md, "Scenarios", says why each default is what it is):

| quantity | meaning | default |
|---|---|---|
| ``mass_offset`` | kg added to the design's mass (battery, payload, a heavier shell) | normal(0, 0.1), within +-0.3 |
| ``friction_scale`` | multiplies the tyres' friction coefficient mu (surface, dust, temperature) | uniform(0.9, 1.05) |
| ``stiffness_scale`` | multiplies both cornering stiffnesses C_Sf, C_Sr (tyre wear, pressure) | normal(1, 0.05), within 0.85..1.15 |
| ``steer_delay`` | steps (of 0.01 s) the steering command is late (servo latency) | integers 1..3 |
| ``actuator_noise`` | std [rad] of white noise on every steering command | uniform(0, 0.01) |
| ``start_lateral`` | m the car starts left of the race line's first point | normal(0, 0.05), within +-0.15 |
| ``start_heading`` | rad its heading is off the race line's | normal(0, 0.03), within +-0.1 |
| ``track`` | the track raced, a shipped name | the run's track |

The noise is drawn from the scenario's seed, so every candidate of a generation sees the same.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from mdopt import ConfigError, Integers, Normal, OneOf, Quantity, Scenario, ScenarioSpace, Uniform

from .actuation import MAX_STEER_DELAY, SimProfile
from .track import track_names
from .vehicle import VehicleParams


def scenario_space(track: str) -> ScenarioSpace:
    """The race car's quantities with their default distributions, on a run whose track is ``track``."""
    return ScenarioSpace((
        Quantity("mass_offset", Normal(0.0, 0.1, -0.3, 0.3), "added to the design's mass", "kg"),
        Quantity("friction_scale", Uniform(0.9, 1.05), "multiplies the tyre friction mu"),
        Quantity("stiffness_scale", Normal(1.0, 0.05, 0.85, 1.15), "multiplies C_Sf and C_Sr"),
        Quantity("steer_delay", Integers(1, 3), "steering command delay", "steps"),
        Quantity("actuator_noise", Uniform(0.0, 0.01), "std of the noise on each steering command", "rad"),
        Quantity("start_lateral", Normal(0.0, 0.05, -0.15, 0.15), "start left of the race line", "m"),
        Quantity("start_heading", Normal(0.0, 0.03, -0.1, 0.1), "start heading off the race line", "rad"),
        Quantity("track", OneOf((track,)), "the track raced"),
    ))


def check_tracks(config: Mapping[str, Any], track: str) -> None:
    """Refuse a ``robust.distributions.track`` naming a track the workers cannot load."""
    entry = ((config.get("robust") or {}).get("distributions") or {}).get("track")
    if entry is None:
        return
    values = entry.get("values", ()) if isinstance(entry, Mapping) else entry
    values = [values] if isinstance(values, str) else list(values)
    valid = sorted({track, *track_names()})
    for value in values:
        if value not in valid:
            raise ConfigError(f"robust.distributions.track: unknown track {value!r}; choose one of: {', '.join(valid)}")


@dataclass(frozen=True)
class Applied:
    """A scenario as the rollout takes it: the car, the simulator, the start and the steering noise."""

    vehicle: VehicleParams
    profile: SimProfile
    track: str
    start: tuple[float, float]
    noise: np.ndarray | None


def apply(scenario: Scenario, vehicle: VehicleParams, profile: SimProfile, max_steps: int) -> Applied:
    """The candidate's car and the run's simulator as ``scenario`` changes them."""
    friction, stiffness = float(scenario["friction_scale"]), float(scenario["stiffness_scale"])
    car = replace(vehicle, m=vehicle.m + float(scenario["mass_offset"]), mu=vehicle.mu * friction,
                  C_Sf=vehicle.C_Sf * stiffness, C_Sr=vehicle.C_Sr * stiffness)
    delay = min(max(int(scenario["steer_delay"]), 0), MAX_STEER_DELAY)
    std = float(scenario["actuator_noise"])
    noise = np.random.default_rng(scenario.seed).normal(0.0, std, max_steps) if std > 0 else None
    return Applied(car, replace(profile, steer_delay_steps=delay), str(scenario["track"]),
                   (float(scenario["start_lateral"]), float(scenario["start_heading"])), noise)
