"""Compiled inner loops of the Gauss-Legendre collocation (numba, ``cache=True``).

The propagator (:mod:`.propagator`) drives the steps; these kernels do, for the steps still
iterating, what a few hundred small numpy operations a step did before: the simplified-Newton
iterations of the predictor and of the corrector (forces at the nodes, the residual, the Newton
move by LU factors, the convergence tests), the guessed drag, the density at the nodes from their
stencil, the Newton matrix and the first crossing of the end altitude; :mod:`.step_kernels`
strings them into one call each between the NRLMSIS calls. Each works row by row on the arrays of the batch (a step's
iterates do not depend on the other steps), in place where it updates the nodes, with the same
arithmetic as the numpy code it replaced: the forces and the geodetic altitude are the very
functions of :mod:`.forces` and :mod:`.epoch`, compiled; the sums of the matrix products run in
another order, which moves the results by rounding only. Measured against the numpy code
(2026-12-25, bench/README.md): the Table 3 re-entry by 1.4e-15 relative, twelve Table 3 masses
of 1.5-40 kg by at most 1.7e-14, the re-entry spread by 1.4e-15, the 1000 lifetimes of the
compliance baseline by at most 6e-15; compiling the predictor's start and the corrector's sweeps
(issue 26) moved them again by rounding: the Table 3 re-entry by 1.9e-15, five masses of 1.5-40 kg
by at most 2.0e-14, the spread by 3.2e-15, the 1000 compliance lifetimes by at most 8.3e-15; and
the Newton moves by LU factors (:func:`lu_factor`, a solve a move) instead of numpy's inverse (a
product a move) again: the Table 3 re-entry by 4.3e-15, the masses by 1.2e-14, the spread by
8.7e-15 (the moves agree to 1e-12: test_lu_factors_solve_as_the_inverse). The kernels against
that arithmetic: ``tests/core/models/test_orbit_kernels.py``; the golden baseline
to 1e-9: ``tests/core/mission/test_golden.py``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...constants import MU_EARTH
from .elements import kepler_point
from .epoch import geodetic_point
from .forces import air_point, drag_point, gravity_point


@njit(cache=True, error_model="numpy")  # a zero pivot divides to infinity, not to an exception
def lu_factor(mat):
    """LU factors with partial pivoting of the matrices ``mat`` (m, n, n): the factors (m, n, n), L
    (unit diagonal, below) and U in one array, and the row swapped with row k at step k (m, n). A
    zero pivot leaves infinities, and the moves that use it are not finite (the step is redone)."""
    m, n = mat.shape[0], mat.shape[1]
    lu = mat.copy()
    pivots = np.empty((m, n), np.int64)
    for i in range(m):
        for col in range(n):
            p = col
            best = abs(lu[i, col, col])
            for r in range(col + 1, n):
                if abs(lu[i, r, col]) > best:
                    best = abs(lu[i, r, col])
                    p = r
            pivots[i, col] = p
            if p != col:
                for c in range(n):
                    lu[i, col, c], lu[i, p, c] = lu[i, p, c], lu[i, col, c]
            d = lu[i, col, col]
            for r in range(col + 1, n):
                f = lu[i, r, col] / d
                lu[i, r, col] = f
                for c in range(col + 1, n):
                    lu[i, r, c] -= f * lu[i, col, c]
    return lu, pivots


@njit(cache=True, error_model="numpy")
def _newton_move(i, residual, newton, pivots, big_f, positions, velocities, h, abar, a):
    """One simplified-Newton move of step ``i``: F += M^-1 residual (M's LU factors ``newton`` and
    ``pivots``, :func:`lu_factor`), and the nodes with it; returns the largest position change, m
    (NaN if any is not finite)."""
    s = residual.shape[0]
    n3 = 3 * s
    x = np.empty(n3)
    for p in range(n3):
        x[p] = residual[p // 3, p % 3]
    for p in range(n3):  # the row swaps, then L y = P r, then U x = y
        q = pivots[i, p]
        if q != p:
            x[p], x[q] = x[q], x[p]
    for p in range(n3):
        acc = x[p]
        for q in range(p):
            acc -= newton[i, p, q] * x[q]
        x[p] = acc
    for p in range(n3 - 1, -1, -1):
        acc = x[p]
        for q in range(p + 1, n3):
            acc -= newton[i, p, q] * x[q]
        x[p] = acc / newton[i, p, p]
    delta = np.empty((s, 3))
    for p in range(n3):
        delta[p // 3, p % 3] = x[p]
    hi = h[i]
    hh = hi * hi
    change = 0.0
    finite = True
    for j in range(s):
        for c in range(3):
            big_f[i, j, c] += delta[j, c]
    for j in range(s):
        for c in range(3):
            sa = 0.0
            sv = 0.0
            for m in range(s):
                sa += abar[j, m] * delta[m, c]
                sv += a[j, m] * delta[m, c]
            move = hh * sa
            positions[i, j, c] += move
            velocities[i, j, c] += hi * sv
            size = abs(move)
            if not math.isfinite(size):
                finite = False
            elif size > change:
                change = size
    return change if finite else math.nan


@njit(cache=True)
def predictor_iterations(todo, positions, velocities, big_f, newton, pivots, h, abar, a, drag_guess, include_j2, rn, ok, tolerance):
    """One iteration of the predictor for the steps ``todo`` (k,): forces = gravity at the
    nodes + the guessed drag; ``ok`` (m,) loses the steps whose nodes are not finite or leave
    (0.5, 2) x the start radius ``rn`` (m,). Returns which of ``todo`` still move by more
    than ``tolerance``, m (k,)."""
    s = positions.shape[1]
    residual = np.empty((s, 3))
    going = np.zeros(todo.size, np.bool_)
    for k in range(todo.size):
        i = todo[k]
        for j in range(s):
            gx, gy, gz = gravity_point(positions[i, j, 0], positions[i, j, 1], positions[i, j, 2], include_j2)
            residual[j, 0] = gx + drag_guess[i, j, 0] - big_f[i, j, 0]
            residual[j, 1] = gy + drag_guess[i, j, 1] - big_f[i, j, 1]
            residual[j, 2] = gz + drag_guess[i, j, 2] - big_f[i, j, 2]
        change = _newton_move(i, residual, newton, pivots, big_f, positions, velocities, h, abar, a)
        inside = True
        for j in range(s):
            x, y, z = positions[i, j, 0], positions[i, j, 1], positions[i, j, 2]
            radius = math.sqrt(x * x + y * y + z * z)
            if not (math.isfinite(radius) and 0.5 * rn[i] < radius < 2.0 * rn[i]):
                inside = False
        ok[i] = ok[i] and inside
        going[k] = ok[i] and change > tolerance
    return going


@njit(cache=True)
def corrector_iterations(todo, positions, velocities, big_f, newton, pivots, h, abar, a, rho, bc, include_j2, corotating, rn, ok,
                         converged, divergence_fraction, rtol):
    """One iteration of the corrector for the steps ``todo`` (k,): forces = gravity + drag in
    air of density ``rho`` (k, s) at the nodes; a step whose move is not finite or exceeds
    ``divergence_fraction`` x ``rn`` loses ``ok``, one whose move is at most ``rtol`` x ``rn``
    is ``converged`` (both (m,)). Returns which of ``todo`` iterate on (k,)."""
    s = positions.shape[1]
    residual = np.empty((s, 3))
    going = np.zeros(todo.size, np.bool_)
    for k in range(todo.size):
        i = todo[k]
        for j in range(s):
            x, y, z = positions[i, j, 0], positions[i, j, 1], positions[i, j, 2]
            wx, wy, wz = air_point(x, y, velocities[i, j, 0], velocities[i, j, 1], velocities[i, j, 2], corotating)
            dx, dy, dz = drag_point(wx, wy, wz, rho[k, j], bc[i])
            gx, gy, gz = gravity_point(x, y, z, include_j2)
            residual[j, 0] = gx + dx - big_f[i, j, 0]
            residual[j, 1] = gy + dy - big_f[i, j, 1]
            residual[j, 2] = gz + dz - big_f[i, j, 2]
        change = _newton_move(i, residual, newton, pivots, big_f, positions, velocities, h, abar, a)
        ok[i] = ok[i] and math.isfinite(change) and change < divergence_fraction * rn[i]
        converged[i] = ok[i] and change <= rtol * rn[i]
        going[k] = ok[i] and not converged[i]
    return going


def _interpolate_terms(dx, dy, dz, ux, uy, uz, alt, lm, l0, lp, stencil_m):
    """rho, kg/m^3, the geodetic altitude, m, and the horizontal and vertical offsets, m, of a
    point offset (dx, dy, dz), m, from a stencil point of vertical (ux, uy, uz), altitude
    ``alt`` and log(rho) (lm, l0, lp) at (-stencil_m, 0, +stencil_m): a parabola in log(rho)
    along the vertical, clipped at twice the offset. Plain arithmetic: numpy arrays
    (:meth:`TrackDensity.interpolate`) and, compiled, floats."""
    dh = dx * ux + dy * uy + dz * uz
    horizontal = np.sqrt(np.maximum(dx * dx + dy * dy + dz * dz - dh * dh, 0.0))
    x = np.minimum(np.maximum(dh / stencil_m, -2.0), 2.0)  # farther points are stale and re-evaluated
    log_r = l0 + 0.5 * x * (lp - lm) + 0.5 * x * x * (lp - 2.0 * l0 + lm)
    return np.exp(log_r), alt + dh, horizontal, np.abs(dh)


_interpolate_point = njit(cache=True)(_interpolate_terms)


@njit(cache=True)
def node_density(todo, positions, r_ref, up, alt_ref, log_rho, stencil_m, refresh_m, live):
    """Density (kg/m^3) and geodetic altitude (m) at the nodes of the steps ``todo`` (k,),
    each (k, s), from their stencil (rows of ``r_ref`` (m, s, 3), ``up``, ``alt_ref`` (m, s),
    ``log_rho`` (m, s, 3)), and which of them are stale (k,): ``live`` (m,) steps with a node
    more than ``refresh_m`` horizontally or twice ``stencil_m`` vertically from its stencil."""
    s = positions.shape[1]
    rho = np.empty((todo.size, s))
    alt = np.empty((todo.size, s))
    stale = np.zeros(todo.size, np.bool_)
    for k in range(todo.size):
        i = todo[k]
        for j in range(s):
            rho[k, j], alt[k, j], horizontal, vertical = _interpolate_point(
                positions[i, j, 0] - r_ref[i, j, 0], positions[i, j, 1] - r_ref[i, j, 1], positions[i, j, 2] - r_ref[i, j, 2],
                up[i, j, 0], up[i, j, 1], up[i, j, 2], alt_ref[i, j], log_rho[i, j, 0], log_rho[i, j, 1], log_rho[i, j, 2],
                stencil_m)
            if live[i] and (horizontal > refresh_m or vertical > 2.0 * stencil_m):
                stale[k] = True
    return rho, alt, stale


@njit(cache=True)
def newton_matrices(h, r, v, rho, drag, up, scale_height_m, bc, corotating, abar, a):
    """The simplified-Newton matrices I - h^2 Abar (x) dA/dR - h A (x) dA/dV, (m, 3s, 3s), of
    :func:`.collocation._newton_inverse` (its docstring: the terms kept), before their inversion (or
    LU factors, :func:`lu_factor`, in the propagator)."""
    m, s = r.shape[0], r.shape[1]
    mat = np.zeros((m, 3 * s, 3 * s))
    jac_r = np.empty((3, 3))
    jac_v = np.empty((3, 3))
    for i in range(m):
        hi = h[i]
        for j in range(s):
            x, y, z = r[i, j, 0], r[i, j, 1], r[i, j, 2]
            rn = math.sqrt(x * x + y * y + z * z)
            rhat = (x / rn, y / rn, z / rn)
            k = MU_EARTH / rn ** 3
            wx, wy, wz = air_point(x, y, v[i, j, 0], v[i, j, 1], v[i, j, 2], corotating)
            w = (wx, wy, wz)
            speed = math.sqrt(wx * wx + wy * wy + wz * wz)
            coef = -0.5 * rho[i, j] * bc[i]
            for p in range(3):
                for q in range(3):
                    eye = 1.0 if p == q else 0.0
                    jac_r[p, q] = -k * (eye - 3.0 * rhat[p] * rhat[q]) - drag[i, j, p] * up[i, j, q] / scale_height_m[i, j]
                    jac_v[p, q] = coef * (speed * eye + w[p] * w[q] / speed)
            for col in range(s):
                for p in range(3):
                    for q in range(3):
                        mat[i, 3 * j + p, 3 * col + q] = -(hi * hi) * abar[j, col] * jac_r[p, q] - hi * a[j, col] * jac_v[p, q]
        for p in range(3 * s):
            mat[i, p, p] += 1.0
    return mat


@njit(cache=True)
def _basis_integrals(theta, j, c, weights, quad_x, quad_w):
    """The integrals over [0, theta] of the Lagrange polynomial l_j of the nodes ``c`` (s,) and of
    (theta - tau) l_j, divided by theta and theta^2: the Gauss rule (quad_x, quad_w) on [0, 1]
    scaled to [0, theta] (exact for degree <= s); ``weights`` are the barycentric denominators."""
    first = 0.0
    second = 0.0
    for q in range(quad_x.size):
        xq = theta * quad_x[q]
        product = 1.0
        for m in range(c.size):
            if m != j:
                product *= xq - c[m]
        basis = product / weights[j]
        first += quad_w[q] * basis
        second += quad_w[q] * (1.0 - quad_x[q]) * basis
    return first, second


@njit(cache=True)
def integral_weights(theta, c, weights, quad_x, quad_w):
    """W1 (n, s) and W2 (n, s) of :meth:`.collocation._Collocation.integrals` at fractions ``theta`` (n,)."""
    s = c.size
    w1 = np.empty((theta.size, s))
    w2 = np.empty((theta.size, s))
    for k in range(theta.size):
        for j in range(s):
            first, second = _basis_integrals(theta[k], j, c, weights, quad_x, quad_w)
            w1[k, j] = theta[k] * first
            w2[k, j] = theta[k] * theta[k] * second
    return w1, w2


@njit(cache=True)
def _position_at(theta, c, weights, quad_x, quad_w, r0, v0, hi, big_f, i, out):
    """Position, m, at the fraction ``theta`` of step ``i`` on its collocation polynomial, into ``out`` (3,)."""
    for d in range(3):
        out[d] = 0.0
    for j in range(c.size):
        w2 = theta * theta * _basis_integrals(theta, j, c, weights, quad_x, quad_w)[1]
        for d in range(3):
            out[d] += w2 * big_f[i, j, d]
    for d in range(3):
        out[d] = r0[i, d] + theta * hi * v0[i, d] + hi * hi * out[d]


@njit(cache=True)
def first_crossing(c, weights, quad_x, quad_w, grid_w2, r0, v0, h, big_f, end_alt, n_bisect):
    """Fraction of each step (k,) where the geodetic altitude first reaches ``end_alt`` (k,),
    m: the first of the grid's n_grid + 1 fractions (``grid_w2`` (n_grid + 1, s), their W2)
    at or below it (the step's end if none), then ``n_bisect`` bisections of its interval."""
    k_steps, s = big_f.shape[0], big_f.shape[1]
    n_grid = grid_w2.shape[0] - 1
    out = np.empty(k_steps)
    pos = np.empty(3)
    for i in range(k_steps):
        hi = h[i]
        first = n_grid
        for g in range(n_grid + 1):
            theta = g / n_grid
            for d in range(3):
                acc = 0.0
                for j in range(s):
                    acc += grid_w2[g, j] * big_f[i, j, d]
                pos[d] = r0[i, d] + hi * theta * v0[i, d] + hi * hi * acc
            if geodetic_point(math.hypot(pos[0], pos[1]), pos[2])[1] <= end_alt[i]:
                first = g
                break
        first = max(first, 1)
        lo, hi_frac = (first - 1) / n_grid, first / n_grid
        for _ in range(n_bisect):
            mid = 0.5 * (lo + hi_frac)
            _position_at(mid, c, weights, quad_x, quad_w, r0, v0, hi, big_f, i, pos)
            if geodetic_point(math.hypot(pos[0], pos[1]), pos[2])[1] <= end_alt[i]:
                hi_frac = mid
            else:
                lo = mid
        out[i] = hi_frac
    return out


@njit(cache=True)
def guessed_drag(r0, v0, h, c, rho_last, alt_last, scale_height_m, bc, corotating):
    """The predictor's first guess for steps from r0, v0 (m, 3) of length h (m,), s: the
    two-body positions at the nodes c (s,) (m, s, 3), m, the last density rho_last (m,),
    kg/m^3, carried from its altitude alt_last (m,) to theirs by the scale height (m,), and
    the drag there (m, s, 3), m/s^2 (``bc`` (m,): Cd A / m)."""
    m, s = r0.shape[0], c.size
    positions = np.empty((m, s, 3))
    rho = np.empty((m, s))
    drag = np.empty((m, s, 3))
    for i in range(m):
        for j in range(s):
            x, y, z, vx, vy, vz = kepler_point(r0[i, 0], r0[i, 1], r0[i, 2], v0[i, 0], v0[i, 1], v0[i, 2], h[i] * c[j],
                                               MU_EARTH, 8)
            positions[i, j, 0], positions[i, j, 1], positions[i, j, 2] = x, y, z
            alt = geodetic_point(math.hypot(x, y), z)[1]
            rho[i, j] = rho_last[i] * math.exp(min(max((alt_last[i] - alt) / scale_height_m[i], -30.0), 30.0))
            wx, wy, wz = air_point(x, y, vx, vy, vz, corotating)
            drag[i, j, 0], drag[i, j, 1], drag[i, j, 2] = drag_point(wx, wy, wz, rho[i, j], bc[i])
    return positions, rho, drag


@njit(cache=True)
def drag_share(positions, velocities, rho, bc, corotating, scale_height_m, h, speed2):
    """The drag at the nodes (m, s, 3), m/s^2, in air of density ``rho`` (m, s), and the size of
    its terms in the Newton matrix, h^2 max |a_drag| / H + 2 h max |a_drag| / v (m,), with the
    scale heights (m, s), m, the steps h (m,), s, and the squared start speeds (m,), m^2/s^2."""
    m, s = positions.shape[0], positions.shape[1]
    drag = np.empty((m, s, 3))
    size = np.empty(m)
    for i in range(m):
        per_height = -np.inf
        largest = -np.inf
        for j in range(s):
            wx, wy, wz = air_point(positions[i, j, 0], positions[i, j, 1], velocities[i, j, 0], velocities[i, j, 1],
                                   velocities[i, j, 2], corotating)
            dx, dy, dz = drag_point(wx, wy, wz, rho[i, j], bc[i])
            drag[i, j, 0], drag[i, j, 1], drag[i, j, 2] = dx, dy, dz
            norm = math.sqrt(dx * dx + dy * dy + dz * dz)
            per_height = max(per_height, norm / scale_height_m[i, j])
            largest = max(largest, norm)
        size[i] = per_height * h[i] * h[i] + 2.0 * largest * h[i] / math.sqrt(speed2[i])
    return drag, size

