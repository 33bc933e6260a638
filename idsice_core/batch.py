"""The batch engine: evaluate many cases of a :class:`~idsice_core.study.Study` at once.

:func:`evaluate_cases` takes a list of cases (index and ``{path: value}`` updates) and returns
one row per case. Where the physics allows, the cases are evaluated together:

sizing
    The two NRLMSIS evaluations of every case (the attitude altitude and the frame's load
    case) are one pymsis call for the whole batch; the closed forms (Eqs. 15, 28, 34-38)
    are then the core's own functions, case by case. Outputs equal single evaluation to
    rounding (no integrator). The numerical torque maximum is an optimisation per case.
deorbit
    See :mod:`idsice_core.batch` ``_deorbit_batch``: many cases propagated together with
    numpy, sharing one NRLMSIS call per integrator stage.
attitude, lifetime
    Case by case through :mod:`idsice_core.evaluate`.

Whatever fails in a batched computation is redone case by case through
:func:`idsice_core.evaluate.evaluate`, which is also the reference (:func:`evaluate_case`):
a case that fails there is recorded as failed with its reason, and the other cases go on.

Rows are dicts of JSON types: ``case`` (0-based index), ``status`` (``"ok"`` or
``"failed"``), ``error`` (the reason, ``""`` when ok), the axis values under their paths,
and each output under its name (None when failed, or when the result is null, e.g.
``deorbit.reentry_s`` without re-entry).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np
from pydantic import ValidationError

from . import aero, authority, frame
from . import evaluate as ev
from .atmosphere import exponential, nrlmsis
from .environment import circular_speed
from .errors import IdsiceError
from .scenario import Scenario, describe_errors
from .study import Study, output_part
from .study import case_scenario as study_case_scenario

OK, FAILED = "ok", "failed"


@dataclass(frozen=True)
class Case:
    """One case of a study: its 0-based index and the values of the swept fields."""

    index: int
    updates: dict[str, Any]


# --- the reference: one case through evaluate() --------------------------------------------
def extract_output(results: dict, name: str):
    """The scalar at the dotted output path ``name`` of evaluate() ``results`` (JSON type)."""
    node: Any = results
    for part in name.split("."):
        node = node[int(part)] if isinstance(node, list) else node[part]
    if isinstance(node, (dict, list)):
        raise IdsiceError(f"output {name} is not a scalar", parameter="outputs")
    return node


def failure_reason(exc: BaseException) -> str:
    """A one-line reason for a failed case: the field's path and the message."""
    if isinstance(exc, ValidationError):
        return "invalid scenario: " + "; ".join(f"{e['path'] or '(scenario)'}: {e['msg']}" for e in describe_errors(exc))
    if isinstance(exc, IdsiceError):
        where = f"{exc.parameter}: " if exc.parameter else ""
        return f"{where}{exc}"
    return f"{type(exc).__name__}: {exc}"


def _row(study: Study, case: Case, status: str, error: str, outputs: dict[str, Any] | None) -> dict:
    row = {"case": case.index, "status": status, "error": error}
    row.update(case.updates)
    for name in study.outputs:
        row[name] = None if outputs is None else outputs.get(name)
    return row


def case_scenario(study: Study, case: Case, base: dict | None = None) -> Scenario:
    """The validated scenario of ``case`` (raises ``pydantic.ValidationError``)."""
    return study_case_scenario(study, case.updates, base)


def evaluate_case(study: Study, case: Case, base: dict | None = None) -> dict:
    """One case by the single-evaluation path: scenario -> :func:`evaluate` -> outputs (the reference)."""
    try:
        scenario = case_scenario(study, case, base)
        results = ev.evaluate(scenario, parts=study.parts)
        outputs = {name: extract_output(results, name) for name in study.outputs}
    except Exception as exc:  # noqa: BLE001 - every failure is recorded and the study goes on
        return _row(study, case, FAILED, failure_reason(exc), None)
    return _row(study, case, OK, "", outputs)


# --- the batch -----------------------------------------------------------------------------
def evaluate_cases(study: Study, cases: Sequence[Case], *, vectorised: bool = True) -> list[dict]:
    """Rows of ``cases`` (in their order); vectorised where possible, else case by case.

    ``vectorised=False`` runs every case through :func:`evaluate_case`.
    """
    base = study.base.to_json_dict()
    if not vectorised:
        return [evaluate_case(study, c, base) for c in cases]
    rows: dict[int, dict] = {}
    scenarios: dict[int, Scenario] = {}
    for k, case in enumerate(cases):
        try:
            scenarios[k] = case_scenario(study, case, base)
        except ValidationError as exc:
            rows[k] = _row(study, case, FAILED, failure_reason(exc), None)
    outputs: dict[int, dict] = {k: {} for k in scenarios}
    fallback: set[int] = set()
    for part in study.parts:
        names = [n for n in study.outputs if output_part(n) == part]
        live = [k for k in scenarios if k not in fallback]
        if not live:
            break
        batch = _PART_BATCH.get(part)
        if batch is None or not batch.applies(names):
            fallback.update(live)
            continue
        try:
            done = batch.run([scenarios[k] for k in live], names)
        except Exception:  # noqa: BLE001 - an unforeseen failure of the batch: every case alone
            done = [None] * len(live)
        for k, values in zip(live, done):
            if values is None:
                fallback.add(k)
            else:
                outputs[k].update(values)
    for k, case in enumerate(cases):
        if k in rows:
            continue
        if k in fallback:
            rows[k] = evaluate_case(study, case, base)
        else:
            rows[k] = _row(study, case, OK, "", outputs[k])
    return [rows[k] for k in range(len(cases))]


def run_chunk(study: Study | str, cases: Iterable[tuple[int, dict]], vectorised: bool = True) -> list[dict]:
    """Worker entry point of the backends: ``cases`` as (index, updates) pairs -> rows.

    ``study`` may be the model or its JSON text. Top-level and picklable, for process pools
    and Dask workers alike.
    """
    if isinstance(study, str):
        study = Study.model_validate_json(study)
    return evaluate_cases(study, [Case(int(i), dict(u)) for i, u in cases], vectorised=vectorised)


# --- sizing --------------------------------------------------------------------------------
class _Flows:
    """Flow conditions of many (scenario, altitude) points from one atmosphere call per model."""

    @staticmethod
    def compute(points: list[tuple[Scenario, float, aero.SurfaceModel]]) -> list[aero.FlowCondition | None]:
        """FlowCondition of each point, as :func:`idsice_core.evaluate.flow_at` gives it (None if invalid)."""
        out: list[aero.FlowCondition | None] = [None] * len(points)
        msis = [i for i, (s, _, _) in enumerate(points) if s.environment.atmosphere == "nrlmsis2.1"]
        expo = [i for i, (s, _, _) in enumerate(points) if s.environment.atmosphere == "exponential"]
        states = {}
        if msis:
            env = [points[i][0].environment for i in msis]
            state = nrlmsis(
                np.array([points[i][1] for i in msis]),
                np.radians([e.latitude_deg for e in env]), np.radians([e.longitude_deg for e in env]),
                np.array([ev.epoch(points[i][0]) for i in msis]),
                f107=np.array([e.f107 for e in env]), f107a=np.array([e.f107a for e in env]), ap=np.array([e.ap for e in env]),
                on_nonfinite="nan",
            )
            states.update({i: (state, j) for j, i in enumerate(msis)})
        if expo:
            state = exponential(np.array([points[i][1] for i in expo]))
            states.update({i: (state, j) for j, i in enumerate(expo)})
        for i, (state, j) in states.items():
            altitude, surface = points[i][1], points[i][2]
            try:
                out[i] = aero.FlowCondition.from_atmosphere(
                    state.density_kg_m3[j], state.temperature_K[j], state.mean_molecular_mass_kg[j],
                    float(circular_speed(altitude)), surface,
                )
            except IdsiceError:
                out[i] = None
        return out


@dataclass(frozen=True)
class _SizingContext:
    config: Any
    surface: aero.SurfaceModel
    flow: aero.FlowCondition
    check: frame.FrameResult
    pressure_Pa: float


def _sizing_value(name: str, ctx: _SizingContext, scenario: Scenario):
    """One sizing output from the core's functions, as evaluate_sizing reports it."""
    key = name.split(".", 1)[1]
    config, flow = ctx.config, ctx.flow
    if key.startswith("inertia_geometry_kgm2."):
        return float(config.inertia_kgm2()[int(key.rsplit(".", 1)[1])])
    if key.startswith("inertia_used_kgm2."):
        return float(ev.inertia_kgm2(scenario, config)[int(key.rsplit(".", 1)[1])])
    if key.startswith("flow."):
        return {"dynamic_pressure_Pa": flow.dynamic_pressure_Pa, "speed_ratio": flow.speed_ratio,
                "wall_to_gas_temperature": flow.wall_to_gas_temperature}[key[5:]]
    if key.startswith("frame."):
        field = key[6:]
        if field == "design_pressure_Pa":
            return ctx.pressure_Pa
        value = getattr(ctx.check, field)
        return value if isinstance(value, (bool, str)) else float(value)
    simple = {
        "total_mass_kg": lambda: config.total_mass_kg,
        "sail_area_m2": lambda: config.total_sail_area_m2,
        "sail_area_each_m2": lambda: config.sail_area_m2,
        "sail_length_m": lambda: config.sail_length_m,
        "sail_width_m": lambda: config.sail_width_m,
        "cd_face_on": lambda: aero.cd_face_on(flow.speed_ratio, flow.wall_to_gas_temperature, ctx.surface.sigma_n),
        "max_yaw_torque_eq38_Nm": lambda: authority.max_yaw_torque_eq38(config, flow, ctx.surface),
    }
    return float(simple[key]())


class _SizingBatch:
    """Sizing of many scenarios with one NRLMSIS call (outputs other than the torque maximum)."""

    @staticmethod
    def applies(names: list[str]) -> bool:
        return not any(n.startswith("sizing.max_torque_Nm.") for n in names)

    @staticmethod
    def run(scenarios: list[Scenario], names: list[str]) -> list[dict | None]:
        prepared: list[tuple | None] = []
        points = []
        for scenario in scenarios:
            try:
                surface = ev.surface_model(scenario)
                config = ev.configuration(scenario)
            except IdsiceError:
                prepared.append(None)
                continue
            prepared.append((config, surface, len(points)))
            points.append((scenario, 1e3 * scenario.attitude.altitude_km, surface))
            points.append((scenario, ev.frame_load_altitude_m(scenario), surface))
        try:
            flows = _Flows.compute(points)
        except IdsiceError:
            return [None] * len(scenarios)  # one bad point: every case on its own
        out: list[dict | None] = []
        for scenario, prep in zip(scenarios, prepared):
            if prep is None or flows[prep[2]] is None or flows[prep[2] + 1] is None:
                out.append(None)
                continue
            config, surface, j = prep
            try:
                pressure = frame.design_pressure_Pa(flows[j + 1], surface)
                check = frame.frame_check(config, ev.frame_material(scenario), scenario.frame.gas_moles, pressure)
                ctx = _SizingContext(config, surface, flows[j], check, pressure)
                values = {n: _sizing_value(n, ctx, scenario) for n in names}
            except (IdsiceError, ArithmeticError, ValueError):
                out.append(None)
                continue
            finite = all(not isinstance(v, float) or math.isfinite(v) for v in values.values())
            out.append(values if finite else None)
        return out


# --- de-orbit ------------------------------------------------------------------------------
def batch_integrator_settings():
    """Integrator settings of the batched de-orbit: :data:`idsice_core.orbit.DEFAULT_SETTINGS`
    with the step control of :data:`BATCH_SETTINGS_OVERRIDES`."""
    from dataclasses import fields, replace

    from .orbit import DEFAULT_SETTINGS

    known = {f.name for f in fields(DEFAULT_SETTINGS)}
    return replace(DEFAULT_SETTINGS, **{k: v for k, v in BATCH_SETTINGS_OVERRIDES.items() if k in known})


#: Step control of the batched de-orbit. Single evaluation uses 8 Gauss-Legendre nodes and
#: about 12 long steps per Table 3 re-entry; with many cases per NRLMSIS call the cost is
#: set by the horizontal NRLMSIS evaluations (~10 us per node, one per node and step) and
#: the fixed-point sweeps, and 3 nodes on shorter steps cost 2.2x less: re-entry times
#: within 2.5e-4 of single evaluation over Table 3-like cases (mass 1.5-2.5 kg, area
#: 48-80 m^2, perigee 300-360 km, F10.7 70-250), and within 1.4e-3 over a wide sample
#: (A/m 0.2-400 m^2/kg, perigee 250-450 km, apogee to 800 km, any inclination, re-entries
#: up to two days); bench/bench_batch.py --wide.
BATCH_SETTINGS_OVERRIDES: dict[str, Any] = {
    "nodes": 3,
    "steps_per_revolution": 8.0,
    "drag_step_fraction": 0.25,
    "scale_height_step_fraction": 1.0,
    "iteration_rtol": 1e-10,
    "density_refresh_m": 20e3,
}


def _propagate_isolating(runs: list, settings) -> list:
    """propagate_deorbit_batch over ``runs``; if the batch raises, split it in halves until
    the run(s) that raise are alone (their result: None, redone by single evaluation)."""
    from .orbit import propagate_deorbit_batch

    try:
        # Fixed-point iterates that diverge overflow before the propagator rejects the step
        # and halves it (it checks finiteness itself): no warnings for those.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return propagate_deorbit_batch(runs, settings, record_series=False)
    except (IdsiceError, ArithmeticError, ValueError):
        if len(runs) == 1:
            return [None]
        half = len(runs) // 2
        return _propagate_isolating(runs[:half], settings) + _propagate_isolating(runs[half:], settings)


#: Runs that have not re-entered after this long with the batch settings are propagated
#: again from the start with the single-evaluation settings: over weeks the coarser steps
#: drift (1e-3 after a week in tests), over the first two days they stay within 3e-4.
FAST_HORIZON_S = 2.0 * 86400.0


def _with_max_duration(run, limit_s: float):
    """``run`` with its duration limit lowered to ``limit_s`` (if longer). A copy without
    re-validation: every other field was checked when ``run`` was made, and a shorter
    positive limit stays valid (``dataclasses.replace`` would check them all again, ~0.3 ms)."""
    if run.max_duration_s <= limit_s:
        return run
    shorter = copy.copy(run)
    object.__setattr__(shorter, "max_duration_s", float(limit_s))
    return shorter


def _propagate_two_tier(runs: list) -> list:
    """Every run with the batch settings up to FAST_HORIZON_S; the longer ones again, in one
    batch, with :data:`idsice_core.orbit.DEFAULT_SETTINGS` and their full duration."""
    from .orbit import DEFAULT_SETTINGS

    first = [_with_max_duration(r, FAST_HORIZON_S) for r in runs]
    results = _propagate_isolating(first, batch_integrator_settings())
    longer = [k for k, (run, res) in enumerate(zip(runs, results))
              if res is not None and res.status == "max_duration" and run.max_duration_s > FAST_HORIZON_S]
    if longer:
        for k, res in zip(longer, _propagate_isolating([runs[k] for k in longer], DEFAULT_SETTINGS)):
            results[k] = res
    return results


class _DeorbitBatch:
    """De-orbit of many scenarios in one vectorised Cowell propagation (plus the spread runs)."""

    @staticmethod
    def applies(names: list[str]) -> bool:
        return True

    @staticmethod
    def run(scenarios: list[Scenario], names: list[str]) -> list[dict | None]:
        from dataclasses import replace

        from .atmosphere import SpaceWeather

        spread = [f for f in ev.SPREAD_F107 if f"deorbit.spread_reentry_s.f107_{f:g}" in names]
        needs_main = any(not n.startswith("deorbit.spread_reentry_s.") for n in names)
        cases, runs, where = [], [], []
        for scenario in scenarios:
            try:
                case = ev.deorbit_case(scenario)
            except IdsiceError:
                cases.append(None)
                where.append(None)
                continue
            cases.append(case)
            first = len(runs)
            if needs_main:
                runs.append(case)
            # as idsice_core.orbit.reentry_spread builds them: F10.7 = F10.7a = f, the case's Ap
            runs.extend(replace(case, space_weather=SpaceWeather(f107=f, f107a=f, ap=case.space_weather.ap)) for f in spread)
            where.append(first)
        # identical runs (e.g. the spread of cases that differ only in F10.7) run once
        unique: dict = {}
        slot = [unique.setdefault(run, len(unique)) for run in runs]
        distinct = _propagate_two_tier(list(unique)) if unique else []
        results = [distinct[k] for k in slot]
        out: list[dict | None] = []
        for case, first in zip(cases, where):
            if case is None:
                out.append(None)
                continue
            mine = results[first:first + int(needs_main) + len(spread)]
            if any(r is None or r.status == "failed" for r in mine):
                out.append(None)  # redone alone by evaluate(), which names the failure
                continue
            values: dict[str, Any] = {}
            if needs_main:
                main = mine[0]
                values.update({
                    "deorbit.reentry_s": main.reentry_s, "deorbit.reentered": bool(main.reentered),
                    "deorbit.mass_kg": float(case.mass_kg), "deorbit.cd": float(case.cd), "deorbit.area_m2": float(case.area_m2),
                })
            for f, res in zip(spread, mine[int(needs_main):]):
                values[f"deorbit.spread_reentry_s.f107_{f:g}"] = res.reentry_s
            values = {n: (None if values[n] is None else values[n]) for n in names}
            if any(isinstance(v, float) and not math.isfinite(v) for v in values.values()):
                out.append(None)
                continue
            out.append(values)
        return out


_PART_BATCH: dict[str, Any] = {"sizing": _SizingBatch, "deorbit": _DeorbitBatch}
