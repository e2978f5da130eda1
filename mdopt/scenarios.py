"""A system's scenario space: the uncertain quantities it can perturb, and their distributions.

The search space holds what the designer chooses; the scenario space holds what the world
chooses (a gust, a heavier payload, a slippery track). A system declares one in its
``SystemSetup``; ``robust.scenarios=K`` then evaluates every candidate in K scenarios drawn
from it (:mod:`mdopt.robust`). A scenario reaches the evaluator as ``candidate.scenario``:
its drawn values by quantity name, and a seed for any noise the system adds along the way.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from .errors import ConfigError


def _number(value: object, where: str, infinite: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (infinite or math.isfinite(value)):
        raise ConfigError(f"{where} must be a {'' if infinite else 'finite '}number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Normal:
    """A normal distribution, clipped to [low, high] (a scale must stay positive, say)."""

    mean: float = 0.0
    std: float = 1.0
    low: float = -math.inf
    high: float = math.inf

    def __post_init__(self) -> None:
        if not (self.std >= 0 and math.isfinite(self.std)) or not self.low <= self.mean <= self.high:
            raise ConfigError(f"normal needs std >= 0 and low <= mean <= high, got {self!r}")

    def draw(self, rng: np.random.Generator) -> float:
        return float(min(max(rng.normal(self.mean, self.std), self.low), self.high))


@dataclass(frozen=True)
class Uniform:
    """A uniform distribution on [low, high]."""

    low: float
    high: float

    def __post_init__(self) -> None:
        if not self.low <= self.high:
            raise ConfigError(f"uniform needs low <= high, got {self!r}")

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class Integers:
    """Integers from low to high, both included, equally likely."""

    low: int
    high: int

    def __post_init__(self) -> None:
        if not (isinstance(self.low, int) and isinstance(self.high, int)) or self.low > self.high:
            raise ConfigError(f"integers needs integer low <= high, got {self!r}")

    def draw(self, rng: np.random.Generator) -> int:
        return int(rng.integers(self.low, self.high + 1))


@dataclass(frozen=True)
class OneOf:
    """One of ``values``, equally likely; a single value is a fixed quantity."""

    values: tuple[Any, ...]

    def __post_init__(self) -> None:
        if not self.values:
            raise ConfigError("choice needs at least one value")

    def draw(self, rng: np.random.Generator) -> Any:
        return self.values[int(rng.integers(len(self.values)))] if len(self.values) > 1 else self.values[0]


Distribution = Union[Normal, Uniform, Integers, OneOf]
KINDS = ("normal", "uniform", "integers", "choice")


def distribution_from_config(value: Any, where: str) -> Distribution:
    """A distribution from ``{kind: normal, mean: 0, std: 0.1}`` and the like; a bare value is fixed."""
    if isinstance(value, Sequence) and not isinstance(value, str):
        return OneOf(tuple(value))
    if not isinstance(value, Mapping):
        return OneOf((value,))
    table = dict(value)
    kind = table.pop("kind", None)
    if kind not in KINDS:
        raise ConfigError(f"{where}: unknown kind {kind!r}; choose one of: {', '.join(KINDS)}")
    expected = {"normal": ("mean", "std", "low", "high"), "uniform": ("low", "high"),
                "integers": ("low", "high"), "choice": ("values",)}[kind]
    unknown = sorted(set(table) - set(expected))
    if unknown:
        raise ConfigError(f"{where}: {kind} takes {', '.join(expected)}, not {', '.join(unknown)}")
    try:
        if kind == "choice":
            values = table.get("values")
            if not isinstance(values, Sequence) or isinstance(values, str):
                raise ConfigError(f"{where}: choice needs a list of values, got {values!r}")
            return OneOf(tuple(values))
        if kind == "integers":
            low, high = table.get("low"), table.get("high")
            if isinstance(low, bool) or isinstance(high, bool) or not (isinstance(low, int) and isinstance(high, int)):
                raise ConfigError(f"{where}: integers needs integer low and high, got {low!r} and {high!r}")
            return Integers(low, high)
        # a normal's clipping bounds may be infinite (YAML's .inf); everything else is finite
        numbers = {k: _number(v, f"{where}.{k}", infinite=kind == "normal" and k in ("low", "high"))
                   for k, v in table.items()}
        return Normal(**numbers) if kind == "normal" else Uniform(**numbers)
    except TypeError:
        raise ConfigError(f"{where}: {kind} needs {', '.join(expected)}, got {dict(value)!r}") from None
    except ConfigError as error:
        message = str(error)
        raise ConfigError(message if message.startswith(where) else f"{where}: {message}") from None


@dataclass(frozen=True)
class Quantity:
    """One uncertain quantity: its name, its default distribution and what it means."""

    name: str
    distribution: Distribution
    summary: str = ""
    unit: str = ""


@dataclass(frozen=True)
class Scenario:
    """One drawn scenario: its number in its set, a seed for the system's own noise, its values."""

    number: int
    seed: int
    values: tuple[tuple[str, Any], ...]

    def __getitem__(self, name: str) -> Any:
        for key, value in self.values:
            if key == name:
                return value
        raise KeyError(name)

    def as_dict(self) -> dict[str, Any]:
        return dict(self.values)


@dataclass(frozen=True)
class ScenarioSpace:
    """The ordered quantities a system can perturb, each with its distribution."""

    quantities: tuple[Quantity, ...]

    def __post_init__(self) -> None:
        names = [q.name for q in self.quantities]
        if not names or len(set(names)) != len(names):
            raise ConfigError(f"a scenario space needs distinct quantity names, got {names!r}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(q.name for q in self.quantities)

    def __iter__(self) -> Iterator[Quantity]:
        return iter(self.quantities)

    def with_distributions(self, overrides: Mapping[str, Any], where: str = "robust.distributions") -> "ScenarioSpace":
        """This space with some distributions replaced; an unknown name is refused, naming the valid ones."""
        unknown = [name for name in overrides if name not in self.names]
        if unknown:
            raise ConfigError(f"{where}: unknown scenario quantity {unknown[0]!r}; "
                              f"choose one of: {', '.join(self.names)}")
        return ScenarioSpace(tuple(
            Quantity(q.name, distribution_from_config(overrides[q.name], f"{where}.{q.name}"), q.summary, q.unit)
            if q.name in overrides else q
            for q in self.quantities
        ))

    def draw(self, count: int, seed: Sequence[int]) -> tuple[Scenario, ...]:
        """``count`` scenarios from the integers ``seed`` alone: the same seed, the same scenarios."""
        scenarios = []
        for number in range(count):
            rng = np.random.default_rng(np.random.SeedSequence([*seed, number]))
            values = tuple((q.name, q.distribution.draw(rng)) for q in self.quantities)
            scenarios.append(Scenario(number, int(rng.integers(2**32)), values))
        return tuple(scenarios)
