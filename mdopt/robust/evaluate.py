"""``mdopt evaluate RUN_DIR --scenarios N --seed S``: a run's best, re-evaluated on held-out scenarios.

The honest check of robustness: the scenarios are drawn afresh from the system's scenario
space (with the run's ``robust.distributions``, if any) on a stream no run trains on, so a
robust run's best never saw them. Each is one task on the run's executor. Writes
``evaluate_seedS.csv`` (a row per scenario: its values, whether it finished, its objective) and
``evaluate_seedS.png`` (a histogram of the finished scenarios' objectives), and prints a table.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

import numpy as np

from ..errors import ConfigError, MdoptError
from ..interrupts import interruptible
from ..loop import candidate_seed
from ..outputs import atomic_write
from ..registry import registry
from ..scenarios import Scenario, ScenarioSpace
from ..sensitivity.source import RunSource, load_run
from ..system import Candidate, Outcome
from .settings import HELD_OUT, RobustSettings

DEFAULT_SCENARIOS = 100
DEFAULT_SEED = 12345


@dataclass(frozen=True)
class Result:
    """One held-out scenario and what the run's best did in it."""

    scenario: Scenario
    outcome: Outcome


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2, as every mdopt error
        raise ConfigError(message)


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mdopt evaluate", description=(__doc__ or "").split(": ", 1)[-1].splitlines()[0])
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run's directory (with config.yaml, best.yaml)")
    p.add_argument("overrides", nargs="*", metavar="OVERRIDE",
                   help="executor=NAME, executor.KEY=VALUE or num_workers=N (the run's own by default)")
    p.add_argument("--scenarios", type=int, default=DEFAULT_SCENARIOS, help=f"how many (default {DEFAULT_SCENARIOS})")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"of the held-out set (default {DEFAULT_SEED})")
    p.add_argument("--out", type=Path, default=None, help="output directory (default RUN_DIR)")
    return p


def scenario_space(source: RunSource) -> ScenarioSpace:
    """The run system's scenario space with the run's own distributions."""
    prepared = source.prepared
    space = prepared.setup.scenarios
    if space is None:
        raise ConfigError(f"system {prepared.system.name!r} declares no scenario space: nothing to evaluate over")
    settings = RobustSettings.from_config(prepared.config.get("robust"))
    return space.with_distributions(settings.distributions)


def held_out(space: ScenarioSpace, count: int, seed: int) -> tuple[Scenario, ...]:
    return space.draw(count, (HELD_OUT, seed))


def evaluate(source: RunSource, scenarios: tuple[Scenario, ...], seed: int) -> list[Result]:
    """The run's best in every scenario, each its own task on a fresh executor of the run's kind."""
    prepared = source.prepared
    config = prepared.config["executor"]
    executor = registry().executor(str(config["name"])).build(config, prepared.settings.num_workers)
    params = source.params if source.params is not None else source.space.decode(source.center)
    try:
        executor.start(prepared.setup.make_evaluator)
        for scenario in scenarios:
            executor.submit(Candidate(scenario.number, 0, params, candidate_seed(seed, scenario.number),
                                      scenario))
        return [Result(s, o) for s, o in zip(scenarios, executor.results(), strict=True)]
    finally:
        executor.close()


def write_csv(path: Path, space: ScenarioSpace, results: list[Result]) -> Path:
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(["scenario", "seed", *space.names, "finished", "objective", "reason"])
    for r in results:
        writer.writerow([r.scenario.number, r.scenario.seed, *(v for _, v in r.scenario.values),
                         "true" if r.outcome.feasible else "false", r.outcome.objective, r.outcome.reason])
    atomic_write(path, text.getvalue().encode("utf-8"))
    return path


def finished_objectives(results: list[Result]) -> np.ndarray:
    return np.array([r.outcome.objective for r in results if r.outcome.feasible and math.isfinite(r.outcome.objective)])


def table(source: RunSource, results: list[Result]) -> list[str]:
    """The command's printed summary: success rate and the spread of the finished scenarios' objectives."""
    done = finished_objectives(results)
    lines = [f"mdopt evaluate: {source.run_dir}, best objective {source.objective:.6g} as the run recorded it",
             f"  scenarios      {len(results)}",
             f"  success rate   {len(done) / len(results):.1%} ({len(done)} finished)"]
    if done.size:
        for name, value in (("mean", done.mean()), ("std", done.std()), ("min", done.min()),
                            ("median", np.median(done)), ("p95", np.percentile(done, 95)), ("max", done.max())):
            lines.append(f"  {name:<14} {value:.6g}")
    reasons: dict[str, int] = {}
    for r in results:
        if not r.outcome.feasible:
            reasons[r.outcome.reason] = reasons.get(r.outcome.reason, 0) + 1
    lines += [f"  not finished   {count} x {reason}" for reason, count in sorted(reasons.items())]
    return lines


def histogram(path: Path, results: list[Result], title: str, label: str, nominal: float) -> Path:
    """The finished scenarios' objectives, with their median and the run's own (nominal) value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    done = finished_objectives(results)
    figure, axes = plt.subplots(figsize=(7, 4), dpi=110)
    if done.size:
        axes.hist(done, bins=min(30, max(5, done.size // 3)), color="#3b75af", edgecolor="white")
        axes.axvline(float(np.median(done)), color="#222222", linestyle="--", linewidth=1, label="median")
        axes.axvline(nominal, color="#c0392b", linestyle=":", linewidth=1.5, label="the run's best, as recorded")
        axes.legend(loc="upper right", fontsize=8)
        axes.yaxis.set_major_locator(MaxNLocator(integer=True))
    else:
        axes.text(0.5, 0.5, "no scenario finished", ha="center", va="center", transform=axes.transAxes)
    axes.set_xlabel(label)
    axes.set_ylabel("scenarios")
    axes.set_title(f"{title}\n{len(done)} of {len(results)} scenarios finished ({len(done) / len(results):.0%})",
                   fontsize=10)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


def main(argv: list[str]) -> int:
    from ..cli import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE

    try:
        arguments = parser().parse_intermixed_args(argv)
        if arguments.scenarios < 1:
            raise ConfigError(f"--scenarios must be at least 1, got {arguments.scenarios}")
        if arguments.seed < 0:
            raise ConfigError(f"--seed must be a non-negative integer, got {arguments.seed}")
        source = load_run(arguments.run_dir, arguments.overrides)
        space = scenario_space(source)
        out = arguments.out or arguments.run_dir
        out.mkdir(parents=True, exist_ok=True)
        with interruptible():
            results = evaluate(source, held_out(space, arguments.scenarios, arguments.seed), arguments.seed)
        stem = f"evaluate_seed{arguments.seed}"
        written = [write_csv(out / f"{stem}.csv", space, results)]
        title = f"{source.prepared.system.name}: best of {source.run_dir.name} on held-out scenarios (seed {arguments.seed})"
        written.append(histogram(out / f"{stem}.png", results, title, source.prepared.setup.objective_label,
                                 source.objective))
    except MdoptError as error:
        print(f"mdopt: error: {error}", file=sys.stderr)
        return EXIT_USAGE if isinstance(error, ConfigError) else EXIT_FAILED
    except KeyboardInterrupt:
        print("mdopt: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    print("\n".join([*table(source, results), *(f"  wrote {p}" for p in written)]))
    return 0
