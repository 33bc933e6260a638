"""The compiled density passes of the propagator (orbit/density_kernels.py) against their numpy road: bit for bit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from idsice_core.constants import R_EARTH
from idsice_core.models.orbit import paper_table3_case
from idsice_core.models.orbit.track_density import TrackDensity
from idsice_core.models.space_weather import SpaceWeather

RNG = np.random.default_rng(2612)


@pytest.mark.parametrize("top", [False, True])
def test_compiled_stencil_is_the_numpy_road(monkeypatch, top):
    """TrackDensity.evaluate's compiled NRLMSIS stencil against its numpy road, bit for bit, with
    inconsistent indices (NaN) in one case and, with ``top``, points above the model's top."""
    case = paper_table3_case()
    bad = replace(case, space_weather=SpaceWeather(f107=0.0, f107a=400.0, ap=4.0))
    later = replace(case, epoch=case.epoch + np.timedelta64(400 * 86400, "s"), space_weather=SpaceWeather(f107=90.0, f107a=110.0, ap=15.0))
    density = TrackDensity.for_cases([case, later, bad])
    direction = RNG.normal(size=(3, 12, 3))
    radius = RNG.uniform(R_EARTH + 90e3, R_EARTH + (1300e3 if top else 900e3), (3, 12, 1))
    r = direction / np.linalg.norm(direction, axis=-1, keepdims=True) * radius
    t = np.sort(RNG.uniform(0.0, 9000.0, (3, 12)), axis=1)
    compiled = density.evaluate(np.arange(3), r, t)
    monkeypatch.setattr(TrackDensity, "_nrlmsis_stencil", lambda self, cases, r, t: None)
    numpy_road = density.evaluate(np.arange(3), r, t)
    assert np.isfinite(compiled[3][:2]).all() and np.isnan(compiled[3][2]).any()
    for got, expected in zip(compiled, numpy_road):
        np.testing.assert_array_equal(got, expected)
