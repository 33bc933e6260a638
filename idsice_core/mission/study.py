"""Batch studies, schema ``idsice-study/1``: sweeps and Monte Carlo over scenario fields.

A study file is JSON::

    {"schema": "idsice-study/1",
     "name": "re-entry vs mass and perigee",
     "base": { ...an idsice-scenario/1 scenario; omitted = the paper's baseline... },
     "axes": [
        {"path": "deorbit.mass_kg", "values": [1.5, 2.0, 2.5]},
        {"path": "orbit.perigee_alt_km", "range": {"start": 300, "stop": 360, "num": 7}},
        {"path": "environment.f107", "distribution": {"kind": "uniform", "low": 70, "high": 250},
         "linked": ["environment.f107a"]}],
     "design": {"kind": "grid" | "random" | "lhs", "samples": 1000, "seed": 0},
     "outputs": ["deorbit.reentry_s", "sizing.total_mass_kg"]}

Axes
    ``path`` is a dotted scenario field (``section.field``, or ``section.field.i`` for one
    component of a fixed-length vector such as ``attitude.initial_euler_deg.2``); it is
    checked against the :class:`~idsice_core.mission.scenario.Scenario` model. Each axis gives
    exactly one of

    - ``values``: a list of JSON values (any field; e.g. lists of failed elements);
    - ``range``: ``start``, ``stop``, ``num`` points, ``spacing`` ``"linear"`` or ``"log"``
      (numeric fields);
    - ``distribution``: ``uniform`` (low, high), ``loguniform`` (low, high), ``normal``
      (mean, std, optional low/high truncation) or ``lognormal`` (median, sigma of ln x,
      optional low/high truncation) (numeric fields; random and lhs designs only).

    ``linked`` (optional) lists other scenario fields that take the axis's value in every
    case: ``{"path": "environment.f107", ..., "linked": ["environment.f107a"]}`` sweeps the
    daily and the 81-day flux together, as the dashboard's F10.7 control does. A linked field
    is checked like the axis's own (a known path, the same kind of value, its bounds) and is a
    result column of its own, after the axis's.

    Integer fields (``spacecraft.sail_count``) take sampled values rounded to the nearest
    integer. Every axis value given explicitly (the values, both ends of a range, the bounds
    and centre of a distribution) is checked against its field's type and bounds up front;
    a sampled value outside the field's bounds, or a combination that the scenario rejects
    (perigee above apogee), makes that case *failed* with the validation message, and the
    study goes on.

Designs
    ``grid``: the full factorial of the axes' values and ranges, the first axis varying
    slowest (row-major order). ``random``: ``samples`` independent draws. ``lhs``: a Latin
    hypercube of ``samples`` points (one per stratum of every axis, strata paired by
    independent random permutations). In random and lhs designs a ``values`` axis draws one
    of its values with equal probability and a ``range`` axis is uniform between its ends
    (log-uniform for ``"log"`` spacing). Draws come from numpy's PCG64 with the design's
    ``seed``: the same file always gives the same cases.

Outputs
    Dotted paths into the results of :func:`idsice_core.mission.evaluate.evaluate`, one scalar
    each: see :data:`OUTPUTS` (e.g. ``deorbit.reentry_s``, ``sizing.max_torque_Nm.2``).

Limits (:data:`STUDY_LIMITS`, documented in the README): at most 1 000 000 cases, 8 axes,
10 000 values per axis, 40 outputs, and 20 000 cases when a costly output is asked for
(the closed-loop attitude, ~0.1-1 s per case, or the numerical torque maximum, ~40 ms per
case). An empty study (no axes, no outputs, an empty values list) is rejected.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import types
import typing
from dataclasses import dataclass
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError
from scipy.special import ndtr, ndtri

from .results import Output, output_catalogue
from .scenario import (
    JSON_NUMBER,
    Integer,
    OptionalInteger,
    Scenario,
    baseline_scenario,
    describe_errors,
)

STUDY_SCHEMA_ID = "idsice-study/1"

#: Limits on the size of one study. Past them the study is rejected, naming the limit.
STUDY_LIMITS: dict[str, int] = {
    "cases_max": 1_000_000,
    "axes_max": 8,
    "values_per_axis_max": 10_000,
    "outputs_max": 40,
    "costly_cases_max": 20_000,  # attitude.* and sizing.max_torque_Nm.* outputs
}

#: The scalar outputs a study may ask for, by dotted path into the results of
#: :func:`idsice_core.mission.evaluate.evaluate`: walked from the result classes of
#: :mod:`idsice_core.mission.results`, each with its unit, type, description, source and cost.
CATALOGUE: dict[str, Output] = output_catalogue()
#: name -> (unit, description) of every output.
OUTPUTS: dict[str, tuple[str, str]] = {name: (o.unit, o.description) for name, o in CATALOGUE.items()}


def output_type(name: str) -> Literal["float", "bool", "str"]:
    """JSON type of an output's values (None aside): ``float``, ``bool`` or ``str``."""
    return CATALOGUE[name].type


def is_costly(name: str) -> bool:
    """Whether an output's per-case cost caps the study at ``costly_cases_max`` cases (the
    closed-loop attitude, the numerical torque search)."""
    return CATALOGUE[name].costly


def output_part(name: str) -> str:
    """The evaluate() part an output comes from: ``sizing``, ``attitude``, ``deorbit`` or ``lifetime``."""
    return name.split(".", 1)[0]


def _limit_error(reason: str, limit: str) -> PydanticCustomError:
    return PydanticCustomError("limit_exceeded", "{reason}", {"reason": reason, "limit": limit})


def _invalid(reason: str) -> PydanticCustomError:
    return PydanticCustomError("invalid_study", "{reason}", {"reason": reason})


def _error_at(loc: tuple, reason: str, value: Any = None, limit: str | None = None) -> ValidationError:
    """A validation error at ``loc`` relative to the model being validated (like scenario.py)."""
    error = _limit_error(reason, limit) if limit else _invalid(reason)
    return ValidationError.from_exception_data("Study", [InitErrorDetails(type=error, loc=loc, input=value)])


class _StudySection(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


Bound = Annotated[float, Field(ge=-1e12, le=1e12), JSON_NUMBER]


class RangeSpec(_StudySection):
    """``num`` points from ``start`` to ``stop`` inclusive, evenly or geometrically spaced."""

    start: Bound
    stop: Bound
    num: Integer = Field(ge=1, le=STUDY_LIMITS["values_per_axis_max"], description="number of points (>= 1)")
    spacing: Literal["linear", "log"] = "linear"

    @model_validator(mode="after")
    def _log_positive(self) -> "RangeSpec":
        if self.spacing == "log" and (self.start <= 0 or self.stop <= 0):
            raise _invalid(f'spacing "log" needs start and stop > 0, got {self.start:g} and {self.stop:g}')
        return self

    def points(self) -> np.ndarray:
        if self.spacing == "log":
            return np.geomspace(self.start, self.stop, self.num)
        return np.linspace(self.start, self.stop, self.num)

    def quantile(self, u: np.ndarray) -> np.ndarray:
        """Uniform (log-uniform) value at probability ``u`` in [0, 1)."""
        if self.spacing == "log":
            return np.exp(math.log(self.start) + u * (math.log(self.stop) - math.log(self.start)))
        return self.start + u * (self.stop - self.start)


class DistributionSpec(_StudySection):
    """A probability distribution of one axis (random and lhs designs).

    uniform, loguniform: ``low`` < ``high`` (loguniform: low > 0).
    normal: ``mean``, ``std`` > 0, optional truncation to [``low``, ``high``].
    lognormal: ``median`` > 0 and ``sigma`` > 0 (standard deviation of ln x), optional
    truncation to [``low``, ``high``].
    """

    kind: Literal["uniform", "loguniform", "normal", "lognormal"]
    low: Bound | None = None
    high: Bound | None = None
    mean: Bound | None = None
    std: Annotated[float, Field(gt=0, le=1e12), JSON_NUMBER] | None = None
    median: Annotated[float, Field(gt=0, le=1e12), JSON_NUMBER] | None = None
    sigma: Annotated[float, Field(gt=0, le=100), JSON_NUMBER] | None = None

    @model_validator(mode="after")
    def _parameters(self) -> "DistributionSpec":
        needs = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "normal": ("mean", "std"), "lognormal": ("median", "sigma")}
        allowed = set(needs[self.kind]) | ({"low", "high"} if self.kind in ("normal", "lognormal") else set())
        missing = [p for p in needs[self.kind] if getattr(self, p) is None]
        if missing:
            raise _invalid(f"a {self.kind} distribution needs {' and '.join(needs[self.kind])}; missing {', '.join(missing)}")
        extra = [p for p in ("low", "high", "mean", "std", "median", "sigma") if getattr(self, p) is not None and p not in allowed]
        if extra:
            raise _invalid(f"a {self.kind} distribution takes {', '.join(sorted(allowed))}; remove {', '.join(extra)}")
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise _invalid(f"low ({self.low:g}) must be below high ({self.high:g})")
        if self.kind == "loguniform" and self.low <= 0:
            raise _invalid(f"a loguniform distribution needs low > 0, got {self.low:g}")
        if self.kind == "lognormal" and self.low is not None and self.low < 0:
            raise _invalid(f"a lognormal distribution is positive: low must be >= 0, got {self.low:g}")
        return self

    def quantile(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF at probabilities ``u`` in [0, 1) (truncated where low/high are set)."""
        if self.kind == "uniform":
            return self.low + u * (self.high - self.low)
        if self.kind == "loguniform":
            return np.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        # normal in z = (x - mean)/std, or in z = ln(x/median)/sigma
        if self.kind == "normal":
            to_z = lambda x: (x - self.mean) / self.std  # noqa: E731
            from_z = lambda z: self.mean + self.std * z  # noqa: E731
        else:
            to_z = lambda x: (math.log(x) - math.log(self.median)) / self.sigma if x > 0 else -math.inf  # noqa: E731
            from_z = lambda z: self.median * np.exp(self.sigma * z)  # noqa: E731
        p_low = float(ndtr(to_z(self.low))) if self.low is not None else 0.0
        p_high = float(ndtr(to_z(self.high))) if self.high is not None else 1.0
        p = p_low + np.asarray(u, float) * (p_high - p_low)
        # u = 0 without truncation would give -inf: keep strictly inside (0, 1)
        p = np.clip(p, 1e-300, np.nextafter(1.0, 0.0))
        x = from_z(ndtri(p))
        if self.low is not None or self.high is not None:
            x = np.clip(x, -np.inf if self.low is None else self.low, np.inf if self.high is None else self.high)
        return x

    def representative_values(self) -> list[float]:
        """Values checked against the field's bounds up front: the bounds and the centre."""
        values = [v for v in (self.low, self.high, self.mean, self.median) if v is not None]
        return values


JsonValue = Union[None, bool, int, float, str, list, dict]


def _scenario_path(path: str) -> str:
    resolve_path(path)  # raises PydanticCustomError naming the valid fields
    return path


class Axis(_StudySection):
    """One swept scenario field: its dotted ``path`` and exactly one of values, range, distribution."""

    path: str = Field(min_length=1, max_length=200, description="dotted scenario field, e.g. deorbit.mass_kg")
    label: str = Field("", max_length=200, description="name shown in plots; default the path")
    values: list[JsonValue] | None = Field(
        None, min_length=1, max_length=STUDY_LIMITS["values_per_axis_max"], description="explicit values of the field"
    )
    range: RangeSpec | None = None
    distribution: DistributionSpec | None = None
    linked: list[Annotated[str, Field(min_length=1, max_length=200), AfterValidator(_scenario_path)]] = Field(
        [], max_length=STUDY_LIMITS["axes_max"],
        description="other scenario fields set to this axis's value in every case, e.g. environment.f107a with environment.f107",
    )

    @field_validator("path")
    @classmethod
    def _known_path(cls, path: str) -> str:
        resolve_path(path)  # raises PydanticCustomError naming the valid fields
        return path

    @field_validator("linked")
    @classmethod
    def _linked_once(cls, linked: list[str]) -> list[str]:
        if len(set(linked)) != len(linked):
            raise _invalid("linked fields must not repeat")
        return linked

    @model_validator(mode="after")
    def _one_kind(self) -> "Axis":
        given = [k for k in ("values", "range", "distribution") if getattr(self, k) is not None]
        if len(given) != 1:
            raise _error_at((), f"axis {self.path!r} must give exactly one of values, range, distribution; got {', '.join(given) or 'none'}")
        leaf = resolve_path(self.path)
        if not leaf.numeric and self.values is None:
            raise _error_at((given[0],), f"axis {self.path!r} is not a number ({leaf.type_name}): give its values, not a {given[0]}")
        for j, path in enumerate(self.linked):
            other = resolve_path(path)
            if path == self.path:
                raise _error_at(("linked", j), f"axis {self.path!r} cannot be linked to itself", path)
            if (other.numeric, other.integer) != (leaf.numeric, leaf.integer) or (not leaf.numeric and other.type_name != leaf.type_name):
                raise _error_at(("linked", j), f"{path} ({other.type_name}) cannot take the values of {self.path} "
                                f"({leaf.type_name}): link fields of the same type", path)
        return self

    @property
    def paths(self) -> tuple[str, ...]:
        """The fields this axis sets: its path, then the linked ones."""
        return (self.path, *self.linked)

    @property
    def kind(self) -> str:
        return "values" if self.values is not None else "range" if self.range is not None else "distribution"

    @property
    def size(self) -> int | None:
        """Number of grid points (None for a distribution)."""
        if self.values is not None:
            return len(self.values)
        if self.range is not None:
            return self.range.num
        return None

    @property
    def value_type(self) -> Literal["int", "float", "bool", "str", "json"]:
        """Type of the axis's values in the results (``json``: lists, objects or a mixture)."""
        if self.values is None:
            return "int" if resolve_path(self.path).integer else "float"
        kinds = {type(v) for v in self.values if v is not None}
        if kinds == {bool}:
            return "bool"
        if kinds == {int}:
            return "int"
        if kinds and kinds <= {int, float}:
            return "float"
        if kinds == {str}:
            return "str"
        return "json"

    @property
    def column(self) -> str:
        """Column name in the results: the path."""
        return self.path

    def grid_values(self) -> list:
        """The axis's values in a grid design (JSON types)."""
        leaf = resolve_path(self.path)
        if self.values is not None:
            return list(self.values)
        return [leaf.coerce(v) for v in self.range.points()]

    def sample(self, u: np.ndarray) -> list:
        """Values at probabilities ``u`` in [0, 1) (random and lhs designs)."""
        leaf = resolve_path(self.path)
        if self.values is not None:
            idx = np.minimum((u * len(self.values)).astype(np.int64), len(self.values) - 1)
            return [self.values[i] for i in idx]
        spec = self.range if self.range is not None else self.distribution
        return [leaf.coerce(v) for v in spec.quantile(u)]

    def checked_values(self) -> list:
        """The values validated on the base scenario before the study runs."""
        if self.values is not None:
            return list(self.values)
        leaf = resolve_path(self.path)
        if self.range is not None:
            return [leaf.coerce(self.range.start), leaf.coerce(self.range.stop)]
        return [leaf.coerce(v) for v in self.distribution.representative_values()]


class Design(_StudySection):
    """How axis values combine into cases."""

    kind: Literal["grid", "random", "lhs"] = Field("grid", description="grid: full factorial; random: Monte Carlo; lhs: Latin hypercube")
    samples: OptionalInteger = Field(None, ge=1, le=2**31, description="number of cases (random and lhs); at most cases_max")
    seed: Integer = Field(0, ge=0, le=2**63 - 1, description="seed of numpy's PCG64 generator")

    @model_validator(mode="after")
    def _samples(self) -> "Design":
        if self.kind == "grid" and self.samples is not None:
            raise _invalid("a grid design takes no samples: its size is the product of the axes' sizes")
        if self.kind != "grid" and self.samples is None:
            raise _invalid(f"a {self.kind} design needs samples (the number of cases)")
        return self


class Study(_StudySection):
    """A batch study (schema ``idsice-study/1``); see the module docstring."""

    schema_: Literal["idsice-study/1"] = Field(STUDY_SCHEMA_ID, alias="schema", description="schema identifier")
    name: str = Field("", max_length=200)
    description: str = Field("", max_length=5000)
    base: Scenario = Field(default_factory=baseline_scenario, description="scenario every case starts from")
    axes: list[Axis] = Field(min_length=1, max_length=STUDY_LIMITS["axes_max"], description="swept fields")
    design: Design = Design()
    outputs: list[str] = Field(
        ["deorbit.reentry_s"], min_length=1, max_length=STUDY_LIMITS["outputs_max"], description="results wanted, see OUTPUTS"
    )

    @field_validator("axes", mode="before")
    @classmethod
    def _axes_not_empty(cls, axes):
        if isinstance(axes, list) and not axes:
            raise _invalid("a study needs at least one axis (an empty study has no cases)")
        if isinstance(axes, list) and len(axes) > STUDY_LIMITS["axes_max"]:
            raise _limit_error(f"{len(axes)} axes exceed the limit axes_max = {STUDY_LIMITS['axes_max']}", "axes_max")
        return axes

    @field_validator("outputs")
    @classmethod
    def _known_outputs(cls, outputs: list[str]) -> list[str]:
        unknown = [o for o in outputs if o not in OUTPUTS]
        if unknown:
            parts = sorted({output_part(o) for o in unknown if output_part(o) in ("sizing", "attitude", "deorbit", "lifetime")})
            known = [o for o in OUTPUTS if not parts or output_part(o) in parts]
            raise _invalid(f"unknown output {unknown[0]!r}; valid outputs include: {', '.join(known)}")
        if len(set(outputs)) != len(outputs):
            raise _invalid("outputs must not repeat")
        return outputs

    @model_validator(mode="after")
    def _consistent(self, info: ValidationInfo) -> "Study":
        seen: list[str] = []
        for i, axis in enumerate(self.axes):
            for j, path in enumerate(axis.paths):
                if path in seen:
                    loc = ("axes", i, "path") if j == 0 else ("axes", i, "linked", j - 1)
                    raise _error_at(loc, f"path {path!r} is swept twice", path)
                seen.append(path)
        if self.design.kind == "grid":
            for i, axis in enumerate(self.axes):
                if axis.distribution is not None:
                    raise _error_at(("axes", i, "distribution"), f"axis {axis.path}: a distribution needs design kind random or lhs, not grid")
        n = self.n_cases
        limit = STUDY_LIMITS["cases_max"]
        if n > limit:
            how = f"grid {' x '.join(str(a.size) for a in self.axes)}" if self.design.kind == "grid" else f"{self.design.kind} samples"
            loc = ("axes",) if self.design.kind == "grid" else ("design", "samples")
            raise _error_at(loc, f"the study has {n} cases ({how}); the limit cases_max is {limit}", n, "cases_max")
        costly = [o for o in self.outputs if is_costly(o)]
        if costly and n > STUDY_LIMITS["costly_cases_max"]:
            raise _error_at(
                ("outputs", self.outputs.index(costly[0])),
                f"the study has {n} cases and asks for {costly[0]} (costly per case); the limit costly_cases_max is "
                f"{STUDY_LIMITS['costly_cases_max']}", costly[0], "costly_cases_max",
            )
        if info.context and info.context.get("trusted"):
            return self  # a study this module validated and wrote (load_study(trusted=True)): its values were checked then
        base = self.base.to_json_dict()
        for i, axis in enumerate(self.axes):
            parent = _null_container(base, axis.path)
            if parent is not None:
                raise _error_at(("axes", i, "path"), f"{axis.path} is a component of {parent}, which is null in the base "
                                f"scenario: give the base a value of {parent}, or sweep {parent} whole", axis.path)
            for j, value in enumerate(axis.checked_values()):
                try:
                    Scenario.model_validate(apply_updates(base, {p: value for p in axis.paths}))
                except ValidationError as exc:
                    # Only the value's own bounds and type: a clash with another field
                    # (perigee above apogee) may be resolved by another axis, and is
                    # then a failed case of its own.
                    own = [e for e in describe_errors(exc)
                           if e["type"] != "inconsistent" and any(e["path"] == p or e["path"].startswith(p + ".") for p in axis.paths)]
                    if own:
                        loc = ("axes", i, "values", j) if axis.values is not None else ("axes", i, axis.kind)
                        raise _error_at(loc, f"{own[0]['path']} = {value!r} is not valid: {own[0]['msg']}", value) from None
        return self

    # --- size and cases --------------------------------------------------------------------
    @property
    def n_cases(self) -> int:
        if self.design.kind == "grid":
            return math.prod(a.size for a in self.axes)
        return int(self.design.samples)

    @property
    def parts(self) -> tuple[str, ...]:
        """evaluate() parts the outputs need, in evaluate's order."""
        wanted = {output_part(o) for o in self.outputs}
        return tuple(p for p in ("sizing", "attitude", "deorbit", "lifetime") if p in wanted)

    def columns(self) -> list[str]:
        """Result columns: case, status, error, the axes' paths (each followed by its linked
        fields), then the outputs."""
        return ["case", "status", "error", *[p for a in self.axes for p in a.paths], *self.outputs]

    def column_types(self) -> dict[str, str]:
        """Type of each result column: int, float, bool, str or json (see Axis.value_type)."""
        types_ = {"case": "int", "status": "str", "error": "str"}
        types_.update({p: a.value_type for a in self.axes for p in a.paths})
        types_.update({o: output_type(o) for o in self.outputs})
        return types_

    def to_json_dict(self) -> dict:
        return self.model_dump(mode="json", by_alias=True)

    def canonical_json(self) -> str:
        return json.dumps(self.to_json_dict(), sort_keys=True, separators=(",", ":"), ensure_ascii=False)

    def content_id(self) -> str:
        """SHA-256 (hex) of the canonical JSON: identifies the study's cases and outputs."""
        return hashlib.sha256(self.canonical_json().encode("utf-8")).hexdigest()


def load_study(data: dict | str | bytes, *, trusted: bool = False) -> Study:
    """Validate a study from a dict or JSON text; raises ``pydantic.ValidationError``.

    ``trusted``: the study was validated before and stored in canonical form (a job's
    ``study.json``): its types and bounds are checked again, but not each axis value against
    the base scenario (80,000 scenario validations for 8 axes of 10,000 values, ~8 s)."""
    context = {"trusted": True} if trusted else None
    if isinstance(data, (str, bytes)):
        return Study.model_validate_json(data, context=context)
    return Study.model_validate(data, context=context)


def study_json_schema() -> dict:
    """JSON Schema (draft 2020-12) of a study file."""
    schema = Study.model_json_schema(by_alias=True, mode="validation")
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "IDSICE study (idsice-study/1)"
    return schema


# --- axis paths ----------------------------------------------------------------------------
@dataclass(frozen=True)
class FieldLeaf:
    """A sweepable scenario field: its path, type, and whether it takes numbers."""

    path: str
    type_name: str
    numeric: bool
    integer: bool

    def coerce(self, value) -> Any:
        """A sampled number as the field's JSON type (integers rounded)."""
        if self.integer:
            return int(round(float(value)))
        return float(value)


def _unwrap(annotation):
    """Strip Annotated and Optional: (inner type, nullable)."""
    nullable = False
    while True:
        origin = typing.get_origin(annotation)
        if origin is Annotated:
            annotation = typing.get_args(annotation)[0]
            continue
        if origin in (Union, types.UnionType):
            args = [a for a in typing.get_args(annotation) if a is not type(None)]
            nullable = nullable or len(args) < len(typing.get_args(annotation))
            if len(args) == 1:
                annotation = args[0]
                continue
        return annotation, nullable


def _type_name(annotation) -> str:
    origin = typing.get_origin(annotation)
    if origin is Literal:
        return " | ".join(repr(a) for a in typing.get_args(annotation))
    if origin in (list, tuple):
        return f"{origin.__name__}"
    return getattr(annotation, "__name__", str(annotation))


_NOT_SWEPT = {"schema_", "name", "description"}


def resolve_path(path: str) -> FieldLeaf:
    """Check a dotted scenario path and describe its field; raises PydanticCustomError.

    The message of a bad path names the valid fields at the level where it went wrong.
    """
    parts = path.split(".")
    model: type[BaseModel] = Scenario
    annotation: Any = None
    walked: list[str] = []
    i = 0
    while i < len(parts):
        part = parts[i]
        if model is None:
            raise _invalid(f"{path!r}: {'.'.join(walked)} has no sub-field {part!r}")
        fields = {k: v for k, v in model.model_fields.items() if not (model is Scenario and k in _NOT_SWEPT)}
        if part not in fields:
            where = ".".join(walked) or "a scenario"
            raise _invalid(f"{path!r} is not a scenario field: {part!r} is not in {where}; valid: {', '.join(fields)}")
        annotation, _ = _unwrap(fields[part].annotation)
        walked.append(part)
        i += 1
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            model = annotation
            continue
        model = None
        if typing.get_origin(annotation) is tuple and i < len(parts):
            args = typing.get_args(annotation)
            index = parts[i]
            if not index.isdigit() or int(index) >= len(args):
                raise _invalid(f"{path!r}: {'.'.join(walked)} is a vector of {len(args)}: index with 0..{len(args) - 1}")
            annotation, _ = _unwrap(args[int(index)])
            walked.append(index)
            i += 1
        if i < len(parts):
            raise _invalid(f"{path!r}: {'.'.join(walked)} is a field, not a section (nothing below it)")
    if model is not None:
        raise _invalid(f"{path!r} is a section, not a field; its fields: {', '.join(model.model_fields)}")
    numeric = annotation in (float, int) and annotation is not bool
    return FieldLeaf(path=path, type_name=_type_name(annotation), numeric=numeric, integer=annotation is int)


def _null_container(base: dict, path: str) -> str | None:
    """The dotted path of the first container on ``path`` that is null in the scenario dict
    ``base`` (a vector such as ``orbit.tle`` or ``spacecraft.inertia_override_kgm2``), or None."""
    node: Any = base
    parts = path.split(".")
    for depth, part in enumerate(parts[:-1]):
        node = node[int(part)] if isinstance(node, list) else node.get(part)
        if node is None:
            return ".".join(parts[: depth + 1])
    return None


def apply_updates(base: dict, updates: dict[str, Any]) -> dict:
    """A copy of the scenario dict ``base`` with each dotted path set to its value.

    Only the containers along each path are copied; ``base`` is not changed. A path into a
    vector (``attitude.initial_euler_deg.2``) replaces that component.
    """
    out = dict(base)
    for path, value in updates.items():
        parts = path.split(".")
        node = out
        for depth, part in enumerate(parts[:-1]):
            child = node[int(part)] if isinstance(node, list) else node[part]
            child = list(child) if isinstance(child, (list, tuple)) else dict(child)
            if isinstance(node, list):
                node[int(part)] = child
            else:
                node[part] = child
            node = child
        last = parts[-1]
        value = copy.deepcopy(value) if isinstance(value, (list, dict)) else value
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return out


# --- case generation -----------------------------------------------------------------------
def _unit_samples(design: Design, n_axes: int) -> np.ndarray:
    """(samples, n_axes) probabilities in [0, 1) of a random or lhs design."""
    rng = np.random.Generator(np.random.PCG64(design.seed))
    n = int(design.samples)
    if design.kind == "random":
        return rng.random((n, n_axes))
    # Latin hypercube: stratum k of n on each axis, a uniform point inside it, strata
    # paired across axes by independent permutations.
    u = np.empty((n, n_axes))
    for j in range(n_axes):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return u


@dataclass(frozen=True, eq=False)
class CaseTable:
    """The cases of a study, generated lazily by index (deterministic: same file, same cases).

    A grid keeps each axis's values and unravels a case index (row-major, first axis
    slowest); random and lhs designs keep the (samples, axes) probabilities drawn from the
    seed and map them through each axis's quantile function on demand.
    """

    study: Study
    grid: tuple[tuple, ...] | None
    unit: np.ndarray | None

    @property
    def n_cases(self) -> int:
        return self.study.n_cases

    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(a.path for a in self.study.axes)

    def updates(self, indices) -> list[dict[str, Any]]:
        """[{path: value}] of the cases at ``indices`` (0-based), in that order; a linked
        field takes its axis's value."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_cases):
            raise IndexError(f"case indices must be in [0, {self.n_cases - 1}]")
        if self.grid is not None:
            shape = tuple(len(g) for g in self.grid)
            coords = np.unravel_index(idx, shape)
            columns = [[g[int(k)] for k in c] for g, c in zip(self.grid, coords)]
        else:
            columns = [a.sample(self.unit[idx, j]) for j, a in enumerate(self.study.axes)]
        axes = self.study.axes
        return [{p: col[i] for a, col in zip(axes, columns) for p in a.paths} for i in range(idx.size)]

    def case_values(self, index: int) -> dict[str, Any]:
        """{path: value} of case ``index``."""
        return self.updates([index])[0]


def generate_cases(study: Study) -> CaseTable:
    """The study's :class:`CaseTable`."""
    if study.design.kind == "grid":
        return CaseTable(study, tuple(tuple(a.grid_values()) for a in study.axes), None)
    return CaseTable(study, None, _unit_samples(study.design, len(study.axes)))


def case_scenario(study: Study, updates: dict[str, Any], base: dict | None = None) -> Scenario:
    """The validated scenario of one case (raises ``pydantic.ValidationError``).

    Only the sections the case changes are validated again: the others are the base's own,
    already validated, section models (pydantic takes a model instance as it is), and the
    scenario's cross-section rules run on the whole. The result equals validating the whole
    updated file (``base``, the base's JSON dict, saves dumping it once per case).
    """
    base = study.base.to_json_dict() if base is None else base
    touched = {path.split(".", 1)[0] for path in updates}
    data = {(info.alias or name): (getattr(study.base, name) if name not in touched else None)
            for name, info in Scenario.model_fields.items()}
    changed = apply_updates({name: base[name] for name in touched}, updates)
    data.update(changed)
    return Scenario.model_validate(data)
