"""A finished run, reopened for a study: its config, its prepared system and its best candidate.

The study evaluates with the run's own system and executor, read back from the run's
``config.yaml``; only the executor and the worker count may be changed. The optimum is the
best feasible candidate of ``best.yaml``, as a point of the free parameters' unit box.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..errors import ConfigError
from ..outputs import BEST
from ..resume import CONFIG
from ..run import Prepared, prepare
from ..space import Params, SearchSpace


@dataclass(frozen=True)
class RunSource:
    """What a study needs from a run."""

    run_dir: Path
    prepared: Prepared
    #: The best feasible candidate's free coordinates in the unit box.
    center: np.ndarray
    #: Its objective, as the run recorded it.
    objective: float
    #: Its parameters, exactly as ``best.yaml`` holds them (``mdopt evaluate`` re-evaluates these).
    params: Params | None = None

    @property
    def space(self) -> SearchSpace:
        return self.prepared.space


def load_run(run_dir: Path, overrides: Sequence[str] = ()) -> RunSource:
    """Reopen the run in ``run_dir``; ``overrides`` such as ``executor=serial`` change how it runs."""
    config_path, best_path = run_dir / CONFIG, run_dir / BEST
    if not config_path.is_file() or not best_path.is_file():
        raise ConfigError(f"no mdopt run in {str(run_dir)!r} (expected {CONFIG} and {BEST} there)")
    config, best = _read(config_path), _read(best_path)
    prepared = prepare(_override(config, overrides))
    prepared.optimizer.close()  # a study asks no optimiser
    if best.get("objective") is None or not isinstance(best.get("params"), Mapping):
        raise ConfigError(f"the run in {str(run_dir)!r} found no feasible candidate: there is no optimum to study")
    params = _params(prepared.space, best["params"])
    center = prepared.space.unit(params)
    return RunSource(run_dir, prepared, np.clip(center, 0.0, 1.0), float(best["objective"]), params)


def _read(path: Path) -> dict[str, Any]:
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as error:
        raise ConfigError(f"cannot read {path} ({type(error).__name__})") from None
    if not isinstance(document, dict):
        raise ConfigError(f"{path} is not a run's {path.name}")
    return document


def _params(space: SearchSpace, by_subspace: Mapping[str, Mapping[str, Any]]) -> Params:
    values = {name: value for group in by_subspace.values() for name, value in group.items()}
    missing = [name for name in space.names if name not in values]
    if missing:
        raise ConfigError(f"{BEST} lacks parameter(s) {', '.join(missing)} of the run's space")
    return space.params(values)


def _override(config: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """The run's config with its executor (a whole group, composed afresh) or worker count changed."""
    executor: list[str] = []
    for override in overrides:
        key, equals, value = override.partition("=")
        # Where and how wide the study runs may change, never what it evaluates.
        if not equals or not (key in ("executor", "num_workers") or key.startswith("executor.")):
            raise ConfigError(
                f"cannot override {override!r} in a study; it takes executor=NAME, executor.KEY=VALUE, num_workers=N"
            )
        if key == "num_workers":
            try:
                config["num_workers"] = int(value)
            except ValueError:
                raise ConfigError(f"num_workers must be a positive integer, got {value!r}") from None
        else:
            executor.append(override)
    if any(o.startswith("executor=") for o in executor):
        from ..cli import compose_config

        # The named executor's whole group, with its defaults; the system is not needed for that.
        config["executor"] = compose_config(["~system", *executor])["executor"]
    else:
        for override in executor:
            key, _, value = override.partition("=")
            config["executor"][key.removeprefix("executor.")] = yaml.safe_load(value)
    return config
