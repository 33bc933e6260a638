"""NRLMSIS 2.1 through pymsis's Fortran routine directly: the inputs built by one compiled pass.

``pymsis.calculate`` checks and converts its inputs with some twenty numpy operations a call
(datetime casts for the day of year and the seconds of the day, degrees, a (n, 14) float32
table, a finiteness test), then calls the Fortran routine ``msis21f.pymsiscalc``. The
propagators call NRLMSIS a few times a step on a few dozen points, where those operations
cost as much as the model. :func:`msis_table` builds the very same float32 table in one pass
(the day of year and the seconds of the day by integer calendar arithmetic, the same casts to
float32), and :func:`calculate` hands it to the routine under pymsis's own lock and switch
initialisation. The outputs are pymsis's bit for bit (``tests/core/models/test_atmosphere_kernels.py``
compares them over dates from 1950 to 2100, both switch settings and non-finite inputs); a
pymsis without these internals, or a non-finite input, goes through ``pymsis.calculate``.
Never a download: the indices are always given.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_NS_PER_S = 1_000_000_000
_S_PER_DAY = 86400
_DEG_PER_RAD = 180.0 / math.pi  # numpy's np.degrees: x * (180.0 / NPY_PI)


@njit(cache=True)
def _year_start_days(days):
    """Days from 1970-01-01 to the first of January of the year of day ``days`` (proleptic
    Gregorian; H. Hinnant's civil_from_days and days_from_civil)."""
    z = days + 719468
    era = (z if z >= 0 else z - 146096) // 146097
    doe = z - era * 146097
    yoe = (doe - doe // 1460 + doe // 36524 - doe // 146096) // 365
    y = yoe + era * 400
    mp = (5 * (doe - (365 * yoe + yoe // 4 - yoe // 100)) + 2) // 153
    if mp >= 10:  # January or February: the civil year is the next
        y += 1
    y1 = y - 1  # the first of January is in the March-based year before
    era1 = (y1 if y1 >= 0 else y1 - 399) // 400
    yoe1 = y1 - era1 * 400
    return era1 * 146097 + yoe1 * 365 + yoe1 // 4 - yoe1 // 100 + 306 - 719468


@njit(cache=True)
def _fill(table, c, ns, longitude_rad, latitude_rad, altitude_m, f107, f107a, aps, k):
    """Column ``c`` of the table: the point at ``ns`` (int64 ns since 1970) with the ap of row
    ``k`` of ``aps``, as ``pymsis.msis.create_input`` builds it (float64 values cast to float32);
    whether every entry is finite."""
    days = ns // (_S_PER_DAY * _NS_PER_S)
    table[0, c] = np.float32(float(days - _year_start_days(days)) + 1.0)
    table[1, c] = np.float32(float(ns // _NS_PER_S - days * _S_PER_DAY))
    table[2, c] = np.float32(longitude_rad * _DEG_PER_RAD)
    table[3, c] = np.float32(latitude_rad * _DEG_PER_RAD)
    table[4, c] = np.float32(altitude_m / 1e3)
    table[5, c] = np.float32(f107)
    table[6, c] = np.float32(f107a)
    for j in range(7):
        table[7 + j, c] = np.float32(aps[k, j])
    finite = True
    for j in range(14):
        if not math.isfinite(table[j, c]):
            finite = False
    return finite


@njit(cache=True)
def msis_table(time_ns, longitude_rad, latitude_rad, altitude_m, f107, f107a, aps):
    """pymsis's input table of flat points (n,), as ``pymsis.msis.create_input`` builds it for
    aligned inputs: (14, n) float32 rows (day of year, seconds of the day, longitude and
    latitude, deg, altitude, km, F10.7, F10.7a, the 7 ap), so that its transpose is the
    Fortran-ordered (n, 14) table; and whether every entry is finite."""
    n = time_ns.size
    table = np.empty((14, n), np.float32)
    finite = True
    for k in range(n):
        finite &= _fill(table, k, time_ns[k], longitude_rad[k], latitude_rad[k], altitude_m[k], f107[k], f107a[k], aps, k)
    return table, finite


def _pymsis_internals():
    """pymsis's lock, parameter path, 2.1 library and option builder, or None if this pymsis has not them."""
    try:
        from pymsis import msis
        internals = (msis._lock, msis._MSIS_PARAMETER_PATH, msis.msis21f, msis.create_options)
        internals[2].pymsiscalc, internals[2].pyinitswitch  # noqa: B018 (both must exist)
        return internals
    except (ImportError, AttributeError):
        return None


_INTERNALS = _pymsis_internals()
_OPTIONS: dict[bool, list] = {}  # pymsis's switch list of each storm-time setting, built once


def owned(x, dtype=float) -> np.ndarray:
    """``x`` as a C-contiguous array of its own (numba warns at a view of ``np.broadcast_arrays``,
    whose writeable flag it reads: a copy has none of that; the arrays here are small beside NRLMSIS)."""
    return np.array(x, dtype=dtype, order="C", copy=True)


def calculate(time_ns, longitude_rad, latitude_rad, altitude_m, f107, f107a, aps, storm_time: bool) -> np.ndarray:
    """pymsis 2.1 at flat points (n,) (``time_ns`` int64 ns since 1970 UTC, ``aps`` (n, 7)): its
    output (n, 11) as float, the same as ``pymsis.calculate(...)`` of those points."""
    time_ns = owned(time_ns, np.int64)
    columns = [owned(x) for x in (longitude_rad, latitude_rad, altitude_m, f107, f107a)]
    aps = owned(aps)
    table, finite = msis_table(time_ns, *columns, aps)
    out = run_table(table, storm_time) if finite else None
    if out is None:  # pymsis's own road (and its error for a non-finite input)
        import pymsis

        kwargs = {"geomagnetic_activity": -1} if storm_time else {}
        out = pymsis.calculate(time_ns.astype("datetime64[ns]"), np.degrees(columns[0]), np.degrees(columns[1]),
                               columns[2] / 1e3, f107s=columns[3], f107as=columns[4], aps=aps, **kwargs)
    return out.reshape(time_ns.size, -1).astype(float)


def run_table(table: np.ndarray, storm_time: bool) -> np.ndarray | None:
    """pymsis 2.1's Fortran routine on a finite input table (14, n) of :func:`msis_table`: the
    float32 output (n, 11); None if this pymsis lacks the internals (then call ``pymsis.calculate``)."""
    if _INTERNALS is None:
        return None
    lock, parameter_path, library, create_options = _INTERNALS
    options = _OPTIONS.get(storm_time)
    if options is None:
        options = _OPTIONS[storm_time] = create_options(**({"geomagnetic_activity": -1} if storm_time else {}))
    rows = table.T  # (n, 14), Fortran order, as pymsis passes it
    with lock:
        if library._last_used_options != options:
            library.pyinitswitch(options, parmpath=parameter_path)
            library._last_used_options = options
        return library.pymsiscalc(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], rows[:, 4], rows[:, 5], rows[:, 6], rows[:, 7:])


@njit(cache=True)
def longitude_and_time(right_ascension_rad, theta0_rad, omega, t_s, epoch_ns):
    """Longitude, rad, in [-pi, pi) of a point of right ascension ``right_ascension_rad`` at ``t_s``
    after an epoch of sidereal angle ``theta0_rad`` (the Earth turning at ``omega``, rad/s), as
    ``np.mod(ra - theta + pi, 2 pi) - pi``; and its time, int64 ns, epoch + round(t 1e9)."""
    two_pi = 2.0 * math.pi
    rem = np.fmod(right_ascension_rad - (theta0_rad + omega * t_s) + math.pi, two_pi)  # numpy's float mod:
    if rem != 0.0 and rem < 0.0:  # fmod, moved to the divisor's sign
        rem += two_pi
    return rem - math.pi, epoch_ns + np.int64(np.rint(t_s * 1e9))


@njit(cache=True)
def stencil_table(latitude_rad, right_ascension_rad, t_s, theta0_rad, epoch_ns, heights_m, f107, f107a, aps, omega):
    """The input table (14, n q) of :func:`msis_table` for n points (each (n,)) at q clipped
    geodetic heights each (``heights_m`` (n, q)), point by point q rows in turn: the longitude
    from the right ascension and the sidereal angle theta0 + omega t (wrapped to [-pi, pi) as
    ``np.mod(x + pi, 2 pi) - pi``), the time epoch + round(t 1e9) ns; ``aps`` (n, 7). As the
    numpy road of :meth:`~idsice_core.models.orbit.TrackDensity.log_density`, in one pass."""
    n, q = heights_m.shape
    table = np.empty((14, n * q), np.float32)
    finite = True
    for k in range(n):
        lon, ns = longitude_and_time(right_ascension_rad[k], theta0_rad[k], omega, t_s[k], epoch_ns[k])
        for j in range(q):
            finite &= _fill(table, k * q + j, ns, lon, latitude_rad[k], heights_m[k, j], f107[k], f107a[k], aps, k)
    return table, finite
