"""One native thread per process for BLAS and OpenMP: the head and every worker share the cores.

NumPy and SciPy each load an OpenBLAS with a thread per CPU. When CMA's linear algebra
wakes those threads in the head every generation, they spin on the cores the workers are
simulating on, costing a third of a second core on a 2-core machine. Each worker, in turn,
is meant to take exactly one core. So the head limits its native thread pools to one for
the whole run, and every worker does so once it has built its evaluator (after the imports
that load the libraries). The limit is the same whatever the executor, so results are too.
"""

from __future__ import annotations

from typing import Any

from threadpoolctl import threadpool_limits


def one_native_thread() -> Any:
    """Limit every native thread pool loaded so far (BLAS, OpenMP) to one thread.

    Usable as a context manager, which restores the previous limits on exit; libraries
    loaded later are not limited, so call it after the heavy imports.
    """
    return threadpool_limits(limits=1)
