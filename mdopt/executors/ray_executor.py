"""Ray actors as workers: the paper's map-reduce, on one machine or a cluster.

One actor per worker builds its evaluator (its own simulator) once and evaluates the
candidates it is sent. By default a local Ray instance is started for the run and shut
down after it; ``address=auto`` or ``ray://HOST:PORT`` joins an existing cluster instead,
which is then left running. A Ray call costs about a millisecond, so a call carries
several candidates (fewer as the generation drains), and each actor holds two calls, the
one it runs and the next (Ray runs an actor's calls in order). Like the local pool, an
actor that dies has its candidates retried on a replacement (one per call from then on,
so the one that kills its worker is found; the others lose one attempt at most), and one that runs past
``eval_timeout`` is killed and its candidate recorded as failed. A replacement is sent
work only once it has built its evaluator, so its start-up never counts against
``eval_timeout``. Outcomes come back in the candidates' order.

Before a run starts, :func:`check_address` probes the cluster's address, so a wrong one
fails in seconds rather than after Ray's minutes of retries. The local instance binds
127.0.0.1 only: nothing outside the machine can reach its servers.
"""

from __future__ import annotations

import logging
import os
import time
from collections import deque
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

from ..errors import ConfigError, EvaluationError, NetworkError
from ..network import split_host_port, unreachable
from ..system import Candidate, EvaluatorFactory, Outcome
from .inflight import DEPTH, MAX_RETRIES, PooledExecutor
from .settings import available_cpus, positive

_START_TIMEOUT = 300.0
_MAX_CHUNK = 8  # candidates in one call, at most
CONNECT_TIMEOUT = 30.0  # seconds to reach executor.address before giving up
_CLIENT_PORT = 10001  # a Ray Client server's default port (a GCS address must name its port, as for ray.init)


def check_address(address: str | None, timeout: float = CONNECT_TIMEOUT) -> None:
    """Raise NetworkError unless the cluster at ``address`` answers within ``timeout`` s.

    ``None`` (a local instance) needs nothing; ``auto`` must find a running cluster the way
    Ray does (``RAY_ADDRESS``, then the last ``ray start`` on this machine).
    """
    if address is None:
        return
    shown = f"executor.address={address}"
    if address == "auto":
        if os.environ.get("RAY_ADDRESS"):
            shown += f" (RAY_ADDRESS={os.environ['RAY_ADDRESS']})"
        target = _running_cluster()
        if target is None:
            raise NetworkError(
                f"{shown}: no running Ray cluster found on this machine (nor in RAY_ADDRESS); "
                "start one with `ray start --head`, or leave executor.address unset for a local Ray instance"
            )
    else:
        target = address
    client = target.startswith("ray://")
    try:
        host, port = split_host_port(target.removeprefix("ray://"), _CLIENT_PORT if client else None)
    except ValueError:
        raise ConfigError(f"executor.address must be auto, ray://HOST[:PORT] or HOST:PORT, got {address!r}") from None
    # Ray's servers speak gRPC; in cleartext unless RAY_USE_TLS, which this probe cannot greet.
    problem = unreachable(host, port, timeout, grpc=os.environ.get("RAY_USE_TLS", "0") in ("", "0", "false"))
    if problem is not None:
        server = "Ray Client server" if client else "Ray cluster (its GCS)"
        raise NetworkError(
            f"cannot reach the {server} at {host}:{port} given by {shown}: {problem}; "
            "check that the cluster is running and the host and port are right"
        )


def _running_cluster() -> str | None:
    """The address ``ray.init(address="auto")`` would join, or None if there is none."""
    from ray._private.services import get_ray_address_from_environment

    try:
        return get_ray_address_from_environment("auto", None)
    except ConnectionError:
        return None


class _Worker:
    """The actor's body: made a Ray actor class lazily, so ``import mdopt`` never imports Ray."""

    def __init__(self, make_evaluator: EvaluatorFactory) -> None:
        import gc
        import signal

        from ..threads import one_native_thread

        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's to handle
        gc.freeze()  # what the actor imported stays out of the collector, as in a local worker (local.py)
        self._evaluator = make_evaluator()
        one_native_thread()

    def pid(self) -> int:
        import os

        return os.getpid()

    def evaluate(self, candidates: list[Candidate]) -> list[Outcome]:
        from ..evaluation import evaluate_safely

        return [evaluate_safely(self._evaluator, candidate) for candidate in candidates]


class RayExecutor(PooledExecutor):
    """Evaluations on one Ray actor per CPU of the Ray instance, at most ``max_actors``."""

    label = "Ray"

    def __init__(
        self, max_actors: int, *, address: str | None = None, num_cpus: int | None = None,
        eval_timeout: float | None = None, max_retries: int = MAX_RETRIES,
    ) -> None:
        if max_actors < 1:
            raise ConfigError(f"the Ray executor needs at least one actor, got {max_actors}")
        super().__init__(max_retries, eval_timeout)
        self._max_actors = max_actors
        self.parallelism = max_actors
        self._address = address
        self._num_cpus = num_cpus
        self._actors: list[Any] = []
        self._starting: dict[int, Any] = {}  # position of a replacement -> its readiness ref
        # Each actor's queue holds (ref, tickets) of the calls sent to it, in the order it runs them.
        self._queues: list[deque[tuple[Any, tuple[int, ...]]]] = []
        self._alone: set[int] = set()  # tickets that were in a call whose actor died: sent one per call
        self._started_at: list[float] = []
        self._actor_class: Any = None
        self._make_evaluator: EvaluatorFactory | None = None
        self._started_ray = False

    def start(self, make_evaluator: EvaluatorFactory) -> None:
        import ray

        if not ray.is_initialized():
            # "local", not None: None would join a cluster named by RAY_ADDRESS or a past `ray start`.
            with _loopback_only(self._address is None):
                try:
                    ray.init(
                        address=self._address or "local",
                        num_cpus=None if self._address else self._num_cpus,
                        include_dashboard=False,
                        logging_level=logging.WARNING,
                        log_to_driver=True,
                        configure_logging=True,
                    )
                except (ConnectionError, RuntimeError, ValueError) as error:
                    if self._address is None:
                        raise
                    # An answering cluster can still refuse the driver: another Ray version, auth mode or token.
                    raise NetworkError(
                        f"could not join the Ray cluster at executor.address={self._address}: {_cause(error)}"
                    ) from None
            self._started_ray = self._address is None
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.parallelism = max(1, min(cpus, self._max_actors))
        self._make_evaluator = make_evaluator
        self._actor_class = ray.remote(num_cpus=1, max_restarts=0)(_Worker)
        self._actors = [self._spawn() for _ in range(self.parallelism)]
        self._queues = [deque() for _ in self._actors]
        self._started_at = [0.0] * len(self._actors)
        self._await([a.pid.remote() for a in self._actors])

    def _spawn(self) -> Any:
        return self._actor_class.remote(self._make_evaluator)

    def _await(self, refs: list[Any]) -> list[Any]:
        import ray

        try:
            return ray.get(refs, timeout=_START_TIMEOUT)
        except ray.exceptions.RayActorError as error:
            raise EvaluationError(f"a Ray worker could not build its evaluator: {_cause(error)}") from None
        except ray.exceptions.GetTimeoutError:
            raise EvaluationError(f"Ray workers did not start within {_START_TIMEOUT:.0f} s") from None

    def close(self) -> None:
        import ray

        for actor in self._actors:
            try:
                ray.kill(actor)
            except Exception:  # already dead
                pass
        self._actors, self._queues, self._started_at = [], [], []
        self._starting = {}
        if self._started_ray and ray.is_initialized():
            ray.shutdown()
            self._started_ray = False

    def _started(self) -> bool:
        return bool(self._actors)

    def _dispatch(self) -> None:
        # One call to every free actor first, then a second to queue behind it (an actor runs
        # its calls in order); replacements still building their evaluator get none yet.
        for depth in range(DEPTH):
            for position, queue in enumerate(self._queues):
                if not self._flight.waiting:
                    return
                if position not in self._starting and len(queue) == depth:
                    tickets = self._chunk()
                    if not queue:
                        self._started_at[position] = time.monotonic()
                    ref = self._actors[position].evaluate.remote([self._flight.pending[t] for t in tickets])
                    queue.append((ref, tickets))

    def _chunk(self) -> tuple[int, ...]:
        """The next call's candidates: a Ray call costs about a millisecond, so send several.

        Guided self-scheduling: a share of what is waiting, smaller as the generation drains,
        so the actors finish together. One at a time under ``eval_timeout`` (which times a
        single evaluation), and for candidates that were in a call whose actor died (so the
        one that kills its worker is found).
        """
        waiting = self._flight.waiting
        first = waiting.popleft()
        if self._eval_timeout is not None or first in self._alone:
            return (first,)
        size = min(_MAX_CHUNK, -(-(len(waiting) + 1) // (DEPTH * len(self._queues))))
        tickets = [first]
        while len(tickets) < size and waiting and waiting[0] not in self._alone:
            tickets.append(waiting.popleft())
        return tuple(tickets)

    def _collect(self, block: bool) -> None:
        import ray

        running = {queue[0][0]: position for position, queue in enumerate(self._queues) if queue}
        starting = {ref: position for position, ref in self._starting.items()}
        if not running and not starting:
            return
        refs = [*running, *starting]
        # Blocking, until the first is in; else every one that is in, in one call, not one a call.
        ready, _ = ray.wait(refs, num_returns=1, timeout=self._wait_timeout()) if block else ray.wait(
            refs, num_returns=len(refs), timeout=0.0)
        for ref in ready:
            if ref in starting:
                del self._starting[starting[ref]]
                self._await([ref])  # raises if the replacement could not build its evaluator
                continue
            position = running[ref]
            _, tickets = self._queues[position].popleft()
            try:
                for ticket, outcome in zip(tickets, ray.get(ref), strict=True):
                    self._flight.finish(ticket, outcome)
                self._started_at[position] = time.monotonic()  # it has taken the next one, if any
            except _worker_lost() as error:
                self._alone.update(tickets)
                self._lost(position, tickets, "Ray worker", f": {_cause(error)}")
        self._sweep_timeouts()

    def _busy(self) -> dict[int, float]:
        return {position: self._started_at[position] for position, queue in enumerate(self._queues) if queue}

    def _take_running(self, slot: int) -> int:
        _, (ticket,) = self._queues[slot].popleft()  # one per call under eval_timeout
        return ticket

    def _release(self, slot: int) -> list[int]:
        queue = self._queues[slot]
        tickets = [ticket for _, call in queue for ticket in call]
        queue.clear()
        return tickets

    def _restart(self, slot: int) -> None:
        """Kill the actor at ``slot`` and start another there; it gets work once it has built its evaluator."""
        import ray

        try:
            ray.kill(self._actors[slot])
        except Exception:
            pass
        self._actors[slot] = self._spawn()
        self._starting[slot] = self._actors[slot].pid.remote()


def build(settings: Mapping[str, Any], num_workers: int) -> RayExecutor:
    """``executor=ray``: ``address`` (null: a local Ray instance for the run), ``num_cpus`` of
    that instance (default: the CPUs available), ``eval_timeout`` in seconds."""
    return RayExecutor(
        num_workers, address=_address(settings), num_cpus=positive(settings, "num_cpus", integer=True) or available_cpus(),
        eval_timeout=positive(settings, "eval_timeout"),
    )


def check(settings: Mapping[str, Any]) -> None:
    """``executor=ray`` before any run starts: the cluster at ``address``, if one is named,
    answers within ``connect_timeout`` seconds."""
    check_address(_address(settings), positive(settings, "connect_timeout") or CONNECT_TIMEOUT)


def _address(settings: Mapping[str, Any]) -> str | None:
    address = settings.get("address")
    if address is not None and not isinstance(address, str):
        raise ConfigError(f"executor.address must be 'auto', ray://HOST:PORT, HOST:PORT or null, got {address!r}")
    return address


@contextmanager
def _loopback_only(local: bool) -> Iterator[None]:
    """A local instance started inside this block has 127.0.0.1 as its node address.

    Ray binds its servers (GCS, raylet, workers, agents) to the node's address, which on
    Linux is the machine's outward one; ``_node_ip_address="127.0.0.1"`` is turned back into
    that. Ray's single-machine mode (its default on macOS and Windows, switched by
    ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER``) takes the loopback address instead: it is set
    for the driver, read when Ray is imported, and for the processes Ray starts.
    """
    if not local:
        yield
        return
    import ray._private.ray_constants as constants

    variable = constants.ENABLE_RAY_CLUSTERS_ENV_VAR
    saved_env, saved_flag = os.environ.get(variable), constants.ENABLE_RAY_CLUSTER
    os.environ[variable], constants.ENABLE_RAY_CLUSTER = "0", False
    try:
        yield
    finally:
        constants.ENABLE_RAY_CLUSTER = saved_flag
        if saved_env is None:
            os.environ.pop(variable, None)
        else:
            os.environ[variable] = saved_env


def _worker_lost() -> tuple[type[Exception], ...]:
    """Ray's errors for a worker process that went away (killed, crashed, out of memory)."""
    from ray import exceptions

    return (exceptions.RayActorError, exceptions.WorkerCrashedError, exceptions.OutOfMemoryError)


def _cause(error: Exception) -> str:
    text = str(error).strip().splitlines()
    return text[-1] if text else type(error).__name__
