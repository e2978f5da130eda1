"""Running one evaluation safely, on whichever worker it lands.

Whatever an evaluator does, the core gets an :class:`Outcome` back: an exception, a result
that is not an Outcome, or a non-finite objective or penalty becomes a failed outcome with
the reason, so the run goes on and the history says what happened.
"""

from __future__ import annotations

import math
import time

from .system import Candidate, Evaluator, Outcome


def evaluate_safely(evaluator: Evaluator, candidate: Candidate) -> Outcome:
    """Evaluate ``candidate``, timing it and turning every kind of failure into an Outcome."""
    start = time.perf_counter()
    try:
        outcome = evaluator.evaluate(candidate)
        if not isinstance(outcome, Outcome):
            outcome = Outcome.failure(f"evaluator returned {type(outcome).__name__}, not an Outcome")
        elif outcome.feasible and not math.isfinite(outcome.objective):
            outcome = Outcome.failure(f"objective is {outcome.objective}", metrics=outcome.metrics)
        elif outcome.penalty is not None and not math.isfinite(outcome.penalty):
            outcome = Outcome.failure(f"penalty is {outcome.penalty}", metrics=outcome.metrics)
    except Exception as error:  # the evaluator's own bug or a simulator blow-up: record, don't crash
        outcome = Outcome.failure(f"{type(error).__name__}: {error}")
    return outcome.timed(time.perf_counter() - start)
