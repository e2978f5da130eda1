"""The executor seam: candidates go to workers as the optimiser proposes them, outcomes come back in order.

An executor builds one evaluator per worker with the system's factory, once, in ``start``.
Each generation, the loop ``submit``s every candidate as soon as it is asked for (so the
workers start on the first while the head still asks for the rest), then reads
``results``: the outcomes in the order of submission, each as soon as it and those before
it are done, so the head tells the optimiser while the workers finish the generation.
The order never depends on scheduling, so neither do results.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from types import TracebackType

from ..system import Candidate, EvaluatorFactory, Outcome


class Executor(ABC):
    """Runs evaluations. Use as a context manager, or call ``start`` and ``close``."""

    #: How many evaluations run at the same time.
    parallelism: int = 1

    @abstractmethod
    def start(self, make_evaluator: EvaluatorFactory) -> None:
        """Called once before the first generation: start workers and build their evaluators."""

    def launch(self, make_evaluator: EvaluatorFactory) -> None:
        """Optionally called before ``start``: set the workers going without waiting for them, so that their
        start-up overlaps the head's own (the optimiser's import and build, the run's files); ``start`` then
        waits until they are ready. By default nothing: ``start`` does it all."""

    @abstractmethod
    def submit(self, candidate: Candidate) -> None:
        """Called for each candidate of a generation, as soon as it is asked for: start it if a worker is free."""

    @abstractmethod
    def results(self) -> Iterator[Outcome]:
        """Called once per generation, after its last ``submit``: every submitted candidate's outcome, in order."""

    @abstractmethod
    def close(self) -> None:
        """Called once at the end, also after an error: stop every worker. Safe to call twice."""

    def __enter__(self) -> "Executor":
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()
