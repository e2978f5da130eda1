"""The one place that reads Nevergrad's private wrapper attributes.

Nevergrad's wrappers (NGOpt, MetaCMA, portfolios) keep the optimisers they delegate to in
private attributes, made on first use. Walking them is how the backend stops the threads
of recast optimisers and switches CMA to :class:`~.nevergrad_cma.CachedCMA`. The names are
Nevergrad 1.0's; ``pyproject.toml`` caps nevergrad below 1.1, and the tests check the walk
finds the optimisers inside the wrappers.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

_CONTAINERS = ("_optim", "optims")  # NGOpt and MetaCMA keep one in _optim, portfolios a list in optims


def optimizer_tree(optimizer: Any) -> Iterator[Any]:
    """``optimizer`` and every optimiser its wrappers have made so far, each once.

    Reads instance attributes only, never the properties that would create an inner optimiser.
    """
    pending, seen = [optimizer], set()
    while pending:
        current = pending.pop()
        if current is None or id(current) in seen:
            continue
        seen.add(id(current))
        yield current
        for attribute in _CONTAINERS:
            inner = getattr(current, "__dict__", {}).get(attribute)
            pending.extend(inner if isinstance(inner, (list, tuple)) else [inner])
