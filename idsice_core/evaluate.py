"""The one evaluation path: a :class:`~idsice_core.scenario.Scenario` in, plain-JSON results out.

This module converts the scenario's boundary units (km, deg, days, mN m) to SI, builds the
core's inputs and calls the core models; it computes no physics of its own. The API, the
CLI and the dashboard all call :func:`evaluate` or one of its parts, so they cannot drift
apart. Results are dicts of JSON types (floats, lists, bools, None) with units in the key
names; NaN or infinity never leaves this module (a non-finite number is a
:class:`~idsice_core.errors.NumericalError`).

Result keys
-----------
sizing
    ``inertia_geometry_kgm2`` (Eq. 15), ``inertia_used_kgm2`` (the override if set),
    ``total_mass_kg``, ``sail_area_m2`` (all sails, n l w), ``sail_area_each_m2``,
    ``cd_face_on`` (Eq. 28 at the attitude altitude), ``max_torque_Nm`` [3] (numerical
    maximum per body axis), ``max_yaw_torque_eq38_Nm`` (Eq. 38), ``flow`` and ``frame``
    {``min_moles``, ``governing``, ``deflection_m``, ``stress_Pa``, ``ok``, ...} (Eqs. 34-37,
    sails face-on at ``frame.load_altitude_km``, default the orbit's perigee).
attitude
    ``linear_settle_s``, ``settle_s`` (closed loop), ``peak_torque_Nm``,
    ``torque_error_rel``, ``energy_J``, ``energy_per_element_J`` and ``series``.
deorbit
    ``reentry_s`` (None without re-entry within ``max_days``), ``reentered``, ``message``,
    ``cd``, ``area_m2``, ``mass_kg``, ``spread_reentry_s`` {``f107_70``, ``f107_150``,
    ``f107_250``} and ``series``.
lifetime
    ``days`` (None without re-entry within 100 years), ``reentered``, ``method``,
    ``message`` and ``compliance`` {``rule_25y``, ``rule_5y``}.

Units at the boundary: km, deg, deg/s and days in the scenario; the results keep the
scenario's units for angles and altitudes (``euler_deg``, ``altitude_km``) and SI otherwise.
"""

from __future__ import annotations

import io
import math
import time
import typing
from concurrent.futures import Executor
from contextlib import contextmanager
from typing import Callable, Iterable

import numpy as np

from . import aero, authority, frame
from .allocation import StuckElement
from .atmosphere import SpaceWeather
from .attitude import AttitudeCase, simulate_attitude
from .constants import SECONDS_PER_DAY
from .environment import flow_condition
from .errors import IdsiceError, NumericalError
from .geometry import Configuration, Mode
from .lifetime import estimate_lifetime
from .lqr import LqrWeights
from .motor import Motor
from .orbit import DeorbitCase, OrbitElements, ballistic_properties, propagate_deorbit, reentry_spread
from .scenario import Scenario
from .solar import SolarCycle

PARTS: tuple[str, ...] = ("sizing", "attitude", "deorbit", "lifetime")

#: Solar-activity cases of the re-entry spread (sfu): low, moderate and high F10.7.
SPREAD_F107 = (70.0, 150.0, 250.0)

#: progress(part, index, total, elapsed_s): called by :func:`evaluate` as each part starts
#: (elapsed_s None) and ends (elapsed_s its run time, s).
ProgressCallback = Callable[[str, int, int, "float | None"], None]


# --- boundary conversions ------------------------------------------------------------------
def configuration(scenario: Scenario) -> Configuration:
    """The spacecraft's :class:`Configuration` (SI), with ``sail_scale`` applied."""
    sc = scenario.spacecraft
    with _at("spacecraft", {"n_sails": "sail_count", "sail_scale": "sail_scale"}):
        config = Configuration(
            n_sails=sc.sail_count, cubesat_edge_m=sc.cubesat_edge_m, sail_length_m=sc.sail_length_m,
            sail_width_m=sc.sail_width_m, cubesat_mass_kg=sc.cubesat_mass_kg, element_mass_kg=sc.element_mass_kg,
            sail_mass_kg=sc.sail_mass_kg, frame_mass_kg=sc.frame_mass_kg,
        )
        return config if sc.sail_scale == 1.0 else config.scaled(sc.sail_scale)


def inertia_kgm2(scenario: Scenario, config: Configuration | None = None) -> np.ndarray:
    """Inertia used by the attitude model: the override if given, else Eq. (15), kg m^2."""
    override = scenario.spacecraft.inertia_override_kgm2
    if override is not None:
        return np.array(override, dtype=float)
    return (config or configuration(scenario)).inertia_kgm2()


def surface_model(scenario: Scenario) -> aero.SurfaceModel:
    """The sails' :class:`~idsice_core.aero.SurfaceModel`."""
    s = scenario.surface
    with _at("surface"):
        return aero.SurfaceModel(sigma_n=s.sigma_n, sigma_t=s.sigma_t, wall_temperature_K=s.wall_temperature_K, faces=s.faces)


def space_weather(scenario: Scenario) -> SpaceWeather:
    """Constant space weather of the scenario's environment."""
    env = scenario.environment
    with _at("environment"):
        return SpaceWeather(f107=env.f107, f107a=env.f107a, ap=env.ap)


def orbit_space_weather(scenario: Scenario) -> SpaceWeather | SolarCycle:
    """Space weather of the de-orbit and lifetime: the solar cycle if given, else the constant indices."""
    env = scenario.environment
    cycle = env.solar_cycle
    if cycle is None:
        return space_weather(scenario)
    with _at("environment.solar_cycle", {"phase_rad": "phase_deg", "ap": "environment.ap"}):
        return SolarCycle(f107_min=cycle.f107_min, f107_max=cycle.f107_max, period_days=cycle.period_days,
                          phase_rad=math.radians(cycle.phase_deg), ap=env.ap)


def epoch(scenario: Scenario) -> np.datetime64:
    """The scenario epoch as a UTC ``datetime64[ns]``."""
    utc = scenario.environment.epoch
    return np.datetime64(utc.replace(tzinfo=None).isoformat(), "ns")


def flow_at(scenario: Scenario, altitude_m: float, surface: aero.SurfaceModel | None = None,
            weather: SpaceWeather | None = None, *, field: str = "attitude.altitude_km") -> aero.FlowCondition:
    """Free-stream condition on a circular orbit at ``altitude_m`` in the scenario's environment."""
    env = scenario.environment
    with _at(field, {"f107": "environment.f107", "f107a": "environment.f107a", "ap": "environment.ap", "time": "environment.epoch"},
             absolute=True):
        return flow_condition(
            altitude_m, surface or surface_model(scenario), weather or space_weather(scenario),
            model=env.atmosphere, time=epoch(scenario),
            latitude_rad=math.radians(env.latitude_deg), longitude_rad=math.radians(env.longitude_deg),
        )


def frame_material(scenario: Scenario) -> frame.FrameMaterial:
    """The frame's :class:`~idsice_core.frame.FrameMaterial`."""
    f = scenario.frame
    with _at("frame"):
        return frame.FrameMaterial(
            tube_inner_radius_m=f.tube_inner_radius_m, wall_thickness_m=f.wall_thickness_m,
            wall_modulus_Pa=f.wall_modulus_Pa, allowable_stress_Pa=f.allowable_stress_Pa,
            deflection_ratio=f.deflection_ratio, gas_gamma=f.gas_gamma, gas_temperature_K=f.gas_temperature_K,
        )


def frame_load_altitude_m(scenario: Scenario) -> float:
    """Altitude of the frame's load case, m: ``frame.load_altitude_km`` or the orbit's perigee."""
    km = scenario.frame.load_altitude_km
    return 1e3 * (scenario.orbit.perigee_alt_km if km is None else km)


# --- parts ---------------------------------------------------------------------------------
def evaluate_sizing(scenario: Scenario) -> dict:
    """Mass, inertia, area, Cd, torque authority and the frame check (see the module docstring)."""
    with _numerics("sizing"):
        config = configuration(scenario)
        surface = surface_model(scenario)
        weather = space_weather(scenario)
        altitude_m = 1e3 * scenario.attitude.altitude_km
        flow = flow_at(scenario, altitude_m, surface, weather)
        load_altitude_m = frame_load_altitude_m(scenario)
        load_field = "frame.load_altitude_km" if scenario.frame.load_altitude_km is not None else "orbit.perigee_alt_km"
        load_flow = flow_at(scenario, load_altitude_m, surface, weather, field=load_field)
        pressure = frame.design_pressure_Pa(load_flow, surface)
        with _at("frame", {"gas_moles": "gas_moles"}):
            check = frame.frame_check(config, frame_material(scenario), scenario.frame.gas_moles, pressure)
        return _finite({
            "inertia_geometry_kgm2": config.inertia_kgm2(),
            "inertia_used_kgm2": inertia_kgm2(scenario, config),
            "total_mass_kg": config.total_mass_kg,
            "sail_area_m2": config.total_sail_area_m2,
            "sail_area_each_m2": config.sail_area_m2,
            "sail_length_m": config.sail_length_m,
            "sail_width_m": config.sail_width_m,
            "cd_face_on": aero.cd_face_on(flow.speed_ratio, flow.wall_to_gas_temperature, surface.sigma_n),
            "max_torque_Nm": authority.max_torque_numerical(config, flow, surface),
            "max_yaw_torque_eq38_Nm": authority.max_yaw_torque_eq38(config, flow, surface),
            "flow": {
                "altitude_km": scenario.attitude.altitude_km,
                "dynamic_pressure_Pa": flow.dynamic_pressure_Pa,
                "speed_ratio": flow.speed_ratio,
                "wall_to_gas_temperature": flow.wall_to_gas_temperature,
            },
            "frame": {
                "gas_moles": check.gas_moles,
                "min_moles": check.min_moles,
                "min_moles_deflection": check.min_moles_deflection,
                "min_moles_stress": check.min_moles_stress,
                "governing": check.governing,
                "deflection_m": check.deflection_m,
                "allowable_deflection_m": check.allowable_deflection_m,
                "stress_Pa": check.stress_Pa,
                "allowable_stress_Pa": check.allowable_stress_Pa,
                "ok": check.ok,
                "load_N_m": check.load_N_m,
                "span_m": check.span_m,
                "design_pressure_Pa": pressure,
                "load_altitude_km": load_altitude_m / 1e3,
            },
        })


def attitude_case(scenario: Scenario) -> AttitudeCase:
    """The :class:`~idsice_core.attitude.AttitudeCase` of the scenario (SI, rad)."""
    att, m = scenario.attitude, scenario.motor
    config = configuration(scenario)
    surface = surface_model(scenario)
    altitude_m = 1e3 * att.altitude_km
    flow = flow_at(scenario, altitude_m, surface)
    with _at("attitude.lqr"):
        weights = LqrWeights(q_angle=att.lqr.q_angle, q_rate=att.lqr.q_rate, r=att.lqr.r)
    with _at("motor"):
        motor = Motor(rated_power_W=m.rated_power_W, rated_speed_rpm=m.rated_speed_rpm, rated_torque_mNm=m.rated_torque_mNm, step_deg=m.step_deg)
    failed = []
    for i, item in enumerate(att.failed_elements):
        with _at(f"attitude.failed_elements.{i}", {"stuck_rad": "stuck_deg", "failed.sail": "sail", "failed.element": "element"}):
            failed.append(StuckElement(sail=item.sail, element=item.element, stuck_rad=math.radians(item.stuck_deg)))
    with _at("attitude", {"initial_euler_rad": "initial_euler_deg", "initial_rates_rad_s": "initial_rates_deg_s",
                          "altitude_m": "altitude_km", "inertia_kgm2": "spacecraft.inertia_override_kgm2"}):
        return AttitudeCase(
            config=config, inertia_kgm2=inertia_kgm2(scenario, config), surface=surface, flow=flow, altitude_m=altitude_m,
            initial_euler_rad=np.radians(att.initial_euler_deg), initial_rates_rad_s=np.radians(att.initial_rates_deg_s),
            duration_s=att.duration_s, control_period_s=att.control_period_s, weights=weights,
            horizon=att.lqr.horizon, failed=tuple(failed), motor=motor,
        )


def evaluate_attitude(scenario: Scenario) -> dict:
    """Closed-loop attitude control (Table 1 case): settle times, torque, energy and the series."""
    with _numerics("attitude"):
        case = attitude_case(scenario)
        with _at("attitude", {"weights": "lqr", "horizon": "lqr.horizon", "failed": "failed_elements",
                              "inertia_kgm2": "spacecraft.inertia_override_kgm2", "initial_euler_rad": "initial_euler_deg",
                              "initial_rates_rad_s": "initial_rates_deg_s"}):
            result = simulate_attitude(case)
        s = result.series
        points = scenario.attitude.series_points
        idx = sample_indices(len(s.t_s), points)
        lin = sample_indices(len(s.linear_t_s), points)
        return _finite({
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


def orbit_elements(scenario: Scenario) -> OrbitElements:
    """The scenario's initial :class:`~idsice_core.orbit.OrbitElements` (SI, rad)."""
    o = scenario.orbit
    with _at("orbit", {"perigee_alt_m": "perigee_alt_km", "apogee_alt_m": "apogee_alt_km", "inclination_rad": "inclination_deg",
                       "raan_rad": "raan_deg", "arg_perigee_rad": "arg_perigee_deg", "true_anomaly_rad": "true_anomaly_deg"}):
        return OrbitElements(
            perigee_alt_m=1e3 * o.perigee_alt_km, apogee_alt_m=1e3 * o.apogee_alt_km,
            inclination_rad=math.radians(o.inclination_deg), raan_rad=math.radians(o.raan_deg),
            arg_perigee_rad=math.radians(o.arg_perigee_deg), true_anomaly_rad=math.radians(o.true_anomaly_deg),
        )


def ballistic_data(scenario: Scenario) -> tuple[float, float, float]:
    """(mass_kg, cd, area_m2) of the de-orbit: the scenario's values, or the model's where null.

    The model (:func:`idsice_core.orbit.ballistic_properties`) uses the deorbit mode and the
    flow on a circular orbit at the perigee altitude.
    """
    d = scenario.deorbit
    config = configuration(scenario)
    mass = config.total_mass_kg if d.mass_kg is None else d.mass_kg
    if d.cd is not None and d.area_m2 is not None:
        return mass, d.cd, d.area_m2
    surface = surface_model(scenario)
    flow = flow_at(scenario, 1e3 * scenario.orbit.perigee_alt_km, surface, field="orbit.perigee_alt_km")
    with _at("deorbit", {"mode": "mode"}):
        cd, area = ballistic_properties(config, Mode(d.mode), surface, flow)
    return mass, float(cd if d.cd is None else d.cd), float(area if d.area_m2 is None else d.area_m2)


def deorbit_case(scenario: Scenario, *, max_duration_s: float | None = None) -> DeorbitCase:
    """The :class:`~idsice_core.orbit.DeorbitCase` of the scenario (SI)."""
    d = scenario.deorbit
    mass, cd, area = ballistic_data(scenario)
    with _at("deorbit", {"end_alt_m": "end_alt_km", "max_duration_s": "max_days", "perigee_alt_m": "orbit.perigee_alt_km",
                         "elements": "orbit", "atmosphere": "environment.atmosphere", "epoch": "environment.epoch",
                         "space_weather": "environment"}):
        return DeorbitCase(
            elements=orbit_elements(scenario), mass_kg=mass, area_m2=area, cd=cd,
            space_weather=orbit_space_weather(scenario), epoch=epoch(scenario), atmosphere=scenario.environment.atmosphere,
            end_alt_m=1e3 * d.end_alt_km, max_duration_s=d.max_days * SECONDS_PER_DAY if max_duration_s is None else max_duration_s,
        )


def evaluate_deorbit(scenario: Scenario) -> dict:
    """Numerical de-orbit (Table 3 case, Fig. 12): re-entry time, its solar-activity spread, the series."""
    with _numerics("deorbit"):
        case = deorbit_case(scenario)
        with _at("deorbit", _orbit_failure_fields(scenario)):
            result = propagate_deorbit(case)
            spread = reentry_spread(case, f107_values=SPREAD_F107)
        s = result.series
        idx = sample_indices(len(s.t_s), scenario.deorbit.series_points)
        return _finite({
            "reentry_s": result.reentry_s,
            "reentered": result.reentered,
            "message": result.message,
            "mass_kg": case.mass_kg,
            "cd": case.cd,
            "area_m2": case.area_m2,
            "spread_reentry_s": {f"f107_{f:g}": spread[f] for f in SPREAD_F107},
            "series": {
                "t_s": s.t_s[idx],
                "altitude_km": s.altitude_m[idx] / 1e3,
                "perigee_alt_km": s.perigee_alt_m[idx] / 1e3,
                "apogee_alt_km": s.apogee_alt_m[idx] / 1e3,
                "semi_major_axis_km": s.semi_major_axis_m[idx] / 1e3,
            },
        })


def _orbit_failure_fields(scenario: Scenario) -> dict[str, str]:
    """Where a failure of the propagation points: NRLMSIS without a valid density for the
    indices is the space weather's fault (the solar cycle's, when one is given)."""
    return {"space_weather": "environment.solar_cycle" if scenario.environment.solar_cycle is not None else "environment.f107"}


def evaluate_lifetime(scenario: Scenario) -> dict:
    """Orbital lifetime of the de-orbit configuration and the 25-year / 5-year rules."""
    with _numerics("lifetime"):
        case = deorbit_case(scenario)
        with _at("deorbit", _orbit_failure_fields(scenario)):
            result = estimate_lifetime(case)
        return _finite({
            "days": result.days,
            "reentered": result.reentered,
            "method": result.method,
            "message": result.message,
            "compliance": {"rule_25y": result.compliance.rule_25y, "rule_5y": result.compliance.rule_5y},
        })


def evaluate(scenario: Scenario, parts: Iterable[str] = PARTS, *, progress: ProgressCallback | None = None,
             executor: Executor | None = None) -> dict:
    """Evaluate the requested parts of ``scenario``: ``{part: results}`` in the order of PARTS.

    ``executor`` (e.g. a ``concurrent.futures.ProcessPoolExecutor``) runs the parts
    concurrently, longest first; the results are the same numbers as without it. ``progress``
    then reports each part as it is collected.

    Raises :class:`~idsice_core.errors.IdsiceError` (``parameter`` = the scenario field's
    dotted path, or the part's name for a numerical failure).
    """
    wanted = list(dict.fromkeys(parts))
    unknown = [p for p in wanted if p not in PARTS]
    if unknown:
        raise IdsiceError(f"parts must be among {', '.join(PARTS)}, got {', '.join(map(str, unknown))}", parameter="parts")
    ordered = [p for p in PARTS if p in wanted]
    results: dict = {}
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
        return results
    for index, part in enumerate(ordered, start=1):
        if progress is not None:
            progress(part, index, len(ordered), None)
        start = time.perf_counter()
        results[part] = PART_FUNCTIONS[part](scenario)
        if progress is not None:
            progress(part, index, len(ordered), time.perf_counter() - start)
    return results


#: The evaluation function of each part (module-level, so a process pool can run them).
PART_FUNCTIONS: dict[str, Callable[[Scenario], dict]] = {
    "sizing": evaluate_sizing, "attitude": evaluate_attitude, "deorbit": evaluate_deorbit, "lifetime": evaluate_lifetime,
}
#: Submission order for an executor: the usually longest part first.
_LONGEST_FIRST = ("attitude", "deorbit", "lifetime", "sizing")


# --- series and CSV ------------------------------------------------------------------------
def sample_indices(n: int, points: int) -> np.ndarray:
    """At most ``points`` indices spread evenly over range(n), always including the first and last."""
    if n <= points:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, points)).astype(int))


def element_labels(n_sails: int) -> list[str]:
    """Labels of the 2n elements in the flat order of idsice_core.frames: s0e1, s0e2, s1e1, ..."""
    return [f"s{i}e{j}" for i in range(n_sails) for j in (1, 2)]


_AXES = ("x", "y", "z")
_EULER = ("roll", "pitch", "yaw")

#: Series names accepted by :func:`series_table` and :func:`series_csv`.
SERIES = ("attitude", "attitude_linear", "deorbit")


def series_table(results: dict, which: str) -> tuple[list[str], np.ndarray]:
    """One time series of ``results`` as (column names, rows): vectors flattened per component."""
    if which not in SERIES:
        raise IdsiceError(f"series must be one of {', '.join(SERIES)}, got {which!r}", parameter="series")
    part = "deorbit" if which == "deorbit" else "attitude"
    if part not in results:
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


def series_csv(results: dict, which: str) -> str:
    """The series as CSV text (header row, then one row per sample; numbers round-trip)."""
    columns, rows = series_table(results, which)
    out = io.StringIO()
    out.write(",".join(columns) + "\n")
    for row in rows:
        out.write(",".join(repr(float(v)) for v in row) + "\n")
    return out.getvalue()


# --- helpers -------------------------------------------------------------------------------
@contextmanager
def _at(section: str, mapping: dict[str, str] | None = None, *, absolute: bool = False):
    """Re-label a core error's ``parameter`` with the scenario field's dotted path.

    ``mapping`` maps core parameter names to field names inside ``section``, or to full
    paths (those starting with a section's name, or all of them with ``absolute``); a core
    name equal to a field name of ``section`` maps to itself; anything else to ``section``.
    """
    try:
        yield
    except IdsiceError as exc:
        name = exc.parameter or ""
        if "." in name and name.split(".", 1)[0] in _SECTIONS:
            raise  # already a scenario path
        mapped = (mapping or {}).get(name)
        if mapped is not None:
            exc.parameter = mapped if absolute or mapped.split(".", 1)[0] in _SECTIONS else f"{section}.{mapped}"
        elif not absolute and name in _section_fields(section):
            exc.parameter = f"{section}.{name}"
        else:
            exc.parameter = section
        raise


_SECTIONS = ("spacecraft", "surface", "environment", "attitude", "motor", "frame", "orbit", "deorbit")


def _section_fields(section: str) -> set[str]:
    """Field names of the scenario section at the dotted path ``section`` (e.g. ``attitude.lqr``)."""
    model = Scenario
    for name in section.split("."):
        info = model.model_fields.get(name)
        if info is None:
            return set()
        candidates = [info.annotation, *typing.get_args(info.annotation)]
        model = next((c for c in candidates if isinstance(c, type) and hasattr(c, "model_fields")), None)
        if model is None:
            return set()
    return set(model.model_fields)


@contextmanager
def _numerics(part: str):
    """Turn a numerical failure inside ``part`` into a NumericalError naming the part."""
    try:
        yield
    except IdsiceError:
        raise
    except (ArithmeticError, ValueError) as exc:  # LinAlgError is a ValueError
        raise NumericalError(f"{part}: numerical failure: {exc}", parameter=part) from exc


def _finite(value, path: str = ""):
    """Convert numpy values to JSON types recursively; raise NumericalError on NaN or inf."""
    if isinstance(value, dict):
        return {k: _finite(v, f"{path}.{k}" if path else k) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v, path) for v in value]
    if isinstance(value, np.ndarray):
        if value.dtype.kind == "f" and not np.all(np.isfinite(value)):
            raise NumericalError(f"{path} is not finite", parameter=path.split(".", 1)[0] or None)
        return value.tolist()
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            raise NumericalError(f"{path} is not finite", parameter=path.split(".", 1)[0] or None)
        return v
    return value
