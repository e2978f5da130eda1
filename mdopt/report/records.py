"""What a system plugin receives to draw its own report figures."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class GroupBest:
    """The best candidate of one report group: its label, its run's config and its parameters.

    ``params`` is flat by name, as ``best.yaml`` holds them (a vector as a list). ``colour``
    and ``line_style`` are the group's in the report's own figures, for a system's to match.
    """

    label: str
    config: Mapping[str, Any]
    params: Mapping[str, Any]
    objective: float
    colour: str
    line_style: str
