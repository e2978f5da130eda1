"""The search space as a Nevergrad parametrization, and Nevergrad's candidates back as points of the unit box.

Without a choice the space is one flat ``Array`` over the unit box of its free parameters,
exactly as before choices had a structure of their own (the golden histories pin it). With
one or more, it is a ``Dict``: ``plain``, the ``Array`` of the other free parameters, and
per choice an ``ng.p.Choice``. A conditional's options are the containers of their
sub-parameters (an ``Array`` of their unit coordinates; an option without any is a
constant), so Nevergrad mutates only the chosen option's values; a plain choice's options
are constants. Nevergrad learns the option by its softmax weights, every option equally
likely at first (its zero weights). A choice kept as one coordinate of the box would not be
searched: Nevergrad samples a bounded ``Array`` around its initial value with a sixth of the
box as its step, so options far from the initial one are almost never drawn.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..conditional import Conditional
from ..parameters import Choice
from ..space import SearchSpace

_PLAIN = "plain"


def parametrization(space: SearchSpace, seed: int) -> Any:
    """A seeded Nevergrad parametrization of the space's free parameters, at their initial values."""
    import nevergrad as ng

    initial = space.unit(space.initial())
    choices = [p for p in space.free if _is_choice(p)]
    if not choices:
        root = ng.p.Array(init=initial, lower=0.0, upper=1.0)
    else:
        plain = _plain_coordinates(space)
        children: dict[str, Any] = {}
        if plain.size:
            children[_PLAIN] = ng.p.Array(init=initial[plain], lower=0.0, upper=1.0)
        for p in choices:
            options = [_option(ng, p, o) for o in p.choices] if isinstance(p, Conditional) else list(p.choices)
            children[p.name] = ng.p.Choice(options)
        root = ng.p.Dict(**children)
    root.random_state = np.random.RandomState(seed)
    return root


def _is_choice(p: Any) -> bool:
    return isinstance(p, (Conditional, Choice))


def _option(ng: Any, conditional: Conditional, option: str) -> Any:
    subs = conditional.branches[option]
    if not subs:
        return option
    init = np.concatenate([sub.unit(sub.initial) for sub in subs])
    return ng.p.Array(init=init, lower=0.0, upper=1.0)


def _plain_coordinates(space: SearchSpace) -> np.ndarray:
    """The indices, in the unit box, of the free coordinates that belong to no choice."""
    indices, position = [], 0
    for p in space.free:
        if not _is_choice(p):
            indices.extend(range(position, position + p.width))
        position += p.width
    return np.array(indices, dtype=int)


def unit_point(space: SearchSpace, candidate: Any) -> np.ndarray:
    """The point of the free parameters' unit box that a candidate of :func:`parametrization` stands for."""
    value = candidate.value
    if not isinstance(value, dict):
        return value
    parts, plain, taken = [], np.asarray(value.get(_PLAIN, ())), 0
    for p in space.free:
        if isinstance(p, Conditional):
            option = p.choices[candidate[p.name].index]
            sub_unit = value[p.name] if p.branches[option] else np.zeros(0)
            parts.append(p.join(option, sub_unit))
        elif isinstance(p, Choice):
            parts.append(p.unit(p.choices[candidate[p.name].index]))
        else:
            parts.append(plain[taken : taken + p.width])
            taken += p.width
    return np.concatenate(parts)
