"""Upper-atmosphere models: NRLMSIS 2.1 (through pymsis) and a documented exponential model.

Both return an :class:`AtmosphereState` with mass density, kinetic temperature and the mean
molecular mass formed from the composition, which sets the molecular speed ratio (Eq. 11).

Space weather is always passed explicitly (:class:`~idsice_core.models.space_weather.SpaceWeather`): pymsis otherwise reads,
and if missing downloads, CelesTrak's space-weather file, and IDSICE runs offline.

Latitude and longitude are geodetic, in rad, as NRLMSIS expects; altitude is geodetic
height above the WGS-84 ellipsoid, in m; time is a numpy ``datetime64`` (UTC).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..constants import AMU, SPECIES_MASS_AMU
from ..errors import AtmosphereRangeError, check_finite, check_range
from .space_weather.indices import SpaceWeather

#: Valid altitude range of NRLMSIS 2.1 used here, m. The model is defined from the ground
#: to the exobase; below 80 km free-molecular flow does not apply anyway.
MSIS_ALTITUDE_RANGE_M = (0.0, 1000e3)
#: Valid altitude range of the exponential model, m (Vallado's table covers 0-1000 km).
EXPONENTIAL_ALTITUDE_RANGE_M = (0.0, 1000e3)
#: Highest temperature taken from NRLMSIS, K. Over 0-1000 km, F10.7 and F10.7a in 0-400 sfu
#: and Ap in 0-400 the model gives at most ~1960 K, except for inconsistent indices (a daily
#: F10.7 far below its 81-day mean, e.g. 0 and 400), where it answers 1e12 K or more with a
#: finite but wrong density (tests/core/test_atmosphere.py, tests/app/test_failures.py).
MSIS_MAX_TEMPERATURE_K = 5000.0

_SPECIES_ORDER = ("N2", "O2", "O", "He", "H", "Ar", "N", "anomalous_O", "NO")
_SPECIES_MASS_KG = np.array([SPECIES_MASS_AMU[k] for k in _SPECIES_ORDER]) * AMU


@dataclass(frozen=True)
class AtmosphereState:
    """Local state of the neutral atmosphere (arrays broadcast to the query's shape).

    density_kg_m3: mass density; temperature_K: kinetic temperature;
    mean_molecular_mass_kg: number-weighted mean molecular mass.
    """

    density_kg_m3: np.ndarray
    temperature_K: np.ndarray
    mean_molecular_mass_kg: np.ndarray


def _check_altitude(altitude_m, valid_range):
    return check_range("altitude_m", altitude_m, valid_range[0], valid_range[1], unit="m", error=AtmosphereRangeError)


def nrlmsis(
    altitude_m,
    latitude_rad,
    longitude_rad,
    time,
    space_weather: SpaceWeather | None = None,
    *,
    f107=None,
    f107a=None,
    ap=None,
    ap_history=None,
    on_nonfinite: Literal["raise", "nan"] = "raise",
) -> AtmosphereState:
    """NRLMSIS 2.1 at the given points, vectorised in one pymsis call.

    ``altitude_m``, ``latitude_rad``, ``longitude_rad`` and ``time`` (datetime64, UTC)
    broadcast together. Indices come from ``space_weather`` or, per point, from the arrays
    ``f107``, ``f107a`` and ``ap`` (which override it); a solar-cycle profile passes arrays.
    ``ap_history`` (..., 7), when given, is NRLMSIS's 7-element ap history per point (daily Ap,
    the 3-hourly ap now and 3, 6 and 9 h before, the means 12-33 h and 36-57 h before) and
    turns on its storm-time switch (pymsis ``geomagnetic_activity=-1``).
    NRLMSIS returns NaN for some index combinations (a daily F10.7 far below F10.7a), and
    for others a finite but unphysical state (temperatures of 1e12 K and more, above
    MSIS_MAX_TEMPERATURE_K): by default either raises :class:`AtmosphereRangeError`; batch
    callers that isolate failing cases themselves pass ``on_nonfinite="nan"`` and get NaN
    for those points.
    """
    alt = _check_altitude(altitude_m, MSIS_ALTITUDE_RANGE_M)
    lat = check_range("latitude_rad", latitude_rad, -np.pi / 2, np.pi / 2, unit="rad", error=AtmosphereRangeError)
    lon = check_finite("longitude_rad", longitude_rad, error=AtmosphereRangeError)
    try:
        t = np.asarray(time, dtype="datetime64[ns]")
    except (TypeError, ValueError) as exc:
        raise AtmosphereRangeError(f"time must be a UTC datetime64 or ISO 8601 string, got {time!r}", parameter="time") from exc
    if np.any(np.isnat(t)):
        raise AtmosphereRangeError("time must not be NaT", parameter="time")
    sw = space_weather or SpaceWeather()  # a SpaceWeather is validated when it is made

    def index(name, per_point, default):
        if per_point is None:
            return np.float64(default)
        return check_range(name, per_point, 0.0, 400.0, unit="sfu" if name != "ap" else "", error=AtmosphereRangeError)

    f107 = index("f107", f107, sw.f107)
    f107a = index("f107a", f107a, sw.f107a)
    ap = index("ap", ap, sw.ap)
    alt, lat, lon, t, f107, f107a, ap = np.broadcast_arrays(alt, lat, lon, t, f107, f107a, ap)
    shape = alt.shape
    n = alt.size
    storm = {}
    if ap_history is None:
        aps = np.broadcast_to(ap.reshape(n, 1), (n, 7))
    else:
        history = check_range("ap_history", ap_history, 0.0, 400.0, error=AtmosphereRangeError)
        aps = np.broadcast_to(history, shape + (7,)).reshape(n, 7)
        storm = {"geomagnetic_activity": -1}
    out = _calculate(t.ravel(), lon.ravel(), lat.ravel(), alt.ravel(), f107.ravel(), f107a.ravel(), aps, bool(storm))
    density = out[:, 0]
    temperature = out[:, 10]
    valid = _valid_states(density, temperature)
    if not valid.all():
        bad = int(np.flatnonzero(~valid)[0])
        if on_nonfinite == "raise":
            finite = np.isfinite(density[bad]) and np.isfinite(temperature[bad])
            what = f"an unphysical state (temperature {temperature[bad]:.3g} K)" if finite else "a non-finite state"
            raise AtmosphereRangeError(
                "NRLMSIS returned {} for f107={:g}, f107a={:g}, ap={:g} at {:g} km: "
                "the indices are inconsistent or outside the model's domain".format(
                    what, float(f107.ravel()[bad]), float(f107a.ravel()[bad]), float(ap.ravel()[bad]), float(alt.ravel()[bad]) / 1e3),
                parameter="f107",
            )
        density, temperature = np.where(valid, density, np.nan), np.where(valid, temperature, np.nan)
    number = out[:, 1:10]
    number[np.isnan(number)] = 0.0  # some species are NaN at some heights
    total = number.sum(axis=1)
    mean_mass = (number @ _SPECIES_MASS_KG) / np.where(valid, total, 1.0)
    mean_mass[~valid] = np.nan
    return AtmosphereState(density.reshape(shape), temperature.reshape(shape), mean_mass.reshape(shape))


def _calculate(time_ns, longitude_rad, latitude_rad, altitude_m, f107, f107a, aps, storm_time: bool) -> np.ndarray:
    """pymsis at flat points (n,) (``time_ns`` datetime64, ``aps`` (n, 7)), its output (n, 11) as
    float: :func:`_calculate_pymsis`'s numbers, with the inputs built in one compiled pass
    (:mod:`.atmosphere_kernels`)."""
    from .atmosphere_kernels import calculate

    ns = np.asarray(time_ns).astype("datetime64[ns]").view(np.int64)
    return calculate(ns, longitude_rad, latitude_rad, altitude_m, f107, f107a, aps, storm_time)


def _calculate_pymsis(time_ns, longitude_rad, latitude_rad, altitude_m, f107, f107a, aps, storm_time: bool) -> np.ndarray:
    """pymsis at flat points (n,) through ``pymsis.calculate``: the reference of :func:`_calculate`."""
    import pymsis

    kwargs = {"geomagnetic_activity": -1} if storm_time else {}
    return pymsis.calculate(time_ns, np.degrees(longitude_rad), np.degrees(latitude_rad), altitude_m / 1e3, f107s=f107,
                            f107as=f107a, aps=aps, **kwargs).reshape(time_ns.size, -1).astype(float)


def _valid_states(density, temperature) -> np.ndarray:
    """Where NRLMSIS's state is physical: a positive density and a temperature in (0, MSIS_MAX_TEMPERATURE_K]."""
    with np.errstate(invalid="ignore"):  # NaN compares False: caught as not finite
        return (density > 0.0) & (temperature > 0.0) & (temperature <= MSIS_MAX_TEMPERATURE_K)


def nrlmsis_density_unchecked(altitude_m, latitude_rad, longitude_rad, time, f107, f107a, ap, ap_history=None) -> np.ndarray:
    """NRLMSIS 2.1 mass density, kg/m^3, at flat points (n,), NaN where :func:`nrlmsis` would
    find an invalid state: the same model, inputs and arithmetic as :func:`nrlmsis` (``time``
    datetime64, the indices per point, ``ap_history`` (n, 7) or None), without its checks and
    broadcasting. For the propagators, whose points are computed (altitudes clipped to
    MSIS_ALTITUDE_RANGE_M, geodetic latitudes, finite longitudes) and whose indices were
    checked where they came from; ~0.2 ms a call less than :func:`nrlmsis`.
    """
    n = np.size(altitude_m)
    aps = np.repeat(np.reshape(ap, (n, 1)), 7, axis=1) if ap_history is None else np.reshape(ap_history, (n, 7))
    out = _calculate(time, longitude_rad, latitude_rad, altitude_m, f107, f107a, aps, ap_history is not None)
    density = out[:, 0]
    return np.where(_valid_states(density, out[:, 10]), density, np.nan)


# Vallado, "Fundamentals of Astrodynamics and Applications", 4th ed., Table 8-4:
# base altitude (km), nominal density (kg/m^3), scale height (km).
_VALLADO_TABLE = np.array([
    [0, 1.225, 7.249], [25, 3.899e-2, 6.349], [30, 1.774e-2, 6.682], [40, 3.972e-3, 7.554],
    [50, 1.057e-3, 8.382], [60, 3.206e-4, 7.714], [70, 8.770e-5, 6.549], [80, 1.905e-5, 5.799],
    [90, 3.396e-6, 5.382], [100, 5.297e-7, 5.877], [110, 9.661e-8, 7.263], [120, 2.438e-8, 9.473],
    [130, 8.484e-9, 12.636], [140, 3.845e-9, 16.149], [150, 2.070e-9, 22.523], [180, 5.464e-10, 29.740],
    [200, 2.789e-10, 37.105], [250, 7.248e-11, 45.546], [300, 2.418e-11, 53.628], [350, 9.518e-12, 53.298],
    [400, 3.725e-12, 58.515], [450, 1.585e-12, 60.828], [500, 6.967e-13, 63.822], [600, 1.454e-13, 71.835],
    [700, 3.614e-14, 88.667], [800, 1.170e-14, 124.64], [900, 5.245e-15, 181.05], [1000, 3.019e-15, 268.00],
])

# Mean molecular mass (amu) against altitude (km), U.S. Standard Atmosphere 1976, Table 1
# and the species tables: used by the exponential model to form the speed ratio.
_US76_MEAN_MASS = np.array([
    [0, 28.964], [86, 28.95], [100, 28.40], [120, 26.20], [150, 24.10], [200, 21.30], [250, 19.19],
    [300, 17.73], [400, 15.98], [500, 14.33], [600, 11.51], [700, 8.30], [800, 5.54], [900, 3.94], [1000, 3.94],
])


def exponential_density(altitude_m) -> np.ndarray:
    """Piecewise-exponential density, kg/m^3, from Vallado Table 8-4 (0-1000 km).

    rho = rho0 exp(-(h - h0)/H) within each band. A static model for quick studies; it
    ignores solar activity, latitude and local time.
    """
    h_km = _check_altitude(altitude_m, EXPONENTIAL_ALTITUDE_RANGE_M) / 1e3
    idx = np.clip(np.searchsorted(_VALLADO_TABLE[:, 0], h_km, side="right") - 1, 0, len(_VALLADO_TABLE) - 1)
    h0, rho0, scale = (_VALLADO_TABLE[idx, col] for col in range(3))
    return rho0 * np.exp(-(h_km - h0) / scale)


def exponential(altitude_m, *, exospheric_temperature_K: float = 1000.0) -> AtmosphereState:
    """The exponential alternative to NRLMSIS: density from :func:`exponential_density`.

    Temperature follows the Bates profile T = Tinf - (Tinf - T120) exp(-0.02/km (h - 120 km))
    above 120 km with T120 = 355 K (Jacchia 1977), and US76 below; the mean molecular mass
    is interpolated in US76. ``exospheric_temperature_K`` defaults to 1000 K (moderate
    activity).
    """
    h_km = _check_altitude(altitude_m, EXPONENTIAL_ALTITUDE_RANGE_M) / 1e3
    t_inf = float(check_range("exospheric_temperature_K", exospheric_temperature_K, 355.0, 3000.0, unit="K", error=AtmosphereRangeError))
    lower = np.interp(h_km, [0.0, 86.0, 120.0], [288.15, 186.87, 355.0])  # US76 below 120 km
    temperature = np.where(h_km > 120.0, t_inf - (t_inf - 355.0) * np.exp(-0.02 * (h_km - 120.0)), lower)
    mean_mass = np.interp(h_km, _US76_MEAN_MASS[:, 0], _US76_MEAN_MASS[:, 1]) * AMU
    return AtmosphereState(exponential_density(altitude_m), np.asarray(temperature, float), np.asarray(mean_mass, float))
