"""Evaluations one after another in the calling process: for debugging and for the
fastest evaluators, where starting processes costs more than it saves."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from ..errors import EvaluationError
from ..evaluation import evaluate_safely
from ..system import Candidate, Evaluator, EvaluatorFactory, Outcome
from .base import Executor


class SerialExecutor(Executor):
    parallelism = 1

    def __init__(self) -> None:
        self._evaluator: Evaluator | None = None
        self._submitted: list[Candidate] = []

    def start(self, make_evaluator: EvaluatorFactory) -> None:
        self._evaluator = make_evaluator()

    def submit(self, candidate: Candidate) -> None:
        if self._evaluator is None:
            raise EvaluationError("the serial executor was not started")
        self._submitted.append(candidate)

    def results(self) -> Iterator[Outcome]:
        submitted, self._submitted = self._submitted, []
        for candidate in submitted:
            yield evaluate_safely(self._evaluator, candidate)  # type: ignore[arg-type]  # checked in submit

    def close(self) -> None:
        self._evaluator = None
        self._submitted = []


def build(settings: Mapping[str, Any], num_workers: int) -> SerialExecutor:
    """``executor=serial``: no settings."""
    return SerialExecutor()
