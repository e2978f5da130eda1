"""A pool of local worker processes, each building its evaluator once.

Batch size and process count are separate: a generation of 24 candidates runs on 2
processes. Each worker holds up to ``DEPTH`` candidates: the one it is evaluating and the
next, already in its pipe, so it never idles for a round trip to the head between two
evaluations (on a VM that round trip, with the caches gone cold, cost a sixth of each
evaluation). The pool watches its workers: one that dies (killed, out of memory) has the
candidate it was evaluating retried on a fresh worker (and the one queued behind it
handed out again), and one that runs past ``eval_timeout`` is killed and its candidate
recorded as failed. Outcomes come back in the candidates' order, so scheduling never
shows in results.

Where the platform has it (POSIX), the workers come from multiprocessing's forkserver: a
server process imports the evaluator's module once and each worker is a fork of it, so the
simulator's libraries are imported once, not once a worker (about a second of a core each,
on the race car). The first fork waits for that import, so the pool is made in a thread
while the head goes on. A forked worker ends without the interpreter's exit (atexit handlers
do not run in it); ``executor.start_method=spawn`` gives each worker a fresh interpreter.
"""

from __future__ import annotations

import gc
import multiprocessing
import signal
import threading
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from ..errors import ConfigError, EvaluationError
from ..evaluation import evaluate_safely
from ..system import EvaluatorFactory
from ..threads import one_native_thread
from .inflight import DEPTH, MAX_RETRIES, PooledExecutor
from .settings import available_cpus, positive

_START_TIMEOUT = 300.0  # seconds a new worker may take to import and build its evaluator
# Each worker a fork of a server process that imported the evaluator's module once, not of the head
# (whose threads and libraries a fork would copy); where there is none (Windows), a fresh interpreter.
START_METHOD = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"


def _worker_main(connection: Connection, make_evaluator: EvaluatorFactory) -> None:
    """A worker's life: build the evaluator, then evaluate whatever arrives until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the head's to handle
    # What the worker has imported (from the server, in a fork) stays out of the garbage collector, which
    # otherwise began the evaluator's build with a full collection of it: 0.1 s of each race-car worker's start.
    gc.freeze()
    try:
        evaluator = make_evaluator()
    except Exception as error:
        connection.send(("error", f"{type(error).__name__}: {error}"))
        return
    one_native_thread()
    try:
        connection.send(("ready", None))
        while (message := connection.recv()) is not None:
            ticket, candidate = message
            connection.send((ticket, evaluate_safely(evaluator, candidate)))
    except (EOFError, OSError):  # the head is gone (its end of the pipe closed, or reset when it was killed)
        return
    # Told to stop: a spawned worker's interpreter exit would go over the whole heap (the simulator's libraries)
    # with the garbage collector, 0.2 s the head waits for; frozen, it is skipped, and atexit handlers still
    # run. (A forked worker skips the interpreter's exit altogether.)
    gc.freeze()


@dataclass(eq=False)  # a worker is itself, not its fields: found in lists by identity, cheaply
class _Worker:
    process: Any
    connection: Connection
    ready: bool = False
    #: The tickets of the candidates sent to this worker and not yet answered, in the order it takes them.
    tickets: deque[int] = field(default_factory=deque)
    #: When the worker started on ``tickets[0]``.
    started_at: float = 0.0


class LocalExecutor(PooledExecutor):
    """Evaluations on ``processes`` local worker processes."""

    label = "local"

    def __init__(
        self, processes: int, *, eval_timeout: float | None = None, max_retries: int = MAX_RETRIES,
        start_method: str = START_METHOD,
    ) -> None:
        if processes < 1:
            raise ConfigError(f"executor.processes must be at least 1, got {processes}")
        methods = multiprocessing.get_all_start_methods()
        if start_method not in methods:
            raise ConfigError(f"unknown executor.start_method {start_method!r}; choose one of: {', '.join(methods)}")
        super().__init__(max_retries, eval_timeout)
        self.parallelism = processes
        self._context = multiprocessing.get_context(start_method)
        self._workers: list[_Worker] = []
        self._make_evaluator: EvaluatorFactory | None = None
        self._launcher: threading.Thread | None = None
        self._launch_error: Exception | None = None

    # -- life cycle -------------------------------------------------------------------------

    def launch(self, make_evaluator: EvaluatorFactory) -> None:
        if not self._workers and self._launcher is None:
            self._make_evaluator = make_evaluator
            if self._context.get_start_method() == "forkserver":
                # The server imports the evaluator's module once; each worker is a fork of it. Only the
                # first launch of the process sets what it imports. The first fork waits for that
                # import, so the workers are made in a thread while the head goes on.
                self._context.set_forkserver_preload([__name__, type(make_evaluator).__module__])
                self._launcher = threading.Thread(target=self._spawn_all, name="mdopt-launch", daemon=True)
                self._launcher.start()
            else:
                self._spawn_all()

    def _spawn_all(self) -> None:
        try:
            self._workers = [self._spawn() for _ in range(self.parallelism)]
        except Exception as error:  # raised by start, in the head's own thread
            self._launch_error = error

    def _launched(self) -> None:
        if self._launcher is not None:
            self._launcher.join()
            self._launcher = None
        if self._launch_error is not None:
            error, self._launch_error = self._launch_error, None
            raise EvaluationError(f"the local workers could not be started: {error}")

    def start(self, make_evaluator: EvaluatorFactory) -> None:
        self.launch(make_evaluator)
        self._launched()
        for worker in self._workers:
            if not worker.ready:
                self._await_ready(worker)

    def close(self) -> None:
        try:
            self._launched()
        except EvaluationError:
            pass
        for worker in self._workers:
            try:
                worker.connection.send(None)
            except (OSError, ValueError):
                pass
        deadline = time.monotonic() + 5.0
        for worker in self._workers:
            worker.process.join(max(0.0, deadline - time.monotonic()))
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join()
            worker.connection.close()
        self._workers = []

    def _spawn(self) -> _Worker:
        head, tail = self._context.Pipe(duplex=True)
        process = self._context.Process(target=_worker_main, args=(tail, self._make_evaluator), daemon=True)
        process.start()
        tail.close()
        return _Worker(process=process, connection=head)

    def _await_ready(self, worker: _Worker) -> None:
        if not worker.connection.poll(_START_TIMEOUT):
            raise EvaluationError(f"a worker did not start within {_START_TIMEOUT:.0f} s")
        try:
            message = worker.connection.recv()
        except EOFError:
            worker.process.join(5.0)
            raise EvaluationError(
                f"a worker exited with code {worker.process.exitcode} before it was ready"
            ) from None
        self._on_ready(worker, message)

    def _on_ready(self, worker: _Worker, message: tuple[str, Any]) -> None:
        kind, detail = message
        if kind == "error":
            raise EvaluationError(f"a worker could not build its evaluator: {detail}")
        worker.ready = True

    def _busy(self) -> dict[int, float]:
        return {slot: w.started_at for slot, w in enumerate(self._workers) if w.tickets}

    def _take_running(self, slot: int) -> int:
        return self._workers[slot].tickets.popleft()

    def _release(self, slot: int) -> list[int]:
        return list(self._workers[slot].tickets)

    def _restart(self, slot: int) -> None:
        worker = self._workers[slot]
        if worker.process.is_alive():
            worker.process.kill()
        worker.process.join()
        worker.connection.close()
        self._workers[slot] = self._spawn()

    # -- evaluation -------------------------------------------------------------------------

    def _started(self) -> bool:
        return bool(self._workers)

    def _dispatch(self) -> None:
        # One candidate to every free worker first, then a second to each to queue behind it.
        flight = self._flight
        for depth in range(DEPTH):
            for worker in self._workers:
                if not flight.waiting:
                    return
                if worker.ready and len(worker.tickets) == depth:
                    ticket = flight.waiting.popleft()
                    if not worker.tickets:
                        worker.started_at = time.monotonic()
                    worker.tickets.append(ticket)
                    try:
                        worker.connection.send((ticket, flight.pending[ticket]))
                    except (OSError, ValueError):
                        pass  # it died; the sentinel will tell, and its candidates are handed out again

    def _collect(self, block: bool) -> None:
        watched = [w for w in self._workers if w.tickets or not w.ready]
        if not watched:
            return
        owner: dict[Any, _Worker] = {w.connection: w for w in watched}
        owner.update((w.process.sentinel, w) for w in watched)
        for handle in wait(list(owner), timeout=self._wait_timeout() if block else 0.0):
            worker = owner[handle]
            if worker not in self._workers:
                continue  # already replaced during this round
            self._receive(worker)
        self._sweep_timeouts()

    def _receive(self, worker: _Worker) -> None:
        try:
            if worker.connection.poll():
                message = worker.connection.recv()
                if not worker.ready:
                    self._on_ready(worker, message)
                else:
                    ticket, outcome = message
                    worker.tickets.remove(ticket)
                    worker.started_at = time.monotonic()  # it has taken the next one, if any
                    self._flight.finish(ticket, outcome)
                return
        except (EOFError, OSError):
            pass
        if worker.process.is_alive():
            return
        # The worker died: retry the candidate it was on elsewhere, up to max_retries times;
        # the one queued behind it was never started and goes back as it is.
        if not worker.ready and not worker.tickets:
            code = worker.process.exitcode
            raise EvaluationError(f"a worker exited with code {code} before it was ready")
        running = [worker.tickets.popleft()] if worker.tickets else []
        self._lost(self._workers.index(worker), running, "worker", f" (exit code {worker.process.exitcode})")


def build(settings: Mapping[str, Any], num_workers: int) -> LocalExecutor:
    """``executor=local``: ``processes`` (default: the CPUs available, at most ``num_workers``),
    ``eval_timeout`` in seconds, ``start_method``."""
    processes = positive(settings, "processes", integer=True)
    return LocalExecutor(
        min(processes or available_cpus(), num_workers),
        eval_timeout=positive(settings, "eval_timeout"),
        start_method=str(settings.get("start_method") or START_METHOD),
    )
