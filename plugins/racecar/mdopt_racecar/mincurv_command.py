"""``mdopt racecar-mincurv [OVERRIDES...]``: the minimum-curvature baseline on a track.

Composes the race car's config from the same overrides a run takes (``track=monza``,
``track.path=FILE``, ``system.speed_profile.a_lat=9``, ...), solves the iterated
minimum-curvature QP (:mod:`.mincurv`), puts the friction-limited speed profile on the
line, and drives it with LQR: with the default gains and, given ``--gains-from RUN_DIR``,
with the gains of that run's best candidate. Writes ``mincurv.csv`` (TUM raceline format),
``mincurv.yaml`` (times, the comparison table, solver and settings) and ``mincurv.png``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict, replace
from datetime import datetime
from importlib.metadata import version
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from mdopt import EXIT_INTERRUPTED, EXIT_USAGE, ConfigError, MdoptError, compose_config, interruptible

from .mincurv import MinCurvResult, MinCurvSettings, QPStep, optimise
from .mincurv_outputs import CSV, GAINS, PICTURE, YAML, RunGains, draw, lap_time, read_run_gains, table_rows
from .mincurv_outputs import write_tum_csv, write_yaml
from .raceline import RaceLine, RaceLineLimits
from .speed_profile import SpeedParams, speed_profile
from .track import DEFAULT_SPACING, Track

PROG = "mdopt racecar-mincurv"
LABELS = {
    "theoretical": "theoretical (friction profile)",
    "lqr_default": "LQR, default gains",
    "lqr_tuned": "LQR, gains of --gains-from",
}
_OPTIONS = {"width": float, "margin": float, "kappa_max": float, "step": float, "min_iterations": int,
            "max_iterations": int, "tolerance": float}


def compose(overrides: list[str]) -> dict[str, Any]:
    """The race car's config with LQR, composed from ``overrides`` as ``mdopt`` composes a run's."""
    chosen = [o for o in overrides if o.split("=")[0].lstrip("+~") in ("system", "controller")]
    if chosen:
        raise ConfigError(f"{chosen[0]!r}: racecar-mincurv always uses system=racecar and controller=lqr")
    return compose_config(["system=racecar", "controller=lqr", *overrides])


def friction_params(config: dict[str, Any]) -> SpeedParams:
    """The friction profile of the config's ``system.speed_profile``, at the fastest speeds the search allows."""
    from .system import RacecarSettings, speed_for

    settings = replace(RacecarSettings.from_config(config), speed_kind="friction")
    params = config["system"]["params"]
    return speed_for(settings, {"v_max": params["v_max"]["upper"], "v_min": params["v_min"]["lower"]})


def race_line(result: MinCurvResult, track: Track, speed: SpeedParams) -> RaceLine:
    """The settled line resampled as finely as the track, with its speed profile."""
    qp = result.line
    fine = Track.from_centerline(qp.cx, qp.cy, qp.w_right, qp.w_left, name=track.name, spacing=DEFAULT_SPACING)
    idx, _, offset = track.project(qp.cx, qp.cy)
    half = 0.5 * (track.w_right[idx] + track.w_left[idx])
    return RaceLine(px=fine.cx, py=fine.cy, ppsi=fine.cpsi, pkappa=fine.ckappa, ps=fine.cs,
                    pv=speed_profile(fine.ckappa, fine.spacing, speed), plength=fine.clength,
                    control_points=np.column_stack((qp.cx, qp.cy)), offsets=offset / half, track=track)


def drive(config: dict[str, Any], line: RaceLine, gains: dict[str, float]) -> float | str:
    """The configured laps of the line with LQR on the default car: their time, or what went wrong."""
    from .controllers import LQR
    from .picture import describe
    from .rollout import Rollout
    from .system import RacecarSettings

    settings = RacecarSettings.from_config(config)
    rollout = Rollout(line.track, profile=settings.sim_profile(), time_limit=settings.time_limit, laps=settings.laps)
    result = rollout.run(line, LQR(**gains))
    if result.finished and result.total_time is not None:
        return float(result.total_time)
    return describe(result)


def _progress(iteration: int, step: QPStep, shift: float) -> None:
    print(f"QP iteration {iteration}: largest shift {shift:.4f} m, linearisation error "
          f"{step.curvature_error:.4f} 1/m, solver {step.seconds:.2f} s", flush=True)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # One line, as every mdopt error, instead of argparse's usage block.
        self.exit(2, f"{PROG}: error: {message} (see {PROG} --help)\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="config overrides as for a run, e.g. track=monza system.laps=1")
    parser.add_argument("--out", type=Path, default=None, help="output directory (default outputs/mincurv/TRACK/TIME)")
    parser.add_argument("--gains-from", type=Path, default=None, metavar="RUN_DIR",
                        help="a racecar run with controller=lqr: drive with its best candidate's gains too")
    defaults = MinCurvSettings()
    for name, kind in _OPTIONS.items():
        parser.add_argument(f"--{name.replace('_', '-')}", type=kind, default=None,
                            help=f"QP setting (default {getattr(defaults, name):.4g})")
    return parser


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Solve, profile, drive and write everything; returns the document written to mincurv.yaml."""
    from .system import RacecarSettings

    qp = MinCurvSettings(**{k: getattr(args, k) for k in _OPTIONS if getattr(args, k) is not None})
    run_gains: RunGains | None = read_run_gains(args.gains_from) if args.gains_from else None
    config = compose(args.overrides)
    settings = RacecarSettings.from_config(config)
    speed = friction_params(config)
    track = settings.track.load()
    out = args.out or Path("outputs") / "mincurv" / track.name / datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    print(f"{track.name}: {track.clength:.1f} m; QP every {qp.step:g} m, car {qp.width:g} m + {qp.margin:g} m "
          f"margin each side, |kappa| <= {qp.kappa_max:.3f} 1/m", flush=True)
    result = optimise(track, qp, progress=_progress)
    if not result.converged:
        print(f"{PROG}: warning: the line moved {result.last_shift:.4f} m in the last of {result.iterations} "
              f"iterations, more than the tolerance {qp.tolerance:g} m", file=sys.stderr)
    line = race_line(result, track, speed)
    outside = line.validate(RaceLineLimits(margin=0.5 * qp.width))
    if outside:
        raise ConfigError(f"the minimum-curvature line is not raceable: {outside}")
    default_gains = {k: float(config["controller"]["params"][k]["init"]) for k in GAINS}
    times: dict[str, float | str | None] = {"theoretical": settings.laps * lap_time(line)}
    times["lqr_default"] = drive(config, line, default_gains)
    labels = dict(LABELS)
    if run_gains is not None:
        times["lqr_tuned"] = drive(config, line, run_gains.gains)
        times[run_gains.key] = run_gains.best
        labels[run_gains.key] = run_gains.label()
    out.mkdir(parents=True, exist_ok=True)
    write_tum_csv(line, out / CSV)
    curvature = {"centerline": float(np.sum(track.ckappa**2) * track.spacing),
                 "mincurv": float(np.sum(line.pkappa**2) * line.spacing)}
    document = {
        "track": track.name, "laps": settings.laps, "length_m": line.plength,
        "lap_time_s": lap_time(line),
        "times_s": times,
        "table": table_rows(times, labels),
        "solver": f"clarabel {version('clarabel')}", "iterations": result.iterations, "converged": result.converged,
        "last_shift_m": result.last_shift, "qp_seconds": result.qp_seconds,
        "summed_squared_curvature": curvature,
        "qp": {name: getattr(qp, name) for name in _OPTIONS},
        "speed_profile": {"kind": "friction", **asdict(speed)},
        "gains": {"default": default_gains, **({"tuned": run_gains.gains, "from": run_gains.source}
                                               if run_gains else {})},
    }
    write_yaml(document, out / YAML)
    draw(line, out / PICTURE, f"{track.name} · minimum curvature · {times['theoretical']:.2f} s for "
                              f"{settings.laps} laps (theoretical)")
    for row in document["table"]:
        print(row)
    for name in (CSV, YAML, PICTURE):
        print(out / name)
    return document


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    try:
        with interruptible():  # the QP iterations and the LQR laps take a while: Ctrl-C must stop them
            run(args)
    except MdoptError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted before its outputs were complete; run the command again", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0
