"""Conditional parameters: a choice whose options each carry their own sub-parameters.

A :class:`Conditional` is a :class:`~mdopt.parameters.Choice` plus, for each option, the
parameters that mean something only while that option is chosen (a controller type and
each controller's gains). A sub-parameter is named by its path in the params table,
``CHOICE.OPTION.SUB`` (``controller_type.lqr.q1``): the history's column, the key of
``Params`` and of ``best.yaml``, and the override ``system.params.controller_type.lqr.q1.upper=5``
all read the same. Sub-parameters belong to their choice's subspace, so freezing a subspace
holds the option and its sub-parameters together.

In the unit box a conditional takes one coordinate for its option (equal slices, as a
choice) followed by the coordinates of every option's sub-parameters, in table order; only
the chosen option's are read. Backends with structure of their own (Nevergrad's ``Choice``
of containers, Optuna's define-by-run trials) search only the active ones and hand the
point back through :meth:`Conditional.join`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import SpaceError
from .parameters import Choice, Parameter, Subspace, parameter_from_table

_FIELDS = ("subspace", "choices", "init")


@dataclass(frozen=True)
class Conditional:
    """A choice among ``choices``; ``branches[option]`` are the sub-parameters active only when it is chosen."""

    name: str
    subspace: Subspace
    choices: tuple[str, ...]
    branches: Mapping[str, tuple[Parameter, ...]]
    init: str | None = None
    _selector: Choice = field(init=False, repr=False, compare=False)
    _starts: dict[str, int] = field(init=False, repr=False, compare=False)
    _resting: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        selector = Choice(self.name, self.subspace, tuple(self.choices), self.init)
        object.__setattr__(self, "_selector", selector)
        object.__setattr__(self, "subspace", selector.subspace)
        object.__setattr__(self, "choices", selector.choices)
        for option in selector.choices:
            if not isinstance(option, str) or not option or "." in option:
                raise SpaceError(f"parameter {self.name!r}: option {option!r} must be a name without dots")
        unknown = [o for o in self.branches if o not in selector.choices]
        if unknown:
            raise SpaceError(
                f"parameter {self.name!r}: unknown option(s) {', '.join(unknown)}; "
                f"options: {', '.join(selector.choices)}"
            )
        branches = {o: tuple(self.branches.get(o, ())) for o in selector.choices}
        for option, subs in branches.items():
            for sub in subs:
                if isinstance(sub, Conditional):
                    raise SpaceError(f"parameter {sub.name!r}: a conditional cannot sit inside another")
                if sub.subspace is not selector.subspace:
                    raise SpaceError(
                        f"parameter {sub.name!r}: sub-parameters share their choice's subspace "
                        f"({selector.subspace.value}), got {sub.subspace.value}"
                    )
                if not sub.name.startswith(f"{self.name}.{option}."):
                    raise SpaceError(f"parameter {sub.name!r}: a sub-parameter of option {option!r} is named "
                                     f"{self.name}.{option}.NAME")
        object.__setattr__(self, "branches", branches)
        # Read for every candidate: where each option's coordinates start in this conditional's
        # slice, and the slice with every sub-parameter at its initial value.
        starts, position = {}, 1
        for option in selector.choices:
            starts[option] = position
            position += sum(sub.width for sub in branches[option])
        object.__setattr__(self, "_starts", starts)
        resting = [np.asarray(sub.unit(sub.initial), dtype=float) for sub in self.subs]
        object.__setattr__(self, "_resting", np.concatenate([np.zeros(1), *resting]))

    # -- shape ----------------------------------------------------------------------------

    @property
    def subs(self) -> tuple[Parameter, ...]:
        """Every option's sub-parameters, in table order."""
        return tuple(sub for option in self.choices for sub in self.branches[option])

    @property
    def width(self) -> int:
        return 1 + sum(sub.width for sub in self.subs)

    @property
    def initial(self) -> str:
        return str(self._selector.initial)

    def columns(self) -> list[str]:
        return [self.name, *(column for sub in self.subs for column in sub.columns())]

    # -- values ---------------------------------------------------------------------------

    def initial_values(self) -> dict[str, Any]:
        """The initial option and its sub-parameters' initial values, by name."""
        option = self.initial
        return {self.name: option, **{sub.name: sub.initial for sub in self.branches[option]}}

    def decode(self, unit: np.ndarray) -> dict[str, Any]:
        """The option of the first coordinate and its sub-parameters from theirs; the others are not read."""
        option = str(self._selector.from_unit(unit[:1]))
        values: dict[str, Any] = {self.name: option}
        position = self._starts[option]
        for sub in self.branches[option]:
            values[sub.name] = sub.from_unit(unit[position : position + sub.width])
            position += sub.width
        return values

    def join(self, option: str, sub_unit: Any) -> np.ndarray:
        """This conditional's unit coordinates from an option and its sub-parameters' unit coordinates.

        The other options' coordinates rest at their initial values: never read, but defined,
        so the normalised space of the statistics is the same whichever backend searched it.
        """
        unit = self._resting.copy()
        unit[0] = self._selector.unit(option)[0]
        active = np.asarray(sub_unit, dtype=float).reshape(-1)
        start = self._starts[option]
        width = sum(sub.width for sub in self.branches[option])
        if active.size != width:
            raise SpaceError(f"option {option!r} of {self.name!r} has {width} coordinates, got {active.size}")
        unit[start : start + width] = active
        return unit

    def encode(self, values: Mapping[str, Any]) -> np.ndarray:
        """The unit coordinates of the option and the active values in ``values``."""
        option = values[self.name]
        subs = self.branches[option]
        active = [u for sub in subs for u in sub.unit(values[sub.name])]
        return self.join(option, np.array(active, dtype=float))

    def row(self, values: Mapping[str, Any]) -> list[Any]:
        """The option, then every sub-parameter's cells: the active option's values, empty for the others."""
        option = values[self.name]
        cells: list[Any] = [option]
        for name in self.choices:
            for sub in self.branches[name]:
                cells += sub.flatten(values[sub.name]) if name == option else [None] * sub.width
        return cells

    def plain(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """The option and its sub-parameters' plain values, by name (for YAML)."""
        option = values[self.name]
        return {self.name: option, **{sub.name: sub.plain(values[sub.name]) for sub in self.branches[option]}}

    def active(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """From any mapping by name (a best.yaml's), the option and its sub-parameters' values only."""
        option = values.get(self.name)
        if option not in self.choices:
            raise SpaceError(f"parameter {self.name!r}: option {option!r} is not one of: {', '.join(self.choices)}")
        missing = [sub.name for sub in self.branches[option] if sub.name not in values]
        if missing:
            raise SpaceError(f"parameter {self.name!r}: option {option!r} needs {', '.join(missing)}")
        return {self.name: option, **{sub.name: values[sub.name] for sub in self.branches[option]}}


def entry_from_table(name: str, entry: Mapping[str, Any]) -> Parameter | Conditional:
    """A parameter from a params-table entry; a choice with a sub-table under an option's name is conditional.

    ``{subspace: control, choices: [pd, pid], init: pd, pd: {kp: {lower: ..}}, pid: {...}}``:
    each sub-table is a params table of its own (``subspace`` may be left out: the choice's).
    """
    if not isinstance(entry, Mapping) or "choices" not in entry:
        return parameter_from_table(name, entry)
    choices = entry["choices"]
    options = [str(c) for c in choices] if isinstance(choices, (list, tuple)) else []
    extra = [key for key in entry if key not in _FIELDS]
    if not extra:
        return parameter_from_table(name, entry)
    unknown = [key for key in extra if key not in options]
    if unknown:
        raise SpaceError(
            f"parameter {name!r}: unknown field(s) or option(s) {', '.join(map(str, unknown))}; "
            f"valid: {', '.join(_FIELDS)} or an option with sub-parameters: {', '.join(options)}"
        )
    if "subspace" not in entry:
        raise SpaceError(f"parameter {name!r}: missing 'subspace' (physical, decision or control)")
    subspace = Subspace.parse(entry["subspace"], what=f"parameter {name!r}")
    branches = {}
    for option in extra:
        table = entry[option]
        if not isinstance(table, Mapping) or not table:
            raise SpaceError(f"parameter {name}.{option}: expected a table of sub-parameters, got {table!r}")
        branches[str(option)] = tuple(
            parameter_from_table(f"{name}.{option}.{sub}", {"subspace": subspace.value, **sub_entry})
            if isinstance(sub_entry, Mapping) else parameter_from_table(f"{name}.{option}.{sub}", sub_entry)
            for sub, sub_entry in table.items()
        )
    return Conditional(name, subspace, tuple(options), branches, entry.get("init"))
