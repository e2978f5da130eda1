"""Reading an ``executor`` config group: the checks every executor's ``build`` shares."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from ..errors import ConfigError


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity on Linux)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def positive(settings: Mapping[str, Any], key: str, *, integer: bool = False) -> Any:
    """``executor.KEY`` as a positive number (an integer if ``integer``), or None if unset."""
    value = settings.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
        raise ConfigError(f"executor.{key} must be a positive number, got {value!r}")
    if integer and not isinstance(value, int):
        raise ConfigError(f"executor.{key} must be an integer, got {value!r}")
    return value
