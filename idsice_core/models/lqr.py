"""Linear-quadratic regulator for the linearised attitude model (Eqs. 30-33).

Cost J = 1/2 integral (X^T Q X + U^T R U) dt (Eq. 30) for X' = D X + E U (Eq. 29).
The control law is U = -G X with G = R^-1 E^T K (Eqs. 31, 32).

- Infinite horizon: K solves the algebraic Riccati equation
  K D + D^T K - K E R^-1 E^T K + Q = 0 (scipy's ``solve_continuous_are``).
- Finite horizon: Eq. (33), K' = -K D - D^T K + K E R^-1 E^T K - Q with K(t_f) = 0,
  integrated backward in time.

The paper's weights are Q = diag((180/pi)^2 I3, 0 I3) (angles penalised in degrees) and
R = 1e12 I3; :class:`LqrWeights` scales them with q_angle, q_rate and r.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import (
    ControlDesignError,
    check_finite,
    check_non_negative,
    check_positive,
)

DEG_PER_RAD_SQ = (180.0 / math.pi) ** 2


@dataclass(frozen=True)
class LqrWeights:
    """The paper's weights, scaled: Q = diag((180/pi)^2 q_angle I3, (180/pi)^2 q_rate I3), R = r I3.

    Paper: q_angle = 1, q_rate = 0, r = 1e12 (torques in N m, angles in rad).
    """

    q_angle: float = 1.0
    q_rate: float = 0.0
    r: float = 1e12

    def __post_init__(self) -> None:
        check_non_negative("q_angle", self.q_angle, error=ControlDesignError)
        check_non_negative("q_rate", self.q_rate, error=ControlDesignError)
        check_positive("r", self.r, error=ControlDesignError)

    @property
    def Q(self) -> np.ndarray:
        """State weight (6, 6), Eq. (30)."""
        return np.diag([DEG_PER_RAD_SQ * self.q_angle] * 3 + [DEG_PER_RAD_SQ * self.q_rate] * 3)

    @property
    def R(self) -> np.ndarray:
        """Control weight (3, 3), Eq. (30)."""
        return self.r * np.eye(3)


def check_weights(Q, R, n_states: int, n_inputs: int) -> tuple[np.ndarray, np.ndarray]:
    """Q must be symmetric positive semi-definite (n x n), R symmetric positive definite (m x m)."""
    q = check_finite("Q", Q, error=ControlDesignError)
    r = check_finite("R", R, error=ControlDesignError)
    if q.shape != (n_states, n_states):
        raise ControlDesignError(f"Q must have shape ({n_states}, {n_states}), got {q.shape}", parameter="Q")
    if r.shape != (n_inputs, n_inputs):
        raise ControlDesignError(f"R must have shape ({n_inputs}, {n_inputs}), got {r.shape}", parameter="R")
    scale_q = max(float(np.abs(q).max()), 1e-300)
    if not np.allclose(q, q.T, rtol=0.0, atol=1e-12 * scale_q):
        raise ControlDesignError("Q must be symmetric", parameter="Q")
    scale_r = max(float(np.abs(r).max()), 1e-300)
    if not np.allclose(r, r.T, rtol=0.0, atol=1e-12 * scale_r):
        raise ControlDesignError("R must be symmetric", parameter="R")
    eig_q = np.linalg.eigvalsh(q)
    if eig_q.min() < -1e-12 * scale_q:
        raise ControlDesignError(f"Q must be positive semi-definite (eigenvalues in [0, inf)), got smallest eigenvalue {eig_q.min():g}", parameter="Q")
    eig_r = np.linalg.eigvalsh(r)
    if eig_r.min() <= 1e-12 * scale_r:
        raise ControlDesignError(f"R must be positive definite (non-singular; eigenvalues in (0, inf)), got smallest eigenvalue {eig_r.min():g}", parameter="R")
    return q, r


@dataclass(frozen=True)
class LqrGain:
    """Infinite-horizon LQR: Riccati solution K (n, n), gain G = R^-1 E^T K (m, n), and the
    closed-loop eigenvalues of D - E G (n,)."""

    K: np.ndarray
    G: np.ndarray
    closed_loop_eigenvalues: np.ndarray


def riccati_residual(D, E, Q, R, K) -> np.ndarray:
    """K D + D^T K - K E R^-1 E^T K + Q (zero for the algebraic solution)."""
    K = np.asarray(K, float)
    return K @ D + D.T @ K - K @ E @ np.linalg.solve(R, E.T @ K) + Q


def lqr_infinite(D, E, Q, R) -> LqrGain:
    """Infinite-horizon LQR from the algebraic Riccati equation (Eqs. 31-33 with K' = 0)."""
    import scipy.linalg  # here: slow to import, and a de-orbit sweep never needs it

    D = check_finite("D", D, error=ControlDesignError)
    E = check_finite("E", E, error=ControlDesignError)
    n, m = E.shape
    q, r = check_weights(Q, R, n, m)
    # R = L L^T: the inputs v = L^T u give R' = I and E' = E L^-T, the same Riccati solution
    # (E R^-1 E^T = E' E'^T) but a far better scaled pencil (the paper's R is 1e12 I).
    chol = np.linalg.cholesky(r)
    e_scaled = np.linalg.solve(chol, E.T).T
    try:
        k = scipy.linalg.solve_continuous_are(D, e_scaled, q, np.eye(m))
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ControlDesignError(f"the algebraic Riccati equation has no stabilising solution for these weights ({exc})", parameter="weights") from exc
    k = 0.5 * (k + k.T)
    g = np.linalg.solve(r, E.T @ k)
    eig = np.linalg.eigvals(D - E @ g)
    if not np.all(eig.real < 0):
        raise ControlDesignError("the LQR closed loop is not stable for these weights (the unstable modes are not weighted in Q)", parameter="weights")
    return LqrGain(k, g, eig)


@dataclass(frozen=True)
class FiniteHorizonGain:
    """Finite-horizon LQR on a time grid: t_s (N,), K (N, n, n) from Eq. (33), G (N, m, n)."""

    t_s: np.ndarray
    K: np.ndarray
    G: np.ndarray


def lqr_finite(D, E, Q, R, horizon_s: float, t_s=None, *, rtol: float = 1e-9) -> FiniteHorizonGain:
    """Integrate Eq. (33) backward from K(t_f) = 0 (t_f = horizon_s) and sample it at t_s.

    t_s defaults to 1 s steps over [0, t_f]. Integrated with LSODA, which switches to BDF
    where the equation is stiff: strong weights (large Q/R) give fast closed-loop modes, and
    an explicit method's steps shrink with them (DOP853 needed hours for q/r ~ 1e2 at 3000 s;
    LSODA takes tens of ms for any weights). The equation is integrated for K / s, s the size
    of the algebraic solution (or of Q t_f without one), so that weights of any magnitude
    keep the unknowns near 1: with K itself, q_angle = 1e-300 put the tolerances among the
    subnormal numbers and the gains came out NaN.
    """
    from scipy.integrate import solve_ivp  # here: slow to import, and a de-orbit sweep never needs it

    D = check_finite("D", D, error=ControlDesignError)
    E = check_finite("E", E, error=ControlDesignError)
    n, m = E.shape
    q, r = check_weights(Q, R, n, m)
    tf = float(check_positive("horizon_s", horizon_s, unit="s", error=ControlDesignError))
    t = np.arange(0.0, tf + 0.5, 1.0) if t_s is None else check_finite("t_s", t_s, error=ControlDesignError)
    if t.ndim != 1 or t.size < 1 or t.min() < 0 or t.max() > tf * (1 + 1e-12):
        raise ControlDesignError(f"t_s must be a 1-d grid inside [0, {tf:g}] s", parameter="t_s")
    w = E @ np.linalg.solve(r, E.T)
    try:
        scale = float(np.abs(lqr_infinite(D, E, q, r).K).max())
    except ControlDesignError:
        scale = float(np.abs(q).max()) * tf
    scale = scale if scale > 0.0 and np.isfinite(scale) else 1.0  # Q = 0: K = 0 whatever the scale
    w_scaled, q_scaled = w * scale, q / scale

    def rhs(_t, p_flat):  # Eq. (33) for P = K / scale
        p = p_flat.reshape(n, n)
        dp = -p @ D - D.T @ p + p @ w_scaled @ p - q_scaled
        return dp.reshape(-1)

    sol = solve_ivp(rhs, (tf, float(t.min())), np.zeros(n * n), method="LSODA", rtol=rtol, atol=1e-12, dense_output=True)
    if not sol.success:
        raise ControlDesignError(f"the Riccati differential equation (Eq. 33) failed to integrate for these weights: {sol.message}",
                                 parameter="weights")
    ks = scale * sol.sol(t).T.reshape(-1, n, n)
    if not np.all(np.isfinite(ks)):
        raise ControlDesignError("the finite-horizon Riccati solution (Eq. 33) is not finite for these weights: "
                                 "q_angle, q_rate and r span more than double precision holds", parameter="weights")
    ks[t >= tf] = 0.0  # the terminal condition exactly (LSODA's interpolant is off by ~1e-20 relative there)
    ks = 0.5 * (ks + np.swapaxes(ks, 1, 2))
    gs = np.einsum("ij,tjk->tik", np.linalg.solve(r, E.T), ks)  # Eq. (32)
    return FiniteHorizonGain(t, ks, gs)
