"""The bookkeeping of a generation in flight, shared by the executors that have workers.

:class:`PooledExecutor` is the streaming half of such an executor: each ``submit`` hands the
candidate out at once if a worker can take it, ``results`` waits for the outcomes in order;
a subclass says how candidates go to its workers and how their answers come back.

Each submitted candidate gets a ticket, unique over the run, so an answer that arrives
after its generation was abandoned (by an error) is recognised and dropped. Tickets wait
in ``waiting`` until a worker takes them; outcomes are kept in whatever order the workers
finish and leave in the order of submission.
"""

from __future__ import annotations

from abc import abstractmethod
from collections import deque
from collections.abc import Callable, Iterator

from ..errors import EvaluationError
from ..system import Candidate, Outcome
from .base import Executor

DEPTH = 2  # candidates a worker holds at once: the one it evaluates, and the next, so it never waits for the head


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
    """An executor whose workers take candidates as they are submitted."""

    #: How the executor is named in errors.
    label = "pooled"

    def __init__(self, max_retries: int) -> None:
        self._flight = InFlight(max_retries)

    def submit(self, candidate: Candidate) -> None:
        if not self._started():
            raise EvaluationError(f"the {self.label} executor was not started")
        self._flight.add(candidate)
        self._collect(block=False)  # free the workers that have finished meanwhile
        self._dispatch()

    def results(self) -> Iterator[Outcome]:
        return self._flight.outcomes(self._progress)

    def _progress(self) -> None:
        self._dispatch()
        self._collect(block=True)

    @abstractmethod
    def _started(self) -> bool:
        """Whether ``start`` has run (and ``close`` not yet)."""

    @abstractmethod
    def _dispatch(self) -> None:
        """Send waiting candidates to the workers that can take them, up to ``DEPTH`` each."""

    @abstractmethod
    def _collect(self, block: bool) -> None:
        """Take the answers that have arrived (waiting for one if ``block``), and notice dead or late workers."""
