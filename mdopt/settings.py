"""The run's top-level settings: each one's default and its check, in one place.

``conf/config.yaml`` repeats these defaults for the command line (a test holds the two
equal); the Python API falls back on them for a key its config leaves out. The config
groups (``system``, ``optimizer``, ``executor``, ``tracking``) are read by their owners.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

from .errors import ConfigError

#: The config groups every run has; a system may add groups of its own (``track``...).
GROUPS = ("system", "optimizer", "executor", "tracking")
PROGRESS_MODES = ("auto", "live", "plain", "none")


@dataclass(frozen=True)
class RunSettings:
    """Every top-level setting of a run, checked."""

    #: Evaluations in total.
    budget: int = 200
    #: Candidates per generation, evaluated in parallel (Nevergrad's ``num_workers``).
    num_workers: int = 8
    #: One seed for the optimiser and every evaluation.
    seed: int = 0
    #: Told to the optimiser for infeasible or failed candidates without a shaped penalty.
    penalty: float = 99999.0
    #: Stop if more than this fraction of a generation's evaluations fail.
    max_failure_rate: float = 0.5
    #: auto (a live line on a terminal, log lines otherwise), live, plain or none.
    progress: str = "auto"
    #: Seconds between checkpoints (0: after every generation).
    checkpoint_interval: float = 1.0
    #: A run directory to continue from its checkpoint.
    resume: str | None = None
    #: Subspaces held at their initial values (``space.freeze``).
    freeze: tuple[str, ...] = ()
    #: The experiment a run belongs to (``+experiment=NAME``): its name and the paper's figures.
    experiment: Mapping[str, Any] | None = None
    #: What to optimise: null (the system's objective), or metric names / {name, direction} tables.
    objectives: Sequence[Any] | Mapping[str, str] | None = None
    #: Bounds on metrics, ``{NAME: {lower: X, upper: X}}``; null: none.
    constraints: Mapping[str, Any] | None = None
    #: The hypervolume's reference point, one value per objective; null: from the first generation.
    hypervolume_reference: Sequence[float] | None = None

    def __post_init__(self) -> None:
        for name in ("budget", "num_workers"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"{name} must be a positive integer, got {value!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {self.seed!r}")
        if not _number(self.penalty) or not math.isfinite(self.penalty):
            raise ConfigError(f"penalty must be a finite number, got {self.penalty!r}")
        if not _number(self.max_failure_rate) or not 0.0 <= self.max_failure_rate <= 1.0:
            raise ConfigError(f"max_failure_rate must be in [0, 1], got {self.max_failure_rate!r}")
        if self.progress not in PROGRESS_MODES:
            raise ConfigError(f"unknown progress mode {self.progress!r}; choose one of: {', '.join(PROGRESS_MODES)}")
        interval = self.checkpoint_interval
        if not _number(interval) or not 0 <= interval < math.inf:
            raise ConfigError(f"checkpoint_interval must be a number of seconds >= 0, got {interval!r}")
        if self.resume is not None and not isinstance(self.resume, str):
            raise ConfigError(f"resume must be a run directory or null, got {self.resume!r}")
        # objectives, constraints and hypervolume_reference need the system's metrics: checked by mdopt.objectives.
        if self.experiment is not None and not (isinstance(self.experiment, Mapping) and self.experiment.get("name")):
            raise ConfigError(f"experiment must be a table with a name, or null, got {self.experiment!r}")

    @property
    def experiment_name(self) -> str | None:
        return str(self.experiment["name"]) if self.experiment else None

    @classmethod
    def keys(cls) -> frozenset[str]:
        """The top-level keys of a run config that are not a system's own groups."""
        # robust: its own table, read and checked by mdopt.robust.settings.RobustSettings
        return frozenset({f.name for f in fields(cls) if f.name != "freeze"} | {"space", "robust", *GROUPS})

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> "RunSettings":
        """Read and check the top-level settings of a plain, resolved run config."""
        unknown = set(config) - cls.keys() - {"hydra"}
        plugin_groups = {k for k in unknown if isinstance(config[k], Mapping)}  # a system's own groups (track...)
        if unknown - plugin_groups:
            raise ConfigError(f"unknown setting(s) {', '.join(sorted(unknown - plugin_groups))}")
        for group in GROUPS:
            if not isinstance(config.get(group), Mapping):
                raise ConfigError(f"config group {group!r} is missing or not a table")
        space = config.get("space") or {}
        if not isinstance(space, Mapping):
            raise ConfigError(f"space must be a table with a freeze list, got {space!r}")
        freeze = space.get("freeze") or []
        values = {f.name: config[f.name] for f in fields(cls) if f.name in config}
        return cls(**{**values, "freeze": tuple([freeze] if isinstance(freeze, str) else freeze)})


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)
