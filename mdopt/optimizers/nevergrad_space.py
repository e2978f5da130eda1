"""The search space as a Nevergrad parametrization, and Nevergrad's candidates back as points of the unit box.

Without a conditional parameter the space is one flat ``Array`` over the unit box of its
free parameters, exactly as before conditionals existed (the golden histories pin it). With
one or more, it is a ``Dict``: ``plain``, the ``Array`` of the other free parameters, and
per conditional an ``ng.p.Choice`` whose options are the containers of their
sub-parameters (an ``Array`` of their unit coordinates; an option without any is a
constant), so Nevergrad mutates only the chosen option's values and learns the option by
its softmax weights. Every option starts equally likely (Nevergrad's zero weights).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..conditional import Conditional
from ..space import SearchSpace

_PLAIN = "plain"


def parametrization(space: SearchSpace, seed: int) -> Any:
    """A seeded Nevergrad parametrization of the space's free parameters, at their initial values."""
    import nevergrad as ng

    initial = space.unit(space.initial())
    conditionals = [p for p in space.free if isinstance(p, Conditional)]
    if not conditionals:
        root = ng.p.Array(init=initial, lower=0.0, upper=1.0)
    else:
        plain = _plain_coordinates(space)
        children: dict[str, Any] = {}
        if plain.size:
            children[_PLAIN] = ng.p.Array(init=initial[plain], lower=0.0, upper=1.0)
        for p in conditionals:
            children[p.name] = ng.p.Choice([_option(ng, p, option) for option in p.choices])
        root = ng.p.Dict(**children)
    root.random_state = np.random.RandomState(seed)
    return root


def _option(ng: Any, conditional: Conditional, option: str) -> Any:
    subs = conditional.branches[option]
    if not subs:
        return option
    init = np.concatenate([sub.unit(sub.initial) for sub in subs])
    return ng.p.Array(init=init, lower=0.0, upper=1.0)


def _plain_coordinates(space: SearchSpace) -> np.ndarray:
    """The indices, in the unit box, of the free coordinates that belong to no conditional."""
    indices, position = [], 0
    for p in space.free:
        if not isinstance(p, Conditional):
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
        else:
            parts.append(plain[taken : taken + p.width])
            taken += p.width
    return np.concatenate(parts)
