"""The search space: an ordered, named collection of parameters, grouped into subspaces.

Optimisers search the unit box of the free parameters (frozen ones stay at their initial
values): one flat vector, which keeps an optimiser's per-candidate overhead small. The space
knows no optimiser library; each backend translates it (:mod:`mdopt.optimizers`). ``decode``
turns a proposed vector into :class:`Params`, the typed object an evaluator receives.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from .conditional import Conditional, entry_from_table
from .errors import SpaceError
from .parameters import Float, FloatVector, Parameter, Subspace


@dataclass(frozen=True)
class Params:
    """One decoded candidate: a value for every parameter, free or frozen.

    Read values by name (``params["mass"]``) or a whole subspace (``params.physical``). A
    conditional parameter contributes its option and only that option's sub-parameters
    (``params["controller_type"]``, ``params["controller_type.lqr.q1"]``); :meth:`branch`
    gives them by their own names.
    """

    values: dict[str, Any]
    subspaces: dict[str, Subspace]

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.values)

    def __contains__(self, name: object) -> bool:
        return name in self.values

    def branch(self, name: str) -> Mapping[str, Any]:
        """The chosen option's sub-parameters of the conditional ``name``, by their own names (``q1``)."""
        prefix = f"{name}.{self.values[name]}."
        return MappingProxyType({k[len(prefix):]: v for k, v in self.values.items() if k.startswith(prefix)})

    def subspace(self, subspace: Subspace | str) -> Mapping[str, Any]:
        wanted = Subspace(subspace)
        return MappingProxyType({k: v for k, v in self.values.items() if self.subspaces[k] is wanted})

    @property
    def physical(self) -> Mapping[str, Any]:
        return self.subspace(Subspace.PHYSICAL)

    @property
    def decision(self) -> Mapping[str, Any]:
        return self.subspace(Subspace.DECISION)

    @property
    def control(self) -> Mapping[str, Any]:
        return self.subspace(Subspace.CONTROL)


class SearchSpace:
    """An ordered collection of uniquely named parameters, some of which may be frozen."""

    def __init__(self, parameters: Iterable[Parameter | Conditional], frozen: Iterable[str] = ()) -> None:
        self._parameters: tuple[Parameter | Conditional, ...] = tuple(parameters)
        names = [p.name for p in self._parameters]
        names += [sub.name for p in self._parameters if isinstance(p, Conditional) for sub in p.subs]
        if not names:
            raise SpaceError("the search space has no parameters")
        repeated = sorted({n for n in names if names.count(n) > 1})
        if repeated:
            raise SpaceError(f"parameter name(s) repeated in the search space: {', '.join(repeated)}")
        self._by_name = {p.name: p for p in self._parameters}
        self._frozen = frozenset(frozen)
        unknown = self._frozen - set(self._by_name)
        if unknown:
            raise SpaceError(f"cannot freeze unknown parameter(s): {', '.join(sorted(unknown))}")
        self._subspaces = {p.name: p.subspace for p in self._parameters} | {
            sub.name: p.subspace for p in self._parameters if isinstance(p, Conditional) for sub in p.subs
        }
        # The space never changes, and decoding reads these for every candidate.
        self._free = tuple(p for p in self._parameters if p.name not in self._frozen)
        self._dimension = sum(p.width for p in self._free)
        self._linear = _LinearMap(self._free)
        self._steps = _steps(self._parameters, self._frozen, self._linear)
        self._free_steps = tuple(step for step in self._steps if step[0] not in (_FROZEN, _SCALAR))
        scalars = [step for step in self._steps if step[0] == _SCALAR]
        self._scalar_names = tuple(p.name for _, p, _, _, _ in scalars)
        self._scalar_positions = np.array([start for _, _, start, _, _ in scalars], dtype=np.intp)
        # Every cell of a row is a float when every parameter is a float or a float vector (the race car's).
        self._float_columns = _float_columns(self._parameters)

    def __setstate__(self, state: dict[str, Any]) -> None:
        # Rebuilt from its parameters: a checkpoint pickled before the derived tables existed loads too.
        self.__init__(state["_parameters"], state["_frozen"])  # type: ignore[misc]

    @classmethod
    def from_table(cls, table: Mapping[str, Mapping[str, Any]]) -> "SearchSpace":
        """Build from a config table ``{name: {subspace, lower, upper, init, ...}}``, in its order."""
        if not isinstance(table, Mapping):
            raise SpaceError(f"expected a table of parameters, got {table!r}")
        return cls(entry_from_table(str(name), entry) for name, entry in table.items())

    # -- inspection -----------------------------------------------------------------------

    @property
    def parameters(self) -> tuple[Parameter | Conditional, ...]:
        return self._parameters

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._by_name)

    @property
    def free(self) -> tuple[Parameter | Conditional, ...]:
        return self._free

    @property
    def frozen(self) -> frozenset[str]:
        return self._frozen

    @property
    def dimension(self) -> int:
        """Number of free scalar coordinates (a vector of size n counts n)."""
        return self._dimension

    def __getitem__(self, name: str) -> Parameter | Conditional:
        try:
            return self._by_name[name]
        except KeyError:
            raise SpaceError(f"unknown parameter {name!r}; parameters: {', '.join(self._by_name)}") from None

    def __len__(self) -> int:
        return len(self._parameters)

    def columns(self) -> list[str]:
        """Flat column names for every parameter: vectors expanded as ``name[i]``, a conditional
        as its option then its sub-parameters."""
        return [column for p in self._parameters for column in p.columns()]

    def describe(self) -> dict[str, Any]:
        """A plain, comparable description (used to refuse resuming with a changed space)."""
        return {
            p.name: {"kind": type(p).__name__, **{k: _plain(v) for k, v in vars(p).items() if not k.startswith("_")}}
            | {"frozen": p.name in self._frozen}
            for p in self._parameters
        }

    # -- narrowing ------------------------------------------------------------------------

    def freeze(self, subspaces: Sequence[str | Subspace]) -> "SearchSpace":
        """A copy with every parameter of the given subspaces held at its initial value."""
        wanted = {Subspace.parse(s, what="space.freeze") for s in subspaces}
        frozen = self._frozen | {p.name for p in self._parameters if p.subspace in wanted}
        narrowed = SearchSpace(self._parameters, frozen)
        if not narrowed.free:
            listed = ", ".join(sorted(s.value for s in wanted))
            raise SpaceError(f"freezing {listed} leaves no parameter to optimise")
        return narrowed

    # -- encoding -------------------------------------------------------------------------

    def decode(self, unit: Any) -> Params:
        """Params from a point of the free parameters' unit box; frozen ones at their initial values."""
        vector = self._vector(unit)
        clipped = np.minimum(np.maximum(vector, 0.0), 1.0)  # np.clip's arithmetic, without its Python layers
        scaled = self._linear.from_unit(clipped)
        scaled.flags.writeable = False  # a float vector's value is a view of it
        return self._decoded(clipped, scaled, scaled[self._scalar_positions].tolist())

    def decode_many(self, units: Sequence[Any]) -> list[Params]:
        """:meth:`decode` of each point, the arithmetic done for all at once (a generation asked together)."""
        if len(units) < 2:  # the arrays' set-up would cost more than it saves
            return [self.decode(unit) for unit in units]
        clipped = np.minimum(np.maximum(np.array([self._vector(unit) for unit in units]), 0.0), 1.0)
        scaled = self._linear.from_unit(clipped)
        scaled.flags.writeable = False
        scalars = scaled[:, self._scalar_positions].tolist()
        return [self._decoded(*point) for point in zip(clipped, scaled, scalars)]

    def _vector(self, unit: Any) -> np.ndarray:
        vector = np.asarray(unit, dtype=float).reshape(-1)
        if vector.size != self._dimension:
            raise SpaceError(f"expected {self._dimension} coordinates, got {vector.size}")
        return vector

    def _decoded(self, unit: np.ndarray, scaled: np.ndarray, scalars: list[float]) -> Params:
        """One point's Params from its clipped unit coordinates, their linear map and its linear floats' values."""
        values: dict[str, Any] = {}
        floats = iter(scalars)
        for kind, p, start, end, fixed in self._steps:
            if kind == _SCALAR:
                values[p.name] = next(floats)
            elif kind == _VECTOR:
                values[p.name] = scaled[start:end]
            elif kind == _FROZEN:
                values.update(fixed)
            elif kind == _CONDITIONAL:
                values.update(p.decode(unit[start:end]))
            else:
                values[p.name] = p.from_unit(unit[start:end])
        return Params(values, self._subspaces)

    def initial(self) -> Params:
        """Every parameter at its initial value."""
        values: dict[str, Any] = {}
        for p in self._parameters:
            values.update(p.initial_values() if isinstance(p, Conditional) else {p.name: p.initial})
        return Params(values, self._subspaces)

    def params(self, values: Mapping[str, Any]) -> Params:
        """Params from plain values by name (a best.yaml's, flattened), each conditional's inactive ones dropped."""
        missing = [name for name in self.names if name not in values]
        if missing:
            raise SpaceError(f"no value for parameter(s) {', '.join(missing)}")
        chosen: dict[str, Any] = {}
        for p in self._parameters:
            chosen.update(p.active(values) if isinstance(p, Conditional) else {p.name: values[p.name]})
        return Params(chosen, self._subspaces)

    def row(self, params: Params) -> list[Any]:
        """Flat values in the order of :meth:`columns` (empty cells for a conditional's inactive sub-parameters)."""
        return [
            v for p in self._parameters
            for v in (p.row(params.values) if isinstance(p, Conditional) else p.flatten(params[p.name]))
        ]

    def rows(self, params: Sequence[Params]) -> np.ndarray | list[list[Any]]:
        """:meth:`row` of each of ``params``: the rows of one float array, filled column by column, when
        every cell is a float (a space of floats and float vectors, the race car's); else lists."""
        if self._float_columns is None:
            return [self.row(q) for q in params]
        cells = np.empty((len(params), self._float_columns[-1][2]))
        for name, start, end in self._float_columns:
            column = [q.values[name] for q in params]
            if end - start == 1:
                cells[:, start] = column
            else:
                cells[:, start:end] = column
        return cells

    def unit(self, params: Params) -> np.ndarray:
        """The free coordinates mapped to the unit box, the normalised space for statistics."""
        return self.units([params])[0]

    def units(self, params: Sequence[Params]) -> np.ndarray:
        """:meth:`unit` of each of ``params``, as the rows of one array: a generation's, column by column."""
        raw = np.empty((len(params), self._dimension))
        if self._scalar_names:
            raw[:, self._scalar_positions] = [[q.values[name] for name in self._scalar_names] for q in params]
        for kind, p, start, end, _ in self._free_steps:
            name = p.name
            if kind == _VECTOR:
                raw[:, start:end] = [q.values[name] for q in params]
            elif kind == _CONDITIONAL:
                raw[:, start:end] = [p.encode(q.values) for q in params]
            else:
                raw[:, start:end] = [p.unit(q.values[name]) for q in params]
        return self._linear.to_unit(raw)

    def by_subspace(self, params: Params) -> dict[str, dict[str, Any]]:
        """Plain values grouped by subspace, for YAML and summaries."""
        grouped: dict[str, dict[str, Any]] = {s.value: {} for s in Subspace}
        for p in self._parameters:
            if isinstance(p, Conditional):
                grouped[p.subspace.value].update(p.plain(params.values))
            else:
                grouped[p.subspace.value][p.name] = p.plain(params[p.name])
        return {k: v for k, v in grouped.items() if v}


# How each parameter is decoded: held at its initial values, a conditional, a float vector or a
# float mapped linearly (by _LinearMap, all at once), or any other by the parameter itself.
_FROZEN, _CONDITIONAL, _VECTOR, _SCALAR, _OTHER = range(5)
Step = tuple[int, Any, int, int, Mapping[str, Any]]  # kind, parameter, its coordinates start:end, frozen values


def _steps(
    parameters: Sequence[Parameter | Conditional], frozen: frozenset[str], linear: "_LinearMap",
) -> tuple[Step, ...]:
    """Every parameter's step of decoding, in order, with its slice of the free coordinates."""
    steps: list[Step] = []
    position = 0
    for p in parameters:
        if p.name in frozen:
            steps.append((_FROZEN, p, position, position,
                          p.initial_values() if isinstance(p, Conditional) else {p.name: p.initial}))
            continue
        end = position + p.width
        kind = (_CONDITIONAL if isinstance(p, Conditional) else _VECTOR if p.name in linear.vectors
                else _SCALAR if p.name in linear.scalars else _OTHER)
        steps.append((kind, p, position, end, {}))
        position = end
    return tuple(steps)


def _float_columns(parameters: Sequence[Parameter | Conditional]) -> tuple[tuple[str, int, int], ...] | None:
    """Each parameter's columns start:end in a row, if every cell is a float; None if some are not."""
    if not all(isinstance(p, (Float, FloatVector)) for p in parameters):
        return None
    columns, start = [], 0
    for p in parameters:
        columns.append((p.name, start, start + p.width))
        start += p.width
    return tuple(columns)


class _LinearMap:
    """The free coordinates that map linearly to the unit box (non-log floats, float vectors), as arrays.

    Decoding and the statistics' normalisation run over the whole vector at once with the
    same arithmetic as :meth:`Float.from_unit` and :meth:`FloatVector.unit` element by element
    (so the same numbers); the other coordinates (log floats, integers, choices) keep their
    parameter's own mapping, and here an identity (lower 0, span 1).
    """

    def __init__(self, free: Sequence[Parameter]) -> None:
        self.scalars = frozenset(p.name for p in free if isinstance(p, Float) and not p.log)
        self.vectors = frozenset(p.name for p in free if isinstance(p, FloatVector))
        bounds = [self._bounds(p) for p in free]
        self.lower = np.concatenate([lower for lower, _ in bounds]) if bounds else np.zeros(0)
        self.upper = np.concatenate([upper for _, upper in bounds]) if bounds else np.zeros(0)
        self.span = self.upper - self.lower

    def _bounds(self, p: Parameter) -> tuple[np.ndarray, np.ndarray]:
        if p.name in self.scalars:
            return np.array([p.lower]), np.array([p.upper])
        if p.name in self.vectors:
            return p.lower_bounds, p.upper_bounds
        return np.zeros(p.width), np.ones(p.width)

    def from_unit(self, unit: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(self.lower + unit * self.span, self.lower), self.upper)

    def to_unit(self, values: np.ndarray) -> np.ndarray:
        return (values - self.lower) / self.span


def _plain(value: Any) -> Any:
    if isinstance(value, Subspace):
        return value.value
    if isinstance(value, Mapping):  # a conditional's branches
        return {k: [{"kind": type(p).__name__, **{f: _plain(v) for f, v in vars(p).items() if not f.startswith("_")}}
                    for p in subs] for k, subs in value.items()}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value
