"""The outcome of a de-orbit run: its time series, status and message, built from the
samples the propagator records."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ...constants import SECONDS_PER_JULIAN_YEAR
from .case import DeorbitCase
from .collocation import _Arc, _Collocation
from .elements import elements_from_state
from .epoch import geodetic_from_cylindrical


@dataclass(frozen=True)
class DeorbitSeries:
    """Time series of a run (Fig. 12): ``series_points_per_step`` samples per step, on the
    collocation polynomial, which is as accurate as the step ends.

    t_s: time since the epoch. altitude_m: geodetic altitude. perigee_alt_m,
    apogee_alt_m, semi_major_axis_m, eccentricity: osculating. position_m,
    velocity_m_s: ECI state (N, 3). The last sample is the re-entry point if there is one.
    """

    t_s: np.ndarray
    altitude_m: np.ndarray
    perigee_alt_m: np.ndarray
    apogee_alt_m: np.ndarray
    semi_major_axis_m: np.ndarray
    eccentricity: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray


Status = Literal["reentered", "max_duration", "failed"]


@dataclass(frozen=True)
class DeorbitResult:
    """Outcome of :func:`propagate_deorbit`.

    reentry_s: time from the epoch to the end altitude, or None. reentered: whether it
    was reached. message: a sentence for the user ("re-entered after 3.26 h",
    "did not re-enter within 60 days"). status: "reentered", "max_duration" or
    "failed" (a numerical failure, with the reason in message). n_steps: accepted steps.
    failed_parameter: the input a failure points at ("space_weather" when NRLMSIS had no
    valid density for the indices), else None.
    """

    reentry_s: float | None
    reentered: bool
    message: str
    series: DeorbitSeries
    status: Status = "reentered"
    n_steps: int = 0
    failed_parameter: str | None = None


def _format_duration(seconds: float) -> str:
    if seconds < 2 * 86400.0:
        return f"{seconds / 3600.0:.3g} h"
    if seconds < 2 * SECONDS_PER_JULIAN_YEAR:
        return f"{seconds / 86400.0:.4g} days"
    return f"{seconds / SECONDS_PER_JULIAN_YEAR:.4g} years"


def not_reentered_message(duration_s: float) -> str:
    """The message of a run that reached its limit."""
    return f"did not re-enter within {duration_s / 86400.0:.6g} days"


def _series_of_samples(t_s, r_m, v_m_s) -> DeorbitSeries:
    """The series of samples at times ``t_s`` (s) with ECI positions ``r_m`` (m) and
    velocities ``v_m_s`` (m/s), put in time order."""
    order = np.argsort(t_s, kind="stable")
    tt, rr, vv = t_s[order], r_m[order], v_m_s[order]
    el = elements_from_state(rr, vv)
    alt = geodetic_from_cylindrical(np.hypot(rr[:, 0], rr[:, 1]), rr[:, 2])[1]
    return DeorbitSeries(tt, alt, el.perigee_alt_m, el.apogee_alt_m, el.semi_major_axis_m, el.eccentricity, rr, vv)


def _result_of(case: DeorbitCase, status, reentry, reason, n_steps, series: DeorbitSeries, parameter=None) -> DeorbitResult:
    """The result of a finished case: "reentered" after ``reentry`` s, "max_duration", or
    "failed" for ``reason`` (pointing at the input ``parameter``, if any)."""
    if status == "reentered":
        return DeorbitResult(float(reentry), True, f"re-entered after {_format_duration(float(reentry))}", series,
                             "reentered", int(n_steps))
    if status == "max_duration":
        return DeorbitResult(None, False, not_reentered_message(case.max_duration_s), series, "max_duration", int(n_steps))
    return DeorbitResult(None, False, reason or "failed", series, "failed", int(n_steps), parameter)


class _SeriesRecorder:
    """Samples of a group's series: case index, time (s), ECI position (m) and velocity
    (m/s). The start states are always kept; the rest only if ``on``, ``points_per_step``
    per step on the collocation polynomial."""

    def __init__(self, col: _Collocation, t, r, v, on: bool, points_per_step: int) -> None:
        self.col = col
        self.on = on
        self.idx, self.t, self.r, self.v = [np.arange(t.size)], [t.copy()], [r.copy()], [v.copy()]
        self.inner = np.arange(1, points_per_step) / points_per_step  # sample fractions inside a step
        self._inner_weights = None  # their integrals of the collocation basis, once

    def record(self, idx, t, r, v) -> None:
        """Samples of the cases ``idx`` (k,) at times ``t`` (k,), s, with states ``r``, m, ``v``, m/s (k, 3)."""
        if self.on:
            self.idx.append(idx)
            self.t.append(t)
            self.r.append(r)
            self.v.append(v)

    def record_inside(self, arc: _Arc, theta_end: np.ndarray) -> None:
        """Samples inside the steps of ``arc``, before the fractions ``theta_end`` (k,) of them."""
        if not self.on or self.inner.size == 0:
            return
        which, j = np.nonzero(self.inner[None, :] < theta_end[:, None])
        if which.size:
            th = self.inner[j]
            inside = arc[which]
            if self._inner_weights is None:
                self._inner_weights = self.col.integrals(self.inner)
            weights = tuple(w[j] for w in self._inner_weights)  # the same fractions every step
            rr, vv = inside.state_at(self.col, th, weights)
            self.record(inside.idx, inside.t0 + th * inside.h, rr, vv)

    def series(self, k: int) -> DeorbitSeries:
        """The series of case ``k``."""
        sel = np.flatnonzero(np.concatenate(self.idx) == k)
        return _series_of_samples(np.concatenate(self.t)[sel], np.concatenate(self.r)[sel], np.concatenate(self.v)[sel])

    def all_series(self, n: int) -> list[DeorbitSeries]:
        """The series of cases 0..n-1, from one pass over the samples (a batch of thousands
        of cases would otherwise scan every sample once per case)."""
        idx, t = np.concatenate(self.idx), np.concatenate(self.t)
        order = np.lexsort((t, idx))  # by case, then in time order (stable, as _series_of_samples)
        idx, t, r, v = idx[order], t[order], np.concatenate(self.r)[order], np.concatenate(self.v)[order]
        el = elements_from_state(r, v)
        alt = geodetic_from_cylindrical(np.hypot(r[:, 0], r[:, 1]), r[:, 2])[1]
        bounds = np.searchsorted(idx, np.arange(n + 1))
        return [DeorbitSeries(t[a:b], alt[a:b], el.perigee_alt_m[a:b], el.apogee_alt_m[a:b], el.semi_major_axis_m[a:b],
                              el.eccentricity[a:b], r[a:b], v[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]
