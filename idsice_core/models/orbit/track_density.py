"""Density along the tracks of a batch of cases: one NRLMSIS (or exponential) call for all
points, with an altitude stencil that later iterates interpolate."""

from __future__ import annotations

from typing import Literal, Sequence

import numpy as np

from ...constants import OMEGA_EARTH, R_EARTH
from ...errors import OrbitError
from .. import atmosphere as _atmosphere
from ..environment import DEFAULT_EPOCH
from ..space_weather import CaseIndices, SpaceWeather
from .epoch import gmst_rad, parse_epoch
from .. import atmosphere_kernels as _msis
from ..atmosphere_kernels import stencil_table
from .density_kernels import nrlmsis_stencil, stencil_log_density, track_points
from .kernels import _interpolate_terms

AtmosphereName = Literal["nrlmsis2.1", "exponential"]
ATMOSPHERES = ("nrlmsis2.1", "exponential")

#: Top of the atmosphere models, m; above it log(rho) continues with the scale height below.
ATMOSPHERE_TOP_M = 1000e3
#: Scale height continuing the density above ATMOSPHERE_TOP_M, m (Vallado Table 8-4, 1000 km band).
TOP_SCALE_HEIGHT_M = 268e3


def _as_shape(x, shape) -> np.ndarray:
    """``x`` broadcast to ``shape`` (as it is when it has it already: the usual case, without broadcast_to's cost)."""
    x = np.asarray(x)
    return x if x.shape == shape else np.broadcast_to(x, shape)


class TrackDensity:
    """Density along the tracks of a batch of cases, with an altitude stencil.

    ``model`` is "nrlmsis2.1" (via :func:`idsice_core.models.atmosphere.nrlmsis`, one call per
    :meth:`evaluate` for all points of all cases) or "exponential". ``epochs_ns`` (n,)
    are the cases' epochs as int64 ns, ``indices`` their space weather
    (:class:`~idsice_core.models.space_weather.CaseIndices`, looked up for all points of a call at
    once). One instance per propagation call: it holds no state between calls.

    :meth:`evaluate` returns, per point, the reference position, the local geodetic
    vertical, the geodetic altitude and log(rho) at altitude offsets (-d, 0, +d);
    :meth:`interpolate` gives rho at nearby positions from it.
    """

    def __init__(self, model: str, epochs_ns: np.ndarray, indices: CaseIndices, stencil_m: float = 1000.0,
                 stencil_nodes: str = "all") -> None:
        if model not in ATMOSPHERES:
            raise OrbitError(f'atmosphere must be "nrlmsis2.1" or "exponential", got {model!r}', parameter="atmosphere")
        self.model = model
        self.epochs_ns = np.asarray(epochs_ns, np.int64)  # (n,)
        self.theta0 = gmst_rad(self.epochs_ns.astype("datetime64[ns]"))  # (n,)
        self.indices = indices
        self.stencil = float(stencil_m)
        self.offsets = np.array([-self.stencil, 0.0, self.stencil])
        self.last_node_only = stencil_nodes == "last"

    @classmethod
    def for_cases(cls, cases: Sequence, stencil_m: float = 1000.0, stencil_nodes: str = "all") -> "TrackDensity":
        """The density of the cases' atmosphere (all must share it), epochs and space weather.

        ``cases`` are :class:`~idsice_core.models.orbit.case.DeorbitCase` (not imported here:
        the case module imports this one).
        """
        models = {c.atmosphere for c in cases}
        if len(models) != 1:
            raise OrbitError("cases in one density batch must share the atmosphere model", parameter="atmosphere")
        epochs = np.array([c.epoch.astype(np.int64) for c in cases])
        return cls(models.pop(), epochs, CaseIndices([c.space_weather for c in cases], epochs), stencil_m, stencil_nodes)

    def evaluate(self, cases: np.ndarray, r: np.ndarray, t: np.ndarray):
        """Density stencil at ECI points ``r`` (k, p, 3) at times ``t`` (k, p) of ``cases`` (k,).

        With ``stencil_nodes="last"`` only the last point of each case is evaluated at the
        altitude offsets; the others are evaluated at their altitude and given its vertical
        slope (a straight line in log(rho) through their value): p + 2 NRLMSIS points per case
        instead of 3 p.
        """
        p = r.shape[1]
        if self.model == "nrlmsis2.1" and (not self.last_node_only or p == 1):
            compiled = self._nrlmsis_stencil(cases, r, t)
            if compiled is not None:
                return compiled
        lat, alt, right_ascension, up = track_points(np.ascontiguousarray(r, float))
        if not self.last_node_only or p == 1:
            heights = alt[..., None] + self.offsets  # (k, p, 3)
            return r.copy(), up, alt, self.log_density(cases, lat, right_ascension, t, heights)

        def with_last_twice(x):
            return np.concatenate([x, x[:, -1:], x[:, -1:]], axis=1)  # (k, p + 2)

        heights = np.concatenate([alt, alt[:, -1:] - self.stencil, alt[:, -1:] + self.stencil], axis=1)
        flat = self.log_density(cases, with_last_twice(lat), with_last_twice(right_ascension), with_last_twice(t),
                                heights[..., None])[..., 0]
        centre, below, above = flat[:, :p], flat[:, p], flat[:, p + 1]
        half_rise = 0.5 * (above - below)[:, None]  # the last point's slope times the offset
        log_rho = np.stack([centre - half_rise, centre, centre + half_rise], axis=-1)
        log_rho[:, -1, 0], log_rho[:, -1, 2] = below, above
        return r.copy(), up, alt, log_rho

    def _nrlmsis_stencil(self, cases, r, t):
        """:meth:`evaluate` of NRLMSIS at every point's three heights, in two compiled passes around
        the Fortran routine (:func:`.kernels.nrlmsis_stencil`, :func:`.kernels.stencil_log_density`):
        the numpy road's numbers; None where that road must run (a non-finite input, or a pymsis
        without the internals), so that it gives its own result or error."""
        cases = np.asarray(cases)
        t = np.asarray(t, float)
        shape = t.shape
        if self.indices.constant:  # one row of indices a case (CaseIndices' values, without its broadcasting)
            rows = self.indices.parameters[cases]
            f107, f107a, history = rows[:, 0:1].copy(), rows[:, 1:2].copy(), None
            aps = np.repeat(rows[:, None, 6:7], 7, axis=-1)
        else:
            f107, f107a, ap = (_msis.owned(_as_shape(x, shape)) for x in self.indices(cases, t))
            history = self.indices.ap_history(cases, t)
            aps = (np.repeat(ap[..., None], 7, axis=-1) if history is None
                   else _msis.owned(np.broadcast_to(history, shape + (7,))))
        lat, alt, up, heights, table, finite = nrlmsis_stencil(
            _msis.owned(r), _msis.owned(t), self.theta0[cases], self.epochs_ns[cases], self.offsets, f107, f107a, aps,
            OMEGA_EARTH, ATMOSPHERE_TOP_M)
        out = _msis.run_table(table, history is not None) if finite else None
        if out is None:
            return None
        log_rho = stencil_log_density(out, heights, _atmosphere.MSIS_MAX_TEMPERATURE_K, ATMOSPHERE_TOP_M, TOP_SCALE_HEIGHT_M)
        return r.copy(), up, alt, log_rho

    def log_density(self, cases: np.ndarray, lat: np.ndarray, right_ascension: np.ndarray, t: np.ndarray,
                    heights: np.ndarray, span: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """log(rho) at geodetic ``heights`` (..., q), m, above the points of geodetic latitude
        ``lat`` and ECI right ascension ``right_ascension`` (...), rad, at times ``t`` (...), s,
        of ``cases`` ((k,) against points (k, p), or one case per point, shaped as ``t``).
        With ``span`` (start, end, s, shaped as ``t``), observed space weather enters as its
        means over each point's span (:meth:`CaseIndices.span_means`), not its values at ``t``.

        NRLMSIS is pointwise: a point gets the same density whatever else is in the call.
        """
        clipped = np.clip(heights, 0.0, ATMOSPHERE_TOP_M)
        if self.model == "exponential":
            log_rho = np.log(_atmosphere.exponential_density(clipped.ravel())).reshape(clipped.shape)
        else:
            per_point = np.asarray(cases).reshape(np.shape(cases) + (1,) * (np.ndim(t) - np.ndim(cases)))
            if span is None:
                f107, f107a, ap = self.indices(cases, t)
                history = self.indices.ap_history(cases, t)
            else:
                f107, f107a, ap = self.indices.span_means(cases, t, *span)
                history = self.indices.span_ap_history(cases, *span)
            log_rho = self._nrlmsis_log_density(per_point, lat, right_ascension, t, clipped, f107, f107a, ap, history)
        # above the model's top, continue with a constant scale height
        return log_rho - np.maximum(heights - ATMOSPHERE_TOP_M, 0.0) / TOP_SCALE_HEIGHT_M

    def _nrlmsis_log_density(self, per_point, lat, right_ascension, t, clipped, f107, f107a, ap, history) -> np.ndarray:
        """log(rho) of NRLMSIS at the clipped geodetic heights (..., q) above the points (...): the
        input table in one compiled pass (:func:`.atmosphere_kernels.stencil_table`), the points'
        columns each repeated for the q heights above them (NRLMSIS reuses its horizontal terms
        for consecutive points at one place and time: the q cost about one)."""
        shape, q = clipped.shape, clipped.shape[-1]
        flat = shape[:-1]
        def column(x, dtype=float):
            return _msis.owned(_as_shape(x, flat), dtype).ravel()

        columns = [column(x) for x in (lat, right_ascension, t, f107, f107a)]
        theta0, epochs = column(self.theta0[per_point]), column(self.epochs_ns[per_point], np.int64)
        n = columns[0].size
        if history is None:
            aps = np.repeat(column(ap).reshape(n, 1), 7, axis=1)
        else:
            aps = _msis.owned(np.broadcast_to(history, flat + (7,))).reshape(n, 7)
        table, finite = stencil_table(columns[0], columns[1], columns[2], theta0, epochs,
                                      _msis.owned(clipped).reshape(n, q), columns[3], columns[4], aps, OMEGA_EARTH)
        out = _msis.run_table(table, history is not None) if finite else None
        if out is None:  # pymsis's own road (its error for a non-finite input)
            lon = np.mod(columns[1] - (theta0 + OMEGA_EARTH * columns[2]) + np.pi, 2.0 * np.pi) - np.pi
            when = (epochs + np.round(columns[2] * 1e9).astype(np.int64)).astype("datetime64[ns]")
            point_columns = [np.repeat(x, q) for x in (columns[0], lon, when, columns[3], columns[4], aps[:, 0])]
            density = _atmosphere.nrlmsis_density_unchecked(clipped.ravel(), *point_columns,
                                                            ap_history=None if history is None else np.repeat(aps, q, axis=0))
        else:
            density = out[:, 0].astype(float)
            density = np.where(_atmosphere._valid_states(density, out[:, 10].astype(float)), density, np.nan)
        return np.log(density).reshape(shape)

    @staticmethod
    def vacuum(r: np.ndarray):
        """A stencil with no air (rho = e^-1000 = 0), for batches without drag."""
        rn = np.linalg.norm(r, axis=-1)
        return r.copy(), r / rn[..., None], rn - R_EARTH, np.full(r.shape[:-1] + (3,), -1000.0)

    def interpolate(self, stencil, r):
        """rho (k, p), geodetic altitude (k, p) and the horizontal and vertical offsets (m)
        of points ``r`` from the stencil's reference points."""
        r_ref, up, alt, log_rho = stencil
        d = r - r_ref
        return _interpolate_terms(d[..., 0], d[..., 1], d[..., 2], up[..., 0], up[..., 1], up[..., 2], alt,
                                  log_rho[..., 0], log_rho[..., 1], log_rho[..., 2], self.stencil)

    def scale_height(self, stencil) -> np.ndarray:
        """Local density scale height, m, at the stencil's points."""
        log_rho = stencil[3]
        slope = (log_rho[..., 0] - log_rho[..., 2]) / (2.0 * self.stencil)
        return 1.0 / np.maximum(slope, 1e-9)


def density_along_track(r_eci_m, t_s, epoch=DEFAULT_EPOCH, space_weather=None, atmosphere: AtmosphereName = "nrlmsis2.1") -> np.ndarray:
    """Density, kg/m^3, at ECI points (..., 3) ``t_s`` seconds after ``epoch`` (one call).

    The same evaluation as the propagator's (geodetic latitude, longitude and altitude;
    indices from a constant SpaceWeather, a SolarCycle or observed weather at each point's time).
    """
    r = np.asarray(r_eci_m, float)
    shape = r.shape[:-1]
    t = np.broadcast_to(np.asarray(t_s, float), shape).reshape(1, -1)
    sw = SpaceWeather() if space_weather is None else space_weather
    epochs = np.array([parse_epoch(epoch).astype(np.int64)])
    model = TrackDensity(atmosphere, epochs, CaseIndices([sw], epochs), 1.0)
    stencil = model.evaluate(np.array([0]), r.reshape(1, -1, 3), t)
    return np.exp(stencil[3][..., 1]).reshape(shape)
