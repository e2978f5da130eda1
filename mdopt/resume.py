"""Resuming a run: its saved config, the overrides that may extend it, and the checks.

``mdopt resume=DIR`` continues the run in ``DIR`` with the run's own config: the command
line it was started with (Hydra's ``.hydra/overrides.yaml``) and the budget it last ran
to (its ``config.yaml``), then the overrides given with ``resume=``. Those may only
extend the run: a ``budget`` above the evaluations done, or a change in how it is carried
out (``HOW_KEYS``: the executor, the progress display, the checkpoint interval), which
leaves its results as they are. Everything else is part of the run, the seed included,
and a change is refused with the list of differences, before anything is written.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from .checkpoint import Checkpoint, differences
from .checkpoint import load as load_checkpoint
from .errors import ResumeError

#: The run's config as it last ran, written by :func:`mdopt.run.run` into the run directory.
CONFIG = "config.yaml"
#: The overrides of the command that started the run, as Hydra saved them.
OVERRIDES = Path(".hydra") / "overrides.yaml"
#: Settings that change how a run is carried out, never its results: a resume may change them.
HOW_KEYS = ("executor", "progress", "checkpoint_interval")
_SHOWN = 8  # differences listed in a refusal, at most


def _key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def directory(value: Any) -> Path:
    """The run directory named by ``resume=``; it must already exist."""
    path = Path(str(value))
    if not path.exists():
        raise ResumeError(f"cannot resume {path}: no such directory")
    if not path.is_dir():
        raise ResumeError(f"cannot resume {path}: not a directory (give the run's directory)")
    return path


def saved_config(run_dir: Path) -> dict[str, Any]:
    """The run's ``config.yaml``."""
    try:
        config = yaml.safe_load((run_dir / CONFIG).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as error:
        raise ResumeError(f"cannot resume {run_dir}: cannot read its {CONFIG} ({type(error).__name__})") from None
    if not isinstance(config, dict):
        raise ResumeError(f"cannot resume {run_dir}: its {CONFIG} is not a run's config")
    return config


def command_line(run_dir: Path, given: Sequence[str]) -> list[str]:
    """The overrides that compose the run's own config, then those ``given`` with ``resume=``.

    A given override replaces the saved one of the same key; a given group choice
    (``executor=ray``) also drops the saved settings inside that group.
    """
    try:
        saved = yaml.safe_load((run_dir / OVERRIDES).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        raise ResumeError(f"cannot resume {run_dir}: no readable {OVERRIDES} (not a run of the mdopt command)") from None
    if not isinstance(saved, list):
        raise ResumeError(f"cannot resume {run_dir}: {OVERRIDES} is not a list of overrides")
    budget = saved_config(run_dir).get("budget")
    keys = {_key(o) for o in given}
    kept = [
        str(o) for o in saved
        if _key(str(o)) not in keys | {"resume", "budget"} and not any(_key(str(o)).startswith(f"{k}.") for k in keys)
    ]
    return [*kept, *([] if "budget" in keys else [f"budget={budget}"]), *given]


def checkpoint(run_dir: Path, config: Mapping[str, Any], expected: Mapping[str, Any]) -> Checkpoint:
    """The checkpoint to continue ``run_dir`` from with ``config``, once every rule holds.

    ``expected`` is the fingerprint ``config`` gives (system, space, seed...), compared with
    the checkpoint's own as a last guard for runs resumed through the Python API.
    """
    previous = load_checkpoint(directory(run_dir))
    done = previous.state.evaluations
    saved = saved_config(run_dir)
    changed = [line for line in differences(_what_counts(saved), _what_counts(config)) if not line.startswith("budget:")]
    changed = changed or differences(previous.fingerprint, dict(expected))
    if changed:
        shown = "; ".join(changed[:_SHOWN]) + (f"; and {len(changed) - _SHOWN} more" if len(changed) > _SHOWN else "")
        raise ResumeError(f"cannot resume {run_dir}: only a larger budget may change, but the run's settings differ: "
                          f"{shown}")
    budget = config.get("budget")
    if isinstance(budget, int) and budget <= done:
        why = f"budget={budget} but" if budget != saved.get("budget") else "the run is complete:"
        raise ResumeError(f"cannot resume {run_dir}: {why} {done} evaluations are done; "
                          f"give budget=N with N above {done} to extend it")
    return previous


def _what_counts(config: Mapping[str, Any]) -> dict[str, Any]:
    from .robust.settings import RobustSettings

    counted = {k: v for k, v in config.items() if k not in (*HOW_KEYS, "hydra", "resume")}
    if RobustSettings.from_config(counted.get("robust")) == RobustSettings():
        counted.pop("robust", None)  # a nominal run's default table, or a run made before the table existed
    return counted
