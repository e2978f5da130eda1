"""The controllers a run can choose (:data:`CONTROLLERS`).

Each row names a ``controller=NAME`` option of the config group ``conf/controller/``: the
parameters it searches, its configuration for each ``controller.variant`` and the other
``controller.*`` settings that configuration takes. Each configuration names its step
kernel (``ControllerConfig.step``); the rollout knows no controller: it is made for the
step of the configuration it is given (``rollout.kernel_for``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import MISSING, dataclass, fields
from typing import Any

from mdopt import ConfigError

from ._config import ControllerConfig
from .lqr import LQR
from .paper import PaperLQR, PaperStanley
from .pure_pursuit import PurePursuit
from .stanley import Stanley

#: The values of ``controller.variant``: mdopt's own controller, or the paper's code's.
VARIANTS = ("mdopt", "paper")


@dataclass(frozen=True)
class ControllerKind:
    """One controller a run can choose: ``controller=NAME``.

    ``params`` are the searched parameters (``controller.params``), ``variants`` the
    configuration for each ``controller.variant`` (one entry: the variant does not apply),
    ``options`` the fixed ``controller.*`` settings passed to a configuration that has them.
    """

    name: str
    params: tuple[str, ...]
    variants: Mapping[str, type[ControllerConfig]]
    options: tuple[str, ...] = ()

    @property
    def has_variants(self) -> bool:
        return len(self.variants) > 1

    def config_type(self, variant: str) -> type[ControllerConfig]:
        """The configuration of ``variant`` (the only one if the controller has no variants)."""
        return self.variants[variant] if self.has_variants else next(iter(self.variants.values()))

    def option_values(self, controller: Mapping[str, Any]) -> tuple[tuple[str, float], ...]:
        """The ``options`` as the config group ``controller`` sets them, else the mdopt variant's defaults."""
        defaults = {f.name: f.default for f in fields(self.variants["mdopt"])}
        values = []
        for name in self.options:
            value = controller.get(name, defaults[name])
            if value is None or value is MISSING:
                raise ConfigError(f"controller.{name} must be set for {self.name}")
            values.append((name, float(value)))
        return tuple(values)

    def build(self, variant: str, params: Mapping[str, Any],
              options: tuple[tuple[str, float], ...] = (), prefix: str = "") -> ControllerConfig:
        """The configuration of ``variant`` with the candidate's ``params`` (named ``prefix + name``:
        ``controller_type.lqr.`` under ``controller=any``) and the run's ``options``."""
        config = self.config_type(variant)
        accepted = {f.name for f in fields(config)}
        values = {name: float(params[prefix + name]) for name in self.params}
        return config(**values, **{name: value for name, value in options if name in accepted})


#: Every controller, by its config group option. Adding one: its module (configuration and
#: step kernel), a row here and conf/controller/NAME.yaml.
CONTROLLERS: dict[str, ControllerKind] = {kind.name: kind for kind in (
    ControllerKind("pure_pursuit", ("lookahead",), {"mdopt": PurePursuit}),
    ControllerKind("stanley", ("k",), {"mdopt": Stanley, "paper": PaperStanley}, options=("softening",)),
    ControllerKind("lqr", ("q1", "q2", "q3", "q4", "r"), {"mdopt": LQR, "paper": PaperLQR}),
)}
CONFIG_TYPES = tuple(config for kind in CONTROLLERS.values() for config in kind.variants.values())
