"""The optimiser seam: ask/tell over a search space, whatever the library behind it.

Public ``ask``/``tell`` do the bookkeeping once (decoding, counting, refusing non-finite
losses); a backend overrides the small ``_ask``/``_tell`` methods. An optimiser is pickled
whole into checkpoints, so a backend keeps all its state, RNG included, in attributes.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError, OptimizerError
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
    """Ask for candidates, tell their losses (lower is better).

    A backend whose ``OptimizerBackend.multi_objective`` is set also takes several losses
    and constraint violations through ``tell_values``; ``takes_violations`` says whether
    this optimiser hands violations to its library (else the run folds them into the penalty).
    """

    takes_violations = False
    #: Asked from the library by one ``_ask_many`` and decoded, not yet handed out.
    _queued: tuple[Proposal, ...] = ()

    def __init__(self, space: SearchSpace) -> None:
        self.space = space
        self.asked = 0
        self.told = 0

    def ask(self) -> Proposal:
        if not self._queued:
            asked = self._ask_many()
            params = self.space.decode_many([point for _, point in asked])
            self._queued = tuple(Proposal(token, p) for (token, _), p in zip(asked, params, strict=True))
        proposal, self._queued = self._queued[0], self._queued[1:]
        self.asked += 1
        return proposal

    def tell(self, proposal: Proposal, loss: float) -> None:
        if not math.isfinite(loss):
            # The loop replaces NaN/inf by the penalty; reaching here is a bug in the caller.
            raise ValueError(f"refusing to tell a non-finite loss {loss!r} to the optimiser")
        self._tell(proposal.token, float(loss))
        self.told += 1

    def tell_values(self, proposal: Proposal, losses: Sequence[float], violations: Sequence[float] = ()) -> None:
        """Tell one loss per objective (each minimised) and each constraint's violation (> 0: violated)."""
        told = tuple(float(v) for v in losses)
        over = tuple(float(v) for v in violations)
        if not all(math.isfinite(v) for v in told + over):
            raise ValueError(f"refusing to tell non-finite losses {told!r} or violations {over!r} to the optimiser")
        self._tell_values(proposal.token, told, over)
        self.told += 1

    def close(self) -> None:
        """Called once when the run is over: release threads or processes the library started."""

    @abstractmethod
    def _ask(self) -> tuple[Any, Any]:
        """Return a token for this candidate and its point in the free parameters' unit box."""

    def _ask_many(self) -> list[tuple[Any, Any]]:
        """Called when every candidate asked before is handed out: those the library has ready at once.

        By default the one of ``_ask``; a backend whose library asks whole generations (pycma)
        returns one batch of the loop's (``num_workers``), decoded together.
        """
        return [self._ask()]

    @abstractmethod
    def _tell(self, token: Any, loss: float) -> None:
        """Take the loss of the candidate ``token`` stands for."""

    def _tell_values(self, token: Any, losses: tuple[float, ...], violations: tuple[float, ...]) -> None:
        """Take several losses and the violations of the candidate ``token`` stands for (multi-objective backends)."""
        raise OptimizerError(f"{type(self).__name__} takes one loss per candidate, not several or constraint violations")
