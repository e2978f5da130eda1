"""One optimisation run from a composed config: testable without Hydra's command line.

``prepare`` turns the config into typed parts and validates everything it can before any
process starts, so the CLI can check every job of a sweep up front. ``run`` wires the parts
together, runs the loop, and always closes the executor and the tracker.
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .checkpoint import Checkpoint, Checkpointer, differences, fingerprint
from .checkpoint import load as load_checkpoint
from .errors import ConfigError, ResumeError
from .loop import Evaluation, LoopSettings, LoopState, OptimisationLoop
from .optimizers.base import OptimizerSpec
from .outputs import BEST, HISTORY, BestWriter, HistoryWriter, atomic_write, best_document
from .progress import Progress
from .registry import registry
from .space import SearchSpace
from .stats import GenerationStats
from .system import BestResult, System, SystemSetup
from .threads import one_native_thread
from .tracking.base import RunInfo

CONFIG = "config.yaml"
CONVERGENCE = "convergence.png"
_TOP_LEVEL = {
    "system", "optimizer", "executor", "tracking", "budget", "num_workers", "seed", "penalty",
    "max_failure_rate", "progress", "space", "resume", "checkpoint_interval",
}
_PROGRESS = ("auto", "live", "plain", "none")


@dataclass(frozen=True)
class Prepared:
    """A validated run: the system set up, the space narrowed, the settings typed."""

    config: dict[str, Any]
    system: System
    setup: SystemSetup
    space: SearchSpace
    optimizer: OptimizerSpec
    settings: LoopSettings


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


def _section(config: Mapping[str, Any], key: str) -> dict[str, Any]:
    value = config.get(key)
    if not isinstance(value, Mapping):
        raise ConfigError(f"config group {key!r} is missing or not a table")
    return dict(value)


def prepare(config: Mapping[str, Any]) -> Prepared:
    """Validate a plain, resolved config and set up its system; nothing is started."""
    config = dict(config)
    unknown = set(config) - _TOP_LEVEL - {"hydra"}
    plugin_groups = {k for k in unknown if isinstance(config[k], Mapping)}  # a system's own groups (track...)
    if unknown - plugin_groups:
        raise ConfigError(f"unknown setting(s) {', '.join(sorted(unknown - plugin_groups))}")
    plugins = registry()
    system = plugins.system(str(_section(config, "system").get("name")))
    optimizer = OptimizerSpec.from_config(_section(config, "optimizer"))
    backend = plugins.optimizer_backend(optimizer.backend)
    plugins.executor(str(_section(config, "executor").get("name")))
    plugins.tracker(str(_section(config, "tracking").get("name")))
    interval = config.get("checkpoint_interval", 1.0)
    if isinstance(interval, bool) or not isinstance(interval, (int, float)) or not 0 <= interval < math.inf:
        raise ConfigError(f"checkpoint_interval must be a number of seconds >= 0, got {interval!r}")
    if config.get("progress") not in _PROGRESS:
        raise ConfigError(f"unknown progress mode {config.get('progress')!r}; choose one of: {', '.join(_PROGRESS)}")
    settings = LoopSettings(
        budget=config.get("budget"),  # type: ignore[arg-type]  # validated by LoopSettings
        num_workers=config.get("num_workers"),  # type: ignore[arg-type]
        seed=config.get("seed"),  # type: ignore[arg-type]
        penalty=config.get("penalty", 99999.0),  # type: ignore[arg-type]
        max_failure_rate=config.get("max_failure_rate", 0.5),  # type: ignore[arg-type]
    )
    setup = system.setup(config)
    freeze = _section(config, "space").get("freeze") or []
    if isinstance(freeze, str):
        freeze = [freeze]
    space = setup.space.freeze(list(freeze)) if freeze else setup.space
    # Building the optimiser once checks its name, popsize and options before any worker starts.
    backend.build(optimizer, space, settings.budget, settings.num_workers, settings.seed)
    return Prepared(config, system, setup, space, optimizer, settings)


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


def run(config: Mapping[str, Any], run_dir: Path, launch_dir: Path | None = None) -> RunResult:
    """Run one optimisation from a plain config, writing its outputs into ``run_dir``.

    With ``resume`` set in the config, continue the run in that directory instead, from its
    checkpoint. Ctrl-C stops after the generation in flight (status KILLED); a second one
    stops at once.
    """
    prepared = prepare(config)
    launch_dir = launch_dir or Path.cwd()
    resume = prepared.config.get("resume")
    run_dir = Path(resume) if resume else run_dir
    run_dir.mkdir(parents=True, exist_ok=True)
    plugins = registry()
    cfg, space, settings, setup = prepared.config, prepared.space, prepared.settings, prepared.setup
    public = {k: v for k, v in cfg.items() if k not in ("hydra", "resume")}
    run_fingerprint = fingerprint(public, space.describe(), _TOP_LEVEL)
    previous = _load_checkpoint(run_dir, run_fingerprint) if resume else None

    tracking = _section(cfg, "tracking")
    tracker = plugins.tracker(tracking["name"]).build(tracking, launch_dir)
    executor_settings = _section(cfg, "executor")
    executor = plugins.executor(executor_settings["name"]).build(executor_settings, settings.num_workers)
    if previous is not None:
        state = previous.state
    else:
        optimizer = plugins.optimizer_backend(prepared.optimizer.backend).build(
            prepared.optimizer, space, settings.budget, settings.num_workers, settings.seed
        )
        state = LoopState(optimizer=optimizer)
    atomic_write(run_dir / CONFIG, yaml.safe_dump(public, sort_keys=False).encode())
    identity = {"system": prepared.system.name, "optimizer": prepared.optimizer.name, "seed": settings.seed}
    history = HistoryWriter(run_dir / HISTORY, space, setup.metrics, keep=state.evaluations)
    best_writer = BestWriter(run_dir / BEST, space, identity)
    if state.best is not None:
        best_writer.write(state.best)
    checkpointer = Checkpointer(
        run_dir, run_fingerprint, tracker, history, float(cfg.get("checkpoint_interval", 1.0))
    )
    observers = [history, best_writer, tracker, Progress(settings.budget, str(cfg.get("progress", "auto"))),
                 checkpointer]
    status, loop_seconds = "FAILED", math.nan
    try:
        with _GracefulInterrupt() as interrupt:
            tracker.start(_run_info(prepared, public, run_dir, launch_dir, previous))
            if previous is not None:
                tracker.catch_up(state.stats)
            executor.start(setup.make_evaluator)
            with _steady_head():
                started = time.perf_counter()
                OptimisationLoop(space, executor, settings, observers).run(state, should_stop=interrupt.requested)
                loop_seconds = time.perf_counter() - started
            checkpointer.save(state)
            status = "KILLED" if state.evaluations < settings.budget else "FINISHED"
    except KeyboardInterrupt:
        status = "KILLED"
        raise
    finally:
        executor.close()
        state.optimizer.close()
        history.close()
        artifacts = _final_outputs(run_dir, prepared, state, identity)
        tracker.finish(status, artifacts)
    return RunResult(
        run_dir=run_dir,
        space=space,
        best=state.best,
        evaluations=state.evaluations,
        generations=state.generation,
        stats=tuple(state.stats),
        tracker_run_id=tracker.run_id,
        tracker_location=tracker.location,
        status=status,
        loop_seconds=loop_seconds,
    )


@contextmanager
def _steady_head() -> Iterator[None]:
    """The head process during the loop, entered after every import and set-up.

    One native thread (``mdopt/threads.py``), and the set-up's objects (modules, config,
    plugins: a quarter of a million) frozen out of the garbage collector, which otherwise
    scans them at every full collection: about 5 % of a fast loop, as Nevergrad's
    parameters make many short-lived cycles.
    """
    gc.collect()
    gc.freeze()
    try:
        with one_native_thread():
            yield
    finally:
        gc.unfreeze()


def _load_checkpoint(run_dir: Path, expected: dict[str, Any]) -> Checkpoint:
    previous = load_checkpoint(run_dir)
    changed = differences(previous.fingerprint, expected)
    if changed:
        shown = "; ".join(changed[:8]) + (f"; and {len(changed) - 8} more" if len(changed) > 8 else "")
        raise ResumeError(f"cannot resume {run_dir}: the system or search space changed: {shown}")
    return previous


def _run_info(
    prepared: Prepared, public: dict[str, Any], run_dir: Path, launch_dir: Path, previous: Checkpoint | None
) -> RunInfo:
    from . import __version__

    name, settings = prepared.system.name, prepared.settings
    tags = {
        "system": name, "optimizer": prepared.optimizer.name, "seed": str(settings.seed),
        "executor": str(public["executor"]["name"]), "mdopt.version": __version__,
        "run_dir": str(run_dir.resolve()),
    }
    commit = git_commit(launch_dir)
    if commit:
        tags["mlflow.source.git.commit"] = commit
    return RunInfo(
        experiment=str(public["tracking"].get("experiment") or name),
        run_name=run_dir.name,
        params=flatten(public),
        tags=tags,
        resume_id=previous.tracker_run_id if previous else None,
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


def _final_outputs(run_dir: Path, prepared: Prepared, state: LoopState, identity: dict[str, Any]) -> list[Path]:
    """Write what is only known at the end, and list every file worth keeping as an artifact."""
    artifacts = [run_dir / HISTORY, run_dir / CONFIG]
    if state.best is None:
        document = {**identity, "objective": None, "feasible": False,
                    "note": f"no feasible candidate in {state.evaluations} evaluations"}
        atomic_write(run_dir / BEST, yaml.safe_dump(document, sort_keys=False).encode())
    artifacts.append(run_dir / BEST)
    if state.stats:
        from .plot import convergence_plot

        title = f"{prepared.system.name} · {prepared.optimizer.name} · seed {prepared.settings.seed}"
        artifacts.append(convergence_plot(state.stats, run_dir / CONVERGENCE, title, prepared.setup.objective_label))
    if state.best is not None and prepared.setup.artifacts is not None:
        best = BestResult(state.best.candidate, state.best.outcome)
        artifacts.extend(Path(p) for p in prepared.setup.artifacts(best, str(run_dir)))
    return artifacts


def summary(result: RunResult) -> str:
    """A short human summary: best objective, best parameters by subspace, where the outputs are."""
    lines = [f"mdopt: {result.status.lower()} after {result.evaluations} evaluations in {result.generations} generations"]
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


