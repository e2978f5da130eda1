"""``mdopt sensitivity RUN_DIR [--method gaussian|sobol|morris] ...``: the command line of the studies."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import NoReturn

from ..cli import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE
from ..errors import ConfigError, MdoptError
from ..interrupts import interruptible
from ..objectives import Goals
from ..outputs import BEST
from ..settings import PROGRESS_MODES
from . import gaussian, indices
from .source import RunSource, load_run
from .trials import evaluate

#: The paper's seed for its perturbations (``--seed`` of benchmark/sensitivity.py).
DEFAULT_SEED = 12345
SUMMARY = "how fragile is a run's optimum: the paper's noise study, or SALib's Sobol'/Morris indices per domain"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2, as every mdopt error
        raise ConfigError(message)


def _scales(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"--scales takes numbers separated by commas, got {text!r}") from None


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="mdopt sensitivity", description=SUMMARY)
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run's directory (with config.yaml, best.yaml)")
    p.add_argument("overrides", nargs="*", metavar="OVERRIDE",
                   help="executor=NAME, executor.KEY=VALUE or num_workers=N (the run's own by default)")
    p.add_argument("--method", choices=("gaussian", *indices.METHODS), default="gaussian",
                   help="gaussian: noise around the optimum (default); sobol, morris: SALib over the whole box")
    p.add_argument("--scales", type=_scales, default=gaussian.DEFAULT_SCALES, metavar="S1,S2,...",
                   help="gaussian: noise standard deviations in the normalised space (default 13 from 1e-4 to 1e-1)")
    p.add_argument("--trials", type=int, default=gaussian.DEFAULT_TRIALS,
                   help=f"gaussian: perturbed copies per scale and subspace (default {gaussian.DEFAULT_TRIALS})")
    p.add_argument("--budget", type=int, default=indices.DEFAULT_BUDGET,
                   help=f"sobol, morris: most evaluations to spend (default {indices.DEFAULT_BUDGET})")
    p.add_argument("--groups", choices=indices.GROUPINGS, default="subspace",
                   help="sobol, morris: group coordinates by subspace (default) or by parameter")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"of the noise and samples (default {DEFAULT_SEED})")
    p.add_argument("--out", type=Path, default=None, help="output directory (default RUN_DIR/sensitivity)")
    p.add_argument("--progress", choices=PROGRESS_MODES, default=PROGRESS_MODES[0],
                   help="auto: a live line on a terminal, a line every 2 s otherwise")
    return p


def main(argv: list[str]) -> int:
    try:
        arguments = parser().parse_intermixed_args(argv)
        if arguments.seed < 0:
            raise ConfigError(f"--seed must be a non-negative integer, got {arguments.seed}")
        # The study's settings are checked before the run is reopened, which sets its system up.
        if arguments.method == "gaussian":
            study: gaussian.NoiseStudy | indices.GlobalStudy = gaussian.NoiseStudy(
                tuple(arguments.scales), arguments.trials, arguments.seed)
        else:
            study = indices.GlobalStudy(arguments.method, arguments.budget, arguments.groups, arguments.seed)
        source = load_run(arguments.run_dir, arguments.overrides)
        if source.prepared.goals is not None:
            print(f"mdopt sensitivity: note: {_goals_note(source.prepared.goals)}", file=sys.stderr)
        out = arguments.out or arguments.run_dir / "sensitivity"
        with interruptible():
            if isinstance(study, gaussian.NoiseStudy):
                written = _gaussian(source, study, out, arguments.progress)
            else:
                written = _global(source, study, out, arguments.progress)
    except MdoptError as error:
        print(f"mdopt: error: {error}", file=sys.stderr)
        return EXIT_USAGE if isinstance(error, ConfigError) else EXIT_FAILED
    except KeyboardInterrupt:
        print("mdopt: interrupted; run the same command again to resume the study", file=sys.stderr)
        return EXIT_INTERRUPTED
    print("\n".join(written))
    return 0


def _gaussian(source: RunSource, study: gaussian.NoiseStudy, out: Path, progress: str) -> list[str]:
    from .figures import noise_figure

    design = gaussian.design(study, source.space, source.center)
    trials = evaluate(source, design, out, "gaussian", study.seed, progress)
    rows = gaussian.summarise(study, source.space, trials)
    table = gaussian.write_table(rows, out / "sensitivity.csv")
    title = f"{source.prepared.system.name}: noise around the optimum ({study.trials} trials per point)"
    picture = noise_figure(rows, out / "sensitivity.png", title, source.prepared.setup.objective_label)
    names = list(dict.fromkeys(r.subspace for r in rows))
    metrics = {f"sensitivity/{name}/success_rate": [r.success_rate for r in rows if r.subspace == name]
               for name in names}
    return _finish(source, [table, picture], metrics, [_robustness(name, rows) for name in names])


def _global(source: RunSource, study: indices.GlobalStudy, out: Path, progress: str) -> list[str]:
    from .figures import index_figure

    design = indices.design(study, source.space)
    trials = evaluate(source, design, out, study.method, study.seed, progress)
    rows = indices.analyse(study, source.space, design.points, trials)
    table = indices.write_table(study.method, rows, out / f"{study.method}.csv")
    title = (f"{source.prepared.system.name}: {indices.TITLES[study.method]} of the loss\n"
             f"{len(trials)} evaluations, 95 % confidence intervals")
    picture = index_figure(study.method, rows, out / f"{study.method}.png", title)
    metrics = {f"{study.method}/{r['group']}/{key}": [r[key]] for r in rows for key in list(r)[1:]}
    shown = [f"  {r['group']:<10} " + "  ".join(f"{k} {v:.3g}" for k, v in list(r.items())[1:]) for r in rows]
    return _finish(source, [table, picture], metrics, shown)


def _finish(source: RunSource, files: list[Path], metrics: dict[str, list[float]], lines: list[str]) -> list[str]:
    from .record import log_to_run

    run_id = log_to_run(source, files, metrics)
    where = f"  logged to MLflow run {run_id}" if run_id else "  (not logged: the run has no MLflow run to add to)"
    optimum = f"mdopt sensitivity: {source.run_dir}, optimum {source.objective:.6g}"
    return [optimum, *lines, *(f"  wrote {f}" for f in files), where]


def _goals_note(goals: Goals) -> str:
    """What a study of a run with several objectives or constraints measures, in a line."""
    what = f"objectives [{','.join(goals.names)}]" if goals.multi else "one objective"
    bounds = f" and constraints on {', '.join(c.name for c in goals.constraints)}" if goals.constraints else ""
    unbounded = ", not the run's constraints" if goals.constraints else ""
    return (f"the run had {what}{bounds}; the study perturbs {BEST}'s best (by the first objective) and measures "
            f"the system's own objective and feasibility{unbounded}")


def _robustness(name: str, rows: list[gaussian.Row]) -> str:
    """How far the optimum survives noise in one subspace, in a line."""
    mine = [r for r in rows if r.subspace == name]
    safe = [r.sigma for r in mine[: next((i for i, r in enumerate(mine) if r.success_rate < 1), len(mine))]]
    reach = f"every trial feasible up to sigma {safe[-1]:.3g}" if safe else "infeasible trials at every sigma"
    last = mine[-1]
    median = "-" if math.isnan(last.objective_median) else f"{last.objective_median:.5g}"
    return f"  {name:<9} {reach}; at sigma {last.sigma:.3g}: {last.success_rate:.0%} feasible, median {median}"
