"""The compiled kernels of the Cowell collocation against closed forms and the numpy arithmetic they replaced."""

from __future__ import annotations

import numpy as np
import pytest

from idsice_core.constants import MU_EARTH, R_EARTH
from idsice_core.models.atmosphere import nrlmsis, nrlmsis_density_unchecked
from idsice_core.models.orbit import paper_table3_case, propagate_deorbit
from idsice_core.models.orbit.collocation import _collocation, _first_crossing, _newton_inverse
from idsice_core.models.orbit.epoch import _geodetic_terms, geodetic_from_cylindrical
from idsice_core.models.orbit.forces import air_relative_velocity
from idsice_core.models.orbit.kernels import _newton_move, corrector_iterations, lu_factor, node_density, predictor_iterations
from idsice_core.models.orbit.step_kernels import corrector_sweeps, predictor_loop, predictor_start, step_sizes
from idsice_core.models.orbit.track_density import TrackDensity

RNG = np.random.default_rng(26)


def _newton_matrix_numpy(col, h, r, v, rho, drag, up, scale_height_m, bc, corotating):
    """The simplified-Newton matrix as the numpy code built it before the kernel (the oracle)."""
    m, s = r.shape[0], r.shape[1]
    rn = np.linalg.norm(r, axis=-1, keepdims=True)
    rhat = r / rn
    eye = np.eye(3)
    k = MU_EARTH / rn[..., 0] ** 3
    jac_r = -k[..., None, None] * (eye - 3.0 * rhat[..., :, None] * rhat[..., None, :])
    jac_r -= drag[..., :, None] * up[..., None, :] / scale_height_m[..., None, None]
    w = air_relative_velocity(r, v, corotating)
    speed = np.linalg.norm(w, axis=-1)
    coef = (-0.5 * rho * bc[:, None])[..., None, None]
    jac_v = coef * (speed[..., None, None] * eye + w[..., :, None] * w[..., None, :] / speed[..., None, None])
    hh = h[:, None, None, None, None]
    mat = (-(hh * hh) * col.abar[None, :, None, :, None] * jac_r[:, :, :, None, :]
           - hh * col.a[None, :, None, :, None] * jac_v[:, :, :, None, :])
    return mat.reshape(m, 3 * s, 3 * s) + np.eye(3 * s)


@pytest.mark.parametrize("corotating", [True, False])
def test_newton_matrices_equal_the_numpy_formula(corotating):
    col = _collocation(6)
    m, s = 3, 6
    r = RNG.normal(size=(m, s, 3)) * 1e5 + np.array([R_EARTH + 400e3, 0.0, 0.0])
    v = RNG.normal(size=(m, s, 3)) * 10.0 + np.array([0.0, 7.6e3, 0.0])
    rho, scale = RNG.uniform(1e-12, 1e-10, (m, s)), RNG.uniform(40e3, 60e3, (m, s))
    drag, up = RNG.normal(size=(m, s, 3)) * 1e-3, r / np.linalg.norm(r, axis=-1, keepdims=True)
    h, bc = RNG.uniform(100.0, 3000.0, m), RNG.uniform(0.01, 50.0, m)
    expected = np.linalg.inv(_newton_matrix_numpy(col, h, r, v, rho, drag, up, scale, bc, corotating))
    got = _newton_inverse(col, h, r, v, rho, drag, up, scale, bc, corotating)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_basis_integrals_integrate_polynomials_exactly():
    """sum_j W1_j p(c_j) = int_0^theta p and sum_j W2_j p(c_j) = int_0^theta (theta - t) p for p of degree < s."""
    col = _collocation(12)
    theta = np.array([0.0, 0.13, 0.5, 0.87, 1.0])
    w1, w2 = col.integrals(theta)
    for degree in range(12):
        values = col.c ** degree
        np.testing.assert_allclose(w1 @ values, theta ** (degree + 1) / (degree + 1), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(w2 @ values, theta ** (degree + 2) / ((degree + 1) * (degree + 2)), rtol=1e-12, atol=1e-15)
    assert col.integrals(np.ones((2, 3)))[0].shape == (2, 3, 12)


def test_first_crossing_lands_on_the_end_altitude():
    """A steep descent through 100 km under a constant force (the polynomial r0 + t v0 + t^2 g / 2): the crossing's
    altitude is the end altitude."""
    col = _collocation(12)
    r0 = np.array([[R_EARTH + 130e3, 0.0, 0.0], [0.0, R_EARTH + 110e3, 1e3]])
    v0 = np.array([[-2e3, 1e3, 0.0], [-1e3, -1e3, 0.0]])
    h = np.array([60.0, 40.0])
    g = -9.0 * r0 / np.linalg.norm(r0, axis=1, keepdims=True)
    big_f = np.repeat(g[:, None, :], 12, axis=1)
    end = np.array([100e3, 100e3])
    theta = _first_crossing(col, r0, v0, h, big_f, end)

    def along(fraction):
        t = fraction * h
        return r0 + t[:, None] * v0 + 0.5 * (t * t)[:, None] * g

    position = along(theta)
    altitude = geodetic_from_cylindrical(np.hypot(position[:, 0], position[:, 1]), position[:, 2])[1]
    np.testing.assert_allclose(altitude, end, atol=1.0)  # 2^-16 of a grid cell: well under a metre here
    before = along(theta - 1e-4)
    assert np.all(geodetic_from_cylindrical(np.hypot(before[:, 0], before[:, 1]), before[:, 2])[1] > end)


def test_compiled_geodetic_altitude_equals_the_numpy_formula():
    p, z = RNG.uniform(1e6, 8e6, (40, 3)), RNG.uniform(-7e6, 7e6, (40, 3))
    lat, alt = geodetic_from_cylindrical(p, z)
    lat0, alt0 = _geodetic_terms(p, z)
    np.testing.assert_allclose(lat, lat0, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(alt, alt0, rtol=1e-15, atol=1e-8)
    assert lat.shape == (40, 3) and isinstance(geodetic_from_cylindrical(7e6, 1e5)[1], np.floating)


def test_node_density_is_the_stencil_interpolation_and_flags_stale_nodes():
    case = paper_table3_case()
    density = TrackDensity.for_cases([case])
    r0, _ = case.elements.state_eci()
    points = r0 + np.array([[0.0, 0.0, 0.0], [0.0, 3e3, 0.0], [0.0, 0.0, 5e3]])[None]  # (1, 3, 3)
    stencil = density.evaluate(np.array([0]), points, np.zeros((1, 3)))
    moved = points + np.array([[[200.0, 0.0, 0.0], [0.0, 0.0, 1.5e3], [0.0, 0.0, 0.0]]])  # node 1 moves 1.5 km sideways
    expected_rho, expected_alt, *_ = density.interpolate(stencil, moved)
    for live, stale in ((True, True), (False, False)):
        rho, alt, flags = node_density(np.array([0]), moved, *stencil, density.stencil, 1000.0, np.array([live]))
        np.testing.assert_array_equal(rho, expected_rho)
        np.testing.assert_array_equal(alt, expected_alt)
        assert flags[0] == stale


def test_unchecked_nrlmsis_is_nrlmsis():
    n = 9
    alt = RNG.uniform(100e3, 900e3, n)
    lat, lon = RNG.uniform(-1.5, 1.5, n), RNG.uniform(-np.pi, np.pi, n)
    when = np.datetime64("2019-03-01T00:00", "ns") + (RNG.uniform(0, 86400, n) * 1e9).astype("timedelta64[ns]")
    f107, f107a, ap = RNG.uniform(70, 250, n), RNG.uniform(70, 250, n), RNG.uniform(0, 50, n)
    plain = nrlmsis(alt, lat, lon, when, f107=f107, f107a=f107a, ap=ap).density_kg_m3
    np.testing.assert_array_equal(nrlmsis_density_unchecked(alt, lat, lon, when, f107, f107a, ap), plain)
    history = RNG.uniform(0, 80, (n, 7))
    storm = nrlmsis(alt, lat, lon, when, f107=f107, f107a=f107a, ap=ap, ap_history=history).density_kg_m3
    np.testing.assert_array_equal(nrlmsis_density_unchecked(alt, lat, lon, when, f107, f107a, ap, history), storm)
    f107[0], f107a[0] = 0.0, 400.0  # inconsistent indices: NaN, as nrlmsis(on_nonfinite="nan") gives
    kept = nrlmsis(alt, lat, lon, when, f107=f107, f107a=f107a, ap=ap, on_nonfinite="nan").density_kg_m3
    got = nrlmsis_density_unchecked(alt, lat, lon, when, f107, f107a, ap)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(kept))
    np.testing.assert_array_equal(got[1:], kept[1:])


def test_table3_reentry_is_in_hours_and_the_crossing_at_the_end_altitude():
    result = propagate_deorbit(paper_table3_case())
    assert result.status == "reentered" and 3.0 < result.reentry_s / 3600.0 < 3.5
    assert abs(result.series.altitude_m[-1] - 100e3) < 1.0



def test_step_sizes_are_the_numpy_expressions():
    """step_sizes against the propagator's numpy expressions before the kernel (the oracle), bit for bit."""
    n = 40
    r = RNG.normal(size=(n, 3)) * 7e6
    v = RNG.normal(size=(n, 3)) * 5e3
    v[0] *= 3.0  # unbound
    t, rho, bc = RNG.uniform(0, 1e5, n), 10.0 ** RNG.uniform(-14, -9, n), RNG.uniform(0.0, 40.0, n)
    bc[:5] = 0.0
    up = RNG.normal(size=(n, 3))
    alt, height, cap, t_max = RNG.uniform(100e3, 800e3, n), RNG.uniform(20e3, 80e3, n), RNG.uniform(10, 1e4, n), t + RNG.uniform(0, 1e4, n)
    cap[:10] = np.inf
    act = np.arange(1, n, 2)
    r0, v0, t0, rn, speed2, inv_a, period, h = step_sizes(act, r, v, t, rho, bc, up, alt, height, cap, t_max, 2.0, 0.5, 300e3, 1.0, 2.0)
    np.testing.assert_array_equal(rn, np.linalg.norm(r[act], axis=1))
    np.testing.assert_array_equal(speed2, np.sum(v[act] * v[act], axis=1))
    np.testing.assert_array_equal(inv_a, 2.0 / rn - speed2 / MU_EARTH)
    bound = inv_a > 0.0
    with np.errstate(invalid="ignore"):
        np.testing.assert_array_equal(period[bound], (2.0 * np.pi * np.sqrt(inv_a ** -3 / MU_EARTH))[bound])
    a_drag = 0.5 * rho[act] * bc[act] * speed2
    hdot = np.abs(np.sum(up[act] * v0, axis=1))
    fraction = np.where(alt[act] < 300e3, 1.0, 2.0)
    with np.errstate(divide="ignore", over="ignore"):
        expected = np.minimum.reduce([period / 2.0, 0.5 * np.sqrt(speed2) / np.maximum(a_drag, 1e-300),
                                      np.where(bc[act] > 0.0, fraction * height[act] / np.maximum(hdot, 1e-300), np.inf),
                                      cap[act], t_max[act] - t0])
    np.testing.assert_array_equal(h[bound], expected[bound])
    np.testing.assert_array_equal(r0, r[act])


def test_compiled_loops_are_the_single_iterations():
    """predictor_loop and corrector_sweeps against the one-iteration kernels in a Python loop (the propagator before them)."""
    case = paper_table3_case()
    col = _collocation(12)
    r0, v0 = (np.array([x]) for x in case.elements.state_eci())
    h, t0, rn = np.array([600.0]), np.zeros(1), np.linalg.norm(r0, axis=1)
    args = (r0, v0, t0, h, col.c, col.abar, col.a, np.array([3e-12]), np.array([330e3]), np.array([50e3]), np.array([70.4]), True, True)
    first = predictor_start(*args)
    again = [x.copy() for x in first]
    newton, pivots = lu_factor(first[-1])
    ok, ok_loop = np.ones(1, bool), np.ones(1, bool)
    todo = np.arange(1)
    for _ in range(30):
        going = predictor_iterations(todo, again[3], again[4], again[2], newton, pivots, h, col.abar, col.a, again[5], True, rn, ok, 100.0)
        if not going.any():
            break
        todo = todo[going]
    predictor_loop(first[3], first[4], first[2], newton, pivots, h, col.abar, col.a, first[5], True, rn, ok_loop, 100.0, 30)
    for got, expected in zip(first[2:5], again[2:5]):
        np.testing.assert_array_equal(got, expected)
    density = TrackDensity.for_cases([case])
    stencil = density.evaluate(np.array([0]), first[3], first[0])
    nodes = [x.copy() for x in first[2:5]]
    converged, converged_loop, alt = np.zeros(1, bool), np.zeros(1, bool), np.empty((1, 12))
    for _ in range(30):
        rho = node_density(np.arange(1), nodes[1], *stencil, density.stencil, 1e9, np.zeros(1, bool))[0]
        if not corrector_iterations(np.arange(1), nodes[1], nodes[2], nodes[0], newton, pivots, h, col.abar, col.a, rho, np.array([70.4]),
                                    True, True, rn, ok, converged, 0.01, 1e-10).any():
            break
    todo, done, *_, finished = corrector_sweeps(np.arange(1), 30, first[3], first[4], first[2], newton, pivots, h, col.abar, col.a, *stencil,
                                                density.stencil, 1e9, np.zeros(1, bool), np.array([70.4]), True, True, rn, ok_loop,
                                                converged_loop, 0.01, 1e-10, alt)
    assert finished and todo.size == 0 and (converged_loop[0], ok_loop[0]) == (converged[0], ok[0]) == (True, True)
    for got, expected in zip(first[2:5], nodes):
        np.testing.assert_array_equal(got, expected)


def test_lu_factors_solve_as_the_inverse():
    """The Newton moves by LU factors (lu_factor, _newton_move) against numpy's inverse of the same matrix."""
    col = _collocation(12)
    m = 3
    mat = np.eye(36)[None] + 0.05 * RNG.normal(size=(m, 36, 36))
    mat[1] = mat[1][::-1]  # needs row swaps
    lu, pivots = lu_factor(mat)
    residual = RNG.normal(size=(12, 3))
    for i in range(m):
        big_f, positions, velocities = np.zeros((m, 12, 3)), np.zeros((m, 12, 3)), np.zeros((m, 12, 3))
        _newton_move(i, residual, lu, pivots, big_f, positions, velocities, np.full(m, 100.0), col.abar, col.a)
        expected = (np.linalg.inv(mat[i]) @ residual.ravel()).reshape(12, 3)
        np.testing.assert_allclose(big_f[i], expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_a_singular_newton_matrix_gives_a_non_finite_move():
    """A zero pivot (a singular matrix) makes the move non-finite, so that the step is redone, not an exception."""
    col = _collocation(12)
    lu, pivots = lu_factor(np.zeros((1, 36, 36)))
    big_f, positions, velocities = np.zeros((1, 12, 3)), np.zeros((1, 12, 3)), np.zeros((1, 12, 3))
    change = _newton_move(0, np.ones((12, 3)), lu, pivots, big_f, positions, velocities, np.full(1, 100.0), col.abar, col.a)
    assert np.isnan(change)
