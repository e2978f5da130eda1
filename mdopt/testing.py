"""A conformance check for system plugins, to call from a plugin's own tests.

    from mdopt.testing import check_system
    from my_plugin.plugin import MY_SYSTEM

    def test_conformance():
        check_system(MY_SYSTEM, {"system": yaml.safe_load(open("conf/system/mine.yaml")), "seed": 0})

It checks what the core relies on: the setup returns a usable space and a picklable
factory, evaluators return well-formed outcomes that declare their metrics, results are
deterministic for a given candidate, and the plugin's config package holds its system file.
"""

from __future__ import annotations

import importlib.resources
import math
import pickle
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from .conditional import Conditional
from .loop import candidate_seed
from .optimizers.nevergrad_space import parametrization as nevergrad_parametrization
from .optimizers.nevergrad_space import unit_point
from .scenarios import ScenarioSpace
from .space import Params, SearchSpace
from .system import Candidate, Outcome, System, SystemSetup


class ConformanceError(AssertionError):
    """A system plugin breaks the contract; the message lists every problem found."""


def _same(a: Outcome, b: Outcome) -> bool:
    def equal(x: float, y: float) -> bool:
        return x == y or (math.isnan(x) and math.isnan(y))

    return (
        equal(a.objective, b.objective)
        and a.feasible == b.feasible
        and a.failed == b.failed
        and set(a.metrics) == set(b.metrics)
        and all(equal(a.metrics[k], b.metrics[k]) for k in a.metrics)
    )


def sample_params(space: SearchSpace, count: int, seed: int) -> list[Params]:
    """``count`` points drawn uniformly from the space's free parameters, the same for the same seed."""
    sampler = nevergrad_parametrization(space, seed)
    return [space.decode(unit_point(space, sampler.sample())) for _ in range(count)]


def every_option(space: SearchSpace) -> list[Params]:
    """The initial values with each other option of each free conditional chosen (its
    sub-parameters at their initial values)."""
    initial = space.initial()
    variants = []
    for p in space.free:
        if not isinstance(p, Conditional):
            continue
        rest = {k: v for k, v in initial.values.items() if k not in p.initial_values()}
        for option in p.choices:
            if option != p.initial:
                chosen = {p.name: option, **{sub.name: sub.initial for sub in p.branches[option]}}
                variants.append(Params(rest | chosen, initial.subspaces))
    return variants


def _candidates(setup: SystemSetup, count: int, seed: int) -> list[Candidate]:
    # The initial point, then every option of every conditional parameter once, then random points.
    params = [setup.space.initial(), *every_option(setup.space), *sample_params(setup.space, count - 1, seed)]
    return [Candidate(index=i, generation=0, params=p, seed=candidate_seed(seed, i)) for i, p in enumerate(params)]


def check_system(system: System, config: Mapping[str, Any], evaluations: int = 8, deterministic: bool = True) -> None:
    """Raise :class:`ConformanceError` listing every way ``system`` breaks the plugin contract."""
    problems: list[str] = []
    if not isinstance(system, System):
        raise ConformanceError(f"expected an mdopt.System, got {type(system).__name__}")
    if not system.name or not system.name.isidentifier():
        problems.append(f"system name {system.name!r} should be a short identifier (it is typed as system=NAME)")
    if not system.summary:
        problems.append("the system has no one-line summary (mdopt --help shows it)")
    if system.config_package:
        try:
            found = importlib.resources.files(system.config_package).joinpath("system", f"{system.name}.yaml")
            if not found.is_file():
                problems.append(f"config package {system.config_package!r} has no system/{system.name}.yaml")
        except ModuleNotFoundError:
            problems.append(f"config package {system.config_package!r} cannot be imported")

    setup = system.setup(config)
    if not isinstance(setup, SystemSetup):
        raise ConformanceError(f"setup() returned {type(setup).__name__}, not a SystemSetup")
    if len(set(setup.metrics)) != len(setup.metrics) or not all(isinstance(m, str) for m in setup.metrics):
        problems.append(f"metric names must be unique strings, got {setup.metrics!r}")
    try:
        factory = pickle.loads(pickle.dumps(setup.make_evaluator))
    except Exception as error:
        raise ConformanceError(f"make_evaluator cannot be pickled for worker processes: {error}") from error

    evaluator = factory()
    twin = factory()
    for candidate in _candidates(setup, evaluations, int(config.get("seed", 0))):
        options = [f"{p.name}={candidate.params[p.name]}" for p in setup.space.parameters if isinstance(p, Conditional)]
        label = f"candidate {candidate.index}" + (f" ({', '.join(options)})" if options else "")
        try:
            candidate = pickle.loads(pickle.dumps(candidate))
        except Exception as error:
            problems.append(f"{label}: cannot be pickled: {error}")
            continue
        try:
            outcome = evaluator.evaluate(candidate)
        except Exception as error:  # reading a sub-parameter of an option not chosen, say
            problems.append(f"{label}: evaluate raised {type(error).__name__}: {error}")
            continue
        if not isinstance(outcome, Outcome):
            problems.append(f"{label}: evaluate returned {type(outcome).__name__}, not an Outcome")
            continue
        if outcome.feasible and not math.isfinite(outcome.objective):
            problems.append(f"{label}: feasible but its objective is {outcome.objective}")
        if outcome.penalty is not None and not math.isfinite(outcome.penalty):
            problems.append(f"{label}: penalty {outcome.penalty} is not finite")
        if not outcome.feasible and not outcome.reason:
            problems.append(f"{label}: infeasible without a reason")
        undeclared = set(outcome.metrics) - set(setup.metrics)
        if undeclared:
            problems.append(f"{label}: metrics not declared in SystemSetup.metrics: {', '.join(sorted(undeclared))}")
        if deterministic:
            again = evaluator.evaluate(candidate)
            fresh = twin.evaluate(candidate)
            if not (_same(outcome, again) and _same(outcome, fresh)):
                problems.append(f"{label}: the same candidate gave different outcomes")
    problems += _scenario_problems(setup, evaluator, twin, int(config.get("seed", 0)), deterministic)
    if problems:
        raise ConformanceError(f"system {system.name!r} breaks the plugin contract:\n- " + "\n- ".join(problems))


def _scenario_problems(setup: SystemSetup, evaluator: Any, twin: Any, seed: int, deterministic: bool) -> list[str]:
    """How a declared scenario space breaks the contract: its type, its draws, the evaluator's use of them."""
    space = setup.scenarios
    if space is None:
        return []
    if not isinstance(space, ScenarioSpace):
        return [f"SystemSetup.scenarios must be an mdopt.ScenarioSpace, got {type(space).__name__}"]
    problems: list[str] = []
    try:
        scenarios = space.draw(3, (seed,))
        if scenarios != space.draw(3, (seed,)):
            problems.append("the scenario space drew different scenarios from the same seed")
    except Exception as error:
        return [f"the scenario space cannot draw scenarios: {type(error).__name__}: {error}"]
    base = _candidates(setup, 1, seed)[0]
    for scenario in scenarios:
        label = f"scenario {scenario.number} ({', '.join(f'{k}={v!r}' for k, v in scenario.values)})"
        try:
            candidate = pickle.loads(pickle.dumps(replace(base, scenario=scenario)))
            outcome = evaluator.evaluate(candidate)
        except Exception as error:
            problems.append(f"{label}: evaluate raised {type(error).__name__}: {error}")
            continue
        if not isinstance(outcome, Outcome):
            problems.append(f"{label}: evaluate returned {type(outcome).__name__}, not an Outcome")
        elif deterministic and not (_same(outcome, evaluator.evaluate(candidate))
                                    and _same(outcome, twin.evaluate(candidate))):
            problems.append(f"{label}: the same candidate in the same scenario gave different outcomes")
    return problems


# -- a trivial system, for testing the core's seams and measuring its overhead ---------------


class QuadraticEvaluator:
    """Squared distance of every numeric parameter to 0.25 of its range: instant to evaluate.

    For failure-policy tests it can misbehave on chosen evaluation indices: raise, return
    NaN, hang for ``hang_seconds``, or send its own process SIGINT (a Ctrl-C, in the serial
    executor); ``sleep_seconds`` makes every evaluation take a while, to give a test time to
    kill a worker mid-run.
    """

    def __init__(
        self, *, raise_on: frozenset[int] = frozenset(), nan_on: frozenset[int] = frozenset(),
        hang_on: frozenset[int] = frozenset(), interrupt_on: frozenset[int] = frozenset(),
        hang_seconds: float = 60.0, sleep_seconds: float = 0.0, infeasible_above: float | None = None,
    ) -> None:
        self.raise_on, self.nan_on, self.hang_on, self.interrupt_on = raise_on, nan_on, hang_on, interrupt_on
        self.hang_seconds = hang_seconds
        self.sleep_seconds = sleep_seconds
        self.infeasible_above = infeasible_above

    def __call__(self) -> "QuadraticEvaluator":
        return self  # the instance is its own factory: it pickles by value into each worker

    def evaluate(self, candidate: Candidate) -> Outcome:
        import time

        index = candidate.index
        if index in self.raise_on:
            raise RuntimeError(f"deliberate failure on evaluation {index}")
        if index in self.hang_on:
            time.sleep(self.hang_seconds)
        if self.sleep_seconds:
            time.sleep(self.sleep_seconds)
        if index in self.interrupt_on:
            import os
            import signal

            os.kill(os.getpid(), signal.SIGINT)
        values = [v for name in candidate.params for v in _numbers(candidate.params[name])]
        objective = float(sum((v - 0.25) ** 2 for v in values))
        if index in self.nan_on:
            objective = math.nan
        if self.infeasible_above is not None and values and values[0] > self.infeasible_above:
            return Outcome.infeasible("first parameter above the limit", metrics={"distance": math.sqrt(objective)})
        return Outcome(objective, metrics={"distance": math.sqrt(objective)})


def _numbers(value: Any) -> list[float]:
    if isinstance(value, str):  # a choice's option: no number to score
        return []
    if isinstance(value, (int, float)):
        return [float(value)]
    try:
        return [float(v) for v in value]
    except TypeError:
        return []


def quadratic_system(name: str = "quadratic", evaluator: QuadraticEvaluator | None = None) -> System:
    """A :class:`System` over ``config['system']['params']`` with a :class:`QuadraticEvaluator`."""

    def setup(config: Mapping[str, Any]) -> SystemSetup:
        return SystemSetup(
            space=SearchSpace.from_table(config["system"]["params"]),
            make_evaluator=evaluator or QuadraticEvaluator(),
            metrics=("distance",),
        )

    return System(name=name, summary="a quadratic bowl, for tests and benchmarks", setup=setup)
