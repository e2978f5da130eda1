"""The worker side: turn a candidate into a flight and the flight into an :class:`Outcome`."""

from __future__ import annotations

import math

from mdopt import Candidate, Normal, OneOf, Outcome, Params, Quantity, ScenarioSpace, Uniform

from .controller import Autopilot
from .flight import Disturbance, Ending, Flight, fly
from .settings import POSITION_LOOP, UavSettings
from .vehicle import Airframe

METRICS: tuple[str, ...] = (
    "waypoints_reached",  # count, of len(course.waypoints)
    "flight_time",  # s, until the flight ended, however it ended
    "max_tilt_deg",  # deg
    "max_speed",  # m/s
    "energy",  # J, ideal rotor power integrated over the flight
    "path_length",  # m, distance flown
    "thrust_to_weight",  # the airframe's, at full power
)


def position_gains(params: Params) -> dict[str, float]:
    """kp_pos and kd_pos: searched as such, or from the chosen structure of ``position_loop``.

    ``pd`` searches both gains; ``damped`` one bandwidth w, with kp_pos = w^2 and kd_pos = 2 w:
    the critically damped loop, which cannot overshoot a waypoint from rest.
    """
    if POSITION_LOOP not in params:
        return {"kp_pos": float(params["kp_pos"]), "kd_pos": float(params["kd_pos"])}
    gains = params.branch(POSITION_LOOP)
    if params[POSITION_LOOP] == "damped":
        bandwidth = float(gains["bandwidth"])
        return {"kp_pos": bandwidth**2, "kd_pos": 2.0 * bandwidth}
    return {"kp_pos": float(gains["kp"]), "kd_pos": float(gains["kd"])}


class UavEvaluator:
    """Flies each candidate once; deterministic, so ``candidate.seed`` is not used.

    The objective is the time to reach every waypoint in order. A crash or a time-out is
    infeasible; with ``shaped_penalty`` its penalty is ``time_limit * (2 - progress / n)``,
    between one and two time limits, so that it is worse than any finished flight and
    better the further along the course the vehicle got.
    """

    def __init__(self, settings: UavSettings) -> None:
        self.settings = settings

    def evaluate(self, candidate: Candidate) -> Outcome:
        airframe = self.airframe(candidate.params)
        settings = self.settings
        flight = fly(airframe.body(), self.autopilot(candidate.params), settings.course, settings.limits,
                     disturbance_of(candidate))
        metrics = {
            "waypoints_reached": float(flight.waypoints_reached),
            "flight_time": flight.time,
            "max_tilt_deg": math.degrees(flight.max_tilt),
            "max_speed": flight.max_speed,
            "energy": flight.energy,
            "path_length": flight.path_length,
            "thrust_to_weight": airframe.thrust_to_weight,
        }
        if flight.ending is Ending.FINISHED:
            return Outcome(objective=flight.time, metrics=metrics)
        return Outcome.infeasible(flight.ending.value, metrics=metrics, penalty=self._penalty(flight))

    def airframe(self, params: Params) -> Airframe:
        return Airframe(float(params["mass"]), float(params["arm_length"]), self.settings.technology)

    def autopilot(self, params: Params) -> Autopilot:
        return Autopilot(
            cruise_speed=float(params["cruise_speed"]),
            acceptance_radius=float(params["acceptance_radius"]),
            **position_gains(params),
            kp_att=float(params["kp_att"]),
            kd_att=float(params["kd_att"]),
            max_tilt_command=self.settings.max_tilt_command,
        )

    def _penalty(self, flight: Flight) -> float | None:
        if not self.settings.shaped_penalty:
            return None
        waypoints = len(self.settings.course.waypoints)
        return self.settings.limits.time_limit * (2.0 - flight.progress / waypoints)


def scenario_space() -> ScenarioSpace:
    """What the world may do to a flight, for ``robust.scenarios=K``: defaults a light breeze and a
    small payload would give (override any with ``robust.distributions.NAME``)."""
    return ScenarioSpace((
        Quantity("mass_offset", Uniform(0.0, 0.2), "payload unknown to the autopilot", "kg"),
        Quantity("wind_gust", Normal(0.0, 2.0), "horizontal wind while the gust blows", "m/s"),
        Quantity("gust_start", Uniform(0.0, 10.0), "when the gust starts", "s"),
        Quantity("gust_duration", OneOf((2.0,)), "how long it blows", "s"),
    ))


def disturbance_of(candidate: Candidate) -> Disturbance:
    """The candidate's scenario as a flight's disturbance; none for a nominal evaluation."""
    scenario = candidate.scenario
    if scenario is None:
        return Disturbance()
    return Disturbance(float(scenario["mass_offset"]), float(scenario["wind_gust"]), float(scenario["gust_start"]),
                       float(scenario["gust_duration"]))
