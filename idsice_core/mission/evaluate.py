"""The one road into the physics: a :class:`~idsice_core.mission.scenario.Scenario` in, typed results out.

Every number that the dashboard, the REST API, the CLI or a study shows comes from one
evaluation function per part, here, with declared inputs (:data:`PART_SPECS`):

========================  =========================================================  ==========
part                      what                                                       result
========================  =========================================================  ==========
``sizing``                mass, inertia (Eq. 15), area, Cd (Eq. 28), torque          :class:`~.results.SizingResults`
                          authority (Eq. 38), the frame check (Eqs. 34-37, burst,
                          wrinkling)
``attitude``              the Table 1 closed loop with allocation                    :class:`~.results.AttitudeResults`
``deorbit``               Cowell de-orbit (Table 3, Fig. 12) and its F10.7 spread     :class:`~.results.DeorbitResults`
``lifetime``              orbital lifetime and the 25-year / 5-year rules             :class:`~.results.LifetimeResults`
``cd_profile``            Fig. 8: face-on Cd against altitude                         :class:`~.results.CdProfileResults`
``linear_attitude``       the linear LQR response (Eqs. 27-33)                        :class:`~.results.LinearAttitudeResults`
``authority_curve``       Fig. 14: maximum torque against sail scale                  :class:`~.results.AuthorityCurveResults`
``frame_window_curve``    the frame's gas window against sail scale                  :class:`~.results.FrameWindowCurveResults`
``track``                 the de-orbit trajectory for the Earth view                  :class:`~.results.TrackResults`
``compliance``            the disposal Monte Carlo and the failure table, only when   :class:`~.results.ComplianceMonteCarloResults`
                          asked for (:mod:`~idsice_core.mission.compliance`)
========================  =========================================================  ==========

This module converts the scenario's boundary units (km, deg, days) to SI through the
scenario's own declarations (:meth:`~idsice_core.mission.scenario._Section.to_core`), calls
the models and builds the results; it computes no physics of its own. The batch engine
(:mod:`idsice_core.mission.batch`) calls the same builders (:func:`sizing_results`,
:func:`deorbit_results`) with inputs it computes for many cases at once.

Epochs: ``environment.epoch`` (:func:`epoch`) is the date of the attitude and sizing flows and
of Fig. 8; the orbit parts (deorbit, lifetime, track) and the free-molecular Cd of the
de-orbit start at :func:`orbit_epoch`, the TLE's epoch when ``orbit.tle`` is given, whose
SGP4 state then sets the initial orbit (:func:`orbit_elements`, :func:`perigee_alt_m`).

Errors: a model's :class:`~idsice_core.errors.IdsiceError` is re-labelled with the
scenario field's dotted path (``attitude.initial_euler_deg``); a numerical failure, a NaN or
an infinity is a :class:`~idsice_core.errors.NumericalError` naming the part.
"""

from __future__ import annotations

import io
import math
import time
import typing
from concurrent.futures import Executor
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Callable, Iterable, Sequence

import numpy as np
from pydantic import BaseModel, ValidationError

from ..constants import SECONDS_PER_DAY, SECONDS_PER_JULIAN_YEAR
from ..errors import IdsiceError, NumericalError
from ..models import aero, authority, inflatable_frame
from ..models.allocation import StuckElement
from ..models.atmosphere import SpaceWeather
from ..models.attitude import AttitudeCase, linear_response, simulate_attitude
from ..models.environment import cd_face_on_profile, flow_conditions
from ..models.geometry import Configuration, scaled_inertia_kgm2
from ..models.lifetime import LifetimeResult, estimate_lifetime, launch_offsets_s, lifetimes_vs_launch
from ..models.lqr import LqrWeights
from ..models.motor import Motor
from ..models.orbit import (
    SPREAD_F107,
    DeorbitCase,
    DeorbitResult,
    OrbitElements,
    ballistic_properties,
    kepler_arcs,
    propagate_deorbit,
    reentry_spread,
    sail_projected_area_m2,
)
from ..models.solar import MAX_INDEX, ObservedSpaceWeather, SolarCycle
from ..models.space_weather import CelesTrakTable, load_space_weather
from ..models.tle import TleState
from .results import (
    AttitudeResults,
    ComplianceMonteCarloResults,
    AuthorityCurveResults,
    CdProfileResults,
    DeorbitResults,
    EvaluationResults,
    FrameWindowCurveResults,
    LifetimeResults,
    LinearAttitudeResults,
    Result,
    SizingResults,
    TrackResults,
)
from .scenario import Scenario

#: The parts of a whole evaluation (``POST /evaluate``, ``idsice run``), in their order.
PARTS: tuple[str, ...] = ("sizing", "attitude", "deorbit", "lifetime")
#: Parts that :func:`evaluate` computes when asked for, not by default (the Monte Carlo costs seconds).
OPTIONAL_PARTS: tuple[str, ...] = ("compliance",)
#: The dashboard's figures, evaluated on their own.
FIGURES: tuple[str, ...] = ("cd_profile", "linear_attitude", "authority_curve", "frame_window_curve", "track")

#: Altitudes of the Fig. 8 Cd profile, km.
FIG8_ALTITUDES_KM = np.linspace(150.0, 1000.0, 35)
#: Sail-scale multipliers of the Fig. 14 curve (on the design at sail scale 1).
FIG14_SCALES = np.linspace(0.25, 2.0, 8)
#: Sail-scale multipliers of the frame's gas-window curve: the dashboard's sail-scale slider, 0.25-4.
FRAME_WINDOW_SCALES = np.linspace(0.25, 4.0, 61)
#: Earth-view trajectory: propagator samples kept, and two-body points drawn per interval.
TRACK_SAMPLES = 240
TRACK_SUBSTEPS = 10

#: progress(part, index, total, elapsed_s): called by :func:`evaluate` as each part starts
#: (elapsed_s None) and ends (elapsed_s its run time, s).
ProgressCallback = Callable[[str, int, int, "float | None"], None]


# --- boundary conversions ------------------------------------------------------------------
def base_configuration(scenario: Scenario) -> Configuration:
    """The spacecraft's :class:`Configuration` (SI) at sail scale 1."""
    with _at("spacecraft"):
        return Configuration(**scenario.spacecraft.to_core(exclude=("sail_scale", "inertia_override_kgm2")))


def configuration(scenario: Scenario) -> Configuration:
    """The spacecraft's :class:`Configuration` (SI), with ``sail_scale`` applied."""
    sc = scenario.spacecraft
    config = base_configuration(scenario)
    with _at("spacecraft"):
        return config if sc.sail_scale == 1.0 else config.scaled(sc.sail_scale)


def inertia_kgm2(scenario: Scenario, config: Configuration | None = None) -> np.ndarray:
    """Inertia used by the attitude model, kg m^2: Eq. (15) of the scaled design, or the override
    (given at sail scale 1) times Eq. (15)'s ratio at ``sail_scale``
    (:func:`~idsice_core.models.geometry.scaled_inertia_kgm2`)."""
    sc = scenario.spacecraft
    if sc.inertia_override_kgm2 is None:
        return (config or configuration(scenario)).inertia_kgm2()
    with _at("spacecraft", extra={"inertia_kgm2": "inertia_override_kgm2"}):
        return scaled_inertia_kgm2(sc.inertia_override_kgm2, base_configuration(scenario), sc.sail_scale)


def surface_model(scenario: Scenario) -> aero.SurfaceModel:
    """The sails' :class:`~idsice_core.models.aero.SurfaceModel`."""
    with _at("surface"):
        return aero.SurfaceModel(**scenario.surface.to_core())


def space_weather(scenario: Scenario, when: np.datetime64 | None = None) -> SpaceWeather:
    """The constant space weather of the flows: the environment's f107, f107a and ap, or with
    ``space_weather`` "celestrak" the file's indices at ``when`` (default ``environment.epoch``)."""
    env = scenario.environment
    if env.space_weather == "celestrak":
        return observed_space_weather(scenario).at(epoch(scenario) if when is None else when)
    with _at("environment"):
        return SpaceWeather(f107=env.f107, f107a=env.f107a, ap=env.ap)


def space_weather_table(scenario: Scenario) -> CelesTrakTable:
    """The CelesTrak file of the scenario: ``environment.space_weather_file``, or the bundled copy."""
    with _at("environment"):
        return load_space_weather(scenario.environment.space_weather_file)


def observed_space_weather(scenario: Scenario) -> ObservedSpaceWeather:
    """The CelesTrak indices of the scenario, with its storm-time option."""
    return ObservedSpaceWeather(space_weather_table(scenario), storm_time=scenario.environment.storm_time_ap)


def orbit_space_weather(scenario: Scenario) -> SpaceWeather | SolarCycle | ObservedSpaceWeather:
    """Space weather of the de-orbit and lifetime, as ``environment.space_weather`` says, with
    F10.7 and F10.7a times ``environment.f107_scale`` (capped at 400 sfu)."""
    env = scenario.environment
    k = env.f107_scale
    if env.space_weather == "celestrak":
        observed = observed_space_weather(scenario)
        return observed if k == 1.0 else ObservedSpaceWeather(observed.table, storm_time=observed.storm_time, f107_scale=k)
    if env.space_weather == "cycle":
        with _at("environment.solar_cycle", "environment"):
            cycle = SolarCycle(**env.solar_cycle.to_core(), ap=env.ap)
            return cycle if k == 1.0 else replace(cycle, f107_min=min(k * cycle.f107_min, MAX_INDEX),
                                                  f107_max=min(k * cycle.f107_max, MAX_INDEX))
    weather = space_weather(scenario)
    with _at("environment"):
        return weather if k == 1.0 else SpaceWeather(f107=min(k * weather.f107, MAX_INDEX), f107a=min(k * weather.f107a, MAX_INDEX),
                                                     ap=weather.ap)


def space_weather_results(scenario: Scenario, start: np.datetime64, duration_s: float) -> dict:
    """What the orbit parts took their indices from over ``duration_s`` after ``start``, as
    the fields of SpaceWeatherResults."""
    env = scenario.environment
    out = {"source": env.space_weather, "file_sha256": None, "file_updated": None, "observed_until": None,
           "predictions_from": None, "monthly_predictions_until": None, "uses_predictions": False, "uses_fallback": False}
    if env.space_weather == "constant":
        out["note"] = f"constant F10.7 = {env.f107:g}, F10.7a = {env.f107a:g}, Ap = {env.ap:g}" + _scaled(env)
        return out
    if env.space_weather == "cycle":
        c = env.solar_cycle
        out["note"] = (f"sinusoidal solar cycle {c.f107_min:g}-{c.f107_max:g} sfu over {c.period_days:g} days, phase "
                       f"{c.phase_deg:g} deg at the epoch, Ap = {env.ap:g}") + _scaled(env)
        return out
    table = space_weather_table(scenario)
    end = np.datetime64(start, "ns") + np.timedelta64(int(round(duration_s * 1e9)), "ns")
    cover = table.coverage(start, end)
    out.update(file_sha256=table.sha256, file_updated=table.updated, observed_until=cover.observed_until,
               predictions_from=cover.predicted_from, monthly_predictions_until=cover.monthly_until,
               uses_predictions=cover.uses_predictions, uses_fallback=cover.uses_fallback)
    what = ("observed only" if not cover.uses_predictions else
            f"observed, then predicted from {cover.predicted_from}" if not cover.uses_fallback else
            f"observed, predicted from {cover.predicted_from}, and past {cover.monthly_until} the mean solar cycle of "
            "cycles 20-24 (the fallback)")
    storm = ", the 3-hourly ap history (storm-time option)" if env.storm_time_ap else ", daily Ap"
    out["note"] = f"CelesTrak indices at each date ({what}){storm}; Ap past the daily predictions {table.mean_ap:.3g}" + _scaled(env)
    return out


def _scaled(env) -> str:
    """The F10.7 scale of the orbit parts in words (nothing at 1)."""
    return "" if env.f107_scale == 1.0 else f"; F10.7 and F10.7a x {env.f107_scale:.6g} (environment.f107_scale, capped at 400 sfu)"


def epoch(scenario: Scenario) -> np.datetime64:
    """``environment.epoch`` as a UTC ``datetime64[ns]``: the epoch of the attitude and sizing flows."""
    utc = scenario.environment.epoch
    return np.datetime64(utc.replace(tzinfo=None).isoformat(), "ns")


def orbit_tle(scenario: Scenario) -> TleState | None:
    """The SGP4 state of ``orbit.tle`` at its epoch, or None without a TLE."""
    if scenario.orbit.tle is None:
        return None
    with _at("orbit.tle"):
        return scenario.orbit.tle_state()[0]


def orbit_epoch(scenario: Scenario) -> np.datetime64:
    """The epoch of the orbit parts (deorbit, lifetime, track), UTC ``datetime64[ns]``: the TLE's
    epoch when ``orbit.tle`` is given, else ``environment.epoch``."""
    tle = orbit_tle(scenario)
    return epoch(scenario) if tle is None else tle.epoch


def perigee_alt_m(scenario: Scenario) -> float:
    """The perigee the orbit parts start from, m (radius minus R_EARTH): ``orbit.perigee_alt_km``,
    or the osculating perigee of ``orbit.tle``."""
    return 1e3 * scenario.orbit.start_perigee_alt_km


def perigee_field(scenario: Scenario) -> str:
    """The scenario field that sets the starting perigee."""
    return "orbit.tle" if scenario.orbit.tle is not None else "orbit.perigee_alt_km"


def flows_at(scenario: Scenario, points: Sequence[tuple[float, str]], surface: aero.SurfaceModel | None = None,
             weather: SpaceWeather | None = None, *, orbit: bool = False) -> list[aero.FlowCondition]:
    """Free-stream conditions on circular orbits at the altitudes of ``points``, one atmosphere call.

    ``points`` are (altitude_m, field) pairs: ``field`` is the scenario field that set the
    altitude, named by an error about it (errors about the indices name the environment).
    At ``environment.epoch``, or with ``orbit`` at the orbit parts' epoch (:func:`orbit_epoch`).
    """
    env = scenario.environment
    surface = surface or surface_model(scenario)
    when = orbit_epoch(scenario) if orbit else epoch(scenario)
    weather = weather or space_weather(scenario, when)
    time_field = perigee_field(scenario) if orbit and scenario.orbit.tle is not None else "environment.epoch"

    def flows(altitudes):
        return flow_conditions(
            altitudes, [surface] * len(altitudes), model=env.atmosphere, time=when,
            latitude_rad=math.radians(env.latitude_deg), longitude_rad=math.radians(env.longitude_deg),
            f107=weather.f107, f107a=weather.f107a, ap=weather.ap,
        )

    try:
        return flows([a for a, _ in points])
    except IdsiceError:
        # Which point failed, and why: each alone, blamed on the field that set its altitude.
        for altitude_m, field in points:
            with _at(field, "environment", extra={"time": time_field}):
                flows([altitude_m])
        raise


def flow_at(scenario: Scenario, altitude_m: float, surface: aero.SurfaceModel | None = None,
            weather: SpaceWeather | None = None, *, field: str = "attitude.altitude_km", orbit: bool = False) -> aero.FlowCondition:
    """Free-stream condition on a circular orbit at ``altitude_m`` in the scenario's environment
    (at the orbit parts' epoch with ``orbit``)."""
    return flows_at(scenario, [(altitude_m, field)], surface, weather, orbit=orbit)[0]


def frame_material(scenario: Scenario) -> inflatable_frame.FrameMaterial:
    """The inflatable frame's :class:`~idsice_core.models.inflatable_frame.FrameMaterial`."""
    with _at("frame"):
        return inflatable_frame.FrameMaterial(**scenario.frame.to_core(exclude=("gas_moles", "load_altitude_km", "leak_rate_mol_per_day")))


def frame_load_altitude_m(scenario: Scenario) -> float:
    """Altitude of the frame's load case, m: ``frame.load_altitude_km`` or the orbit's starting
    perigee (:func:`perigee_alt_m`: the TLE's when ``orbit.tle`` is given)."""
    km = scenario.frame.load_altitude_km
    return perigee_alt_m(scenario) if km is None else 1e3 * km


def frame_load_field(scenario: Scenario) -> str:
    """The scenario field that sets the frame's load altitude."""
    return "frame.load_altitude_km" if scenario.frame.load_altitude_km is not None else perigee_field(scenario)


def failed_elements(scenario: Scenario) -> tuple[StuckElement, ...]:
    """The stuck elements of ``attitude.failed_elements`` (SI, rad), for the attitude loop and the de-orbit."""
    failed = []
    for i, item in enumerate(scenario.attitude.failed_elements):
        with _at(f"attitude.failed_elements.{i}", extra={"failed.sail": "sail", "failed.element": "element",
                                                          "failed.stuck_rad": "stuck_deg"}):
            failed.append(StuckElement(**item.to_core()))
    return tuple(failed)


def attitude_case(scenario: Scenario) -> AttitudeCase:
    """The :class:`~idsice_core.models.attitude.AttitudeCase` of the scenario (SI, rad)."""
    att = scenario.attitude
    config = configuration(scenario)
    surface = surface_model(scenario)
    flow = flow_at(scenario, 1e3 * att.altitude_km, surface)
    with _at("attitude.lqr"):
        weights = LqrWeights(**att.lqr.to_core(exclude=("horizon",)))
    with _at("motor"):
        motor = Motor(**scenario.motor.to_core())
    failed = failed_elements(scenario)
    with _at("attitude", "attitude.lqr", "spacecraft"):
        return AttitudeCase(config=config, inertia_kgm2=inertia_kgm2(scenario, config), surface=surface, flow=flow,
                            weights=weights, horizon=att.lqr.horizon, failed=failed, motor=motor,
                            **att.to_core(exclude=("failed_elements", "series_points")))


def orbit_elements(scenario: Scenario) -> OrbitElements:
    """The scenario's initial :class:`~idsice_core.models.orbit.OrbitElements` (SI, rad): the
    osculating elements of ``orbit.tle``'s SGP4 state when given, else the orbit fields."""
    if scenario.orbit.tle is not None:
        with _at("orbit.tle"):
            return scenario.orbit.tle_state()[1]
    with _at("orbit"):
        return OrbitElements(**scenario.orbit.to_core(exclude=("tle",)))


def ballistic_data(scenario: Scenario) -> tuple[float, float, float]:
    """(mass_kg, cd, area_m2) of the de-orbit: the scenario's values, or the model's where null.

    The model (:func:`idsice_core.models.orbit.ballistic_properties`) uses the deorbit mode
    (``TUMBLE`` too), the stuck elements of ``attitude.failed_elements`` and the flow on a
    circular orbit at the starting perigee (:func:`perigee_alt_m`) at the orbit's epoch.
    Values the scenario gives are used as they are: with ``cd`` and ``area_m2`` both given
    (Table 3's 2.2 and 64 m^2) the model is not used, so neither the mode nor
    the stuck elements change the drag; with ``cd`` alone given the model supplies only the
    reference area, which the stuck elements do not change (the paper's baseline: Cd = 2.2 on the
    sails' n l w + a^2, 64.01 m^2 at sail scale 1, so the sail scale moves the re-entry); with ``area_m2`` alone given the
    model's Cd (its Cd A over its reference area) carries the mode and the stuck elements.
    :func:`attitude_assumption` says which.
    """
    d = scenario.deorbit
    config = configuration(scenario)
    mass = config.total_mass_kg if d.mass_kg is None else d.mass_kg
    if d.cd is not None and d.area_m2 is not None:
        return mass, d.cd, d.area_m2
    surface = surface_model(scenario)
    flow = flow_at(scenario, perigee_alt_m(scenario), surface, field=perigee_field(scenario), orbit=True)
    failed = failed_elements(scenario)
    with _at("deorbit", extra=_FAILED_FIELDS):
        cd, area = ballistic_properties(config, d.mode, surface, flow, failed)
    return mass, float(cd if d.cd is None else d.cd), float(area if d.area_m2 is None else d.area_m2)


#: Where an error about the stuck elements of the drag model points.
_FAILED_FIELDS = {"failed": "attitude.failed_elements", "failed.sail": "attitude.failed_elements"}

#: The drag model's attitude in words, per deorbit mode.
_ATTITUDE_WORDS = {
    "DO": "DO: every sail face-on",
    "OF": "OF: sails edge-on",
    "CS": "CS: stowed 1U cube",
    "TUMBLE": "TUMBLE: random tumbling, Cd A averaged over uniformly random attitudes",
}


def attitude_assumption(scenario: Scenario) -> str:
    """The attitude assumption of the de-orbit's and the lifetime's drag, in one sentence.

    ``"DO: every sail face-on, with 1 element stuck: sail 0 element 1 at 30 deg"``; it says
    when the stuck elements do not matter (TUMBLE, CS) or are not applied, and what the
    scenario pins (:func:`ballistic_data`).
    """
    d = scenario.deorbit
    failed = scenario.attitude.failed_elements
    pinned_cd, pinned_area = d.cd is not None, d.area_m2 is not None
    text = _ATTITUDE_WORDS[d.mode]
    which = ", ".join(f"sail {f.sail} element {f.element} at {f.stuck_deg:g} deg" for f in failed)
    several = len(failed) > 1
    if failed and not pinned_cd:
        text += f", with {len(failed)} element{'s' if several else ''} stuck: {which}"
        twisted = " (a sail with a stuck element twists linearly between its element angles, Eq. 14)"
        text += {"DO": twisted, "OF": twisted,
                 "TUMBLE": ", which does not change the tumbling average",
                 "CS": ", which does not matter with the sails stowed"}[d.mode]
    if pinned_cd and pinned_area:
        text += f"; Cd and area pinned by the scenario (cd = {d.cd:g}, area_m2 = {d.area_m2:g}): the model is not used"
    elif pinned_cd:
        text += f"; Cd pinned by the scenario (cd = {d.cd:g}) on the model's reference area"
    elif pinned_area:
        text += f"; area pinned by the scenario (area_m2 = {d.area_m2:g}) with the model's Cd"
    if failed and pinned_cd:
        text += f", and the {len(failed)} stuck element{'s' if several else ''} ({which}) {'are' if several else 'is'} not applied"
    return text


def drag_summary(scenario: Scenario, case: DeorbitCase) -> dict:
    """The drag assumptions of ``case`` that the de-orbit and lifetime results report:
    ``cd_area_m2``, ``sail_projected_area_m2`` (None when the model is not used) and
    ``attitude_assumption``."""
    d = scenario.deorbit
    projected = None
    if d.cd is None or d.area_m2 is None:
        failed = failed_elements(scenario)
        with _at("deorbit", extra=_FAILED_FIELDS):
            projected = sail_projected_area_m2(configuration(scenario), d.mode, failed)
    return {"cd_area_m2": case.cd * case.area_m2, "sail_projected_area_m2": projected,
            "attitude_assumption": attitude_assumption(scenario)}


def deorbit_case(scenario: Scenario, *, max_duration_s: float | None = None) -> DeorbitCase:
    """The :class:`~idsice_core.models.orbit.DeorbitCase` of the scenario (SI)."""
    mass, cd, area = ballistic_data(scenario)
    d = scenario.deorbit.to_core(exclude=("mode", "mass_kg", "cd", "area_m2", "series_points", "launch_dates", "launch_span_years",
                                          "lifetime_horizon_years"))
    if max_duration_s is not None:
        d["max_duration_s"] = max_duration_s
    with _at("deorbit", "orbit", "environment", extra={"elements": "orbit", "space_weather": "environment"}):
        return DeorbitCase(elements=orbit_elements(scenario), mass_kg=mass, area_m2=area, cd=cd,
                           space_weather=orbit_space_weather(scenario), epoch=orbit_epoch(scenario),
                           atmosphere=scenario.environment.atmosphere, **d)


def orbit_failure_fields(scenario: Scenario) -> dict[str, str]:
    """Where a failure of a propagation points: NRLMSIS without a valid density for the
    indices is the space weather's fault (the solar cycle's, when one is given)."""
    return {"space_weather": "environment.solar_cycle" if scenario.environment.solar_cycle is not None else "environment.f107"}


# --- builders: one road from the models' outputs to the results ------------------------------
def frame_check_results(scenario: Scenario, config: Configuration, pressure_Pa: float, load_altitude_m: float) -> dict:
    """The frame at the scenario's gas load, as the fields of FrameCheckResults: the paper's check
    (Eqs. 34-37, at ``frame.gas_temperature_K``) and the pressure limits at the cold and the hot case
    (:func:`~idsice_core.models.inflatable_frame.frame_limits`), whose verdict is ``ok``."""
    material = frame_material(scenario)
    leak_rate = scenario.frame.to_core()["leak_rate_mol_s"]
    with _at("frame"):
        check = inflatable_frame.frame_check(config, material, scenario.frame.gas_moles, pressure_Pa)
        limits = inflatable_frame.frame_limits(config, material, scenario.frame.gas_moles, pressure_Pa, leak_rate)
        film = inflatable_frame.film_mass_kg(config, material)
    return {
        "gas_moles": check.gas_moles, "min_moles": check.min_moles, "min_moles_deflection": check.min_moles_deflection,
        "min_moles_stress": check.min_moles_stress, "governing": check.governing, "deflection_m": check.deflection_m,
        "allowable_deflection_m": check.allowable_deflection_m, "stress_Pa": check.stress_Pa,
        "allowable_stress_Pa": check.allowable_stress_Pa, "paper_ok": check.ok,
        "ok": limits.ok, "verdict": limits.verdict, "reason": limits.reason, "window_moles": limits.window_moles,
        "window_min_governing": limits.window_min_governing, "window_max_governing": limits.window_max_governing,
        "gas_temperature_range_K": (limits.cold_K, limits.hot_K), "gas_pressure_Pa": (limits.pressure_cold_Pa, limits.pressure_hot_Pa),
        "volume_m3": limits.volume_m3, "wall_stress_Pa": limits.wall_stress_Pa, "hoop_stress_Pa": limits.hoop_stress_Pa,
        "axial_stress_Pa": limits.axial_stress_Pa, "bending_stress_Pa": limits.bending_stress_Pa,
        "bending_moment_Nm": limits.bending_moment_Nm, "wrinkling_moment_Nm": limits.wrinkling_moment_Nm,
        "collapse_moment_Nm": limits.collapse_moment_Nm, "wrinkling_pressure_Pa": limits.wrinkling_pressure_Pa,
        "burst_pressure_Pa": limits.burst_pressure_Pa,
        "leak_time_days": None if limits.leak_time_s is None else limits.leak_time_s / SECONDS_PER_DAY,
        "film_mass_kg": film, "frame_mass_kg": config.frame_mass_kg, "film_within_frame_mass": film <= config.frame_mass_kg,
        "load_N_m": check.load_N_m, "span_m": check.span_m, "design_pressure_Pa": pressure_Pa,
        "load_altitude_km": load_altitude_m / 1e3,
    }


def sizing_results(scenario: Scenario, config: Configuration, surface: aero.SurfaceModel, flow: aero.FlowCondition,
                   load_flow: aero.FlowCondition, *, max_torque: bool = True) -> SizingResults:
    """The sizing of ``scenario`` from its flows at the attitude altitude and at the frame's load case.

    ``max_torque=False`` leaves out the numerical torque search (``max_torque_Nm`` null), for
    batch studies that do not ask for it.
    """
    pressure = inflatable_frame.design_pressure_Pa(load_flow, surface)
    return build(SizingResults, "sizing", {
        "inertia_geometry_kgm2": config.inertia_kgm2(),
        "inertia_used_kgm2": inertia_kgm2(scenario, config),
        "total_mass_kg": config.total_mass_kg,
        "sail_mass_each_kg": config.sail_mass_each_kg,
        "sail_area_m2": config.total_sail_area_m2,
        "sail_area_each_m2": config.sail_area_m2,
        "sail_length_m": config.sail_length_m,
        "sail_width_m": config.sail_width_m,
        "cd_face_on": aero.cd_face_on(flow.speed_ratio, flow.wall_to_gas_temperature, surface.sigma_n),
        "max_torque_Nm": authority.max_torque_numerical(config, flow, surface) if max_torque else None,
        "max_yaw_torque_eq38_Nm": authority.max_yaw_torque_eq38(config, flow, surface),
        "flow": {
            "altitude_km": scenario.attitude.altitude_km,
            "dynamic_pressure_Pa": flow.dynamic_pressure_Pa,
            "speed_ratio": flow.speed_ratio,
            "wall_to_gas_temperature": flow.wall_to_gas_temperature,
        },
        "frame": frame_check_results(scenario, config, pressure, frame_load_altitude_m(scenario)),
    })


def with_frame_gas(sizing: SizingResults, scenario: Scenario) -> SizingResults:
    """``sizing`` with its frame check redone for ``scenario.frame.gas_moles`` and ``leak_rate_mol_per_day``.

    The design pressure and the geometry are those ``sizing`` was computed with: only the
    frame check (:func:`frame_check_results`, microseconds) runs again. For a change of the
    gas load or the leak rate alone (the dashboard's gas slider) this equals
    :func:`evaluate_sizing` without repeating the torque search.
    """
    with _numerics("sizing"):
        frame = frame_check_results(scenario, configuration(scenario), sizing.frame.design_pressure_Pa,
                                    1e3 * sizing.frame.load_altitude_km)
        return sizing.model_copy(update={"frame": build(type(sizing.frame), "sizing.frame", frame)})


def deorbit_results(scenario: Scenario, case: DeorbitCase, result: DeorbitResult, spread: dict[float, float | None] | None,
                    *, series: bool = True) -> DeorbitResults:
    """The de-orbit results of ``case``'s propagation and its spread (None: not computed)."""
    data = {
        "reentry_s": result.reentry_s,
        "reentry_date": reentry_date(case.epoch, result.reentry_s),
        "epoch": iso_utc(case.epoch),
        "reentered": result.reentered,
        "message": result.message,
        "mass_kg": case.mass_kg,
        "cd": case.cd,
        "area_m2": case.area_m2,
        **drag_summary(scenario, case),
        "spread_reentry_s": None if spread is None else {f"f107_{f:g}": spread[f] for f in SPREAD_F107},
        "space_weather": space_weather_results(scenario, case.epoch, case.max_duration_s if result.reentry_s is None else result.reentry_s),
        "series": None,
    }
    if series:
        s = result.series
        idx = sample_indices(len(s.t_s), scenario.deorbit.series_points)
        data["series"] = {
            "t_s": s.t_s[idx],
            "altitude_km": s.altitude_m[idx] / 1e3,
            "perigee_alt_km": s.perigee_alt_m[idx] / 1e3,
            "apogee_alt_km": s.apogee_alt_m[idx] / 1e3,
            "semi_major_axis_km": s.semi_major_axis_m[idx] / 1e3,
        }
    return build(DeorbitResults, "deorbit", data)


def reentry_date(epoch_utc: np.datetime64, reentry_s: float | None) -> str | None:
    """``epoch + reentry_s`` as UTC ISO 8601 to the millisecond (``2019-01-01T03:15:36.123Z``), or None."""
    if reentry_s is None:
        return None
    when = np.datetime64(epoch_utc, "ms") + np.timedelta64(int(round(reentry_s * 1e3)), "ms")
    return f"{when}Z"


def iso_utc(when: np.datetime64) -> str:
    """A UTC instant as ISO 8601 to the microsecond (``2008-09-20T12:25:40.104192Z``)."""
    return f"{np.datetime64(when, 'us')}Z"


def lifetime_results(scenario: Scenario, case: DeorbitCase, result: LifetimeResult,
                     launches: list[LifetimeResult] | None = None) -> LifetimeResults:
    """The lifetime results of an :func:`~idsice_core.models.lifetime.estimate_lifetime` run of
    ``case`` (from its epoch), and of its runs at other launch dates (None: not computed)."""
    span_s = (lifetime_horizon_s(scenario) if result.days is None else result.days * SECONDS_PER_DAY)
    return build(LifetimeResults, "lifetime", {
        "vs_epoch": None if launches is None else launch_dates_results(scenario, case, launches),
        "epoch": iso_utc(case.epoch),
        "days": result.days, "reentry_date": reentry_date(case.epoch, None if result.days is None else result.days * SECONDS_PER_DAY),
        "reentered": result.reentered, "method": result.method, "message": result.message,
        **drag_summary(scenario, case),
        "compliance": {"rule_25y": result.compliance.rule_25y, "rule_5y": result.compliance.rule_5y},
        "space_weather": space_weather_results(scenario, case.epoch, span_s),
    })


# --- parts ---------------------------------------------------------------------------------
def sizing_flow_points(scenario: Scenario) -> list[tuple[float, str]]:
    """The two flows of the sizing, as (altitude_m, the field that sets it): the attitude case's
    circular orbit, and the frame's load case (the batch engine evaluates the same points)."""
    return [(1e3 * scenario.attitude.altitude_km, "attitude.altitude_km"), (frame_load_altitude_m(scenario), frame_load_field(scenario))]


def evaluate_sizing(scenario: Scenario) -> SizingResults:
    """Mass, inertia, area, Cd, torque authority and the frame check."""
    with _numerics("sizing"):
        config = configuration(scenario)
        surface = surface_model(scenario)
        flow, load_flow = flows_at(scenario, sizing_flow_points(scenario), surface)
        return sizing_results(scenario, config, surface, flow, load_flow)


def evaluate_attitude(scenario: Scenario) -> AttitudeResults:
    """Closed-loop attitude control (Table 1 case): settle times, torque, energy and the series."""
    with _numerics("attitude"):
        case = attitude_case(scenario)
        with _at("attitude", "attitude.lqr", "spacecraft"):
            result = simulate_attitude(case)
        s = result.series
        points = scenario.attitude.series_points
        idx = sample_indices(len(s.t_s), points)
        lin = sample_indices(len(s.linear_t_s), points)
        return build(AttitudeResults, "attitude", {
            "linear_settle_s": result.linear_settle_s,
            "settle_s": result.settle_s,
            "peak_torque_Nm": result.peak_torque_Nm,
            "torque_error_rel": result.torque_error_rel,
            "energy_J": result.energy_J,
            "energy_per_element_J": result.energy_per_element_J,
            "series": {
                "element_labels": element_labels(case.config.n_sails),
                "t_s": s.t_s[idx],
                "euler_deg": np.degrees(s.euler_rad[idx]),
                "rates_deg_s": np.degrees(s.rates_rad_s[idx]),
                "torque_cmd_Nm": s.torque_cmd_Nm[idx],
                "torque_real_Nm": s.torque_real_Nm[idx],
                "deltas_deg": np.degrees(s.deltas_rad[idx]),
                "drag_N": s.drag_N[idx],
                "energy_J": s.energy_J[idx],
                "linear_t_s": s.linear_t_s[lin],
                "linear_euler_deg": np.degrees(s.linear_euler_rad[lin]),
                "linear_torque_Nm": s.linear_torque_Nm[lin],
            },
        })


def evaluate_deorbit(scenario: Scenario) -> DeorbitResults:
    """Numerical de-orbit (Table 3 case, Fig. 12): re-entry time and date, the F10.7 spread, the series."""
    with _numerics("deorbit"):
        case = deorbit_case(scenario)
        with _at("deorbit", extra=orbit_failure_fields(scenario)):
            result = propagate_deorbit(case)
            spread = reentry_spread(case, f107_values=SPREAD_F107)
        return deorbit_results(scenario, case, result, spread)


def launch_dates_results(scenario: Scenario, case: DeorbitCase, launches: list[LifetimeResult]) -> dict:
    """The fields of LaunchDatesResults of the lifetimes at the launch dates."""
    offsets = launch_offsets_s(len(launches), scenario.deorbit.launch_span_years * SECONDS_PER_JULIAN_YEAR)
    epochs = [f"{np.datetime64(case.epoch + np.timedelta64(int(round(dt * 1e9)), 'ns'), 's')}Z" for dt in offsets]
    days = [r.days for r in launches]
    span = [math.inf if d is None else d for d in days]
    worst, best = int(np.argmax(span)), int(np.argmin(span))
    rules = launches[worst].compliance
    return {"epochs": epochs, "days": days, "worst_days": days[worst], "worst_epoch": epochs[worst],
            "best_days": days[best], "best_epoch": epochs[best],
            "compliance_worst": {"rule_25y": rules.rule_25y, "rule_5y": rules.rule_5y}}


def lifetime_horizon_s(scenario: Scenario) -> float:
    """How far the lifetime searches, s: ``deorbit.lifetime_horizon_years``."""
    return scenario.deorbit.lifetime_horizon_years * SECONDS_PER_JULIAN_YEAR


def evaluate_lifetime(scenario: Scenario, *, launch_dates: bool = True) -> LifetimeResults:
    """Orbital lifetime of the de-orbit configuration, the 25-year / 5-year rules, and (with
    ``launch_dates`` and ``deorbit.launch_dates`` > 0) the lifetime against the launch date."""
    with _numerics("lifetime"):
        case = deorbit_case(scenario)
        with _at("deorbit", extra=orbit_failure_fields(scenario)):
            horizon = lifetime_horizon_s(scenario)
            result = estimate_lifetime(case, max_duration_s=horizon)
            count = scenario.deorbit.launch_dates
            launches = None
            if launch_dates and count > 0:
                offsets = launch_offsets_s(count, scenario.deorbit.launch_span_years * SECONDS_PER_JULIAN_YEAR)
                # the first date is the epoch's own run
                launches = [result, *lifetimes_vs_launch(case, offsets[1:], max_duration_s=horizon)]
            return lifetime_results(scenario, case, result, launches)


def evaluate_cd_profile(scenario: Scenario) -> CdProfileResults:
    """Fig. 8: face-on Cd (Eq. 28) against altitude in the scenario's atmosphere."""
    with _numerics("cd_profile"), _at("environment"):
        cd = cd_face_on_profile(FIG8_ALTITUDES_KM * 1e3, surface_model(scenario), space_weather(scenario),
                                model=scenario.environment.atmosphere, time=epoch(scenario))
        return build(CdProfileResults, "cd_profile", {"altitude_km": FIG8_ALTITUDES_KM, "cd": cd})


def evaluate_linear_attitude(scenario: Scenario) -> LinearAttitudeResults:
    """The linear LQR response of the attitude case (the live settle time and the first curves)."""
    with _numerics("linear_attitude"):
        case = attitude_case(scenario)
        with _at("attitude", "attitude.lqr", "spacecraft"):
            response = linear_response(case.inertia_kgm2, case.orbital_rate_rad_s, case.initial_euler_rad,
                                       case.initial_rates_rad_s, duration_s=case.duration_s, step_s=case.control_period_s,
                                       weights=case.weights, horizon=case.horizon)
        idx = sample_indices(len(response.t_s), scenario.attitude.series_points)
        return build(LinearAttitudeResults, "linear_attitude", {
            "linear_settle_s": response.settle_s,
            "linear_peak_torque_Nm": response.peak_torque_Nm,
            "t_s": response.t_s[idx],
            "euler_deg": np.degrees(response.euler_rad[idx]),
            "torque_Nm": response.torque_Nm[idx],
        })


def evaluate_authority_curve(scenario: Scenario) -> AuthorityCurveResults:
    """Fig. 14: maximum torque per axis and Eq. (38) against sail scale, for the design at sail scale 1.

    The curve does not depend on the scenario's own sail scale; the dashboard marks the
    current design with the sizing's maximum torque.
    """
    with _numerics("authority_curve"):
        base = scenario.model_copy(update={"spacecraft": scenario.spacecraft.model_copy(update={"sail_scale": 1.0})})
        surface = surface_model(scenario)
        curve = authority.torque_vs_sail_scale(configuration(base), flow_at(scenario, 1e3 * scenario.attitude.altitude_km, surface),
                                               surface, FIG14_SCALES)
        return build(AuthorityCurveResults, "authority_curve", {
            "sail_scale": curve.scales, "area_m2": curve.area_m2, "max_torque_Nm": curve.max_torque_Nm, "eq38_Nm": curve.eq38_Nm,
        })


def frame_load_pressure_Pa(scenario: Scenario, surface: aero.SurfaceModel | None = None) -> float:
    """The sails' normal pressure pn of the frame's load case (face-on at :func:`frame_load_altitude_m`), Pa."""
    surface = surface or surface_model(scenario)
    flow = flow_at(scenario, frame_load_altitude_m(scenario), surface, field=frame_load_field(scenario))
    return inflatable_frame.design_pressure_Pa(flow, surface)


def evaluate_frame_window_curve(scenario: Scenario) -> FrameWindowCurveResults:
    """The frame's gas window against sail scale (FRAME_WINDOW_SCALES), for the design at sail scale 1.

    Like Fig. 14 the curve does not depend on the scenario's own sail scale, nor on its gas load;
    the dashboard marks the current design with the sizing's gas load.
    """
    with _numerics("frame_window_curve"):
        base = scenario.model_copy(update={"spacecraft": scenario.spacecraft.model_copy(update={"sail_scale": 1.0})})
        pressure = frame_load_pressure_Pa(scenario)
        with _at("frame"):
            curve = inflatable_frame.window_vs_sail_scale(configuration(base), frame_material(scenario), pressure,
                                                          FRAME_WINDOW_SCALES)
        return build(FrameWindowCurveResults, "frame_window_curve", {
            "sail_scale": curve.scales, "area_m2": curve.area_m2, "min_moles": curve.min_moles, "max_moles": curve.max_moles,
            "paper_min_moles": curve.paper_min_moles,
        })


def evaluate_track(scenario: Scenario) -> TrackResults:
    """The de-orbit trajectory for the Earth view, from the same propagation as the de-orbit.

    The propagator's ECI states are thinned to TRACK_SAMPLES and each interval is filled
    with TRACK_SUBSTEPS points of the two-body arc from its start
    (:func:`~idsice_core.models.orbit.kepler_arcs`), so the drawn path is smooth even where
    the integrator took long steps.
    """
    with _numerics("track"):
        with _at("deorbit", extra=orbit_failure_fields(scenario)):
            series = propagate_deorbit(deorbit_case(scenario)).series
        idx = sample_indices(len(series.t_s), TRACK_SAMPLES)
        t, r, v = series.t_s[idx], series.position_m[idx], series.velocity_m_s[idx]
        dt = np.diff(t)[:, None] * (np.arange(TRACK_SUBSTEPS) / TRACK_SUBSTEPS)[None, :]
        arcs = kepler_arcs(r[:-1], v[:-1], dt)[0]
        points = np.concatenate([arcs.reshape(-1, 3), r[-1:]])
        times = np.concatenate([(t[:-1, None] + dt).reshape(-1), t[-1:]])
        return build(TrackResults, "track", {"t_s": times, "position_m": points})


def evaluate_compliance(scenario: Scenario):
    """The disposal Monte Carlo and the failure table (:mod:`idsice_core.mission.compliance`), in this process."""
    from .compliance import evaluate_compliance as run  # it runs the batch engine, which imports this module

    return run(scenario)


@dataclass(frozen=True)
class PartSpec:
    """One part: its evaluation function, its result class and the scenario fields it reads.

    ``inputs`` are dotted scenario paths (sections or fields): two scenarios that agree on
    them give the same result, which is what the dashboard's cache keys on.
    """

    name: str
    compute: Callable[[Scenario], Result]
    result: type[Result]
    inputs: tuple[str, ...]


_ORBIT_INPUTS = ("spacecraft", "surface", "environment", "orbit", "deorbit", "attitude.failed_elements")
#: Frame fields that only the frame check reads: :func:`with_frame_gas` redoes it for them, and the
#: gas-window curve does not depend on them.
FRAME_CHECK_ONLY = ("gas_moles", "leak_rate_mol_per_day")
#: The spacecraft fields but its sail scale: the inputs of the curves against sail scale.
_DESIGN_AT_ANY_SCALE = tuple(f"spacecraft.{name}" for name in Scenario.model_fields["spacecraft"].annotation.model_fields
                             if name != "sail_scale")
#: Every part, by name (module-level functions, so a process pool can run them).
PART_SPECS: dict[str, PartSpec] = {spec.name: spec for spec in (
    PartSpec("sizing", evaluate_sizing, SizingResults,
             ("spacecraft", "surface", "environment", "attitude.altitude_km", "orbit.perigee_alt_km", "orbit.tle", "frame")),
    PartSpec("attitude", evaluate_attitude, AttitudeResults, ("spacecraft", "surface", "environment", "attitude", "motor")),
    PartSpec("deorbit", evaluate_deorbit, DeorbitResults, _ORBIT_INPUTS),
    PartSpec("lifetime", evaluate_lifetime, LifetimeResults, _ORBIT_INPUTS),
    PartSpec("cd_profile", evaluate_cd_profile, CdProfileResults, ("surface", "environment")),
    PartSpec("linear_attitude", evaluate_linear_attitude, LinearAttitudeResults, ("spacecraft", "attitude")),
    # Fig. 14 is drawn for the design at sail scale 1: the sail scale only moves the current point.
    PartSpec("authority_curve", evaluate_authority_curve, AuthorityCurveResults,
             (*_DESIGN_AT_ANY_SCALE, "surface", "environment", "attitude.altitude_km")),
    # The gas window against sail scale: neither the sail scale nor the gas load moves the curve.
    PartSpec("frame_window_curve", evaluate_frame_window_curve, FrameWindowCurveResults,
             (*_DESIGN_AT_ANY_SCALE, "surface", "environment", "orbit.perigee_alt_km", "orbit.tle",
              *(f"frame.{name}" for name in Scenario.model_fields["frame"].annotation.model_fields if name not in FRAME_CHECK_ONLY))),
    PartSpec("track", evaluate_track, TrackResults, _ORBIT_INPUTS),
    PartSpec("compliance", evaluate_compliance, ComplianceMonteCarloResults,
             (*_ORBIT_INPUTS, "attitude.altitude_km", "motor", "compliance")),
)}
#: The evaluation function of each part.
PART_FUNCTIONS: dict[str, Callable[[Scenario], Result]] = {name: spec.compute for name, spec in PART_SPECS.items()}
#: Submission order for an executor: the usually longest part first.
_LONGEST_FIRST = ("compliance", "attitude", "deorbit", "lifetime", "sizing")


def evaluate_part(part: str, scenario: Scenario) -> Result:
    """The results of one part (a name of :data:`PART_SPECS`)."""
    spec = PART_SPECS.get(part)
    if spec is None:
        raise IdsiceError(f"part must be one of {', '.join(PART_SPECS)}, got {part!r}", parameter="parts")
    return spec.compute(scenario)


def evaluate(scenario: Scenario, parts: Iterable[str] = PARTS, *, progress: ProgressCallback | None = None,
             executor: Executor | None = None) -> EvaluationResults:
    """Evaluate the requested parts of ``scenario`` (of :data:`PARTS`, in that order).

    ``executor`` (e.g. a ``concurrent.futures.ProcessPoolExecutor``) runs the parts
    concurrently, longest first; the results are the same numbers as without it. ``progress``
    then reports each part as it is collected.

    Raises :class:`~idsice_core.errors.IdsiceError` (``parameter`` = the scenario field's
    dotted path, or the part's name for a numerical failure).
    """
    wanted = list(dict.fromkeys(parts))
    known = PARTS + OPTIONAL_PARTS
    unknown = [p for p in wanted if p not in known]
    if unknown:
        raise IdsiceError(f"parts must be among {', '.join(known)}, got {', '.join(map(str, unknown))}", parameter="parts")
    ordered = [p for p in known if p in wanted]
    results: dict[str, Result] = {}
    if executor is not None and len(ordered) > 1:
        start = time.perf_counter()
        futures = {part: executor.submit(PART_FUNCTIONS[part], scenario) for part in sorted(ordered, key=_LONGEST_FIRST.index)}
        try:
            for index, part in enumerate(ordered, start=1):
                if progress is not None:
                    progress(part, index, len(ordered), None)
                results[part] = futures[part].result()
                if progress is not None:
                    progress(part, index, len(ordered), time.perf_counter() - start)
        finally:
            for future in futures.values():
                future.cancel()
        return EvaluationResults(**results)
    for index, part in enumerate(ordered, start=1):
        if progress is not None:
            progress(part, index, len(ordered), None)
        start = time.perf_counter()
        results[part] = PART_FUNCTIONS[part](scenario)
        if progress is not None:
            progress(part, index, len(ordered), time.perf_counter() - start)
    return EvaluationResults(**results)


# --- series and CSV ------------------------------------------------------------------------
def sample_indices(n: int, points: int) -> np.ndarray:
    """At most ``points`` indices spread evenly over range(n), always including the first and last."""
    if n <= points:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, points)).astype(int))


def element_labels(n_sails: int) -> list[str]:
    """Labels of the 2n elements in the flat order of idsice_core.models.coordinate_frames: s0e1, s0e2, s1e1, ..."""
    return [f"s{i}e{j}" for i in range(n_sails) for j in (1, 2)]


_AXES = ("x", "y", "z")
_EULER = ("roll", "pitch", "yaw")

#: Series names accepted by :func:`series_table` and :func:`series_csv`.
SERIES = ("attitude", "attitude_linear", "deorbit")


def series_table(results: EvaluationResults | dict, which: str) -> tuple[list[str], np.ndarray]:
    """One time series of ``results`` as (column names, rows): vectors flattened per component."""
    if which not in SERIES:
        raise IdsiceError(f"series must be one of {', '.join(SERIES)}, got {which!r}", parameter="series")
    if isinstance(results, BaseModel):
        results = results.to_json_dict()
    part = "deorbit" if which == "deorbit" else "attitude"
    if part not in results or results[part].get("series") is None:
        raise IdsiceError(f"series {which!r} needs the {part} results", parameter="series")
    s = results[part]["series"]
    columns: list[str] = []
    data: list[np.ndarray] = []

    def add(names, values):
        values = np.asarray(values, dtype=float)
        values = values.reshape(len(values), -1)
        columns.extend(names)
        data.append(values)

    if which == "attitude":
        add(["t_s"], s["t_s"])
        add([f"{a}_deg" for a in _EULER], s["euler_deg"])
        add([f"{a}_rate_deg_s" for a in _EULER], s["rates_deg_s"])
        add([f"torque_cmd_{a}_Nm" for a in _AXES], s["torque_cmd_Nm"])
        add([f"torque_real_{a}_Nm" for a in _AXES], s["torque_real_Nm"])
        add([f"delta_{label}_deg" for label in s["element_labels"]], s["deltas_deg"])
        add(["drag_N"], s["drag_N"])
        add(["energy_J"], s["energy_J"])
    elif which == "attitude_linear":
        add(["t_s"], s["linear_t_s"])
        add([f"{a}_deg" for a in _EULER], s["linear_euler_deg"])
        add([f"torque_{a}_Nm" for a in _AXES], s["linear_torque_Nm"])
    else:
        for name in ("t_s", "altitude_km", "perigee_alt_km", "apogee_alt_km", "semi_major_axis_km"):
            add([name], s[name])
    return columns, np.hstack(data)


def series_csv(results: EvaluationResults | dict, which: str) -> str:
    """The series as CSV text (header row, then one row per sample; numbers round-trip)."""
    columns, rows = series_table(results, which)
    out = io.StringIO()
    out.write(",".join(columns) + "\n")
    for row in rows:
        out.write(",".join(repr(float(v)) for v in row) + "\n")
    return out.getvalue()


# --- helpers -------------------------------------------------------------------------------
def build(model: type[Result], part: str, data: dict) -> Result:
    """``model`` from ``data`` (numpy values allowed); a NaN or infinity is a NumericalError
    naming the field, ``parameter`` the part."""
    try:
        return model.model_validate(_plain(data))
    except ValidationError as exc:
        first = exc.errors(include_url=False)[0]
        where = ".".join(str(p) for p in (part, *first["loc"]))
        top = part.split(".", 1)[0]
        if first["type"] == "finite_number":
            raise NumericalError(f"{where} is not finite", parameter=top) from None
        raise NumericalError(f"{where}: {first['msg']}", parameter=top) from None


def _plain(value):
    """numpy values as plain Python (arrays as nested lists), recursively."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    return value


_SECTIONS = tuple(Scenario.model_fields)


def _section_class(path: str):
    """The scenario section model at dotted ``path`` (``attitude.lqr``,
    ``attitude.failed_elements.0``), or None if ``path`` is a field, not a section."""
    model = Scenario
    for name in path.split("."):
        if name.isdigit():
            continue  # an item of a list of sections: the item's model, already found
        info = model.model_fields.get(name)
        if info is None:
            return None
        annotation = info.annotation
        candidates = [annotation, *typing.get_args(annotation)]
        for candidate in list(candidates):
            candidates.extend(typing.get_args(candidate))
        model = next((c for c in candidates if isinstance(c, type) and issubclass(c, BaseModel)), None)
        if model is None:
            return None
    return model


@contextmanager
def _at(target: str, *also: str, extra: dict[str, str] | None = None):
    """Re-label a model error's ``parameter`` with the scenario field's dotted path.

    ``target`` is the section (``attitude``) or the field (``attitude.altitude_km``) the
    model was built from. A model parameter maps to the field that the section's
    declarations name (:meth:`_Section.core_fields`), in ``target`` first, then in each
    section of ``also``; ``extra`` maps model parameters with no field of their own to a
    field name in ``target`` or to a full path. Anything else is blamed on ``target``.
    """
    try:
        yield
    except IdsiceError as exc:
        name = exc.parameter or ""
        if "." in name and name.split(".", 1)[0] in _SECTIONS:
            raise  # already a scenario path
        exc.parameter = _field_for(name, target, also, extra or {})
        raise


def _field_for(name: str, target: str, also: tuple[str, ...], extra: dict[str, str]) -> str:
    if name in extra:
        mapped = extra[name]
        return mapped if mapped.split(".", 1)[0] in _SECTIONS else f"{target}.{mapped}"
    for section in (target, *also):
        model = _section_class(section)
        if model is not None and name in model.core_fields():
            return f"{section}.{model.core_fields()[name]}"
    return target


@contextmanager
def _numerics(part: str):
    """Turn a numerical failure inside ``part`` into a NumericalError naming the part."""
    try:
        yield
    except IdsiceError:
        raise
    except (ArithmeticError, ValueError) as exc:  # LinAlgError is a ValueError
        raise NumericalError(f"{part}: numerical failure: {exc}", parameter=part) from exc
