"""Low-level actuation: how a [steering angle, speed] command becomes raw inputs.

This is the gym's ``pid``: bang-bang steering at the rate limit and a proportional speed
controller. Which gym generation to copy (integrator, gains, kinematic switch speed) is a
:class:`SimProfile`, picked by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real
from typing import ClassVar

import numpy as np

from mdopt import ConfigError

from .dynamics import INTEGRATORS
from .models import DEFAULT_MODEL, STD, model_code
from .per_step import per_step

# Slots of SimProfile.as_array(), read by the rollout kernel.
PROF_INTEGRATOR = 0
PROF_K = 1
PROF_K_REVERSE = 2
PROF_V_KIN = 3
PROF_STEER_DELAY = 4
PROF_DT = 5
PROF_MODEL = 6

STEER_DEADBAND = 1e-4  # rad; inside it the gym stops the steering motor
MAX_STEER_DELAY = 16  # steps; bounds the rollout's ring buffer


@per_step
def actuate(steer_cmd, speed_cmd, delta, v, sv_max, a_max, v_max, v_min, k, k_reverse):
    """Raw inputs (steer_vel, accel) that drive the state (delta, v) toward the command.

    The speed gain is scaled by v_max when the command is above the speed and by |v_min|
    below it; ``k`` applies while moving forward, ``k_reverse`` at rest or reversing.
    """
    err = steer_cmd - delta
    if abs(err) > STEER_DEADBAND:
        sv = sv_max if err > 0.0 else -sv_max
    else:
        sv = 0.0
    gain = k if v > 0.0 else k_reverse
    dv = speed_cmd - v
    if dv > 0.0:
        accel = gain * a_max / v_max * dv
    else:
        accel = gain * a_max / (-v_min) * dv
    return sv, accel


@dataclass(frozen=True)
class SimProfile:
    """One generation of the gym's simulator: integrator, speed gain, kinematic switch, delay,
    and the vehicle model it integrates (``st``, or ``std``: see :mod:`.models`).

    ``k_reverse`` is the speed gain at rest or reversing: the current gym uses 2 there while
    using ``k`` = 10 going forward. ``steer_delay_steps`` delays the steering command by
    that many steps (the gym's 2-step buffer, which answers 0 until it fills).
    """

    name: str
    integrator: str = "rk4"
    k: float = 10.0
    v_kin: float = 0.5
    steer_delay_steps: int = 2
    dt: float = 0.01
    k_reverse: float = 2.0
    model: str = DEFAULT_MODEL

    PROFILES: ClassVar[dict[str, dict[str, object]]] = {
        "current": {"integrator": "rk4", "k": 10.0, "v_kin": 0.5},
        "paper2021": {"integrator": "euler", "k": 2.0, "v_kin": 0.1},
    }

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ConfigError(
                f"unknown integrator {self.integrator!r} in profile {self.name!r}; choose one of: "
                + ", ".join(sorted(INTEGRATORS))
            )
        for name in ("k", "k_reverse", "v_kin", "dt"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
                raise ConfigError(f"profile {self.name!r}: {name} must be a finite number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.k <= 0.0 or self.k_reverse <= 0.0 or self.dt <= 0.0 or self.v_kin < 0.0:
            raise ConfigError(
                f"profile {self.name!r} needs k > 0, k_reverse > 0, dt > 0 and v_kin >= 0, got "
                f"k={self.k}, k_reverse={self.k_reverse}, dt={self.dt}, v_kin={self.v_kin}"
            )
        delay = self.steer_delay_steps
        if isinstance(delay, bool) or not isinstance(delay, Integral) or not 0 <= delay <= MAX_STEER_DELAY:
            raise ConfigError(
                f"profile {self.name!r}: steer_delay_steps must be an integer in [0, {MAX_STEER_DELAY}], got {delay!r}"
            )
        object.__setattr__(self, "steer_delay_steps", int(delay))
        if model_code(self.model) == STD and self.integrator != "rk4":
            raise ConfigError(f"model {self.model!r} integrates with its own RK4 step; profile {self.name!r} uses "
                              f"{self.integrator!r}")

    @classmethod
    def named(cls, name: str) -> "SimProfile":
        """The profile of a gym generation: ``current`` (RK4) or ``paper2021`` (Euler)."""
        if name not in cls.PROFILES:
            raise ConfigError(f"unknown simulation profile {name!r}; choose one of: " + ", ".join(sorted(cls.PROFILES)))
        return cls(name=name, **cls.PROFILES[name])  # type: ignore[arg-type]

    def as_array(self) -> np.ndarray:
        """The profile as a float64 vector indexed by this module's PROF_* constants."""
        out = np.empty(7)
        out[PROF_INTEGRATOR] = INTEGRATORS[self.integrator]
        out[PROF_K] = self.k
        out[PROF_K_REVERSE] = self.k_reverse
        out[PROF_V_KIN] = self.v_kin
        out[PROF_STEER_DELAY] = self.steer_delay_steps
        out[PROF_DT] = self.dt
        out[PROF_MODEL] = model_code(self.model)
        return out
