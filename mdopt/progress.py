"""What a person watching a run sees: a progress bar on a terminal, log lines otherwise.

The bar is tqdm's (evaluations done of the budget, elapsed time, time remaining, rate),
with the best objective so far and the share of feasible candidates after it. Without a
terminal (a log file, CI), a plain line every few seconds says the same. In a sweep, both
begin with which job of how many this is.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

from .loop import GenerationReport, LoopState, Observer
from .stats import GenerationStats

_PLAIN_EVERY = 2.0  # seconds between log lines when not on a terminal
_REDRAW_EVERY = 0.2  # seconds between redraws of the bar
_BAR = "{desc}{percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}<{remaining}, {rate_fmt}{postfix}]"


class Progress(Observer):
    """Shows evaluations done of the budget, elapsed and remaining time, best so far and feasible share.

    ``job`` names the run within a sweep ("job 2/6"); empty for a single run. ``scenarios``
    is the simulations per candidate of a robust run, whose display also counts simulations.
    """

    def __init__(self, budget: int, mode: str = "auto", stream: TextIO | None = None, job: str = "",
                 scenarios: int = 1) -> None:
        self.stream = stream or sys.stderr
        self.budget = budget
        self.job = job
        self.scenarios = scenarios
        self.live = mode == "live" or (mode == "auto" and self.stream.isatty())
        self.enabled = mode != "none"
        self._last = -math.inf
        self._bar: Any = None
        self._drawn = -math.inf
        self._feasible = 0
        self._start: tuple[int, float] | None = None  # evaluations and loop time before this process's first generation

    def on_generation(self, report: GenerationReport, state: LoopState) -> None:
        if not self.enabled:
            return
        stats = report.stats
        if self._start is None:  # a resumed run counts its rate and remaining time from where it resumed
            first = state.stats[-2].elapsed if len(state.stats) > 1 else 0.0
            self._start = (stats.evaluations - len(report.evaluations), first)
            self._feasible = sum(s.n_feasible for s in state.stats[:-1])
        self._feasible += stats.n_feasible
        done, elapsed = self._start
        if self.live:
            postfix = lambda: f"gen {stats.generation}  {self._best_and_share(stats)}"  # noqa: E731
            self._show_bar(stats.evaluations, stats.elapsed - elapsed, postfix)
            return
        now = time.monotonic()
        if stats.evaluations < self.budget and now - self._last < _PLAIN_EVERY:
            return
        self._last = now
        seconds = max(stats.elapsed - elapsed, 1e-9)
        rate = (stats.evaluations - done) / seconds
        remaining = (self.budget - stats.evaluations) / rate if rate > 0 else math.inf
        prefix = f"{self.job}  " if self.job else ""
        self.stream.write(
            f"{prefix}gen {stats.generation:>4}  evals {stats.evaluations:>6}/{self.budget}  {self._best_and_share(stats)} "
            f"(this generation {stats.n_feasible}/{len(report.evaluations)})  {rate:,.0f} evals/s  "
            f"elapsed {_clock(stats.elapsed)}  eta {_clock(remaining)}\n"
        )
        self.stream.flush()

    def _best_and_share(self, stats: GenerationStats) -> str:
        best = "-" if math.isnan(stats.best) else f"{stats.best:.6g}"
        simulations = f"  sims {stats.evaluations * self.scenarios}" if self.scenarios > 1 else ""
        return f"best {best}  feasible {self._feasible / max(stats.evaluations, 1):.0%}{simulations}"

    def _show_bar(self, evaluations: int, seconds: float, postfix: Callable[[], str]) -> None:
        """Draw the bar at ``evaluations``, ``seconds`` into this process's loop; ``postfix`` is
        made only when the bar is redrawn (at most five times a second)."""
        if self._bar is None:
            from tqdm import tqdm

            tqdm.monitor_interval = 0  # no monitor thread: the bar is redrawn from the loop's own calls
            done = self._start[0] if self._start else 0
            self._bar = tqdm(
                total=self.budget, initial=done, desc=f"{self.job}: " if self.job else "", file=self.stream,
                unit=" evals", bar_format=_BAR, miniters=1, mininterval=0, smoothing=0.1, leave=True, **_width(self.stream),
            )
            # The loop began before this first generation ended: time and rate count from its start.
            self._bar.start_t = self._bar.last_print_t = self._bar.start_t - seconds
        now, finished = time.monotonic(), evaluations >= self.budget
        if finished or now - self._drawn >= _REDRAW_EVERY:
            self._drawn = now
            self._bar.set_postfix_str(postfix(), refresh=False)
            self._bar.update(evaluations - self._bar.n)  # redraws: its own throttle is off (miniters=1, mininterval=0)
        if finished:
            self._bar.close()


def _width(stream: TextIO) -> dict[str, Any]:
    """Follow the terminal's width, or take 100 columns if it reports none (a pty nobody sized)."""
    try:
        sized = os.get_terminal_size(stream.fileno()).columns > 0
    except (OSError, ValueError, AttributeError):
        sized = False
    return {"dynamic_ncols": True} if sized else {"ncols": 100}


def _clock(seconds: float) -> str:
    """``[H:]MM:SS`` as tqdm writes it; ``?`` when unknown."""
    from tqdm import tqdm

    return tqdm.format_interval(seconds) if math.isfinite(seconds) else "?"
