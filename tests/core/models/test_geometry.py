"""Configuration, layout and the Eq. (15) inertia against an independent mass sum."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from idsice_core.errors import ConfigurationError, IdsiceError
from idsice_core.models.coordinate_frames import element_index
from idsice_core.models.geometry import Configuration, Mode


def _plate_points(y0, y1, z0, z1, mass, nodes=200):
    """Midpoint grid of a thin plate in the x = 0 plane: positions (N, 3) and masses (N,)."""
    ys = y0 + (np.arange(nodes) + 0.5) * (y1 - y0) / nodes
    zs = z0 + (np.arange(nodes) + 0.5) * (z1 - z0) / nodes
    yy, zz = np.meshgrid(ys, zs)
    pos = np.stack([np.zeros(yy.size), yy.ravel(), zz.ravel()], axis=1)
    return pos, np.full(yy.size, mass / yy.size)


def _independent_inertia(c: Configuration) -> np.ndarray:
    """Principal moments from point masses: the cube's closed form, motors, sails and frame plates."""
    pos, mass = [], []
    # motors: point masses at the sail ends
    pos.append(c.element_positions_m)
    mass.append(np.full(c.n_elements, c.element_mass_kg))
    # sails: thin plates w x l centred on each sail line
    for y in c.sail_centres_y_m:
        p, m = _plate_points(y - c.sail_width_m / 2, y + c.sail_width_m / 2, -c.sail_length_m / 2, c.sail_length_m / 2, c.sail_mass_each_kg)
        pos.append(p)
        mass.append(m)
    # frame: Eq. (15) treats it as a uniform plate (a + n w) x l
    half_w = c.frame_width_m / 2
    p, m = _plate_points(-half_w, half_w, -c.sail_length_m / 2, c.sail_length_m / 2, c.frame_mass_kg)
    pos.append(p)
    mass.append(m)
    pos, mass = np.concatenate(pos), np.concatenate(mass)
    x, y, z = pos.T
    cube = c.cubesat_mass_kg * c.cubesat_edge_m**2 / 6  # solid cube about its centre
    return np.array([
        cube + np.sum(mass * (y * y + z * z)),
        cube + np.sum(mass * (x * x + z * z)),
        cube + np.sum(mass * (x * x + y * y)),
    ])


@pytest.mark.parametrize("config", [
    Configuration(),
    Configuration(sail_mass_kg=0.15),
    Configuration(n_sails=6, sail_length_m=5.0, sail_width_m=1.2, sail_mass_kg=0.05, element_mass_kg=0.03, frame_mass_kg=0.3),
    Configuration(n_sails=2, cubesat_edge_m=0.2, cubesat_mass_kg=4.0),
])
def test_eq15_inertia_matches_independent_point_mass_sum(config):
    # The midpoint grid underestimates each plate's own moment by 1/N^2 = 2.5e-5 (N = 200).
    np.testing.assert_allclose(config.inertia_kgm2(), _independent_inertia(config), rtol=3e-5)


def test_paper_defaults():
    c = Configuration()
    assert c.n_sails == 4 and c.n_elements == 8
    assert c.total_sail_area_m2 == 64.0  # Table 3's effective area
    # Table 3's 2 kg with massless sails (the paper's simulation), plus the film: 1420 kg/m^3 x 7.5 um x 16 m^2 per sail
    assert Configuration(sail_mass_kg=0.0).total_mass_kg == pytest.approx(2.0)
    assert c.sail_mass_each_kg == pytest.approx(1420 * 7.5e-6 * 16.0, rel=1e-12)
    assert c.total_mass_kg == pytest.approx(2.0 + 4 * 0.1704, rel=1e-12)
    np.testing.assert_allclose(c.sail_centres_y_m, [-3.05, -1.05, 1.05, 3.05])
    assert c.frame_width_m == pytest.approx(8.1)


def test_element_positions_follow_the_numbering_convention():
    c = Configuration()
    pos = c.element_positions_m
    assert pos.shape == (8, 3)
    for sail in range(4):
        top, bottom = pos[element_index(sail, 1, 4)], pos[element_index(sail, 2, 4)]
        assert top[2] == pytest.approx(4.0) and bottom[2] == pytest.approx(-4.0)
        assert top[1] == bottom[1] == pytest.approx(c.sail_centres_y_m[sail])


def test_mode_presets():
    c = Configuration()
    np.testing.assert_array_equal(c.mode_deltas(Mode.DO), np.zeros(8))
    for mode in ("OF", "CS", "AC"):
        np.testing.assert_allclose(c.mode_deltas(mode), np.full(8, np.pi / 2))
    with pytest.raises(ConfigurationError, match="mode"):
        c.mode_deltas("XX")


@settings(max_examples=30, deadline=None)
@given(scale=st.floats(0.05, 10.0))
def test_scaling_multiplies_area_and_keeps_aspect_ratio(scale):
    base = Configuration()
    scaled = base.scaled(scale)
    assert scaled.total_sail_area_m2 == pytest.approx(64.0 * scale)
    assert scaled.sail_length_m / scaled.sail_width_m == pytest.approx(4.0)


@pytest.mark.parametrize("kwargs, name", [
    ({"n_sails": 3}, "n_sails"),
    ({"n_sails": 0}, "n_sails"),
    ({"n_sails": 2.0}, "n_sails"),
    ({"sail_length_m": 0.0}, "sail_length_m"),
    ({"sail_width_m": -2.0}, "sail_width_m"),
    ({"cubesat_edge_m": float("nan")}, "cubesat_edge_m"),
    ({"cubesat_mass_kg": 0.0}, "cubesat_mass_kg"),
    ({"element_mass_kg": -0.1}, "element_mass_kg"),
    ({"frame_mass_kg": float("inf")}, "frame_mass_kg"),
])
def test_configuration_rejects_bad_input(kwargs, name):
    with pytest.raises(ConfigurationError) as info:
        Configuration(**kwargs)
    assert name in str(info.value) and info.value.parameter == name
    assert isinstance(info.value, IdsiceError)


def test_odd_sail_count_message_states_the_range():
    with pytest.raises(ConfigurationError, match=r"n_sails must be an even integer in \[2, 64\], got 3"):
        Configuration(n_sails=3)


def test_element_index_rejects_out_of_range():
    with pytest.raises(ConfigurationError, match="sail"):
        element_index(4, 1, 4)
    with pytest.raises(ConfigurationError, match="element"):
        element_index(0, 3, 4)


def test_the_film_mass_follows_the_sail_area_and_a_pinned_mass_stays():
    c = Configuration()
    assert c.scaled(2.0).sail_mass_each_kg == pytest.approx(2 * c.sail_mass_each_kg, rel=1e-12)
    pinned = Configuration(sail_mass_kg=0.05)
    assert pinned.scaled(2.0).sail_mass_each_kg == 0.05


def test_a_given_inertia_scales_with_eq15s_ratio_of_the_moment_sums():
    from idsice_core.models.geometry import scaled_inertia_kgm2

    table1 = np.array([1.93, 1.55, 0.39])
    base = Configuration()
    np.testing.assert_array_equal(scaled_inertia_kgm2(table1, base, 1.0), table1)
    for scale in (0.25, 0.5, 2.0, 4.0):
        ratio = np.sum(base.scaled(scale).inertia_kgm2()) / np.sum(base.inertia_kgm2())
        scaled = scaled_inertia_kgm2(table1, base, scale)
        np.testing.assert_allclose(scaled, table1 * ratio, rtol=1e-15)
        assert scaled[0] <= scaled[1] + scaled[2]  # Table 1's shape, so its triangle inequality, is kept
    # without the override the same ratio is what Eq. (15) itself does to its sum of moments
    assert np.sum(base.scaled(2.0).inertia_kgm2()) == pytest.approx(np.sum(base.inertia_kgm2()) * (
        np.sum(scaled_inertia_kgm2(table1, base, 2.0)) / table1.sum()), rel=1e-12)
