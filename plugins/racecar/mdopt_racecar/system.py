"""The race car as an mdopt system: two laps as fast as possible, jointly over mass, centre of
gravity, race line, speed map and controller gains.

An evaluation builds the candidate's car (mass; lf with lr = 0.3302 - lf, the yaw inertia
unchanged, as in the paper's code), its race line through the control-point offsets with its
speed profile, and its controller, then drives the closed-loop laps. The objective is the
time for all laps. A crash, a time-out or an invalid race line is infeasible; by default it
is told a progress-shaped penalty, ``time_limit * (2 - progress)``, which is above every
feasible time (at most ``time_limit``) and lower the further the car got, so that the
optimiser learns from crashed candidates too. ``penalty: flat`` uses the run's flat penalty
instead, as the paper's code did.

``system.profile`` picks mdopt's set-up (``current``) or the paper's (``paper2021``) for
every option that is left null (``profile.py``).
"""

from __future__ import annotations

import functools
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from mdopt import Candidate, ConfigError, Outcome, Params, SearchSpace, SpaceError, SystemSetup

from .actuation import SimProfile
from .controllers import ControllerConfig
from .controllers.table import CONTROLLERS, VARIANTS
from .models import DEFAULT_MODEL, MODELS
from .profile import check_choice, check_profile, choice, param_bounds, resolve
from .raceline import CONSTRUCTIONS, DEFAULT_CONTROL_POINTS, Construction, RaceLine, RaceLineLimits, RaceLineSettings
from .raceline_file import initial_offsets
from .rollout import Rollout, RolloutResult, check_length
from .speed_profile import EDGES, WINDOW_UNITS, CurvatureSpeed, FrictionSpeed, SpeedParams
from .track_source import TrackSource
from .scenario import apply, check_tracks, scenario_space
from .track import Track
from .vehicle import VehicleParams

#: The car's wheelbase, lf + lr, which the paper's code holds fixed while lf moves.
WHEELBASE = 0.3302
SYSTEM_PARAMS = ("mass", "lf", "offsets", "v_min", "v_max")
#: ``controller=any``: the controller is the conditional parameter CONTROLLER_TYPE, one option per controller.
ANY, CONTROLLER_TYPE = "any", "controller_type"
PENALTIES = ("progress", "flat")
SPEED_PROFILES = ("curvature", "friction")
SIMULATORS = tuple(SimProfile.PROFILES)
METRICS = ("lap_1", "lap_2", "collision", "progress", "max_abs_beta", "max_lat_accel", "mean_speed", "steps")


@dataclass(frozen=True)
class RacecarSettings:
    """Everything about an evaluation that is not searched: picklable, sent to each worker."""

    track: TrackSource
    controller: str  # a name in controllers.table.CONTROLLERS, or ANY: each candidate's controller_type
    controller_variant: str  # mdopt or paper (for a controller with variants)
    controller_options: tuple[tuple[str, float], ...]  # its fixed controller.* settings, e.g. Stanley's softening
    profile: str
    simulator: str  # the gym generation, SimProfile.named
    model: str  # the vehicle model, st or std (models.py)
    steer_delay: int | None
    laps: int
    time_limit: float
    speed_kind: str
    speed_window: float
    speed_window_unit: str
    speed_edges: str
    a_lat: float
    a_accel: float
    a_brake: float
    penalty: str
    line_margin: float
    raceline: RaceLineSettings = RaceLineSettings()

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> "RacecarSettings":
        system, track, controller = config["system"], config.get("track") or {}, config.get("controller") or {}
        name = controller.get("name")
        if name not in CONTROLLERS and name != ANY:
            raise ConfigError(f"unknown controller {name!r}; choose one of: {', '.join(CONTROLLERS)}, {ANY}")
        kinds = list(CONTROLLERS.values()) if name == ANY else [CONTROLLERS[name]]
        speed = system.get("speed_profile") or {}
        check_length(system.get("time_limit", 240.0), system.get("laps", 2))  # before any worker builds a rollout
        profile = check_profile(system.get("profile", "current"))
        variant = controller.get("variant")
        if variant is not None and not any(kind.has_variants for kind in kinds):
            with_variants = [k.name for k in CONTROLLERS.values() if k.has_variants]
            raise ConfigError(f"controller.variant applies to {' and '.join(with_variants)}, not to {name}")
        unit = speed.get("window_unit")
        if unit is not None and speed.get("window") is None:
            raise ConfigError("system.speed_profile.window_unit needs system.speed_profile.window set as well")
        if "window_unit" not in speed and speed.get("window") is not None:
            unit = "m"  # a run recorded before window_unit existed, when the window was in metres
        settings = cls(
            track=TrackSource.from_config(track),
            controller=name,
            controller_variant=resolve(profile, "controller.variant", variant, VARIANTS),
            controller_options=tuple(dict(o for kind in kinds for o in kind.option_values(controller)).items()),
            profile=profile,
            simulator=resolve(profile, "simulator", system.get("simulator"), SIMULATORS),
            model=check_choice(system.get("model", DEFAULT_MODEL), tuple(MODELS), "system.model"),
            steer_delay=system.get("steer_delay"),
            laps=int(system.get("laps", 2)),
            time_limit=float(system.get("time_limit", 240.0)),
            speed_kind=check_choice(speed.get("kind", "curvature"), SPEED_PROFILES, "system.speed_profile.kind"),
            speed_window=_number(choice(profile, "speed_profile.window", speed.get("window")),
                                 "system.speed_profile.window"),
            speed_window_unit=resolve(profile, "speed_profile.window_unit", unit, WINDOW_UNITS),
            speed_edges=resolve(profile, "speed_profile.edges", speed.get("edges"), EDGES),
            a_lat=float(speed.get("a_lat", 8.0)),
            a_accel=float(speed.get("a_accel", 6.0)),
            a_brake=float(speed.get("a_brake", 8.0)),
            penalty=resolve(profile, "penalty", system.get("penalty"), PENALTIES),
            line_margin=float(system.get("line_margin", 0.0)),
            raceline=_raceline_settings(system, profile),
        )
        try:
            settings.curvature_speed(1.0, 1.0)  # checks the window
        except ConfigError as err:  # named as the config spells it
            raise ConfigError(str(err).replace("CurvatureSpeed.", "system.speed_profile.")) from None
        settings.sim_profile()  # names the valid profiles if this one is unknown, checks the delay
        return settings

    def sim_profile(self) -> SimProfile:
        """The simulator generation with the configured vehicle model, and its steering delay
        unless the config sets one."""
        profile = replace(SimProfile.named(self.simulator), model=self.model)
        return profile if self.steer_delay is None else replace(profile, steer_delay_steps=self.steer_delay)

    def curvature_speed(self, v_min: float, v_max: float) -> CurvatureSpeed:
        """The curvature speed map between ``v_min`` and ``v_max``, smoothed as configured."""
        return CurvatureSpeed(v_min, v_max, window=self.speed_window, window_unit=self.speed_window_unit,
                              edges=self.speed_edges)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} must be a number, got {value!r}")
    return float(value)


def _raceline_settings(system: Mapping[str, Any], profile: str) -> RaceLineSettings:
    table = dict(system.get("raceline") or {})
    defaults = RaceLineSettings()
    return RaceLineSettings(
        construction=resolve(profile, "raceline.construction", table.get("construction"), CONSTRUCTIONS),
        control_points=system.get("control_points", DEFAULT_CONTROL_POINTS),
        smoothing=float(table.get("smoothing", defaults.smoothing)),
        max_spacing=float(table.get("max_spacing", defaults.max_spacing)),
        init=table.get("init"),
    )


def vehicle_for(params: Any) -> VehicleParams:
    """The candidate's car: the gym's, with its mass and centre of gravity."""
    lf = float(params["lf"])
    return VehicleParams(m=float(params["mass"]), lf=lf, lr=WHEELBASE - lf)


def speed_for(settings: RacecarSettings, params: Any) -> SpeedParams:
    if settings.speed_kind == "friction":
        return FrictionSpeed(settings.a_lat, settings.a_accel, settings.a_brake, float(params["v_max"]),
                             float(params["v_min"]))
    return settings.curvature_speed(float(params["v_min"]), float(params["v_max"]))


def controller_name(settings: RacecarSettings, params: Any) -> str:
    """The candidate's controller: the run's, or under ``controller=any`` the candidate's ``controller_type``."""
    return str(params[CONTROLLER_TYPE]) if settings.controller == ANY else settings.controller


def controller_for(settings: RacecarSettings, params: Any) -> ControllerConfig:
    """The candidate's controller with its parameters, in the run's variant."""
    name = controller_name(settings, params)
    prefix = f"{CONTROLLER_TYPE}.{name}." if settings.controller == ANY else ""
    return CONTROLLERS[name].build(settings.controller_variant, params, settings.controller_options, prefix)


def metrics_of(result: RolloutResult) -> dict[str, float]:
    laps = list(result.lap_times) + [math.nan, math.nan]
    return {
        "lap_1": laps[0], "lap_2": laps[1], "collision": float(result.crashed), "progress": result.progress,
        "max_abs_beta": result.max_abs_beta, "max_lat_accel": result.max_lat_accel,
        "mean_speed": result.mean_speed, "steps": float(result.steps),
    }


class RacecarEvaluator:
    """One per worker: holds the track and the packed rollout, reused for every candidate."""

    def __init__(self, settings: RacecarSettings) -> None:
        self.settings = settings
        self.track = settings.track.load()
        self.rollout = Rollout(self.track, profile=settings.sim_profile(), time_limit=settings.time_limit,
                               laps=settings.laps)
        self.limits = RaceLineLimits(margin=settings.line_margin)
        self.construction = settings.raceline.construction_on(self.track)
        # A robust run's other tracks and steering delays, built when a scenario first needs them.
        self._tracks: dict[str, tuple[Track, Construction]] = {}
        self._rollouts: dict[tuple[str, int], Rollout] = {}

    def penalty(self, progress: float) -> float | None:
        if self.settings.penalty == "flat":
            return None
        return self.settings.time_limit * (2.0 - progress)

    def race_line(self, params: Any, track: Track | None = None, construction: Construction | None = None) -> RaceLine:
        return RaceLine.build(track or self.track, np.asarray(params["offsets"]), speed=speed_for(self.settings, params),
                              construction=construction or self.construction)

    def _course(self, name: str) -> tuple[Track, Construction]:
        """A scenario's track with the run's construction on it (the run's own, or another loaded once)."""
        if name == self.settings.track.name:
            return self.track, self.construction
        if name not in self._tracks:
            track = TrackSource(name).load()
            self._tracks[name] = (track, self.settings.raceline.construction_on(track))
        return self._tracks[name]

    def _rollout(self, track: Track, profile: SimProfile) -> Rollout:
        key = (track.name, profile.steer_delay_steps)
        if key not in self._rollouts:
            self._rollouts[key] = Rollout(track, profile=profile, time_limit=self.settings.time_limit,
                                          laps=self.settings.laps)
        return self._rollouts[key]

    def replay(self, params: Any) -> tuple[RaceLine, RolloutResult]:
        """Simulate ``params`` again, recording the whole trajectory."""
        line = self.race_line(params)
        return line, self.rollout.run(line, controller_for(self.settings, params), vehicle_for(params), record=True)

    def evaluate(self, candidate: Candidate) -> Outcome:
        params = candidate.params
        if self.settings.speed_kind == "friction" and params["v_min"] > params["v_max"]:
            return Outcome.infeasible("v_min above v_max", penalty=self.penalty(0.0), metrics=_nan_metrics())
        scenario = candidate.scenario
        if scenario is None:
            rollout, line = self.rollout, self.race_line(params)
        else:
            applied = apply(scenario, vehicle_for(params), self.rollout.profile, self.rollout.max_steps)
            track, construction = self._course(applied.track)
            rollout, line = self._rollout(track, applied.profile), self.race_line(params, track, construction)
        invalid = line.validate(self.limits)
        if invalid:
            return Outcome.infeasible(f"invalid race line: {invalid}", penalty=self.penalty(0.0),
                                      metrics=_nan_metrics())
        if scenario is None:
            result = rollout.run(line, controller_for(self.settings, params), vehicle_for(params))
        else:
            result = rollout.run(line, controller_for(self.settings, params), applied.vehicle, start=applied.start,
                                 noise=applied.noise)
        metrics = metrics_of(result)
        if result.finished and result.total_time is not None:
            return Outcome(result.total_time, metrics=metrics)
        return Outcome.infeasible(result.status, penalty=self.penalty(result.progress), metrics=metrics)


def _nan_metrics() -> dict[str, float]:
    return {name: math.nan for name in METRICS}


def setup(config: Mapping[str, Any]) -> SystemSetup:
    """Set the race car up for a run from the composed config."""
    settings = RacecarSettings.from_config(config)
    track = settings.track.load()  # fail now, on the head node, if the track cannot be loaded
    count = settings.raceline.count(track)
    if not 6 <= count <= track.n_points // 2:
        raise SpaceError(f"system.control_points={count} must be between 6 and {track.n_points // 2} on this track")
    # The resolved count goes into the run's config (config.yaml), and to the workers.
    config["system"]["control_points"] = count
    settings = replace(settings, raceline=replace(settings.raceline, control_points=count))
    construction = settings.raceline.construction_on(track)  # checked here, not first in a worker
    check_tracks(config, settings.track.name)
    table = dict(config["system"].get("params") or {})
    if "offsets" in table:
        table["offsets"] = _offsets_entry(dict(table["offsets"]), settings, construction)
    control = _controller_table(settings, (config.get("controller") or {}).get("params") or {})
    _check_names(table, SYSTEM_PARAMS, "system.params")
    overlap = set(table) & set(control)
    if overlap:
        raise SpaceError(f"parameter(s) {', '.join(sorted(overlap))} appear in both system.params and controller.params")
    space = SearchSpace.from_table({**table, **control})
    return SystemSetup(
        space=space,
        make_evaluator=_Factory(settings, warm_up=space.initial()),
        metrics=METRICS,
        objective_label=f"time for {settings.laps} laps [s]",
        artifacts=lambda best, run_dir: best_artifacts(settings, best.candidate.params, run_dir),
        scenarios=scenario_space(settings.track.name),
    )


def best_artifacts(settings: RacecarSettings, params: Any, out_dir: str | Path) -> list[str]:
    """Replay a run's best candidate into ``out_dir``: the trajectory CSV and the picture."""
    from .picture import write_replay

    line, result = RacecarEvaluator(settings).replay(params)
    return write_replay(line, result, controller_name(settings, params), out_dir)


def _controller_table(settings: RacecarSettings, table: Mapping[str, Any]) -> dict[str, Any]:
    """``controller.params`` checked against the controller table, null bounds from the profile.

    Under ``controller=any`` it is the one conditional ``controller_type``: one option per
    controller, each with exactly that controller's parameters.
    """
    def bounded(entries: Mapping[str, Any], where: str, expected: tuple[str, ...]) -> dict[str, Any]:
        _check_names(entries, expected, where)
        return {name: param_bounds(settings.profile, name, entry) if isinstance(entry, Mapping) else entry
                for name, entry in entries.items()}

    if settings.controller != ANY:
        return bounded(table, "controller.params", CONTROLLERS[settings.controller].params)
    _check_names(table, (CONTROLLER_TYPE,), "controller.params")
    entry = dict(table[CONTROLLER_TYPE])
    choices = list(entry.get("choices") or [])
    if sorted(map(str, choices)) != sorted(CONTROLLERS):
        raise SpaceError(f"controller.params.{CONTROLLER_TYPE}.choices={choices}: expected each controller once: "
                         f"{', '.join(CONTROLLERS)}")
    for name, kind in CONTROLLERS.items():
        if kind.params:
            entry[name] = bounded(entry.get(name) or {}, f"controller.params.{CONTROLLER_TYPE}.{name}", kind.params)
    return {CONTROLLER_TYPE: entry}


def _offsets_entry(entry: dict[str, Any], settings: RacecarSettings, construction: Construction) -> dict[str, Any]:
    """The offsets' search-space entry sized by the control points, started on the init line if any:
    ``system.raceline.init``, else the catalogue's race line that ``track.raceline`` fetched."""
    count = construction.count
    entry["size"] = count
    path = settings.raceline.init or settings.track.raceline
    if path:
        init, warning = initial_offsets(construction, path, scale=settings.track.scale,
                                        lower=entry.get("lower", -np.inf), upper=entry.get("upper", np.inf))
        if warning:
            _warn(warning)
        entry["init"] = [float(v) for v in init]
    return entry


@functools.lru_cache(maxsize=None)
def _warn(message: str) -> None:
    # Once per process: the CLI sets a run up twice (to validate, then to run it).
    print(f"mdopt: warning: {message}", file=sys.stderr)


@dataclass(frozen=True)
class _Factory:
    """Builds the evaluator in each worker (a picklable callable), warmed up by one evaluation.

    The compiled simulator loads from numba's cache at its first call, about 0.3 s.
    Evaluating ``warm_up`` (the space's initial point; its outcome is dropped) puts that into
    the worker's start, not into its first candidate: the first generation then waits for no
    straggler, and ``eval_timeout`` times simulation only.
    """

    settings: RacecarSettings
    warm_up: Params = field(compare=False)

    def __call__(self) -> RacecarEvaluator:
        evaluator = RacecarEvaluator(self.settings)
        try:
            evaluator.evaluate(Candidate(-1, -1, self.warm_up, 0))
        except Exception:  # noqa: BLE001, S110  # dropped with its outcome; a candidate failing so is recorded
            pass
        return evaluator


def _check_names(table: Mapping[str, Any], expected: tuple[str, ...], where: str) -> None:
    missing = [n for n in expected if n not in table]
    unknown = [n for n in table if n not in expected]
    if missing or unknown:
        parts = ([f"missing {', '.join(missing)}"] if missing else []) + (
            [f"unknown {', '.join(unknown)}"] if unknown else []
        )
        raise SpaceError(f"{where}: {'; '.join(parts)}; expected: {', '.join(expected)}")
