"""Response models of the REST API: the result dicts of :mod:`idsice_core.evaluate`, typed.

The field names are those of the core's results (units in the names); the OpenAPI schema at
``/docs`` documents them for the dashboard and for scripts.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

Vector3 = list[float]


class _Out(BaseModel):
    model_config = ConfigDict(extra="forbid")


class FlowOut(_Out):
    """Free stream at the attitude altitude (circular orbit, NRLMSIS or exponential)."""

    altitude_km: float
    dynamic_pressure_Pa: float
    speed_ratio: float
    wall_to_gas_temperature: float


class FrameOut(_Out):
    """Frame check, Eqs. (34)-(37), sails face-on at ``load_altitude_km``."""

    gas_moles: float
    min_moles: float = Field(description="required gas, mol (max of both limits, >= 0)")
    min_moles_deflection: float
    min_moles_stress: float
    governing: Literal["deflection", "stress"]
    deflection_m: float
    allowable_deflection_m: float
    stress_Pa: float
    allowable_stress_Pa: float
    ok: bool
    load_N_m: float
    span_m: float
    design_pressure_Pa: float
    load_altitude_km: float


class SizingOut(_Out):
    """Mass, inertia, area, Cd and torque authority."""

    inertia_geometry_kgm2: Vector3 = Field(description="Eq. (15), [Jx, Jy, Jz]")
    inertia_used_kgm2: Vector3 = Field(description="the override if set, else Eq. (15)")
    total_mass_kg: float
    sail_area_m2: float = Field(description="all sails, n l w")
    sail_area_each_m2: float
    sail_length_m: float
    sail_width_m: float
    cd_face_on: float = Field(description="Eq. (28) at the attitude altitude")
    max_torque_Nm: Vector3 = Field(description="largest |M| per body axis")
    max_yaw_torque_eq38_Nm: float
    flow: FlowOut
    frame: FrameOut


class AttitudeSeriesOut(_Out):
    """Closed-loop and linear-model time series, sampled to at most ``attitude.series_points``."""

    element_labels: list[str] = Field(description="s<sail>e<element>, the column order of deltas_deg")
    t_s: list[float]
    euler_deg: list[Vector3] = Field(description="rows [roll, pitch, yaw]")
    rates_deg_s: list[Vector3]
    torque_cmd_Nm: list[Vector3]
    torque_real_Nm: list[Vector3]
    deltas_deg: list[list[float]] = Field(description="rows of the 2n element angles")
    drag_N: list[float]
    energy_J: list[float]
    linear_t_s: list[float]
    linear_euler_deg: list[Vector3]
    linear_torque_Nm: list[Vector3]


class AttitudeOut(_Out):
    """Attitude-control results (Table 1 case)."""

    linear_settle_s: float | None
    settle_s: float | None = Field(description="closed loop; null if it does not settle")
    peak_torque_Nm: float = Field(description="largest |component| of the commanded torque")
    torque_error_rel: float = Field(description="max |realised - commanded| / max |commanded| (vector norms)")
    energy_J: float = Field(description="motor energy, the paper's method (rated power x run time)")
    energy_per_element_J: list[float]
    series: AttitudeSeriesOut


class SpreadOut(_Out):
    """Re-entry time, s, at three solar-activity levels (null = none within max_days)."""

    f107_70: float | None
    f107_150: float | None
    f107_250: float | None


class DeorbitSeriesOut(_Out):
    t_s: list[float]
    altitude_km: list[float]
    perigee_alt_km: list[float]
    apogee_alt_km: list[float]
    semi_major_axis_km: list[float]


class DeorbitOut(_Out):
    """De-orbit results (Table 3 case, Fig. 12)."""

    reentry_s: float | None = Field(description="null if there is no re-entry within deorbit.max_days")
    reentered: bool
    message: str
    mass_kg: float
    cd: float
    area_m2: float
    spread_reentry_s: SpreadOut
    series: DeorbitSeriesOut


class ComplianceOut(_Out):
    """Debris-mitigation rules: True/False, or null when the search horizon is shorter than the rule."""

    rule_25y: bool | None = Field(description="re-entry within 25 years (IADC, ISO 24113)")
    rule_5y: bool | None = Field(description="re-entry within 5 years (FCC 22-74)")


class LifetimeOut(_Out):
    """Orbital lifetime (orbit-averaged drag handing over to Cowell), searched up to 100 years."""

    days: float | None = Field(description="null if no re-entry within the search horizon")
    reentered: bool
    method: str
    message: str
    compliance: ComplianceOut


class EvaluationOut(_Out):
    """Results of the requested parts (absent parts are omitted)."""

    sizing: SizingOut | None = None
    attitude: AttitudeOut | None = None
    deorbit: DeorbitOut | None = None
    lifetime: LifetimeOut | None = None


class HealthOut(_Out):
    status: Literal["ok"]
    version: str
    schema_: str = Field(alias="schema")


class StoredOut(_Out):
    id: str = Field(description="SHA-256 of the scenario's canonical JSON")
    url: str


class ErrorItem(BaseModel):
    loc: list[str | int]
    path: str
    msg: str
    type: str
    limit: str | None = None


class ErrorOut(BaseModel):
    """Body of every 4xx: one item per error, ``loc`` naming the field."""

    detail: list[ErrorItem]


#: The 415 of a route with a JSON body: the body was sent with another Content-Type.
NOT_JSON = {415: 'the body is not sent as JSON; loc is ["header", "content-type"]'}


def error_responses(descriptions: dict[int, str]) -> dict[int, dict]:
    """OpenAPI ``responses`` entries for error statuses, each with the :class:`ErrorOut` body."""
    return {status: {"model": ErrorOut, "description": text} for status, text in descriptions.items()}
