"""One optimisation run from a composed config: testable without Hydra's command line.

A run has three stages. :func:`prepare` turns the config into typed parts and validates
everything it can before any process starts (so the CLI can check every job of a sweep up
front): it sets up the system and builds the optimiser, once. :func:`open_run` makes the
run directory's writers, the tracker and the executor (or reloads a checkpoint, resuming);
:func:`drive` runs the loop; :func:`close_run` always closes what was opened and writes
what is only known at the end. :func:`run` does all three.
"""

from __future__ import annotations

import gc
import math
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from . import resume as resuming
from .checkpoint import Checkpoint, Checkpointer, fingerprint
from .errors import ConfigError, StorageError
from .executors.base import Executor
from .interrupts import deferred as deferred_interrupts
from .loop import Evaluation, LoopState, OptimisationLoop, Observer
from .judge import Judge
from .objectives import Goals
from .optimizers.base import Optimizer, OptimizerSpec
from .outputs import BEST, HISTORY, BestWriter, HistoryWriter, atomic_write, best_document
from .pareto_outputs import PARETO_CSV, ParetoWriter, pareto_plot
from .progress import Progress
from .registry import registry
from .resume import CONFIG
from .robust.fanout import ScenarioExecutor
from .robust.log import SCENARIOS, ScenarioLog
from .robust.settings import RobustPlan, plan as robust_plan
from .settings import RunSettings
from .space import SearchSpace
from .stats import GenerationStats
from .sweep import parent_run_id
from .system import BestResult, System, SystemSetup
from .threads import one_native_thread
from .tracking.base import RunInfo, Tracker
from .version import __version__

CONVERGENCE = "convergence.png"


@dataclass(frozen=True)
class Prepared:
    """A validated run: the system set up, the space narrowed, the settings typed, the optimiser built."""

    config: dict[str, Any]
    system: System
    setup: SystemSetup
    space: SearchSpace
    spec: OptimizerSpec
    settings: RunSettings
    #: Built by ``prepare`` (which checks its name, popsize and options so), used by a fresh run.
    optimizer: Optimizer
    #: Built by ``prepare`` (which checks its settings so), started by the run; its workers are
    #: starting already if ``prepare`` was asked to launch them.
    executor: Executor
    #: The run's objectives and constraints; None for one objective without constraints.
    goals: Goals | None = None
    #: ``robust.scenarios=K``: the scenarios every candidate is evaluated in; None for a nominal run.
    robust: RobustPlan | None = None


@dataclass(frozen=True)
class RunResult:
    run_dir: Path
    space: SearchSpace
    best: Evaluation | None
    evaluations: int
    generations: int
    stats: tuple[GenerationStats, ...]
    tracker_run_id: str | None
    tracker_location: str
    status: str
    #: Wall time of the generations themselves, without starting workers or the tracker.
    loop_seconds: float
    #: Simulations per candidate: K in a robust run, else 1.
    scenarios: int = 1


def prepare(config: Mapping[str, Any], *, launch: bool = False) -> Prepared:
    """Validate a plain, resolved config, set up its system and build its optimiser and executor.

    Nothing is started unless ``launch``: then the executor's workers start up (import, build
    their evaluators) on the other cores while this process imports and builds the optimiser
    (Nevergrad's import alone takes over a second), for a run that follows at once. If the
    config turns out bad after that, they are stopped before the error is raised.
    """
    config = dict(config)
    settings = RunSettings.from_config(config)
    plugins = registry()
    system = plugins.system(str(config["system"].get("name")))
    spec = OptimizerSpec.from_config(config["optimizer"])
    backend = plugins.optimizer_backend(spec.backend)
    executor_kind = plugins.executor(str(config["executor"].get("name")))
    # Building the executor (which starts nothing yet) checks its settings before any run directory exists.
    executor: Executor = executor_kind.build(config["executor"], settings.num_workers)
    tracker_kind = plugins.tracker(str(config["tracking"].get("name")))
    for kind, group in ((executor_kind, "executor"), (tracker_kind, "tracking")):
        if kind.check is not None:
            kind.check(config[group])  # a cluster or server it names answers, before any run directory exists
    setup = system.setup(config)
    robust = robust_plan(config, setup.scenarios, system.name, settings.seed)
    if robust is not None:  # its success rate and each scenario's objective are metrics of every candidate
        setup = replace(setup, metrics=(*setup.metrics, *robust.metric_names()))
        executor = ScenarioExecutor(executor, robust, settings.penalty, setup.metrics)
    if launch:
        executor.launch(setup.make_evaluator)
    try:
        space = setup.space.freeze(list(settings.freeze)) if settings.freeze else setup.space
        goals = Goals.from_settings(settings, setup.metrics)
        backend.check_objectives(spec.name, len(goals.objectives) if goals is not None else 1)
        if goals is not None and goals.multi and not backend.multi_objective:
            able = sorted(n for n, b in plugins.optimizer_backends.items() if b.multi_objective)
            raise ConfigError(f"optimizer backend {backend.name!r} optimises one objective; for objectives="
                              f"[{','.join(goals.names)}] use a backend that takes several: {', '.join(able)}")
        extra = {"goals": goals} if goals is not None and backend.multi_objective else {}
        optimizer = backend.build(spec, space, settings.budget, settings.num_workers, settings.seed, **extra)
    except BaseException:
        executor.close()
        raise
    return Prepared(config, system, setup, space, spec, settings, optimizer, executor, goals, robust)


def flatten(config: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested config as ``{"a.b": "value"}``, for tracker params."""
    flat: dict[str, str] = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten(value, f"{name}."))
        else:
            flat[name] = str(value)
    return flat


def git_commit(directory: Path) -> str | None:
    try:
        done = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=directory, capture_output=True, text=True, timeout=5, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip() or None if done.returncode == 0 else None


@dataclass
class OpenRun:
    """A run with its directory, writers, tracker and executor made, nothing started yet."""

    prepared: Prepared
    run_dir: Path
    launch_dir: Path
    public: dict[str, Any]
    previous: Checkpoint | None
    state: LoopState
    tracker: Tracker
    executor: Executor
    history: HistoryWriter
    best: BestWriter | ParetoWriter
    checkpointer: Checkpointer
    observers: list[Observer]
    status: str = "FAILED"
    loop_seconds: float = math.nan


def run(
    config: Mapping[str, Any], run_dir: Path, launch_dir: Path | None = None, prepared: Prepared | None = None,
    job: str = "",
) -> RunResult:
    """Run one optimisation from a plain config, writing its outputs into ``run_dir``.

    With ``resume`` set in the config, continue the run in that directory instead, from its
    checkpoint. Ctrl-C stops after the generation in flight (status KILLED); a second one
    stops at once. ``prepared``, if given, is ``prepare(config)`` done already (the CLI
    prepares every job of a sweep before the first starts). ``job`` is what the progress
    display calls the run in a sweep ("job 2/6").
    """
    opened = open_run(prepared or prepare(config, launch=True), run_dir, launch_dir or Path.cwd(), job)
    try:
        drive(opened)
    except KeyboardInterrupt:
        opened.status = "KILLED"
        raise
    finally:
        try:
            close_run(opened)
        finally:
            gc.unfreeze()  # frozen by drive as the loop started (_steady_head)
    state, tracker = opened.state, opened.tracker
    return RunResult(
        run_dir=opened.run_dir,
        space=opened.prepared.space,
        best=state.best,
        evaluations=state.evaluations,
        generations=state.generation,
        stats=tuple(state.stats),
        tracker_run_id=tracker.run_id,
        tracker_location=tracker.location,
        status=opened.status,
        loop_seconds=opened.loop_seconds,
        scenarios=opened.prepared.robust.count if opened.prepared.robust else 1,
    )


def open_run(prepared: Prepared, run_dir: Path, launch_dir: Path, job: str = "") -> OpenRun:
    """Make the run directory, its writers and the tracker, and launch the executor's workers (unless
    ``prepare`` did); reload the checkpoint if resuming. If anything fails, the workers are stopped."""
    executor = prepared.executor
    # Unless prepare launched them already (the CLI's first job, run()), the workers start up (import, build
    # their evaluators) while the head builds the tracker and the run's files; drive waits for them.
    executor.launch(prepared.setup.make_evaluator)
    try:
        return _open(prepared, run_dir, launch_dir, job)
    except BaseException:  # a checkpoint, a tracker or a file that cannot be made: the workers go too
        executor.close()
        raise


def _open(prepared: Prepared, run_dir: Path, launch_dir: Path, job: str) -> OpenRun:
    cfg, space, settings = prepared.config, prepared.space, prepared.settings
    previous = previous_run(prepared)
    run_dir = Path(settings.resume) if previous is not None else run_dir
    run_dir.mkdir(parents=True, exist_ok=True)
    public = _public(cfg)
    run_fingerprint = fingerprint(public, space.describe(), set(RunSettings.keys()))
    if previous is not None:
        prepared.optimizer.close()  # the checkpoint's optimiser carries on instead
    state = previous.state if previous is not None else LoopState(optimizer=prepared.optimizer)
    tracker = registry().tracker(cfg["tracking"]["name"]).build(cfg["tracking"], launch_dir)
    atomic_write(run_dir / CONFIG, yaml.safe_dump(public, sort_keys=False).encode())
    goals = prepared.goals
    constrained = [c.name for c in goals.constraints] if goals is not None else []
    history = HistoryWriter(run_dir / HISTORY, space, prepared.setup.metrics, keep=state.evaluations,
                            constraints=constrained)
    best_writer: BestWriter | ParetoWriter
    if goals is not None and goals.multi:
        best_writer = ParetoWriter(run_dir, space, goals, _identity(prepared), float(settings.checkpoint_interval))
        best_writer.write(state)
    else:
        best_writer = BestWriter(run_dir / BEST, space, _identity(prepared), float(settings.checkpoint_interval))
        if state.best is not None:
            best_writer.write(state.best)
    checkpointer = Checkpointer(run_dir, run_fingerprint, tracker, history, float(settings.checkpoint_interval))
    robust = prepared.robust
    progress = Progress(settings.budget, settings.progress, job=job, scenarios=robust.count if robust else 1)
    observers = [history, best_writer, tracker, progress, checkpointer]
    if robust is not None:
        observers.insert(1, ScenarioLog(run_dir / SCENARIOS, robust, state.generation))
    return OpenRun(prepared, run_dir, launch_dir, public, previous, state, tracker, prepared.executor, history,
                   best_writer, checkpointer, observers)


def drive(opened: OpenRun) -> None:
    """Start the tracker and the workers and run the loop until the budget is spent or Ctrl-C."""
    prepared, state, settings = opened.prepared, opened.state, opened.prepared.settings
    with _GracefulInterrupt() as interrupt:
        opened.tracker.start(_run_info(prepared, opened.public, opened.run_dir, opened.launch_dir, opened.previous))
        if opened.previous is not None:
            opened.tracker.catch_up(state.stats)
        opened.executor.start(prepared.setup.make_evaluator)
        goals = prepared.goals
        judge = None if goals is None else Judge(goals, settings.penalty, state.optimizer.takes_violations)
        loop = OptimisationLoop(prepared.space, opened.executor, settings, opened.observers, judge)
        with _steady_head():
            started = time.perf_counter()
            loop.run(state, should_stop=interrupt.requested)
            opened.loop_seconds = time.perf_counter() - started
        opened.tracker.opened()  # the last checkpoint names the tracker's run
        opened.checkpointer.save(state)
        opened.status = "KILLED" if state.evaluations < settings.budget else "FINISHED"


def close_run(opened: OpenRun) -> None:
    """Stop the workers and the optimiser, write the final outputs, close the tracker with the status.

    A Ctrl-C meanwhile waits until this is done (:mod:`mdopt.interrupts`); a full disk still
    ends the tracker's run, FAILED, with the files there are.
    """
    run_dir = opened.run_dir
    with deferred_interrupts():
        opened.executor.close()
        opened.state.optimizer.close()
        opened.history.close()
        try:
            opened.best.flush()
            artifacts = _final_outputs(run_dir, opened.prepared, opened.state)
        except OSError as error:
            opened.tracker.finish("FAILED", [p for p in (run_dir / HISTORY, run_dir / CONFIG) if p.exists()])
            raise StorageError.of(error, f"writing the last outputs in {run_dir}") from None
        opened.tracker.finish(opened.status, artifacts)


@contextmanager
def _steady_head() -> Iterator[None]:
    """The head process during the loop, entered after every import and set-up.

    One native thread (``mdopt/threads.py``), and the set-up's objects (modules, config,
    plugins: a quarter of a million) frozen out of the garbage collector, which otherwise
    scans them at every full collection: about 5 % of a fast loop, as Nevergrad's
    parameters make many short-lived cycles. They are frozen without a collection first:
    it would take the head 0.1 to 0.25 s while the workers wait for their first candidates.
    They stay frozen through the final outputs too (:func:`run` unfreezes them once the run
    is closed), which would otherwise begin with a full collection of the whole heap, 0.3 s
    of the race car's command on one core; the set-up's garbage (a few thousand objects) is
    collected after the run.
    """
    gc.freeze()
    with one_native_thread():
        yield


def _public(config: Mapping[str, Any]) -> dict[str, Any]:
    """The run's own settings, as ``config.yaml`` keeps them."""
    return {k: v for k, v in config.items() if k not in ("hydra", "resume")}


def previous_run(prepared: Prepared) -> Checkpoint | None:
    """The checkpoint a ``resume=`` run continues from, once the resume rules hold; None for a new run."""
    resume = prepared.settings.resume
    if not resume:
        return None
    public = _public(prepared.config)
    return resuming.checkpoint(Path(resume), public, fingerprint(public, prepared.space.describe(),
                                                                 set(RunSettings.keys())))


def _run_info(
    prepared: Prepared, public: dict[str, Any], run_dir: Path, launch_dir: Path, previous: Checkpoint | None
) -> RunInfo:
    name, settings = prepared.system.name, prepared.settings
    tags = {
        "system": name, "optimizer": prepared.spec.name, "seed": str(settings.seed),
        "executor": str(public["executor"]["name"]), "mdopt.version": __version__,
        "run_dir": str(run_dir.resolve()),
    }
    commit = git_commit(launch_dir)
    if commit:
        tags["mlflow.source.git.commit"] = commit
    if settings.experiment_name:
        tags["experiment"] = settings.experiment_name
    parent = parent_run_id(run_dir)
    if parent:
        tags["mlflow.parentRunId"] = parent
    return RunInfo(
        experiment=str(public["tracking"].get("experiment") or name),
        run_name=run_dir.name,
        params=flatten(public),
        tags=tags,
        resume_id=previous.tracker_run_id if previous else None,
        resuming=previous is not None,
    )


class _GracefulInterrupt:
    """The first Ctrl-C asks the loop to stop after the generation in flight; the second stops at once."""

    def __init__(self) -> None:
        self._asked = False
        self._previous: Any = None

    def requested(self) -> bool:
        return self._asked

    def _handle(self, signum: int, frame: Any) -> None:
        if self._asked:
            raise KeyboardInterrupt
        self._asked = True
        print("mdopt: stopping after the generation in flight (Ctrl-C again to stop now)", file=sys.stderr)

    def __enter__(self) -> "_GracefulInterrupt":
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


def _identity(prepared: Prepared) -> dict[str, Any]:
    """What best.yaml says the run was."""
    return {"system": prepared.system.name, "optimizer": prepared.spec.name, "seed": prepared.settings.seed}


def _final_outputs(run_dir: Path, prepared: Prepared, state: LoopState) -> list[Path]:
    """Write what is only known at the end, and list every file worth keeping as an artifact."""
    artifacts = [run_dir / HISTORY, run_dir / CONFIG] + ([run_dir / SCENARIOS] if prepared.robust else [])
    if state.best is None:
        document = {**_identity(prepared), "objective": None, "feasible": False,
                    "note": f"no feasible candidate in {state.evaluations} evaluations"}
        atomic_write(run_dir / BEST, yaml.safe_dump(document, sort_keys=False).encode())
    artifacts.append(run_dir / BEST)
    title = f"{prepared.system.name} · {prepared.spec.name} · seed {prepared.settings.seed}"
    if state.stats:
        from .plot import convergence_plot

        artifacts.append(convergence_plot(state.stats, run_dir / CONVERGENCE, title, prepared.setup.objective_label))
    goals = prepared.goals
    if goals is not None and goals.multi and state.stats:
        artifacts += [run_dir / PARETO_CSV, pareto_plot(run_dir, goals, title)]
    if state.best is not None and prepared.setup.artifacts is not None:
        best = BestResult(state.best.candidate, state.best.outcome)
        artifacts.extend(Path(p) for p in prepared.setup.artifacts(best, str(run_dir)))
    return artifacts


def summary(result: RunResult) -> str:
    """A short human summary: best objective, best parameters by subspace, where the outputs are."""
    lines = [f"mdopt: {result.status.lower()} after {result.evaluations} evaluations in {result.generations} generations"]
    if result.scenarios > 1:
        lines[0] += f" ({result.evaluations * result.scenarios} simulations: {result.scenarios} scenarios each)"
    if result.best is None:
        lines.append("  no feasible candidate found")
    else:
        best = result.best
        lines.append(f"  best objective {best.outcome.objective:.6g} (evaluation {best.candidate.index})")
        for subspace, values in best_document(result.space, best, {})["params"].items():
            shown = ", ".join(f"{k}={_short(v)}" for k, v in values.items())
            lines.append(f"  {subspace:<9} {shown}")
    lines.append(f"  outputs   {result.run_dir}")
    if result.tracker_run_id:
        lines.append(f"  tracking  {result.tracker_location} run {result.tracker_run_id}")
    return "\n".join(lines)


def _short(value: Any) -> str:
    if isinstance(value, list):
        return f"[{len(value)} values in {min(value):.3g}..{max(value):.3g}]"
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else str(value)
    return str(value)


