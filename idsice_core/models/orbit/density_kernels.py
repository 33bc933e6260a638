"""Compiled passes of the density along the tracks (numba, ``cache=True``): the geodetic points,
NRLMSIS's input table of a stencil and its log density, for
:meth:`.track_density.TrackDensity.evaluate`. The same arithmetic as its numpy road, bit for bit
(``tests/core/models/test_orbit_density_kernels.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..atmosphere_kernels import _fill, longitude_and_time
from .epoch import geodetic_point


@njit(cache=True)
def track_points(r):
    """Geodetic latitude (rad), altitude (m), right ascension (rad), each (k, p), and the local
    geodetic vertical (k, p, 3) of ECI points ``r`` (k, p, 3): in one pass what
    :func:`.epoch.geodetic_from_cylindrical`, ``np.arctan2`` and :func:`.epoch._geodetic_up`
    give (the same functions of the same floats)."""
    k_rows, p = r.shape[0], r.shape[1]
    lat = np.empty((k_rows, p))
    alt = np.empty((k_rows, p))
    ra = np.empty((k_rows, p))
    up = np.empty((k_rows, p, 3))
    for i in range(k_rows):
        for j in range(p):
            x, y = r[i, j, 0], r[i, j, 1]
            lat[i, j], alt[i, j] = geodetic_point(math.hypot(x, y), r[i, j, 2])
            ra[i, j] = math.atan2(y, x)
            cl = math.cos(lat[i, j])
            up[i, j, 0] = cl * math.cos(ra[i, j])
            up[i, j, 1] = cl * math.sin(ra[i, j])
            up[i, j, 2] = math.sin(lat[i, j])
    return lat, alt, ra, up


@njit(cache=True)
def nrlmsis_stencil(r, t, theta0, epoch_ns, offsets, f107, f107a, aps, omega, top_m):
    """The NRLMSIS input table of a density stencil at ECI points ``r`` (k, p, 3) at times ``t``
    (k, p) after their rows' epochs (``theta0`` (k,): the sidereal angle there, ``epoch_ns``
    (k,)), the indices per point (k, p) or per row (k, 1), ``aps`` (k, p or 1, 7): :func:`track_points` of the points,
    their geodetic heights alt + ``offsets`` (k, p, q), and the (14, k p q) table of
    :func:`..atmosphere_kernels.msis_table` at those heights clipped to [0, ``top_m``], with
    whether it is finite. As :meth:`.track_density.TrackDensity.evaluate`'s numpy road."""
    k_rows, p = t.shape
    q = offsets.size
    lat, alt, ra, up = track_points(r)
    heights = np.empty((k_rows, p, q))
    table = np.empty((14, k_rows * p * q), np.float32)
    finite = True
    for i in range(k_rows):
        for j in range(p):
            lon, ns = longitude_and_time(ra[i, j], theta0[i], omega, t[i, j], epoch_ns[i])
            jj = j if f107.shape[1] > 1 else 0  # indices per point, or one per row (constant weather)
            for c in range(q):
                height = alt[i, j] + offsets[c]
                heights[i, j, c] = height
                clipped = min(max(height, 0.0), top_m)
                finite &= _fill(table, (i * p + j) * q + c, ns, lon, lat[i, j], clipped, f107[i, jj], f107a[i, jj],
                                aps[i], jj)
    return lat, alt, up, heights, table, finite


@njit(cache=True)
def stencil_log_density(out, heights, valid_max_temperature, top_m, top_scale_height_m):
    """log(rho) (k, p, q) of NRLMSIS's output ``out`` (k p q, 11) at ``heights`` (k, p, q): NaN
    where its state is not physical (density <= 0, temperature outside (0, max]), and above
    ``top_m`` continued with the constant scale height (as the numpy road)."""
    k_rows, p, q = heights.shape
    log_rho = np.empty((k_rows, p, q))
    for i in range(k_rows):
        for j in range(p):
            for c in range(q):
                n = (i * p + j) * q + c
                density, temperature = np.float64(out[n, 0]), np.float64(out[n, 10])
                valid = density > 0.0 and 0.0 < temperature <= valid_max_temperature
                log_rho[i, j, c] = ((math.log(density) if valid else math.nan)
                                    - max(heights[i, j, c] - top_m, 0.0) / top_scale_height_m)
    return log_rho

