"""What the race-car tests share: the run config exactly as the CLI composes it."""

from __future__ import annotations

from mdopt import compose_config as compose


def compose_config(*overrides: str) -> dict:
    """The run config exactly as `mdopt system=racecar ...` composes it."""
    return compose(["system=racecar", *overrides])
