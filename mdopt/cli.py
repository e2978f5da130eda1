"""The ``mdopt`` command: a thin Hydra wrapper around :func:`mdopt.run.run`.

Before Hydra starts, every job the command line describes (one, or each of a ``-m`` sweep)
is composed and prepared, so a bad system, optimiser, group option or value is reported
in one line with the valid choices and a non-zero exit, before any run begins. So are the
rules of ``resume=`` (:mod:`mdopt.resume`), and then the run's directory is made, one of
its own (:mod:`mdopt.rundir`), so that Hydra writes nowhere for a run refused. Each job
then runs with what was prepared for it: its system is set up and its optimiser built once.
"""

from __future__ import annotations

import atexit
import gc
import json
import math
import re
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import rundir
from . import resume as resuming
from .errors import ConfigError, MdoptError
from .sweep_summary import JobSummary, job_label, table

if TYPE_CHECKING:
    from .records import OptimizerBackend
    from .run import Prepared

CONFIG_MODULE = "mdopt.conf"
CONFIG_NAME = "config"
EXIT_USAGE = 2
EXIT_FAILED = 1
EXIT_INTERRUPTED = 130
# Hydra flags that take a value as the next argument.
_FLAGS_WITH_VALUE = {"--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd", "--package", "-p",
                     "--experimental-rerun"}
_MULTIRUN = {"-m", "--multirun"}
#: The jobs validated before Hydra started, by their config, for the Hydra task to run.
_PREPARED: dict[str, Prepared] = {}


def register_search_path() -> None:
    """Make sure Hydra knows the plugins' config packages.

    Hydra finds search-path plugins by scanning the ``hydra_plugins`` namespace package,
    which an editable install hides from it; registering the class here covers that case,
    and Hydra ignores the second registration when its scan found it too.
    """
    from hydra.core.plugins import Plugins

    from hydra_plugins.mdopt_searchpath import MdoptSearchPathPlugin

    Plugins.instance().register(MdoptSearchPathPlugin)


def _fail(message: str, code: int = EXIT_USAGE) -> None:
    print(f"mdopt: error: {message}", file=sys.stderr)
    sys.exit(code)


def split_arguments(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """Separate Hydra's flags from the overrides."""
    flags: list[str] = []
    overrides: list[str] = []
    arguments = iter(argv)
    for argument in arguments:
        if argument.startswith("-"):
            flags.append(argument)
            if argument in _FLAGS_WITH_VALUE:
                flags.append(next(arguments, ""))
        else:
            overrides.append(argument)
    return flags, overrides


def addable(argument: str) -> str:
    """``constraints.NAME.upper=X`` and ``robust.distributions.NAME=...`` as Hydra's ``++`` (add or
    override): those tables start empty, and their keys are names no config can list in advance."""
    return f"++{argument}" if argument.startswith(("constraints.", "robust.distributions.")) else argument


# -- validation before Hydra runs -------------------------------------------------------------


def _group_options(group: str) -> list[str]:
    from hydra.core.global_hydra import GlobalHydra

    return sorted(GlobalHydra.instance().config_loader().get_group_options(group))


def _explain(error: Exception, overrides: Sequence[str]) -> str:
    """Turn a Hydra composition error into one line with the valid choices."""
    text = str(error)
    missing = re.search(r"Could not find '([^']+)/([^'/]+)'", text)
    if missing:
        group, option = missing.groups()
        return f"unknown {group} {option!r}; choose one of: {', '.join(_group_options(group))}"
    mandatory = re.search(r"You must specify '([^']+)'", text)
    if mandatory:
        group = mandatory.group(1)
        return f"no {group} chosen; add {group}=NAME with NAME one of: {', '.join(_group_options(group))}"
    unknown_key = re.search(r"Could not override '([^']+)'", text) or re.search(r"Key '([^']+)' is not in struct", text)
    if unknown_key:
        key = unknown_key.group(1)
        override = next((o for o in overrides if o.split("=")[0].lstrip("+~") == key), None)
        return f"unknown setting {key!r}" + (f" in {override!r}" if override else "") + _setting_hint(key, overrides)
    first = next((line.strip() for line in text.splitlines() if line.strip()), type(error).__name__)
    return first


def _setting_hint(key: str, overrides: Sequence[str]) -> str:
    """Name the keys that do exist where ``key`` was looked for."""
    from hydra import compose
    from omegaconf import OmegaConf

    others = [o for o in overrides if o.split("=")[0].lstrip("+~") != key]
    try:
        node = compose(config_name=CONFIG_NAME, overrides=others)
    except Exception:  # another override is bad too; it will be reported on its own
        return ""
    parts = key.split(".")
    for depth in range(len(parts) - 1, -1, -1):
        parent = OmegaConf.select(node, ".".join(parts[:depth])) if depth else node
        if OmegaConf.is_dict(parent):
            where = ".".join(parts[:depth]) or "the top level"
            return f"; {where} has: {', '.join(str(k) for k in parent if k != 'hydra')}"
    return ""


def _sweep_params(parsed: list[Any]) -> list[str]:
    """The sweep an experiment config declares (``hydra.sweeper.params``) as overrides, to go
    before the command line's own, which win, as in Hydra's basic sweeper."""
    from hydra import compose
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    single = [o.input_line for o in parsed if not o.is_sweep_override()]
    try:
        cfg = compose(config_name=CONFIG_NAME, overrides=single, return_hydra_config=True)
    except (HydraException, OmegaConfBaseException) as error:
        raise ConfigError(_explain(error, single)) from None
    params = OmegaConf.select(cfg, "hydra.sweeper.params", default=None) or {}
    return [f"{key}={value}" for key, value in params.items()]


def _jobs(overrides: list[str], multirun: bool) -> list[list[str]]:
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import OverrideParseException

    parser = OverridesParser.create()
    try:
        parsed = parser.parse_overrides(overrides)
        if multirun:
            parsed = parser.parse_overrides(_sweep_params(parsed)) + parsed
    except OverrideParseException as error:
        raise ConfigError(f"cannot read override: {str(error).splitlines()[0]}") from None
    sweeps = [o.input_line for o in parsed if o.is_sweep_override()]
    if sweeps and not multirun:
        raise ConfigError(f"{sweeps[0]!r} lists several values; add -m to run one job for each")
    if not multirun:
        return [overrides]
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


def _job_key(config: Mapping[str, Any]) -> str:
    return json.dumps(config, sort_keys=True, default=str)


def _compose(overrides: Sequence[str]) -> dict[str, Any]:
    """One job's config as plain containers; inside ``initialize_config_module``."""
    from hydra import compose
    from hydra.errors import HydraException
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        cfg = compose(config_name=CONFIG_NAME, overrides=list(overrides))
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    except (HydraException, OmegaConfBaseException) as error:
        raise ConfigError(_explain(error, overrides)) from None


def compose_config(overrides: Sequence[str]) -> dict[str, Any]:
    """The run config ``mdopt OVERRIDES...`` would run, as plain containers, for a plugin's command.

    A bad override raises :class:`~mdopt.ConfigError` with the one-line explanation the
    command gives (the unknown option and the valid ones).
    """
    from hydra import initialize_config_module

    register_search_path()
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        return _compose([addable(o) for o in overrides])


def validate(overrides: list[str], multirun: bool) -> int:
    """Compose and prepare every job, keeping each for its run, and check a resume's rules;
    raise an MdoptError explaining the first bad one.

    The first job's workers are launched as it is prepared, so they start up while the head
    goes on (its optimiser's import, the other jobs, Hydra); if a job is bad, they are stopped.
    """
    from hydra import initialize_config_module

    from .run import prepare, previous_run

    try:
        with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
            jobs = _jobs(overrides, multirun)
            for number, job in enumerate(jobs):
                config = _compose(job)
                _PREPARED[_job_key(config)] = prepared = prepare(config, launch=number == 0)
                previous_run(prepared)  # a resume's rules, checked before Hydra writes anything
    except BaseException:
        _close_prepared()
        raise
    return len(jobs)


def _close_prepared() -> None:
    """Stop the workers launched for the validated jobs and forget the jobs; after a second Ctrl-C
    meanwhile the rest are left, to end with the head's pipes."""
    try:
        for prepared in _PREPARED.values():
            prepared.executor.close()
    except KeyboardInterrupt:
        pass
    finally:
        _PREPARED.clear()


def _own_directory(overrides: list[str], multirun: bool) -> str:
    """The override that gives the run (or the sweep) the directory made for it alone."""
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        planned = compose(config_name=CONFIG_NAME, overrides=_jobs(overrides, multirun)[0], return_hydra_config=True)
        path = Path(str(OmegaConf.select(planned, key)))
    named = any(o.split("=", 1)[0] == key for o in overrides)
    made = rundir.ensure(path) if named else rundir.claim(path)
    quoted = str(made).replace("'", "\\'")
    return f"{key}='{quoted}'"


# -- help -----------------------------------------------------------------------------------


def help_text() -> str:
    from hydra import initialize_config_module

    from .registry import registry

    plugins = registry()
    lines = [
        "mdopt: gradient-free multi-domain optimisation of autonomous systems",
        "",
        "usage: mdopt system=NAME [group=option ...] [key=value ...]",
        "       mdopt -m system=NAME optimizer=cma,pso seed=0,1,2     (a sweep: one job per combination)",
        "       mdopt resume=RUN_DIR [budget=N]                      (continue a run; only a larger budget may change)",
        "       mdopt COMMAND ...                                    (a plugin's command)",
        "",
        "systems:",
        *(f"  {name:<16} {s.summary}" for name, s in sorted(plugins.systems.items())),
    ]
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        lines += ["", "optimizers (optimizer=NAME):", "  " + ", ".join(_group_options("optimizer"))]
        lines += ["", "optimizer backends (optimizer.backend=NAME optimizer.name=OPTIMISER):",
                  *(f"  {n:<16} {b.summary}: {_some(_marked(b))}" for n, b in sorted(plugins.optimizer_backends.items()))]
        lines += ["", "executors:", *(f"  {n:<16} {e.summary}" for n, e in sorted(plugins.executors.items()))]
        lines += ["", "trackers (tracking=NAME):",
                  *(f"  {n:<16} {t.summary}" for n, t in sorted(plugins.trackers.items()))]
        lines += ["", "experiments of the paper (mdopt -m +experiment=NAME; docs/analysis.md):",
                  "  " + ", ".join(_group_options("experiment"))]
        groups = [g for g in _all_groups()
                  if g not in ("system", "optimizer", "executor", "tracking", "experiment", "hydra")]
        if groups:
            lines += ["", "other config groups (from plugins):",
                      *(f"  {g:<16} {', '.join(_group_options(g))}" for g in groups)]
    if plugins.commands:
        lines += ["", "commands:", *(f"  {n:<16} {c.summary}" for n, c in sorted(plugins.commands.items()))]
    lines += [
        "",
        "settings: budget=N num_workers=N seed=N penalty=X space.freeze=[physical,decision,control]",
        "          objectives=[objective,METRIC,METRIC:maximize] constraints.METRIC.upper=X constraints.METRIC.lower=X",
        "          system.params.NAME.lower=X system.params.NAME.upper=X system.params.NAME.init=X",
        "          robust.scenarios=K robust.aggregate=mean|cvar|worst robust.min_success=X "
        "robust.distributions.NAME=... (docs/robust.md)",
        "Hydra's own flags work too: --cfg job (show the composed config), --hydra-help, -m.",
        "resume= loads RUN_DIR/checkpoint.pkl, a pickle: resume only runs you trust.",
    ]
    return "\n".join(lines)


def _marked(backend: OptimizerBackend) -> list[str]:
    """A backend's optimiser names, those that need several objectives marked so."""
    return [f"{n} (multi-objective)" if n in backend.multi_objective_only else n for n in backend.names()]


def _some(names: list[str], shown: int = 8) -> str:
    return ", ".join(names) if len(names) <= shown else f"{len(names)} names"


def _all_groups() -> list[str]:
    from hydra.core.global_hydra import GlobalHydra

    return sorted(GlobalHydra.instance().config_loader().list_groups(""))


# -- the Hydra task -------------------------------------------------------------------------


@dataclass
class _Sweep:
    """The jobs of this command's sweep: how many were validated, and each one's summary once it ended."""

    total: int | None = None
    finished: list[JobSummary] = field(default_factory=list)


_SWEEP = _Sweep()


def _task(cfg: Any) -> float | None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode
    from hydra.utils import get_original_cwd
    from omegaconf import OmegaConf

    from .run import run, summary

    config = OmegaConf.to_container(cfg, resolve=True)
    hydra_config = HydraConfig.get()
    run_dir = Path(hydra_config.runtime.output_dir)
    prepared = _PREPARED.pop(_job_key(config), None)  # type: ignore[arg-type]
    number = hydra_config.job.num if hydra_config.mode == RunMode.MULTIRUN else None
    job = "" if number is None else job_label(number, _SWEEP.total) if _SWEEP.total else f"job {number + 1}"
    started = time.monotonic()
    try:
        result = run(config, run_dir, launch_dir=Path(get_original_cwd()), prepared=prepared,  # type: ignore[arg-type]
                     job=job)
    except MdoptError as error:
        _fail(str(error), EXIT_FAILED)
    except KeyboardInterrupt:
        print(f"mdopt: interrupted; outputs so far are in {run_dir}", file=sys.stderr)
        sys.exit(EXIT_INTERRUPTED)
    print(summary(result))
    if number is not None:
        feasible = sum(s.n_feasible for s in result.stats) / result.evaluations if result.evaluations else math.nan
        _SWEEP.finished.append(JobSummary(
            number, tuple(hydra_config.overrides.task), result.best.outcome.objective if result.best else None,
            feasible, time.monotonic() - started, result.run_dir, result.status,
        ))
    if result.status == "KILLED":  # stopped by Ctrl-C after the generation in flight
        print(f"mdopt: interrupted; resume with resume={result.run_dir}", file=sys.stderr)
        sys.exit(EXIT_INTERRUPTED)
    # Returning the objective lets Hydra sweepers (Optuna's, say) optimise over runs.
    return result.best.outcome.objective if result.best else None


#: Young collections between two full ones in the command's process (Python's default is 10).
FULL_COLLECTION_EVERY = 100


def main(argv: Sequence[str] | None = None) -> None:
    """The ``mdopt`` command. A Ctrl-C before a run has begun (its validation, Hydra's set-up,
    between a sweep's jobs) ends it with one line and exit code 130; one during a run is the
    run's to handle (:func:`_task`).

    While it runs, the garbage collector goes over the whole heap ten times less often. The
    command makes long-lived objects by the hundred thousand (its imports, MLflow's among them in
    the tracker's thread as the loop starts) and few short-lived cycles that outlive a young
    collection; at Python's default, full collections of the growing heap took about 1 s of the
    head's CPU in the race car's headline run, and at this setting none over 10 ms is left
    (docs/benchmarks-log.md). Python 3.14's incremental collector ignores the setting. The
    thresholds are put back on return, for a caller whose process goes on.
    """
    thresholds = gc.get_threshold()
    gc.set_threshold(thresholds[0], thresholds[1], FULL_COLLECTION_EVERY)
    try:
        _main(argv)
    except KeyboardInterrupt:
        _close_prepared()
        print("mdopt: interrupted", file=sys.stderr)
        sys.exit(EXIT_INTERRUPTED)
    finally:
        gc.set_threshold(*thresholds)


def _main(argv: Sequence[str] | None) -> None:
    arguments = [addable(a) for a in (sys.argv[1:] if argv is None else argv)]
    register_search_path()
    try:
        if arguments and arguments[0] in ("-h", "--help"):
            print(help_text())
            return
        if arguments and not arguments[0].startswith("-") and "=" not in arguments[0]:
            from .registry import registry

            command = registry().command(arguments[0])
            if command is None:
                names = ", ".join(sorted(registry().commands)) or "(none installed)"
                _fail(f"unknown command {arguments[0]!r}; commands: {names}; or give overrides like system=NAME")
            sys.exit(command.main(arguments[1:]))  # type: ignore[union-attr]
        flags, overrides = split_arguments(arguments)
        resume = next((o.split("=", 1)[1] for o in overrides if o.startswith("resume=")), None)
        if resume not in (None, "", "null"):
            if any(flag in _MULTIRUN for flag in flags):
                raise ConfigError("resume= continues one run; drop -m")
            overrides = resuming.command_line(resuming.directory(resume), overrides)
            # Continue in the run's own directory, and leave its .hydra record of how it began as it is.
            arguments = [*flags, *overrides, f"hydra.run.dir={resume}", "hydra.output_subdir=null"]
        if all(flag in _MULTIRUN for flag in flags):  # other Hydra flags: let Hydra handle them as it does
            _SWEEP.total = validate(overrides, multirun=bool(flags))
            if resume in (None, "", "null"):
                arguments.append(_own_directory(overrides, multirun=bool(flags)))
            else:
                rundir.ensure(Path(resume))
    except MdoptError as error:
        _fail(str(error))
    import hydra

    sys.argv = [sys.argv[0], *arguments]
    # At the interpreter's exit, once the runs are over (their files closed, the tracker's runs ended), the
    # garbage collector would go over the whole heap again: half a million objects once MLflow, Nevergrad
    # and matplotlib are loaded, about a second of the race car's command. Frozen, they are skipped; the
    # other atexit handlers still run and modules are still torn down. (At exit only: a caller of main in a
    # process that goes on keeps its collector.)
    atexit.register(gc.freeze)
    hydra.main(version_base="1.3", config_path=f"pkg://{CONFIG_MODULE}", config_name=CONFIG_NAME)(_task)()
    if _SWEEP.finished:
        print(table(_SWEEP.finished, Path.cwd()))
