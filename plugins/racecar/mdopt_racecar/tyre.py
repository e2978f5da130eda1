"""Pacejka "magic formula" tyre forces at zero camber, as the CommonRoad drift model uses them.

The formulas are those of CommonRoad's vehicle-models documentation (Althoff and
Würsching, "CommonRoad: Vehicle Models", 2020, section on the single-track drift model and
its table of tyre coefficients, which come from the ADAMS handbook): pure-slip forces, then
the combined-slip weighting of each by the other slip. Turn slip is neglected and every
scaling factor is 1, as there. The drift model never tilts a wheel, so the camber terms
(``p_dx3, p_dy3, p_hy1, p_hy3, p_vy1, p_vy3, r_vy3``) vanish and are not kept.

Sign convention, as CommonRoad's: the longitudinal slip ``kappa`` is ``1 - R_w omega / u``
(positive when the wheel turns slower than it rolls, i.e. braking); the lateral slip angle
``alpha`` is the wheel's velocity angle minus its heading, and ``p_ky1 < 0`` so that the
force opposes it.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass, fields, replace
from numbers import Real

import numpy as np

from mdopt import ConfigError

from .per_step import per_step

# Slots of PacejkaTyre.as_array(), in field order.
P_CX1, P_DX1, P_EX1, P_KX1, P_HX1, P_VX1 = range(6)
R_BX1, R_BX2, R_CX1, R_EX1, R_HX1 = range(6, 11)
P_CY1, P_DY1, P_EY1, P_KY1 = range(11, 15)
R_BY1, R_BY2, R_BY3, R_CY1, R_EY1, R_HY1, R_VY1, R_VY4, R_VY5, R_VY6 = range(15, 25)
N_TYRE = 25


@dataclass(frozen=True)
class PacejkaTyre:
    """One axle's tyre coefficients; the defaults are CommonRoad's (ADAMS handbook) tyre.

    ``p_dx1`` and ``p_dy1`` are the peak friction coefficients; ``p_kx1`` and ``p_ky1``
    the slip stiffnesses per unit of normal load, so at small slip the lateral force is
    ``p_ky1 * F_z * alpha``.
    """

    p_cx1: float = 1.6411  # longitudinal shape factor
    p_dx1: float = 1.1739  # longitudinal peak friction
    p_ex1: float = 0.46403  # longitudinal curvature
    p_kx1: float = 22.303  # longitudinal slip stiffness / F_z
    p_hx1: float = 0.0012297  # horizontal shift
    p_vx1: float = -8.8098e-06  # vertical shift / F_z
    r_bx1: float = 13.276  # combined slip: Fx reduction slope
    r_bx2: float = -13.778  # its variation with kappa
    r_cx1: float = 1.2568  # Fx reduction shape
    r_ex1: float = 0.65225  # Fx reduction curvature
    r_hx1: float = 0.0050722  # Fx reduction shift
    p_cy1: float = 1.3507  # lateral shape factor
    p_dy1: float = 1.0489  # lateral peak friction
    p_ey1: float = -0.0074722  # lateral curvature
    p_ky1: float = -21.92  # cornering stiffness / F_z (negative: the force opposes alpha)
    r_by1: float = 7.1433  # combined slip: Fy reduction slope
    r_by2: float = 9.1916  # its variation with alpha
    r_by3: float = -0.027856  # its alpha shift
    r_cy1: float = 1.0719  # Fy reduction shape
    r_ey1: float = -0.27572  # Fy reduction curvature
    r_hy1: float = 5.7448e-06  # Fy reduction shift
    r_vy1: float = -0.027825  # kappa-induced lateral force / (mu_y F_z)
    r_vy4: float = 12.12  # its variation with alpha
    r_vy5: float = 1.9  # its variation with kappa
    r_vy6: float = -10.704

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
                raise ConfigError(f"tyre coefficient {f.name} must be a finite number, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for name in ("p_cx1", "p_dx1", "p_kx1", "p_cy1", "p_dy1"):
            if getattr(self, name) <= 0.0:
                raise ConfigError(f"tyre coefficient {name} must be > 0, got {getattr(self, name)!r}")
        if self.p_ky1 >= 0.0:
            raise ConfigError(f"tyre coefficient p_ky1 must be < 0 (the force opposes the slip), got {self.p_ky1!r}")

    @classmethod
    def f1tenth(cls, mu: float, cornering_stiffness: float) -> "PacejkaTyre":
        """CommonRoad's tyre shape with the gym's grip: peak friction ``mu`` both ways, and
        ``dF_y/dalpha = mu * C_S * F_z`` at zero slip, the gym's linear tyre (docs/racecar.md)."""
        return replace(cls(), p_dx1=mu, p_dy1=mu, p_ky1=-mu * cornering_stiffness)

    @classmethod
    def from_commonroad(cls, tire: object) -> "PacejkaTyre":
        """The coefficients of a ``vehiclemodels`` tyre parameter object (its zero-camber ones)."""
        return cls(**{f.name: getattr(tire, f.name) for f in fields(cls)})

    def as_array(self) -> np.ndarray:
        """The coefficients as a float64 vector indexed by this module's slot constants."""
        return np.array(astuple(self), dtype=np.float64)


@per_step
def _magic(b, c, e, x):
    """The magic formula's inner angle C * atan(B x - E (B x - atan(B x)))."""
    bx = b * x
    return c * math.atan(bx - e * (bx - math.atan(bx)))


@per_step
def _weight(b, c, e, shift, x):
    """Combined-slip weight cos(magic(x + shift)) / cos(magic(shift))."""
    return math.cos(_magic(b, c, e, x + shift)) / math.cos(_magic(b, c, e, shift))


@per_step
def lateral_weight(kappa, alpha, t, o):
    """The factor by which the longitudinal slip ``kappa`` reduces the lateral force."""
    rby = t[o + R_BY2] * (alpha - t[o + R_BY3])
    # r_by1 * cos(atan(r_by2 (alpha - r_by3))), with cos(atan(z)) = 1 / sqrt(1 + z^2)
    return _weight(t[o + R_BY1] / math.sqrt(1.0 + rby * rby), t[o + R_CY1], t[o + R_EY1], t[o + R_HY1], kappa)


@per_step
def longitudinal_weight(kappa, alpha, t, o):
    """The factor by which the slip angle ``alpha`` reduces the longitudinal force."""
    rbx = t[o + R_BX2] * kappa
    # r_bx1 * cos(atan(r_bx2 kappa)), with cos(atan(z)) = 1 / sqrt(1 + z^2)
    return _weight(t[o + R_BX1] / math.sqrt(1.0 + rbx * rbx), t[o + R_CX1], t[o + R_EX1], t[o + R_HX1], alpha)


@per_step
def slip_terms(kappa, alpha, t, o):
    """The parts of the forces that do not scale with the load, tyre at offset ``o`` of ``t``:
    (angle_x, dangle_x, weight_x, weight_y, induced_y).

    ``angle_x`` is the longitudinal magic-formula angle at slip ``kappa`` (its slope
    ``dangle_x`` by kappa), ``weight_x`` and ``weight_y`` the factors by which each slip
    reduces the other direction's force, ``induced_y`` the sine of the kappa-induced
    lateral force. The drift step holds them over a step (drift_step.py).
    """
    c = t[o + P_CX1]
    b = t[o + P_KX1] / (c * t[o + P_DX1])
    e = t[o + P_EX1]
    bx = b * (t[o + P_HX1] - kappa)
    inner = bx - e * (bx - math.atan(bx))
    d_inner = -b * (1.0 - e + e / (1.0 + bx * bx))
    weight_x = longitudinal_weight(kappa, alpha, t, o)
    weight_y = lateral_weight(kappa, alpha, t, o)
    induced_y = math.sin(t[o + R_VY5] * math.atan(t[o + R_VY6] * kappa))
    return c * math.atan(inner), c * d_inner / (1.0 + inner * inner), weight_x, weight_y, induced_y


@per_step
def longitudinal_force(fz, angle_x, t, o):
    """The pure-slip longitudinal force at the magic-formula angle ``angle_x``.

    CommonRoad adds the vertical shift inside the sine; kept so, to stay its model.
    """
    return t[o + P_DX1] * fz * math.sin(angle_x + fz * t[o + P_VX1])


@per_step
def pure_lateral(alpha, fz, t, o):
    """Lateral force at slip angle ``alpha`` alone (at zero camber it has no shifts)."""
    c = t[o + P_CY1]
    b = t[o + P_KY1] / (c * t[o + P_DY1])
    return t[o + P_DY1] * fz * math.sin(_magic(b, c, t[o + P_EY1], alpha))


@per_step
def held_forces(alpha, fz, angle_x, weight_x, weight_y, induced_y, t, o):
    """(F_x, F_y) under combined slip, from the load-free parts of :func:`slip_terms`."""
    rv = t[o + R_VY4] * alpha
    d_v = t[o + P_DY1] * fz * t[o + R_VY1] / math.sqrt(1.0 + rv * rv)  # ... cos(atan(r_vy4 alpha))
    fx = weight_x * longitudinal_force(fz, angle_x, t, o)
    return fx, weight_y * pure_lateral(alpha, fz, t, o) + d_v * induced_y
