"""The bookkeeping executors share for a generation in flight: order, retries, leftovers."""

from __future__ import annotations

from mdopt import Float, SearchSpace
from mdopt.executors.inflight import InFlight
from mdopt.system import Candidate, Outcome

SPACE = SearchSpace([Float("x", "control", 0.0, 1.0)])


def _candidates(count: int) -> list[Candidate]:
    return [Candidate(i, 0, SPACE.initial(), seed=i) for i in range(count)]


def test_outcomes_leave_in_submission_order_whatever_order_they_finish_in():
    flight = InFlight(max_retries=2)
    for candidate in _candidates(3):
        flight.add(candidate)
    finishing = iter([(2, 2.0), (0, 0.0), (1, 1.0)])

    def progress() -> None:
        ticket, value = next(finishing)
        flight.finish(ticket, Outcome(value))

    assert [o.objective for o in flight.outcomes(progress)] == [0.0, 1.0, 2.0]


def test_a_lost_candidate_is_retried_first_then_failed_after_max_retries():
    flight = InFlight(max_retries=1)
    for candidate in _candidates(2):
        flight.add(candidate)
    assert flight.waiting.popleft() == 0
    flight.lost(0, "worker", " (exit code -9)")
    assert list(flight.waiting) == [0, 1]
    flight.waiting.popleft()
    flight.lost(0, "worker", " (exit code -9)")
    assert list(flight.waiting) == [1]
    flight.finish(1, Outcome(1.0))
    failed, done = list(flight.outcomes(lambda: None))
    assert failed.failed and failed.reason == "worker died 2 times on this candidate (exit code -9)"
    assert done.objective == 1.0


def test_handed_back_tickets_go_first_in_their_order_and_leftovers_are_dropped():
    flight = InFlight(max_retries=2)
    for candidate in _candidates(4):
        flight.add(candidate)
    taken = [flight.waiting.popleft() for _ in range(3)]
    flight.hand_back(taken[1:])
    assert list(flight.waiting) == [1, 2, 3]
    flight.waiting.clear()  # taken by workers again
    for ticket in range(4):
        flight.finish(ticket, Outcome(float(ticket)))
    assert len(list(flight.outcomes(lambda: None))) == 4
    flight.finish(0, Outcome(9.0))  # an answer for a generation already read: ignored
    flight.hand_back([0])
    assert not flight.waiting and list(flight.outcomes(lambda: None)) == []
