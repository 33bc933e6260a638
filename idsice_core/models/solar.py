"""Solar and geomagnetic activity over a mission: constant indices, a sinusoidal cycle, or
CelesTrak's observed and predicted indices.

Three descriptions of the space weather feed the orbit and lifetime models:

:class:`~idsice_core.models.atmosphere.SpaceWeather` (re-exported here)
    Constant F10.7, F10.7a and Ap for the whole run. The project's baseline is
    F10.7 = F10.7a = 150 sfu, Ap = 4.
:class:`SolarCycle`
    A documented model of the 11-year cycle, with no data files and no downloads::

        F10.7(t) = F_mean - F_amp cos(2 pi t / P + phase)
        F_mean = (f107_min + f107_max) / 2,   F_amp = (f107_max - f107_min) / 2

    where t is the time since the case's epoch. ``phase_rad = 0`` puts the epoch at solar
    minimum, ``pi`` at solar maximum, ``pi/2`` on the rising branch at the mean level.
    F10.7a is the 81-day centred mean of the same profile, which for a sinusoid is the
    sinusoid with its amplitude times ``sinc = sin(pi W / P) / (pi W / P)``, W = 81 days
    (0.9993 for P = 11 years). NRLMSIS takes the daily F10.7 *of the previous day*, so the
    daily value is taken one day earlier. Ap is constant. Real cycles are neither sinusoidal
    nor periodic (cycle 24 peaked near 150 sfu in its monthly mean, cycle 22 near 240); the
    profile is a design envelope, not a forecast.

:class:`ObservedSpaceWeather`
    The indices of a CelesTrak space-weather file (:mod:`idsice_core.models.space_weather`)
    at each point's own UTC time: observed, then predicted, then the documented mean-cycle
    fallback; optionally the 7-element ap history of NRLMSIS's storm-time option.

:func:`indices_at` turns a constant or cyclic description into index arrays at given times;
:class:`CaseIndices` gives the indices of many cases (each its own weather and epoch) in one
vectorised call, which is what the propagators pass to
:func:`idsice_core.models.atmosphere.nrlmsis` point by point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..constants import SECONDS_PER_DAY
from ..errors import OrbitError, check_finite, check_range
from .atmosphere import SpaceWeather
from .space_weather import CelesTrakTable

__all__ = ["SpaceWeather", "SolarCycle", "ObservedSpaceWeather", "CaseIndices", "indices_at", "check_space_weather",
           "profile_parameters", "profile_indices", "MAX_INDEX"]

#: Largest F10.7 / F10.7a / Ap accepted, matching :class:`SpaceWeather` (the highest
#: observed daily F10.7 is about 370 sfu).
MAX_INDEX = 400.0
#: Width of the F10.7a running mean, days (NRLMSIS's definition).
F107A_WINDOW_DAYS = 81.0
#: Default cycle length, days (the mean solar-cycle length, 11 Julian years).
DEFAULT_CYCLE_PERIOD_DAYS = 11.0 * 365.25
#: Range of :attr:`ObservedSpaceWeather.f107_scale`.
F107_SCALE_RANGE = (0.1, 10.0)


@dataclass(frozen=True)
class SolarCycle:
    """Sinusoidal solar cycle between ``f107_min`` and ``f107_max`` (see the module docstring).

    f107_min, f107_max
        F10.7 at solar minimum and maximum, sfu. Defaults 70 and 200 sfu, a typical
        recent cycle in its smoothed values.
    period_days
        Cycle length, days (default 11 Julian years).
    phase_rad
        Phase at the epoch, rad: 0 at minimum, pi at maximum.
    ap
        Constant daily Ap index (default 4, quiet).
    """

    f107_min: float = 70.0
    f107_max: float = 200.0
    period_days: float = DEFAULT_CYCLE_PERIOD_DAYS
    phase_rad: float = 0.0
    ap: float = 4.0

    def __post_init__(self) -> None:
        check_range("f107_min", self.f107_min, 0.0, MAX_INDEX, unit="sfu", error=OrbitError)
        check_range("f107_max", self.f107_max, 0.0, MAX_INDEX, unit="sfu", error=OrbitError)
        if self.f107_max < self.f107_min:
            raise OrbitError(
                f"f107_max must be at least f107_min ({self.f107_min:g} sfu), got {self.f107_max:g} sfu",
                parameter="f107_max",
            )
        check_range("period_days", self.period_days, 1.0, 1e5, unit="days", error=OrbitError)
        check_finite("phase_rad", self.phase_rad, error=OrbitError)
        check_range("ap", self.ap, 0.0, MAX_INDEX, error=OrbitError)

    @property
    def mean_f107(self) -> float:
        """(f107_min + f107_max) / 2, sfu."""
        return 0.5 * (self.f107_min + self.f107_max)

    @property
    def amplitude_f107(self) -> float:
        """(f107_max - f107_min) / 2, sfu."""
        return 0.5 * (self.f107_max - self.f107_min)

    def f107(self, t_s) -> np.ndarray:
        """Daily F10.7 (of the day before ``t_s``) at ``t_s`` seconds after the epoch, sfu."""
        return profile_indices(profile_parameters(self), t_s)[0]

    def f107a(self, t_s) -> np.ndarray:
        """81-day centred mean of the profile at ``t_s`` seconds after the epoch, sfu."""
        return profile_indices(profile_parameters(self), t_s)[1]

    def at(self, t_s: float) -> SpaceWeather:
        """The constant :class:`SpaceWeather` equal to the cycle at one instant."""
        return SpaceWeather(f107=float(self.f107(t_s)), f107a=float(self.f107a(t_s)), ap=float(self.ap))


@dataclass(frozen=True)
class ObservedSpaceWeather:
    """The indices of a CelesTrak space-weather file at each point's own UTC time.

    table
        The file (:func:`idsice_core.models.space_weather.load_space_weather`).
    storm_time
        Give NRLMSIS the 7-element ap history (its storm-time option, switch 9 = -1) instead of
        the daily Ap alone.
    f107_scale
        Multiplies the file's F10.7 and F10.7a at every date (Ap untouched), in
        [:data:`F107_SCALE_RANGE`]: 1 is the file as it is. A solar activity above or below
        the prediction, for the disposal Monte Carlo (:mod:`idsice_core.mission.compliance`).

    Two of these are equal when their files have the same SHA-256, the same option and scale.
    """

    table: CelesTrakTable = field(compare=False, repr=False)
    storm_time: bool = False
    f107_scale: float = 1.0
    sha256: str = field(init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.table, CelesTrakTable):
            raise OrbitError(f"table must be a CelesTrakTable, got {type(self.table).__name__}", parameter="space_weather")
        check_range("f107_scale", self.f107_scale, *F107_SCALE_RANGE, error=OrbitError)
        object.__setattr__(self, "f107_scale", float(self.f107_scale))
        object.__setattr__(self, "sha256", self.table.sha256)

    @property
    def ap(self) -> float:
        """The Ap of runs that stand in for this weather at constant indices (the F10.7 spread):
        the mean daily Ap of the observed cycles 20-24."""
        return self.table.mean_ap

    def at(self, time) -> SpaceWeather:
        """The constant :class:`SpaceWeather` equal to the indices at one UTC time."""
        f107, f107a, ap = self.table.indices(np.asarray([np.datetime64(time, "ns")]))
        k = self.f107_scale
        return SpaceWeather(f107=min(k * float(f107[0]), MAX_INDEX), f107a=min(k * float(f107a[0]), MAX_INDEX), ap=float(ap[0]))


def check_space_weather(space_weather, name: str = "space_weather") -> SpaceWeather | SolarCycle | ObservedSpaceWeather:
    """Return ``space_weather`` if it is a :class:`SpaceWeather` or :class:`SolarCycle` with
    indices in [0, 400], or an :class:`ObservedSpaceWeather`; raise :class:`OrbitError` naming
    the field otherwise."""
    if isinstance(space_weather, (SolarCycle, ObservedSpaceWeather)):
        return space_weather
    if not isinstance(space_weather, SpaceWeather):
        raise OrbitError(
            f"{name} must be a SpaceWeather (constant indices), a SolarCycle or an ObservedSpaceWeather, got "
            f"{type(space_weather).__name__}",
            parameter=name,
        )
    for index in ("f107", "f107a", "ap"):
        check_range(f"{name}.{index}", getattr(space_weather, index), 0.0, MAX_INDEX, error=OrbitError)
    return space_weather


#: Number of entries of :func:`profile_parameters`.
N_PROFILE_PARAMETERS = 7


def profile_parameters(space_weather: SpaceWeather | SolarCycle) -> np.ndarray:
    """The space weather as the 7 numbers of :func:`profile_indices`.

    ``[f107_mean, f107a_mean, amplitude, omega_rad_s, phase_rad, f107a_factor, ap]``; a
    constant :class:`SpaceWeather` has amplitude 0. Stacking these rows lets the propagators
    evaluate the indices of many cases in one vectorised call.
    """
    sw = check_space_weather(space_weather)
    if isinstance(sw, ObservedSpaceWeather):
        raise OrbitError("observed space weather has no profile parameters: use CaseIndices", parameter="space_weather")
    if isinstance(sw, SpaceWeather):
        return np.array([sw.f107, sw.f107a, 0.0, 0.0, 0.0, 1.0, sw.ap], float)
    x = math.pi * F107A_WINDOW_DAYS / sw.period_days
    omega = 2.0 * math.pi / (sw.period_days * SECONDS_PER_DAY)
    return np.array([sw.mean_f107, sw.mean_f107, sw.amplitude_f107, omega, sw.phase_rad, math.sin(x) / x, sw.ap], float)


def profile_indices(parameters, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F10.7, F10.7a, Ap) of the profile(s) at ``t_s`` seconds after the epoch.

    ``parameters`` is one row of :func:`profile_parameters` (7,) or a stack (..., 7) that
    broadcasts against ``t_s`` once its last axis is split off, so a case axis of
    ``parameters[:, None, :]`` meets node times of shape (cases, nodes). The profile is
    the one of the module docstring: F10.7 one day earlier, F10.7a with the 81-day factor.
    """
    p = np.asarray(parameters, float)
    t = np.asarray(t_s, float)
    f107_mean, f107a_mean, amp, omega, phase, factor, ap = (p[..., k] for k in range(N_PROFILE_PARAMETERS))
    f107 = f107_mean - amp * np.cos(omega * (t - SECONDS_PER_DAY) + phase)
    f107a = f107a_mean - amp * factor * np.cos(omega * t + phase)
    return f107, f107a, np.broadcast_to(ap, f107.shape)


def indices_at(space_weather: SpaceWeather | SolarCycle, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F10.7, F10.7a, Ap) at ``t_s`` seconds after the epoch, each of the shape of ``t_s``."""
    t = np.asarray(t_s, float)
    f107, f107a, ap = profile_indices(profile_parameters(space_weather), t)
    return np.broadcast_to(f107, t.shape).copy(), np.broadcast_to(f107a, t.shape).copy(), np.broadcast_to(ap, t.shape).copy()



#: Profile row that stands in for observed cases in a mixed batch (their values are replaced).
_PLACEHOLDER_ROW = np.array([150.0, 150.0, 0.0, 0.0, 0.0, 1.0, 4.0])


class CaseIndices:
    """F10.7, F10.7a and Ap of many cases, each with its own space weather and epoch.

    ``weathers`` (n,) are :class:`SpaceWeather`, :class:`SolarCycle` or
    :class:`ObservedSpaceWeather` (all observed ones from one file); ``epochs_ns`` (n,) the
    cases' epochs as int64 ns (UTC). :meth:`__call__` gives the indices of cases ``cases``
    (k,) at times ``t_s`` after their epochs (k, ...) in one vectorised pass; ``storm_time``
    says whether :meth:`ap_history` is wanted (all cases must agree: pymsis sets the
    storm-time switch per call).
    """

    def __init__(self, weathers: Sequence, epochs_ns) -> None:
        weathers = [check_space_weather(w) for w in weathers]
        self.epochs_ns = np.asarray(epochs_ns, np.int64)
        self.observed = np.array([isinstance(w, ObservedSpaceWeather) for w in weathers], bool)
        files = {w.sha256: w.table for w in weathers if isinstance(w, ObservedSpaceWeather)}
        if len(files) > 1:
            raise OrbitError("cases of one batch must share their space-weather file", parameter="space_weather")
        self.table: CelesTrakTable | None = next(iter(files.values()), None)
        storm = {bool(getattr(w, "storm_time", False)) for w in weathers}
        if len(storm) > 1:
            raise OrbitError("cases of one batch must agree on the storm-time ap history", parameter="space_weather")
        self.storm_time = storm.pop() if storm else False
        self.parameters = np.array([_PLACEHOLDER_ROW if isinstance(w, ObservedSpaceWeather) else profile_parameters(w)
                                    for w in weathers]).reshape(len(weathers), N_PROFILE_PARAMETERS)
        # F10.7 and F10.7a scale of the observed cases (1 elsewhere); None when every case has 1
        scales = np.array([w.f107_scale if isinstance(w, ObservedSpaceWeather) else 1.0 for w in weathers], float)
        self.f107_scales: np.ndarray | None = None if np.all(scales == 1.0) else scales

    def _times_ns(self, cases, t_s) -> np.ndarray:
        t = np.asarray(t_s, float)
        epochs = self.epochs_ns[np.asarray(cases)].reshape(np.shape(cases) + (1,) * (t.ndim - np.ndim(cases)))
        return epochs + np.round(t * 1e9).astype(np.int64)

    def __call__(self, cases, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F10.7, F10.7a, Ap) of cases ``cases`` at ``t_s`` seconds after their epochs."""
        cases = np.asarray(cases)
        t = np.asarray(t_s, float)
        shape = np.broadcast_shapes(cases.shape + (1,) * (t.ndim - cases.ndim), t.shape)
        observed = self.observed[cases]
        if self.table is not None and observed.all():  # the usual batch: one file for all
            f107, f107a, ap = (np.broadcast_to(x, shape) for x in self.table.indices(self._times_ns(cases, t)))
            if self.f107_scales is not None:
                k = self.f107_scales[cases].reshape(cases.shape + (1,) * (t.ndim - cases.ndim))
                f107, f107a = np.minimum(k * f107, MAX_INDEX), np.minimum(k * f107a, MAX_INDEX)
            return f107, f107a, ap
        rows = self.parameters[cases].reshape(cases.shape + (1,) * (t.ndim - cases.ndim) + (N_PROFILE_PARAMETERS,))
        f107, f107a, ap = (np.array(np.broadcast_to(x, shape), float) for x in profile_indices(rows, t))
        if self.table is not None and observed.any():
            mask = np.broadcast_to(observed.reshape(cases.shape + (1,) * (t.ndim - cases.ndim)), shape)
            o107, o107a, oap = self.table.indices(np.broadcast_to(self._times_ns(cases, t), shape)[mask])
            if self.f107_scales is not None:
                k = np.broadcast_to(self.f107_scales[cases].reshape(cases.shape + (1,) * (t.ndim - cases.ndim)), shape)[mask]
                o107, o107a = np.minimum(k * o107, MAX_INDEX), np.minimum(k * o107a, MAX_INDEX)
            f107[mask], f107a[mask], ap[mask] = o107, o107a, oap
        return f107, f107a, ap

    def ap_history(self, cases, t_s) -> np.ndarray | None:
        """The 7-element ap history (..., 7) of the storm-time option, or None when it is off."""
        if not self.storm_time or self.table is None:
            return None
        return self.table.ap_history(self._times_ns(cases, t_s))

    def span_means(self, cases, t_s, start_s, end_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """As :meth:`__call__`, but the observed cases take the means of their indices over the
        spans [``start_s``, ``end_s``] (s after their epochs, shaped as ``t_s``) instead of the
        values at ``t_s`` (:meth:`CelesTrakTable.mean_indices`; the F10.7 scale applies to the
        means). The profiles (constant, solar cycle) are smooth and keep their values at ``t_s``."""
        cases = np.asarray(cases)
        t = np.asarray(t_s, float)
        per_point = cases.reshape(cases.shape + (1,) * (t.ndim - cases.ndim))
        if self.table is None:
            return tuple(np.array(x, float) for x in self(cases, t_s))
        shape = np.broadcast_shapes(per_point.shape, t.shape)
        observed = np.broadcast_to(self.observed[per_point], shape)
        if observed.all():  # the usual batch: nothing to look up at t_s
            f107, f107a, ap = np.empty(shape), np.empty(shape), np.empty(shape)
        else:
            f107, f107a, ap = (np.array(np.broadcast_to(x, shape), float) for x in self(cases, t_s))
        point_case = np.broadcast_to(per_point, shape)[observed]
        start = np.broadcast_to(self._times_ns(cases, start_s), shape)[observed]
        end = np.broadcast_to(self._times_ns(cases, end_s), shape)[observed]
        # the points of a case's orbit share its span: one mean per case (per distinct span in general)
        _, first, inverse = np.unique(point_case, return_index=True, return_inverse=True)
        if not (np.array_equal(start, start[first][inverse]) and np.array_equal(end, end[first][inverse])):
            _, first, inverse = np.unique(np.stack([point_case, start, end]), axis=1, return_index=True, return_inverse=True)
        scale = None if self.f107_scales is None else self.f107_scales[point_case[first]]
        means = self.table.mean_indices(start[first], end[first], scale, MAX_INDEX)
        inverse = inverse.ravel()
        f107[observed], f107a[observed], ap[observed] = (m[inverse] for m in means)
        return f107, f107a, ap

    def span_ap_history(self, cases, start_s, end_s) -> np.ndarray | None:
        """The storm-time ap history averaged over the spans (:meth:`CelesTrakTable.mean_ap_history`), or None when it is off."""
        if not self.storm_time or self.table is None:
            return None
        return self.table.mean_ap_history(self._times_ns(cases, start_s), self._times_ns(cases, end_s))

    def at(self, case: int, t_s: float) -> tuple[float, float, float]:
        """(F10.7, F10.7a, Ap) of one case at one time, for messages."""
        f107, f107a, ap = self(np.array([case]), np.array([[float(t_s)]]))
        return float(f107.ravel()[0]), float(f107a.ravel()[0]), float(ap.ravel()[0])
