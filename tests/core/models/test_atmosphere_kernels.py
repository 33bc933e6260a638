"""NRLMSIS through its Fortran routine directly (atmosphere_kernels) against pymsis.calculate: bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from idsice_core.models import atmosphere, atmosphere_kernels
from idsice_core.models.orbit.track_density import TrackDensity
from idsice_core.models.space_weather import CaseIndices, SpaceWeather

RNG = np.random.default_rng(2026)


def _points(n: int):
    start, end = (np.datetime64(x, "ns").astype(np.int64) for x in ("1950-01-01", "2100-12-31"))
    ns = RNG.integers(start, end, n)
    # the turns of a day, a year and a leap day, to the nanosecond
    for k, edge in enumerate(("2024-12-31T23:59:59.999999999", "2024-02-28T23:59:59.5", "2000-02-29T23:59:59.999999999",
                              "2100-02-28T23:59:59.999999999", "1970-01-01T00:00:00")):
        ns[4 * k:4 * k + 4] = np.datetime64(edge, "ns").astype(np.int64) + np.array([0, 1, 500_000_000, 86_400_000_000_000])
    return (ns.astype("datetime64[ns]"), RNG.uniform(-np.pi, np.pi, n), RNG.uniform(-1.55, 1.55, n), RNG.uniform(0.0, 1000e3, n),
            RNG.uniform(60.0, 300.0, n), RNG.uniform(60.0, 300.0, n), RNG.uniform(0.0, 300.0, (n, 7)))


@pytest.mark.parametrize("storm_time", [False, True])
def test_direct_call_is_pymsis_bit_for_bit(storm_time):
    points = _points(3000)
    fast = atmosphere._calculate(*points, storm_time)
    reference = atmosphere._calculate_pymsis(*points, storm_time)
    assert fast.shape == (3000, 11)
    np.testing.assert_array_equal(fast, reference)


def test_day_of_year_by_calendar_arithmetic():
    days = np.arange(-25567, 47482, 13)  # 1900-01-01 to 2100, every 13th day
    year_start = np.array([atmosphere_kernels._year_start_days(int(d)) for d in days])
    dates = days.astype("datetime64[D]")
    np.testing.assert_array_equal(year_start, dates.astype("datetime64[Y]").astype("datetime64[D]").astype(np.int64))


def test_non_finite_input_takes_pymsis_road_and_its_error():
    points = list(_points(40))
    points[3] = points[3].copy()
    points[3][4] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        atmosphere._calculate(*points, False)


def test_stencil_table_is_the_numpy_road(monkeypatch):
    """TrackDensity.log_density by the compiled table against its numpy road (the pymsis call), bit for bit."""
    epochs = np.array([np.datetime64("2026-03-20T23:00", "ns").astype(np.int64), np.datetime64("2019-01-01", "ns").astype(np.int64)])
    model = TrackDensity("nrlmsis2.1", epochs, CaseIndices([SpaceWeather(f107=150.0, f107a=140.0, ap=7.0),
                                                            SpaceWeather(f107=70.0, f107a=70.0, ap=4.0)], epochs))
    cases = np.array([0, 1])
    lat, ra = RNG.uniform(-1.5, 1.5, (2, 12)), RNG.uniform(-7.0, 7.0, (2, 12))
    t = np.sort(RNG.uniform(0.0, 9000.0, (2, 12)), axis=1)
    heights = RNG.uniform(100e3, 1100e3, (2, 12))[..., None] + model.offsets
    fast = model.log_density(cases, lat, ra, t, heights)
    monkeypatch.setattr(atmosphere_kernels, "run_table", lambda table, storm_time: None)
    numpy_road = model.log_density(cases, lat, ra, t, heights)
    assert np.isfinite(fast).all() and fast.shape == (2, 12, 3)
    np.testing.assert_array_equal(fast, numpy_road)
