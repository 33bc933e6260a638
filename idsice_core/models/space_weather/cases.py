"""The indices of many cases at once, each with its own space weather and epoch.

What the propagators pass to :func:`idsice_core.models.atmosphere.nrlmsis` point by point:
one vectorised look-up for a whole batch, whichever of the three descriptions
(:mod:`.indices`) each case holds. A case is told apart by what it answers (its ``table`` and
``profile_row()``), never by its type.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ...errors import OrbitError
from .celestrak import CelesTrakTable
from .indices import MAX_INDEX, N_PROFILE_PARAMETERS, check_space_weather, profile_indices, scale_flux

__all__ = ["CaseIndices"]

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
        # a case whose file is read off its own dates (a historical cycle) looks up its epoch shifted
        shifts = np.array([int(round(w.time_shift_s * 1e9)) for w in weathers], np.int64)
        self.epochs_ns = np.asarray(epochs_ns, np.int64) + shifts
        self.observed = np.array([w.table is not None for w in weathers], bool)
        files = {w.table.sha256: w.table for w in weathers if w.table is not None}
        if len(files) > 1:
            raise OrbitError("cases of one batch must share their space-weather file", parameter="space_weather")
        self.table: CelesTrakTable | None = next(iter(files.values()), None)
        storm = {bool(w.storm_time) for w in weathers}
        if len(storm) > 1:
            raise OrbitError("cases of one batch must agree on the storm-time ap history", parameter="space_weather")
        self.storm_time = storm.pop() if storm else False
        rows = [w.profile_row() for w in weathers]
        self.parameters = np.array([_PLACEHOLDER_ROW if row is None else row
                                    for row in rows]).reshape(len(weathers), N_PROFILE_PARAMETERS)
        # F10.7 and F10.7a scale of the look-ups (the observed cases'; 1 elsewhere); None when every case has 1
        scales = np.array([w.f107_scale for w in weathers], float)
        self.f107_scales: np.ndarray | None = None if np.all(scales == 1.0) else scales
        # no file and no cycle (amplitude 0): the indices are the rows' means at every time
        self.constant = self.table is None and bool(np.all(self.parameters[:, 2] == 0.0))

    def _times_ns(self, cases, t_s) -> np.ndarray:
        t = np.asarray(t_s, float)
        epochs = self.epochs_ns[np.asarray(cases)].reshape(np.shape(cases) + (1,) * (t.ndim - np.ndim(cases)))
        return epochs + np.round(t * 1e9).astype(np.int64)

    def _observed_indices(self, cases, t_s, shape, mask=None):
        """The file's indices of the observed points (all, or those of ``mask``), scaled."""
        times = self._times_ns(cases, t_s)
        if mask is not None:
            times = np.broadcast_to(times, shape)[mask]
        f107, f107a, ap = self.table.indices(times)
        if mask is None:
            f107, f107a, ap = (np.broadcast_to(x, shape) for x in (f107, f107a, ap))
        if self.f107_scales is not None:
            t = np.asarray(t_s, float)
            k = self.f107_scales[cases].reshape(cases.shape + (1,) * (t.ndim - cases.ndim))
            if mask is not None:
                k = np.broadcast_to(k, shape)[mask]
            f107, f107a = scale_flux(k, f107, f107a)
        return f107, f107a, ap

    def __call__(self, cases, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F10.7, F10.7a, Ap) of cases ``cases`` at ``t_s`` seconds after their epochs."""
        cases = np.asarray(cases)
        t = np.asarray(t_s, float)
        shape = np.broadcast_shapes(cases.shape + (1,) * (t.ndim - cases.ndim), t.shape)
        if self.constant:  # what profile_indices gives with amplitude 0, without its cosines
            rows = self.parameters[cases].reshape(cases.shape + (1,) * (t.ndim - cases.ndim) + (N_PROFILE_PARAMETERS,))
            out = np.empty((3,) + shape)  # a fresh array each, by broadcast assignment
            out[0], out[1], out[2] = rows[..., 0], rows[..., 1], rows[..., 6]
            return out[0], out[1], out[2]
        observed = self.observed[cases]
        if self.table is not None and observed.all():  # the usual batch: one file for all
            return self._observed_indices(cases, t, shape)
        rows = self.parameters[cases].reshape(cases.shape + (1,) * (t.ndim - cases.ndim) + (N_PROFILE_PARAMETERS,))
        f107, f107a, ap = (np.array(np.broadcast_to(x, shape), float) for x in profile_indices(rows, t))
        if self.table is not None and observed.any():
            mask = np.broadcast_to(observed.reshape(cases.shape + (1,) * (t.ndim - cases.ndim)), shape)
            f107[mask], f107a[mask], ap[mask] = self._observed_indices(cases, t, shape, mask)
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
