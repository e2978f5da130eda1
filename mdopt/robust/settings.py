"""The ``robust`` table of a run: each setting's default and its check, in one place.

``conf/config.yaml`` repeats these defaults for the command line (a test holds the two equal).
``scenarios: null`` (the default) is a nominal run, exactly as before scenarios existed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..scenarios import Scenario, ScenarioSpace

AGGREGATES = ("mean", "cvar", "worst")
RESAMPLES = ("generation", "run")
#: Salts of the scenario streams, so a run's training scenarios and a held-out set never coincide.
TRAINING, HELD_OUT = 0x5CE7A, 0x4E1D0


@dataclass(frozen=True)
class RobustSettings:
    """How a candidate is judged over scenarios, checked."""

    #: Scenarios per candidate (K); null: one nominal evaluation, no scenarios.
    scenarios: int | None = None
    #: Distributions replacing the system's defaults, by quantity name.
    distributions: Mapping[str, Any] = field(default_factory=dict)
    #: What the optimiser is told of the K losses: their mean, their CVaR or the worst.
    aggregate: str = "mean"
    #: CVaR's share of the worst scenarios averaged, in (0, 1]; 1 is the mean.
    cvar_alpha: float = 0.25
    #: The least share of scenarios finished for a candidate to be feasible; null: at least one.
    min_success: float | None = None
    #: Fresh scenarios every generation, or one set for the whole run.
    resample: str = "generation"

    def __post_init__(self) -> None:
        k = self.scenarios
        if k is not None and (isinstance(k, bool) or not isinstance(k, int) or k < 1):
            raise ConfigError(f"robust.scenarios must be an integer >= 1 or null, got {k!r}")
        if not isinstance(self.distributions, Mapping):
            raise ConfigError(f"robust.distributions must be a table by quantity name, got {self.distributions!r}")
        if self.aggregate not in AGGREGATES:
            raise ConfigError(f"unknown robust.aggregate {self.aggregate!r}; choose one of: {', '.join(AGGREGATES)}")
        alpha = self.cvar_alpha
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0.0 < alpha <= 1.0:
            raise ConfigError(f"robust.cvar_alpha must be in (0, 1], got {alpha!r}")
        least = self.min_success
        if least is not None and (isinstance(least, bool) or not isinstance(least, (int, float))
                                  or not 0.0 <= least <= 1.0):
            raise ConfigError(f"robust.min_success must be in [0, 1] or null, got {least!r}")
        if self.resample not in RESAMPLES:
            raise ConfigError(f"unknown robust.resample {self.resample!r}; choose one of: {', '.join(RESAMPLES)}")

    @property
    def enabled(self) -> bool:
        return self.scenarios is not None

    @classmethod
    def from_config(cls, table: Any) -> "RobustSettings":
        """From a run config's ``robust`` table (absent or null: the defaults)."""
        if table is None:
            return cls()
        if not isinstance(table, Mapping):
            raise ConfigError(f"robust must be a table, got {table!r}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ConfigError(f"unknown setting robust.{unknown[0]}; robust has: {', '.join(sorted(known))}")
        values = dict(table)
        given = values.get("distributions") or {}
        values["distributions"] = dict(given) if isinstance(given, Mapping) else given  # checked below
        return cls(**values)

    def aggregate_of(self, losses: Sequence[float]) -> float:
        """The K losses as one: their mean, the mean of the worst ceil(alpha K) (CVaR), or the worst."""
        ordered = np.sort(np.asarray(losses, dtype=float))[::-1]
        if self.aggregate == "worst":
            return float(ordered[0])
        if self.aggregate == "cvar":
            return float(ordered[: max(1, math.ceil(self.cvar_alpha * len(ordered) - 1e-9))].mean())
        return float(ordered.mean())


@dataclass(frozen=True)
class RobustPlan:
    """A robust run's settings with the scenario space it draws from (the system's, overridden)."""

    settings: RobustSettings
    space: ScenarioSpace
    seed: int

    @property
    def count(self) -> int:
        return int(self.settings.scenarios or 1)

    def round_of(self, generation: int) -> int:
        """Which set of scenarios a generation sees: its own, or the run's one set."""
        return generation if self.settings.resample == "generation" else 0

    def scenarios(self, round_: int) -> tuple[Scenario, ...]:
        """The K scenarios of set ``round_`` (``round_of`` a generation), from the run seed alone:
        common random numbers, the same on every worker, executor and resume."""
        return self.space.draw(self.count, (TRAINING, self.seed, round_))

    def metric_names(self) -> tuple[str, ...]:
        """The metrics a robust run adds to every candidate (history columns)."""
        return ("success_rate", *(f"scenario_objective[{i}]" for i in range(self.count)))


def plan(config: Mapping[str, Any], scenario_space: ScenarioSpace | None, system: str, seed: int) -> RobustPlan | None:
    """The robust plan of a run config, or None for a nominal run; refuses scenarios a system cannot give."""
    settings = RobustSettings.from_config(config.get("robust"))
    if not settings.enabled:
        if settings.distributions and scenario_space is not None:
            scenario_space.with_distributions(settings.distributions)  # a typo is named even when unused
        return None
    if scenario_space is None:
        raise ConfigError(f"robust.scenarios={settings.scenarios}: system {system!r} declares no scenario space")
    return RobustPlan(settings, scenario_space.with_distributions(settings.distributions), seed)
