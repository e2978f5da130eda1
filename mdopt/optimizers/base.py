"""The optimiser seam: ask/tell over a search space, whatever the library behind it.

Public ``ask``/``tell`` do the bookkeeping once (decoding, counting, refusing non-finite
losses); a backend overrides the small ``_ask``/``_tell`` methods. An optimiser is pickled
whole into checkpoints, so a backend keeps all its state, RNG included, in attributes.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ..space import Params, SearchSpace


@dataclass(frozen=True)
class OptimizerSpec:
    """The ``optimizer`` config group: which optimiser and how it is set up.

    ``sigma0`` is the initial step size of the CMA-ES backends, in the unit box; a backend
    that has none refuses it.
    """

    backend: str
    name: str
    popsize: int | str | None = None
    options: Mapping[str, Any] | None = None
    sigma0: float | None = None

    @classmethod
    def from_config(cls, section: Mapping[str, Any]) -> "OptimizerSpec":
        valid = ("backend", "name", "popsize", "options", "sigma0")
        unknown = set(section) - set(valid)
        if unknown:
            raise ConfigError(f"unknown optimizer setting(s) {', '.join(sorted(unknown))}; valid: {', '.join(valid)}")
        name = section.get("name")
        if not isinstance(name, str) or not name:
            raise ConfigError(f"optimizer.name must be an optimiser name, got {name!r}")
        sigma0 = section.get("sigma0")
        if sigma0 is not None and (
            isinstance(sigma0, bool) or not isinstance(sigma0, (int, float)) or not 0 < sigma0 < math.inf
        ):
            raise ConfigError(f"optimizer.sigma0={sigma0!r} must be a positive number (a step in the unit box)")
        return cls(
            backend=str(section.get("backend", "nevergrad")),
            name=name,
            popsize=section.get("popsize"),
            options=dict(section.get("options") or {}),
            sigma0=None if sigma0 is None else float(sigma0),
        )


@dataclass(frozen=True)
class Proposal:
    """A candidate the optimiser asked for; hand it back to ``tell`` with its loss."""

    token: Any
    params: Params


class Optimizer(ABC):
    """Ask for candidates, tell their losses (lower is better)."""

    def __init__(self, space: SearchSpace) -> None:
        self.space = space
        self.asked = 0
        self.told = 0

    def ask(self) -> Proposal:
        token, free_values = self._ask()
        self.asked += 1
        return Proposal(token, self.space.decode(free_values))

    def tell(self, proposal: Proposal, loss: float) -> None:
        if not math.isfinite(loss):
            # The loop replaces NaN/inf by the penalty; reaching here is a bug in the caller.
            raise ValueError(f"refusing to tell a non-finite loss {loss!r} to the optimiser")
        self._tell(proposal.token, float(loss))
        self.told += 1

    def close(self) -> None:
        """Called once when the run is over: release threads or processes the library started."""

    @abstractmethod
    def _ask(self) -> tuple[Any, Any]:
        """Return a token for this candidate and its point in the free parameters' unit box."""

    @abstractmethod
    def _tell(self, token: Any, loss: float) -> None:
        """Take the loss of the candidate ``token`` stands for."""
