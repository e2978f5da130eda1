"""Grouping runs by what differs between their configs (optimiser, popsize, track, ...).

Runs whose configs differ only in the seed, where they ran or how they were tracked form one
group: the seeds of one setting. A group's label names the settings that set it apart.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ..run import flatten as flat
from .runs import Run

#: Keys (or key prefixes, ending in a dot) that never make runs different settings.
IGNORED = ("seed", "resume", "progress", "checkpoint_interval", "experiment", "hydra.", "tracking.", "executor.",
           "experiment.")


@dataclass(frozen=True)
class Group:
    label: str
    #: The settings that set the group apart, by flat config key.
    settings: Mapping[str, str]
    runs: tuple[Run, ...]


def _ignored(key: str) -> bool:
    return any(key == i or (i.endswith(".") and key.startswith(i)) for i in IGNORED)


def check_one_system(runs: Sequence[Run]) -> str:
    """The runs' one system; ConfigError naming them if several are mixed."""
    systems: dict[str, list[str]] = {}
    for run in runs:
        systems.setdefault(run.system, []).append(run.name)
    if len(systems) > 1:
        listed = "; ".join(f"{s}: {', '.join(names[:3])}{' ...' if len(names) > 3 else ''}"
                           for s, names in sorted(systems.items()))
        raise ConfigError(f"runs of different systems mixed ({listed}); report one system at a time")
    return next(iter(systems))


def _shown(key: str) -> str:
    return key[: -len(".name")] if key.endswith(".name") else key


def _implied(key: str, differing: Sequence[str], flats: Sequence[Mapping[str, str]]) -> bool:
    """Whether ``key``, missing from some runs, comes with a choice another differing key of its
    section names (``controller.params.k`` comes with ``controller.name=stanley``)."""
    if all(key in f for f in flats):
        return False
    section = key.split(".")[0]
    return any(k != key and k.split(".")[0] == section and all(k in f for f in flats) for k in differing)


def group_runs(runs: Sequence[Run]) -> list[Group]:
    """Groups in the order their first run came, each with the settings that differ."""
    flats = [flat(r.config) for r in runs]
    keys = sorted({k for f in flats for k in f if not _ignored(k)})
    differing = [k for k in keys if len({f.get(k) for f in flats}) > 1]
    differing = [k for k in differing if not _implied(k, differing, flats)]
    grouped: dict[tuple[str | None, ...], list[int]] = {}
    for i, f in enumerate(flats):
        grouped.setdefault(tuple(f.get(k) for k in differing), []).append(i)
    groups = []
    for values, members in grouped.items():
        settings = {k: v for k, v in zip(differing, values) if v is not None}
        label = ", ".join(f"{_shown(k)}={v}" for k, v in settings.items()) or "all runs"
        groups.append(Group(label, settings, tuple(runs[i] for i in members)))
    return groups


def paper_value(group: Group, experiment: Mapping[str, Any] | None) -> tuple[float | None, str] | None:
    """The paper's figure of merit for ``group`` from the experiment config's ``paper`` list, if one matches."""
    if not experiment:
        return None
    config = flat(group.runs[0].config)
    for entry in experiment.get("paper") or []:
        match = {str(k): str(v) for k, v in (entry.get("match") or {}).items()}
        if all(config.get(k) == v for k, v in match.items()):
            value = entry.get("value")
            return (None if value is None else float(value)), str(entry.get("note") or "")
    return None
