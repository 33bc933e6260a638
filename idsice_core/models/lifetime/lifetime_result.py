"""The lifetime's settings and results, and the 25-year / 5-year rules (the package docstring)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...constants import R_EARTH, SECONDS_PER_DAY, SECONDS_PER_JULIAN_YEAR
from ...errors import OrbitError, check_range
from ..orbit import MAX_DURATION_S, not_reentered_message

#: The debris-mitigation limits, s.
RULE_25Y_S = 25.0 * SECONDS_PER_JULIAN_YEAR
RULE_5Y_S = 5.0 * SECONDS_PER_JULIAN_YEAR
#: Default search horizon of :func:`estimate_lifetime`, s (100 Julian years).
DEFAULT_HORIZON_S = 100.0 * SECONDS_PER_JULIAN_YEAR


@dataclass(frozen=True)
class LifetimeSettings:
    """Tolerances of the orbit-averaged phase.

    sma_tolerance_m, eccentricity_tolerance, angle_tolerance_rad: absolute tolerances of
    the RK45 integration of the mean elements (a, the eccentricity vector, i/RAAN/phi).
    min_samples, max_samples: orbit samples per averaged rate (K grows with a e / H).
    handover_decay_fraction: hand over to Cowell when the decay of a per revolution
    reaches this fraction of the density scale height at perigee.
    handover_margin_m: ... or when the mean perigee is this close to the end altitude.
    max_step_scale_heights: a step decays a by at most this many scale heights.
    max_step_days: and spans at most this many days, so that the steps resolve the
    atmosphere's semiannual variation (~180 days) instead of sampling it.
    method: "collocation" (Lobatto IIIA with ``collocation_nodes`` nodes, one density
    evaluation per node and step, :mod:`.collocated`) or "rk45" (the Dormand-Prince pair with
    the absolute tolerances above, a density evaluation per stage: the reference).
    stencil_m: the altitude spacing of the collocation's density stencil.
    """

    sma_tolerance_m: float = 20.0
    eccentricity_tolerance: float = 1e-5
    angle_tolerance_rad: float = 1e-4
    max_step_scale_heights: float = 0.5
    max_step_days: float = 90.0
    min_samples: int = 6
    max_samples: int = 128
    handover_decay_fraction: float = 0.1
    handover_margin_m: float = 30e3
    method: str = "collocation"
    collocation_nodes: int = 4
    stencil_m: float = 5000.0

    def __post_init__(self) -> None:
        check_range("sma_tolerance_m", self.sma_tolerance_m, 1e-3, 1e5, unit="m", error=OrbitError)
        check_range("eccentricity_tolerance", self.eccentricity_tolerance, 1e-12, 1e-2, error=OrbitError)
        check_range("angle_tolerance_rad", self.angle_tolerance_rad, 1e-12, 1.0, unit="rad", error=OrbitError)
        for name in ("min_samples", "max_samples"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or not 4 <= value <= 1024:
                raise OrbitError(f"{name} must be an integer in [4, 1024], got {value!r}", parameter=name)
        if self.max_samples < self.min_samples:
            raise OrbitError("max_samples must be at least min_samples", parameter="max_samples")
        check_range("handover_decay_fraction", self.handover_decay_fraction, 0.0, 10.0, low_inclusive=False, error=OrbitError)
        check_range("handover_margin_m", self.handover_margin_m, 0.0, 500e3, unit="m", error=OrbitError)
        check_range("max_step_scale_heights", self.max_step_scale_heights, 0.0, 100.0, low_inclusive=False, error=OrbitError)
        check_range("max_step_days", self.max_step_days, 0.0, 366.0, low_inclusive=False, unit="days", error=OrbitError)
        if self.method not in ("collocation", "rk45"):
            raise OrbitError(f'method must be "collocation" or "rk45", got {self.method!r}', parameter="method")
        if not isinstance(self.collocation_nodes, (int, np.integer)) or not 3 <= self.collocation_nodes <= 8:
            raise OrbitError(f"collocation_nodes must be an integer in [3, 8], got {self.collocation_nodes!r}",
                             parameter="collocation_nodes")
        check_range("stencil_m", self.stencil_m, 1.0, 50e3, unit="m", error=OrbitError)


DEFAULT_LIFETIME_SETTINGS = LifetimeSettings()
#: The reference the collocation is measured against: RK45 with 16 samples (the method before issue 26).
RK45_REFERENCE_SETTINGS = LifetimeSettings(method="rk45", min_samples=16)


@dataclass(frozen=True)
class Compliance:
    """Whether the lifetime meets a rule: True, False, or None when the run's horizon is
    shorter than the rule and the spacecraft had not re-entered by then."""

    rule_25y: bool | None
    rule_5y: bool | None


@dataclass(frozen=True)
class LifetimeSeries:
    """Mean elements over the lifetime, one sample per step (the Cowell phase appended).

    t_s from the epoch; perigee_alt_m and apogee_alt_m are radii minus R_EARTH.
    """

    t_s: np.ndarray
    semi_major_axis_m: np.ndarray
    eccentricity: np.ndarray
    perigee_alt_m: np.ndarray
    apogee_alt_m: np.ndarray


@dataclass(frozen=True)
class LifetimeResult:
    """Outcome of :func:`estimate_lifetime`.

    days: lifetime in days, or None if it did not re-enter within the horizon.
    method: "orbit-averaged + Cowell", "Cowell" or "orbit-averaged" (no re-entry).
    handover_s: time of the handover to Cowell, s, or None.
    message: a sentence for the user.
    """

    days: float | None
    reentered: bool
    method: str
    compliance: Compliance
    message: str
    handover_s: float | None
    series: LifetimeSeries

    @property
    def years(self) -> float | None:
        return None if self.days is None else self.days * SECONDS_PER_DAY / SECONDS_PER_JULIAN_YEAR


def compliance_for(lifetime_s: float | None, horizon_s: float) -> Compliance:
    """The two rules for a lifetime (s) or a non-re-entry within ``horizon_s``."""
    def rule(limit):
        if lifetime_s is not None:
            return bool(lifetime_s <= limit)
        return False if horizon_s >= limit else None

    return Compliance(rule_25y=rule(RULE_25Y_S), rule_5y=rule(RULE_5Y_S))


def _horizon(max_duration_s: float | None) -> float:
    """The search horizon, s: ``max_duration_s`` checked, or :data:`DEFAULT_HORIZON_S`."""
    return DEFAULT_HORIZON_S if max_duration_s is None else float(
        check_range("max_duration_s", max_duration_s, 0.0, MAX_DURATION_S, low_inclusive=False, unit="s", error=OrbitError))



def _finish(ts, ys, lifetime_s, horizon_s, method, cowell, handover_s) -> LifetimeResult:
    y = np.array(ys)
    t = np.array(ts)
    a = y[:, 0]
    e = np.hypot(y[:, 1], y[:, 2])
    if cowell is not None:
        t = np.concatenate([t, handover_s + cowell.series.t_s[1:]])
        a = np.concatenate([a, cowell.series.semi_major_axis_m[1:]])
        e = np.concatenate([e, cowell.series.eccentricity[1:]])
    series = LifetimeSeries(t, a, e, a * (1.0 - e) - R_EARTH, a * (1.0 + e) - R_EARTH)
    handover_s = None if handover_s is None else float(handover_s)
    if lifetime_s is None:
        return LifetimeResult(None, False, method, compliance_for(None, horizon_s), not_reentered_message(horizon_s),
                              handover_s, series)
    lifetime_s = float(lifetime_s)
    days = lifetime_s / SECONDS_PER_DAY
    text = f"{days / 365.25:.3g} years" if days > 2 * 365.25 else (f"{days:.4g} days" if days > 2 else f"{lifetime_s / 3600:.3g} h")
    return LifetimeResult(days, True, method, compliance_for(lifetime_s, horizon_s), f"re-entered after {text}", handover_s, series)

