"""What every controller configuration gives the rollout kernel."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Real
from typing import TYPE_CHECKING, ClassVar, NamedTuple

import numpy as np

from mdopt import ConfigError

if TYPE_CHECKING:
    from ..actuation import SimProfile
    from ..vehicle import VehicleParams


#: A controller's step as the rollout calls it, every step: ``(params, gains, gain_dv, path,
#: inv_spacing, max_chord, i_path, x, y, psi, v, yaw_rate, beta, lf, wheelbase, dt, memory) ->
#: (steer_cmd, speed_cmd, nearest path index)``, with the fields of its KernelInputs, the
#: PathView's arrays and the car's state; ``memory`` is the rollout's scratch (2,) for a
#: controller that remembers the previous step. A ``numba.extending.register_jitable``
#: function, so that the rollout made for it can be cached (see rollout.kernel_for).
StepKernel = Callable[..., tuple[float, float, int]]


class KernelInputs(NamedTuple):
    """A controller as the rollout kernel takes it: its parameters, gain table and lead."""

    params: np.ndarray  # float64, the controller's own layout
    gains: np.ndarray  # (n, 4) float64 gain table over speed; a (1, 4) dummy if unused
    gain_dv: float  # speed step of the gain table rows, m/s
    lead: float  # m ahead of the centre of gravity it measures from, where the path search starts


@dataclass(frozen=True)
class ControllerConfig:
    """Base of the controller configurations; ``step`` is the kernel the rollout calls.

    A subclass sets ``step = staticmethod(its_rollout_step)`` (a :data:`StepKernel`).
    """

    step: ClassVar[StepKernel]

    def params_array(self) -> np.ndarray:
        """The parameters as the controller's kernel reads them."""
        raise NotImplementedError

    def lead(self, vehicle: VehicleParams) -> float:
        """How far ahead of the centre of gravity, along the heading, it measures from [m]."""
        return 0.0

    def kernel_inputs(self, vehicle: VehicleParams, profile: SimProfile) -> KernelInputs:
        """Everything the rollout kernel needs for this controller on this car and profile."""
        return KernelInputs(self.params_array(), np.zeros((1, 4)), 1.0, self.lead(vehicle))


def check_positive(config: object, name: str, *, allow_zero: bool = False) -> None:
    """Store ``config.name`` as a float, raising a ConfigError unless it is finite and > 0 (or >= 0)."""
    value = getattr(config, name)
    kind = type(config).__name__
    number = type(value) is float or (isinstance(value, Real) and not isinstance(value, bool))  # float: no ABC check
    if not number or not math.isfinite(value):
        raise ConfigError(f"{kind}.{name} must be a finite number, got {value!r}")
    if value < 0.0 or (value == 0.0 and not allow_zero):
        raise ConfigError(f"{kind}.{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    object.__setattr__(config, name, float(value))
