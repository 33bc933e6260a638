"""LQR (Eqs. 30-33) against closed forms: scalar and single-axis Riccati solutions, residual, horizon limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from idsice_core.errors import ControlDesignError, IdsiceError
from idsice_core.models import dynamics as dy
from idsice_core.models import lqr
from idsice_core.models.geometry import PAPER_TABLE1_INERTIA_KGM2

J_TABLE1 = PAPER_TABLE1_INERTIA_KGM2
W0_500KM = 0.0011067834463349404


@given(st.floats(-2, 2), st.floats(0.1, 10), st.floats(1e-3, 1e3), st.floats(1e-3, 1e3))
def test_scalar_lqr_closed_form(a, b, q, r):
    # x' = a x + b u: the ARE 2 a P - P^2 b^2 / r + q = 0 has P = (a r + s) / b^2, s = sqrt(a^2 r^2 + q r b^2),
    # written q r / (s - a r) for a < 0: there a r + s cancels (a = -2, r = 1e3, q = 1e-3 lost 8 digits of
    # the reference, not of the solver)
    gain = lqr.lqr_infinite([[a]], [[b]], [[q]], [[r]])
    s = math.sqrt(a * a * r * r + q * r * b * b)
    p = (a * r + s) / (b * b) if a >= 0 else q * r / (s - a * r)
    assert gain.K[0, 0] == pytest.approx(p, rel=1e-8)
    assert gain.G[0, 0] == pytest.approx(b * p / r, rel=1e-8)
    # closed loop a - b^2 P / r = -sqrt(a^2 + q b^2 / r)
    assert gain.closed_loop_eigenvalues[0].real == pytest.approx(-math.sqrt(a * a + q * b * b / r), rel=1e-8)


def test_double_integrator_axis_is_sqrt_qr():
    # omega0 = 0 decouples the axes into J theta'' = u: P12 = J sqrt(q r), G = [sqrt(q/r), sqrt(2 J sqrt(q/r))]
    model = dy.linear_model(J_TABLE1, 0.0)
    weights = lqr.LqrWeights()
    q, r = weights.Q[0, 0], weights.r
    gain = lqr.lqr_infinite(model.D, model.E, weights.Q, weights.R)
    for axis, j in enumerate(J_TABLE1):
        assert gain.K[axis, axis + 3] == pytest.approx(j * math.sqrt(q * r), rel=1e-8)
        assert gain.G[axis, axis] == pytest.approx(math.sqrt(q / r), rel=1e-8)
        assert gain.G[axis, axis + 3] == pytest.approx(math.sqrt(2 * j * math.sqrt(q / r)), rel=1e-8)
    # damping ratio 1/sqrt(2), natural frequency (q/r)^(1/4)/sqrt(J)
    eig = gain.closed_loop_eigenvalues
    wn = np.sort((q / r) ** 0.25 / np.sqrt(J_TABLE1))
    assert np.allclose(np.sort(np.abs(eig))[::2], wn, rtol=1e-6)
    assert np.allclose(-eig.real / np.abs(eig), 1 / math.sqrt(2), rtol=1e-6)


def test_pitch_axis_of_table1_solved_by_hand():
    """Pitch decouples in Eq. (27): Jy theta'' + 3 w0^2 (Jx - Jz) theta = u, a spring-mass ARE."""
    model = dy.linear_model(J_TABLE1, W0_500KM)
    weights = lqr.LqrWeights()
    gain = lqr.lqr_infinite(model.D, model.E, weights.Q, weights.R)
    jx, jy, jz = J_TABLE1
    k = 3 * W0_500KM**2 * (jx - jz) / jy
    b = 1 / jy
    q, r = weights.Q[1, 1], weights.r
    p2 = r / b**2 * (-k + math.sqrt(k * k + q * b * b / r))
    p3 = math.sqrt(2 * p2 * r) / b
    p1 = p3 * (k + b * b * p2 / r)
    assert gain.K[1, 1] == pytest.approx(p1, rel=1e-8)
    assert gain.K[1, 4] == pytest.approx(p2, rel=1e-8)
    assert gain.K[4, 4] == pytest.approx(p3, rel=1e-8)
    assert np.allclose(gain.K[1, [0, 2, 3, 5]], 0, atol=1e-9 * p1)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.2, 5), st.floats(0.2, 5), st.floats(0.05, 1), st.floats(0, 100), st.floats(1e9, 1e14))
def test_riccati_residual_is_zero(jx, jy, fraction, q_rate, r):
    jz = abs(jx - jy) + fraction * 2 * min(jx, jy)  # inside the triangle inequalities
    model = dy.linear_model([jx, jy, jz], W0_500KM)
    weights = lqr.LqrWeights(q_angle=1.0, q_rate=q_rate, r=r)
    gain = lqr.lqr_infinite(model.D, model.E, weights.Q, weights.R)
    residual = lqr.riccati_residual(model.D, model.E, weights.Q, weights.R, gain.K)
    k, d, e = gain.K, model.D, model.E
    terms = [k @ d, d.T @ k, k @ e @ np.linalg.solve(weights.R, e.T @ k), weights.Q]
    scale = max(np.abs(t).max() for t in terms)
    assert np.abs(residual).max() <= 1e-10 * scale  # relative to the largest term of the ARE
    assert np.allclose(gain.K, gain.K.T)
    assert np.linalg.eigvalsh(gain.K).min() > 0
    assert np.all(gain.closed_loop_eigenvalues.real < 0)
    assert np.allclose(gain.G, np.linalg.solve(weights.R, model.E.T @ gain.K))


def _finite_horizon_closed_form(model, weights, k_inf, tau):
    """K(tf - tau) = K_inf + Y^-1, Y(tau) = e^{-Acl tau} (Y0 - X) e^{-Acl^T tau} + X, Y0 = -K_inf^-1,
    Acl X + X Acl^T = E R^-1 E^T (derived from Eq. 33 with Delta = K - K_inf)."""
    w = model.E @ np.linalg.solve(weights.R, model.E.T)
    acl = model.D - w @ k_inf
    x = scipy.linalg.solve_continuous_lyapunov(acl, w)
    m = scipy.linalg.expm(-acl * tau)
    y = m @ (-np.linalg.inv(k_inf) - x) @ m.T + x
    return k_inf + np.linalg.inv(y)


def test_finite_horizon_matches_closed_form_and_tends_to_are():
    model = dy.linear_model(J_TABLE1, W0_500KM)
    weights = lqr.LqrWeights()
    k_inf = lqr.lqr_infinite(model.D, model.E, weights.Q, weights.R).K
    tf = 3000.0
    finite = lqr.lqr_finite(model.D, model.E, weights.Q, weights.R, tf, np.array([0.0, 1500.0, 2500.0, 2900.0, 2990.0, 3000.0]))
    scale = np.abs(k_inf).max()
    assert np.abs(finite.K[-1]).max() == 0.0  # K(t_f) = 0
    for t, k in zip(finite.t_s[:-1], finite.K[:-1]):
        assert np.abs(k - _finite_horizon_closed_form(model, weights, k_inf, tf - t)).max() <= 1e-6 * scale
    # long horizon: K(t) -> the algebraic solution, monotonically in the horizon
    gaps = [np.abs(k - k_inf).max() / scale for k in finite.K]
    assert gaps[0] < 1e-8
    assert gaps == sorted(gaps)
    assert gaps[-2] > 0.1  # 10 s before t_f the gain is far from the ARE


def test_finite_horizon_gain_is_eq32():
    model = dy.linear_model(J_TABLE1, W0_500KM)
    weights = lqr.LqrWeights(q_rate=1.0)
    finite = lqr.lqr_finite(model.D, model.E, weights.Q, weights.R, 500.0)
    assert finite.t_s.shape == (501,)
    assert np.allclose(finite.G, np.einsum("ij,tjk->tik", np.linalg.solve(weights.R, model.E.T), finite.K))


def test_paper_weights():
    w = lqr.LqrWeights()
    assert np.allclose(np.diag(w.Q), [(180 / math.pi) ** 2] * 3 + [0] * 3)
    assert np.allclose(w.R, 1e12 * np.eye(3))
    assert np.allclose(np.diag(lqr.LqrWeights(2.0, 3.0, 5.0).Q), [2 * 3282.806350011744] * 3 + [3 * 3282.806350011744] * 3)


def test_indefinite_q_is_rejected():
    model = dy.linear_model(J_TABLE1, W0_500KM)
    q = np.diag([1.0, 1.0, -1.0, 0.0, 0.0, 0.0])
    with pytest.raises(ControlDesignError, match="Q must be positive semi-definite") as info:
        lqr.lqr_infinite(model.D, model.E, q, np.eye(3))
    assert info.value.parameter == "Q"
    with pytest.raises(ControlDesignError, match="Q must be symmetric"):
        lqr.lqr_infinite(model.D, model.E, np.triu(np.ones((6, 6))), np.eye(3))
    with pytest.raises(ControlDesignError, match="q_angle must be in"):
        lqr.LqrWeights(q_angle=-1.0)


def test_singular_r_is_rejected():
    model = dy.linear_model(J_TABLE1, W0_500KM)
    q = lqr.LqrWeights().Q
    with pytest.raises(ControlDesignError, match="R must be positive definite") as info:
        lqr.lqr_infinite(model.D, model.E, q, np.diag([1e12, 1e12, 0.0]))
    assert info.value.parameter == "R"
    with pytest.raises(ControlDesignError, match="R must be positive definite"):
        lqr.lqr_finite(model.D, model.E, q, np.diag([1.0, -1.0, 1.0]), 100.0)
    with pytest.raises(ControlDesignError, match=r"r must be in \(0, inf"):
        lqr.LqrWeights(r=0.0)


def test_unweighted_angles_cannot_stabilise():
    model = dy.linear_model(J_TABLE1, W0_500KM)
    weights = lqr.LqrWeights(q_angle=0.0, q_rate=0.0)
    with pytest.raises(IdsiceError, match="weights"):
        lqr.lqr_infinite(model.D, model.E, weights.Q, weights.R)


def test_bad_shapes_and_horizon():
    model = dy.linear_model(J_TABLE1, W0_500KM)
    with pytest.raises(ControlDesignError, match=r"Q must have shape \(6, 6\)"):
        lqr.lqr_infinite(model.D, model.E, np.eye(3), np.eye(3))
    with pytest.raises(ControlDesignError, match="horizon_s must be in"):
        lqr.lqr_finite(model.D, model.E, lqr.LqrWeights().Q, lqr.LqrWeights().R, 0.0)


def test_finite_horizon_with_fast_closed_loop_modes():
    # Regression (found by tests/core/test_properties.py): strong weights give closed-loop
    # modes of ~1.5e3 rad/s, and an explicit integrator needed hours for a 3000 s horizon.
    model = dy.linear_model(J_TABLE1, W0_500KM)
    weights = lqr.LqrWeights(q_angle=1e8, q_rate=1e8, r=1e6)
    gain = lqr.lqr_infinite(model.D, model.E, weights.Q, weights.R)
    assert np.abs(gain.closed_loop_eigenvalues).max() > 1e3
    tf = 3000.0
    times = np.array([0.0, 1500.0, tf - 0.005, tf - 0.001, tf])
    finite = lqr.lqr_finite(model.D, model.E, weights.Q, weights.R, tf, times)
    scale = np.abs(gain.K).max()
    assert np.abs(finite.K[0] - gain.K).max() <= 1e-9 * scale and np.abs(finite.K[1] - gain.K).max() <= 1e-9 * scale
    for t, k in zip(times[2:4], finite.K[2:4]):  # near t_f, where K still moves
        assert np.abs(k - _finite_horizon_closed_form(model, weights, gain.K, tf - t)).max() <= 1e-6 * scale
    assert np.abs(finite.K[-1]).max() == 0.0
