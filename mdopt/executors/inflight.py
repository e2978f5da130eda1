"""The bookkeeping of a generation in flight, shared by the executors that have workers.

:class:`PooledExecutor` is what such an executor does whatever its transport: each ``submit``
hands the candidate out at once if a worker can take it, ``results`` waits for the outcomes
in order, an evaluation past ``eval_timeout`` is recorded as failed and its worker
replaced, and the candidates of a worker that died are retried. A subclass says how
candidates go to its workers, how their answers come back, and how a worker is replaced.

Each submitted candidate gets a ticket, unique over the run, so an answer that arrives
after its generation was abandoned (by an error) is recognised and dropped. Tickets wait
in ``waiting`` until a worker takes them; outcomes are kept in whatever order the workers
finish and leave in the order of submission.
"""

from __future__ import annotations

import time
from abc import abstractmethod
from collections import deque
from collections.abc import Callable, Iterator, Sequence

from ..errors import EvaluationError
from ..system import Candidate, Outcome
from .base import Executor

DEPTH = 2  # candidates a worker holds at once: the one it evaluates, and the next, so it never waits for the head
MAX_RETRIES = 2  # times a candidate whose worker died is tried again before it is recorded as failed


class InFlight:
    """The tickets, retries and outcomes of the candidates submitted and not yet read back."""

    def __init__(self, max_retries: int) -> None:
        self.max_retries = max_retries
        self.pending: dict[int, Candidate] = {}
        self.waiting: deque[int] = deque()
        self._next = 0
        self._order: list[int] = []
        self._attempts: dict[int, int] = {}
        self._done: dict[int, Outcome] = {}

    def add(self, candidate: Candidate) -> None:
        ticket = self._next
        self._next += 1
        self._order.append(ticket)
        self.pending[ticket] = candidate
        self._attempts[ticket] = 0
        self.waiting.append(ticket)

    def finish(self, ticket: int, outcome: Outcome) -> None:
        if ticket in self.pending:  # not a leftover of a generation abandoned by an error
            self._done[ticket] = outcome

    def hand_back(self, tickets: list[int]) -> None:
        """Tickets a worker held but never started: first in line again, in their order."""
        self.waiting.extendleft(reversed([t for t in tickets if t in self.pending]))

    def lost(self, ticket: int, worker: str, detail: str) -> None:
        """The worker evaluating ``ticket`` died: retry it, or record it failed after ``max_retries``."""
        if ticket not in self.pending:
            return
        self._attempts[ticket] += 1
        attempts = self._attempts[ticket]
        if attempts > self.max_retries:
            self.finish(ticket, Outcome.failure(f"{worker} died {attempts} times on this candidate{detail}"))
        else:
            self.waiting.appendleft(ticket)

    def outcomes(self, progress: Callable[[], None]) -> Iterator[Outcome]:
        """The outcomes of everything added since the last call, in order; ``progress`` waits for more."""
        order, self._order = self._order, []
        for ticket in order:
            while ticket not in self._done:
                progress()
            del self.pending[ticket], self._attempts[ticket]
            yield self._done.pop(ticket)


class PooledExecutor(Executor):
    """An executor whose workers take candidates as they are submitted.

    Workers are known by their slot, a position that a replacement takes over.
    """

    #: How the executor is named in errors.
    label = "pooled"

    def __init__(self, max_retries: int, eval_timeout: float | None) -> None:
        self._flight = InFlight(max_retries)
        self._eval_timeout = eval_timeout
        #: How many workers died or were killed and replaced, over the executor's life.
        self.replaced = 0

    def submit(self, candidate: Candidate) -> None:
        if not self._started():
            raise EvaluationError(f"the {self.label} executor was not started")
        self._flight.add(candidate)
        self._dispatch()
        if self._flight.waiting:  # every worker holds DEPTH: free those that have finished meanwhile
            # (only then: a look at every worker's pipe costs more than the send, 30 us at 32 workers)
            self._collect(block=False)
            self._dispatch()

    def results(self) -> Iterator[Outcome]:
        return self._flight.outcomes(self._progress)

    def _progress(self) -> None:
        self._dispatch()
        self._collect(block=True)

    def _sweep_timeouts(self) -> None:
        """Record every evaluation running past ``eval_timeout`` as failed, and replace its worker."""
        if self._eval_timeout is None:
            return
        now = time.monotonic()
        for slot, started in self._busy().items():
            if now - started > self._eval_timeout:
                self._flight.finish(self._take_running(slot), Outcome.failure(
                    f"timeout: evaluation ran past eval_timeout={self._eval_timeout:g} s"
                ))
                self._replace(slot)

    def _wait_timeout(self) -> float | None:
        """How long ``_collect`` may block before the next evaluation could time out (None: no limit)."""
        busy = self._busy()
        if self._eval_timeout is None or not busy:
            return None
        now = time.monotonic()
        return max(0.0, min(self._eval_timeout - (now - started) for started in busy.values())) + 0.01

    def _lost(self, slot: int, tickets: Sequence[int], worker: str, detail: str) -> None:
        """The worker in ``slot`` died evaluating ``tickets``: retry them (or fail them, past
        ``max_retries``), ahead of everything waiting and in their order, and replace it."""
        for ticket in reversed(tickets):
            self._flight.lost(ticket, worker, detail)
        self._replace(slot)

    def _replace(self, slot: int) -> None:
        """Start a worker in ``slot`` instead of the one there; what it held but never started goes back."""
        self._flight.hand_back(self._release(slot))
        self._restart(slot)
        self.replaced += 1

    @abstractmethod
    def _started(self) -> bool:
        """Whether ``start`` has run (and ``close`` not yet)."""

    @abstractmethod
    def _dispatch(self) -> None:
        """Send waiting candidates to the workers that can take them, up to ``DEPTH`` each."""

    @abstractmethod
    def _collect(self, block: bool) -> None:
        """Take the answers that have arrived (waiting for one if ``block``, at most ``_wait_timeout()``),
        and notice dead workers (``_lost``) and late ones (``_sweep_timeouts``)."""

    @abstractmethod
    def _busy(self) -> dict[int, float]:
        """The slots evaluating a candidate, each with the ``time.monotonic()`` it started that one at."""

    @abstractmethod
    def _take_running(self, slot: int) -> int:
        """Remove and return the ticket ``slot`` is evaluating (it timed out)."""

    @abstractmethod
    def _release(self, slot: int) -> list[int]:
        """Remove and return the tickets ``slot`` holds but never started, in their order."""

    @abstractmethod
    def _restart(self, slot: int) -> None:
        """Stop the worker in ``slot`` (if it still runs) and start a new one there."""
