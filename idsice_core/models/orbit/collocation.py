"""Gauss-Legendre collocation for r'' = a(r, v): the tables, the Newton matrix, the dense output.

An s-node collocation step is an implicit Runge-Kutta-Nystrom method of order 2s. The
unknowns are the forces F_j at the nodes c_j h; positions and velocities at the nodes and
at the end of the step follow from the tables (:class:`_Collocation`), and the
collocation polynomial gives the state anywhere inside the step (:func:`_dense_state`).
:class:`_Nodes` holds the unknowns of a step during its Newton iterations, :class:`_Arc`
the converged steps.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from .kernels import first_crossing, integral_weights, newton_matrices


@dataclass(frozen=True)
class _Collocation:
    c: np.ndarray  # nodes in (0, 1)
    a: np.ndarray  # V_i = v0 + h sum_j a_ij F_j
    abar: np.ndarray  # R_i = r0 + c_i h v0 + h^2 sum_j abar_ij F_j
    b: np.ndarray  # v1 = v0 + h sum_j b_j F_j
    bbar: np.ndarray  # r1 = r0 + h v0 + h^2 sum_j bbar_j F_j
    weights: np.ndarray  # barycentric denominators prod_{m != j} (c_j - c_m)
    quad_x: np.ndarray  # Gauss-Legendre rule on [0, 1] with s points, exact for these integrals
    quad_w: np.ndarray

    def integrals(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """W1_j = int_0^theta l_j and W2_j = int_0^theta (theta - tau) l_j of the Lagrange basis
        l_j of the nodes, each (..., s), by Gauss quadrature on [0, theta] (exact: the
        integrands have degree <= s); :func:`.kernels.integral_weights`."""
        theta = np.asarray(theta, float)
        w1, w2 = integral_weights(np.ascontiguousarray(theta).ravel(), self.c, self.weights, self.quad_x, self.quad_w)
        return w1.reshape(theta.shape + (-1,)), w2.reshape(theta.shape + (-1,))


@lru_cache(maxsize=8)
def _collocation(s: int) -> _Collocation:
    x, w = np.polynomial.legendre.leggauss(s)
    c = 0.5 * (x + 1.0)
    weights = np.array([np.prod(c[j] - np.delete(c, j)) for j in range(s)])
    tables = _Collocation(c, np.empty((s, s)), np.empty((s, s)), np.empty(s), np.empty(s), weights, c.copy(), 0.5 * w)
    a, abar = tables.integrals(c)
    b, bbar = tables.integrals(np.array(1.0))
    tables = replace(tables, a=a, abar=abar, b=b, bbar=bbar)
    for arr in (tables.c, tables.a, tables.abar, tables.b, tables.bbar, tables.weights, tables.quad_x, tables.quad_w):
        arr.setflags(write=False)
    return tables


def _newton_inverse(col: _Collocation, h, r, v, rho, drag, up, scale_height_m, bc, corotating):
    """Inverse of the simplified-Newton matrix of the collocation equations, (m, 3s, 3s).

    The equations are F_i = a(R_i, V_i) with R = base + h^2 Abar F and V = v0 + h A F.
    Their Jacobian is I - h^2 Abar (x) dA/dR - h A (x) dA/dV, with dA/dR from two-body
    gravity (-mu/r^3 (I - 3 rhat rhat^T)) plus the density gradient of the drag
    (-a_drag up^T / H), and dA/dV from the drag's speed dependence. J2 and the
    co-rotation's position dependence are left out: they only slow the convergence a
    little. Arguments are per node (m, s, ...) except h and bc = Cd A / m (m,); the
    matrices are built by :func:`.kernels.newton_matrices`.
    """
    shape = r.shape[:2]
    rho, scale_height_m = (x if x.shape == shape else np.ascontiguousarray(np.broadcast_to(x, shape))
                           for x in (np.asarray(rho, float), np.asarray(scale_height_m, float)))
    mat = newton_matrices(np.asarray(h, float), r, v, rho, drag, up, scale_height_m, np.asarray(bc, float), corotating,
                          col.abar, col.a)
    return np.linalg.inv(mat)


def _dense_state(col: _Collocation, r0, v0, h, big_f, theta, weights=None):
    """Position and velocity on the collocation polynomial at fractions ``theta`` (k,) of the step
    (``weights``: their :meth:`_Collocation.integrals`, when the caller has them already)."""
    w1, w2 = col.integrals(theta) if weights is None else weights  # (k, s)
    r = r0 + (theta * h)[:, None] * v0 + (h * h)[:, None] * (w2[:, None, :] @ big_f)[:, 0]
    v = v0 + h[:, None] * (w1[:, None, :] @ big_f)[:, 0]
    return r, v


@lru_cache(maxsize=16)
def _grid_integrals(s: int, n_grid: int) -> np.ndarray:
    """W2 of :meth:`_Collocation.integrals` of ``s`` nodes at n_grid + 1 evenly spaced
    fractions of a step."""
    w2 = _collocation(s).integrals(np.linspace(0.0, 1.0, n_grid + 1))[1]
    w2.setflags(write=False)
    return w2


def _first_crossing(col: _Collocation, r0, v0, h, big_f, end_alt, n_grid: int = 32, n_bisect: int = 16):
    """Fraction of the step where the geodetic altitude first reaches ``end_alt`` (k,): the
    first of n_grid + 1 even fractions at or below it, then ``n_bisect`` bisections
    (:func:`.kernels.first_crossing`)."""
    return first_crossing(col.c, col.weights, col.quad_x, col.quad_w, _grid_integrals(col.c.size, n_grid), r0, v0,
                          np.asarray(h, float), big_f, np.asarray(end_alt, float), n_bisect)


class _Nodes:
    """The unknowns of collocation steps from r0 (m, 3), m, v0 (m, 3), m/s, at t0 (m,), s,
    of length h (m,), s: the forces F (m, s, 3), m/s^2, at the nodes, and the node
    positions R = base + h^2 Abar F, m, and velocities V = v0 + h A F, m/s, they give.
    ``t`` (m, s): the nodes' times, s. ``newton``, ``pivots``: the LU factors of the
    simplified-Newton matrix (:func:`.kernels.lu_factor`), (m, 3s, 3s) and (m, 3s), set by the caller."""

    def __init__(self, col: _Collocation, r0, v0, t0, h, big_f: np.ndarray) -> None:
        self.col = col
        self.h = h
        self.t = t0[:, None] + h[:, None] * col.c[None, :]
        self.base = r0[:, None, :] + (h[:, None] * col.c[None, :])[..., None] * v0[:, None, :]
        self.h2 = (h * h)[:, None, None]
        self.big_f = big_f
        self.positions = self.base + self.h2 * (col.abar @ big_f)
        self.velocities = v0[:, None, :] + h[:, None, None] * (col.a @ big_f)
        self.newton: np.ndarray | None = None
        self.pivots: np.ndarray | None = None

    @classmethod
    def of_arrays(cls, col: _Collocation, h, t, base, big_f, positions, velocities) -> "_Nodes":
        """Nodes whose arrays were computed together (:func:`.kernels.predictor_start`)."""
        nodes = cls.__new__(cls)
        nodes.col, nodes.h, nodes.t, nodes.base, nodes.big_f = col, h, t, base, big_f
        nodes.h2 = (h * h)[:, None, None]
        nodes.positions, nodes.velocities, nodes.newton, nodes.pivots = positions, velocities, None, None
        return nodes

    def reset(self, where: np.ndarray, v0: np.ndarray) -> None:
        """Straight-line nodes with F = 0 where the iteration diverged: the arrays stay
        finite, and those steps are redone shorter."""
        self.positions[where], self.velocities[where], self.big_f[where] = self.base[where], v0[where][:, None, :], 0.0


@dataclass(frozen=True)
class _Arc:
    """Converged steps of the cases ``idx`` (k,): start position r0 (k, 3), m, velocity
    v0 (k, 3), m/s, time t0 (k,), s, step h (k,), s, and the node forces big_f (k, s, 3),
    m/s^2, which define the collocation polynomial."""

    idx: np.ndarray
    r0: np.ndarray
    v0: np.ndarray
    t0: np.ndarray
    h: np.ndarray
    big_f: np.ndarray

    def __getitem__(self, sel) -> _Arc:
        return _Arc(self.idx[sel], self.r0[sel], self.v0[sel], self.t0[sel], self.h[sel], self.big_f[sel])

    def end(self, col: _Collocation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m), velocity (m/s) and time (s) at the end of the steps."""
        h = self.h
        r1 = self.r0 + h[:, None] * self.v0 + (h * h)[:, None] * (col.bbar @ self.big_f)
        v1 = self.v0 + h[:, None] * (col.b @ self.big_f)
        return r1, v1, self.t0 + h

    def state_at(self, col: _Collocation, theta: np.ndarray, weights=None) -> tuple[np.ndarray, np.ndarray]:
        """Position (m) and velocity (m/s) at fractions ``theta`` (k,) of the steps (``weights``: as
        :func:`_dense_state`'s)."""
        return _dense_state(col, self.r0, self.v0, self.h, self.big_f, theta, weights)
