"""The Cowell step's compiled passes (numba, ``cache=True``), one call each between the propagator's
NRLMSIS calls: the predictor's start and its iterations, the corrector's sweeps, the refreshed
Newton matrices and the step sizes. They call the row kernels of :mod:`.kernels` (their
arithmetic, and its measured effect on the results, in that module's docstring); the tests
compare them with those kernels in a Python loop (``tests/core/models/test_orbit_kernels.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ...constants import MU_EARTH
from .forces import gravity_point
from .kernels import corrector_iterations, drag_share, guessed_drag, newton_matrices, node_density, predictor_iterations


@njit(cache=True)
def predictor_start(r0, v0, t0, h, c, abar, a, rho_last, alt_last, scale_height_m, bc, corotating, include_j2):
    """The predictor's start for steps from r0, v0 (m, 3) at t0 of length h (m,): the forces of
    :func:`guessed_drag`'s two-body arcs (gravity + the guessed drag) at the nodes, and the nodes
    they give, :class:`.collocation._Nodes`' arrays (times t, base, F, positions, velocities);
    the guessed drag (m, s, 3) and the simplified-Newton matrices (m, 3s, 3s) before inversion
    (:func:`newton_matrices` with the guessed density, the radial vertical and the last scale height)."""
    m, s = r0.shape[0], c.size
    kepler, rho, drag = guessed_drag(r0, v0, h, c, rho_last, alt_last, scale_height_m, bc, corotating)
    t = np.empty((m, s))
    base = np.empty((m, s, 3))
    big_f = np.empty((m, s, 3))
    positions = np.empty((m, s, 3))
    velocities = np.empty((m, s, 3))
    up = np.empty((m, s, 3))
    heights = np.empty((m, s))
    for i in range(m):
        for j in range(s):
            gx, gy, gz = gravity_point(kepler[i, j, 0], kepler[i, j, 1], kepler[i, j, 2], include_j2)
            big_f[i, j, 0], big_f[i, j, 1], big_f[i, j, 2] = gx + drag[i, j, 0], gy + drag[i, j, 1], gz + drag[i, j, 2]
            t[i, j] = t0[i] + h[i] * c[j]
            hc = h[i] * c[j]
            for d in range(3):
                base[i, j, d] = r0[i, d] + hc * v0[i, d]
            heights[i, j] = scale_height_m[i]
        hh = h[i] * h[i]
        for j in range(s):
            for d in range(3):
                sa = 0.0
                sv = 0.0
                for k in range(s):
                    sa += abar[j, k] * big_f[i, k, d]
                    sv += a[j, k] * big_f[i, k, d]
                positions[i, j, d] = base[i, j, d] + hh * sa
                velocities[i, j, d] = v0[i, d] + h[i] * sv
            x, y, z = positions[i, j, 0], positions[i, j, 1], positions[i, j, 2]
            norm = math.sqrt(x * x + y * y + z * z)
            up[i, j, 0], up[i, j, 1], up[i, j, 2] = x / norm, y / norm, z / norm
    mat = newton_matrices(h, positions, velocities, rho, drag, up, heights, bc, corotating, abar, a)
    return t, base, big_f, positions, velocities, drag, mat


@njit(cache=True)
def predictor_loop(positions, velocities, big_f, newton, pivots, h, abar, a, drag_guess, include_j2, rn, ok, tolerance, max_iterations):
    """The predictor's iterations (:func:`predictor_iterations`) until no step moves by more than
    ``tolerance`` or ``max_iterations`` are done; each step stops once its nodes settle."""
    todo = np.arange(positions.shape[0])
    for _ in range(max_iterations):
        going = predictor_iterations(todo, positions, velocities, big_f, newton, pivots, h, abar, a, drag_guess, include_j2, rn,
                                     ok, tolerance)
        if not going.any():
            break
        todo = todo[going]


@njit(cache=True)
def corrector_sweeps(todo, iterations, positions, velocities, big_f, newton, pivots, h, abar, a, r_ref, up, alt_ref, log_rho, stencil_m,
                     refresh_m, live, bc, include_j2, corotating, rn, ok, converged, divergence_fraction, rtol, alt):
    """Up to ``iterations`` iterations of the corrector for the steps ``todo``: the density at the
    nodes from their stencil (:func:`node_density`, the altitudes into ``alt`` (m, s)), then
    :func:`corrector_iterations`. Stops early when no step iterates on, or when a ``live`` step's
    nodes left its stencil: then, before that iteration's corrector, it returns the steps, their
    density and altitudes and which are stale, for the caller to evaluate afresh. Returns (todo,
    iterations done, rho, alt of todo, stale (or None's stand-in: an empty array), finished)."""
    for it in range(iterations):
        rho, alt_todo, stale = node_density(todo, positions, r_ref, up, alt_ref, log_rho, stencil_m, refresh_m, live)
        if stale.any():
            return todo, it, rho, alt_todo, stale, False
        for k in range(todo.size):
            for j in range(alt.shape[1]):
                alt[todo[k], j] = alt_todo[k, j]
        going = corrector_iterations(todo, positions, velocities, big_f, newton, pivots, h, abar, a, rho, bc, include_j2,
                                     corotating, rn, ok, converged, divergence_fraction, rtol)
        if not going.any():
            return todo[:0], it + 1, rho, alt_todo, stale, True
        todo = todo[going]
    return todo, iterations, np.empty((0, alt.shape[1])), np.empty((0, alt.shape[1])), np.zeros(0, np.bool_), True


@njit(cache=True)
def _nan_min(x, y):
    """np.minimum of two floats (NaN if either is)."""
    if x != x or y != y:
        return math.nan
    return x if x < y else y


@njit(cache=True)
def step_sizes(act, r, v, t, rho_last, bc, up_last, alt_last, scale_height_m, h_cap, t_max, steps_per_revolution,
               drag_step_fraction, plunge_alt_m, plunge_fraction, scale_height_fraction):
    """The trial steps of the cases ``act`` (m,): their start states r0, v0 (m, 3), t0; the start
    radius rn, m, squared speed speed2, m^2/s^2, 1/a = 2/rn - v^2/mu, 1/m, and the osculating
    period, s (NaN where 1/a <= 0: unbound); and the step h, s (the propagator's ``_step_size``:
    the smallest of period / steps_per_revolution, drag_step_fraction v / |a_drag|, the time
    to cross the fraction of a scale height (plunge_fraction below plunge_alt_m) at the last
    |dh/dt| where there is drag, the cap h_cap and the time left), in numpy's order of operations."""
    m = act.size
    r0, v0, t0 = np.empty((m, 3)), np.empty((m, 3)), np.empty(m)
    rn, speed2, inv_a, period, h = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for i in range(m):
        k = act[i]
        for d in range(3):
            r0[i, d], v0[i, d] = r[k, d], v[k, d]
        t0[i] = t[k]
        rn[i] = math.sqrt(r0[i, 0] * r0[i, 0] + r0[i, 1] * r0[i, 1] + r0[i, 2] * r0[i, 2])
        speed2[i] = v0[i, 0] * v0[i, 0] + v0[i, 1] * v0[i, 1] + v0[i, 2] * v0[i, 2]
        inv_a[i] = 2.0 / rn[i] - speed2[i] / MU_EARTH
        period[i] = 2.0 * math.pi * math.sqrt(inv_a[i] ** -3.0 / MU_EARTH) if inv_a[i] > 0.0 else math.nan
        speed = math.sqrt(speed2[i])
        a_drag = 0.5 * rho_last[k] * bc[k] * speed2[i]
        hdot = abs(up_last[k, 0] * v0[i, 0] + up_last[k, 1] * v0[i, 1] + up_last[k, 2] * v0[i, 2])
        fraction = plunge_fraction if alt_last[k] < plunge_alt_m else scale_height_fraction
        by_drag = drag_step_fraction * speed / (math.nan if a_drag != a_drag else max(a_drag, 1e-300))
        by_height = fraction * scale_height_m[k] / (math.nan if hdot != hdot else max(hdot, 1e-300)) if bc[k] > 0.0 else math.inf
        step = _nan_min(period[i] / steps_per_revolution, by_drag)
        step = _nan_min(_nan_min(step, by_height), h_cap[k])
        h[i] = _nan_min(step, t_max[k] - t0[i])
    return r0, v0, t0, rn, speed2, inv_a, period, h


@njit(cache=True)
def refreshed_newton_matrices(positions, velocities, r_ref, up, alt_ref, log_rho, stencil_m, bc, corotating, h, speed2, abar, a,
                              share):
    """The steps (g,) whose drag terms in the Newton matrix (:func:`drag_share`, with the density
    at the nodes from their stencil and its scale height 1 / max(d log(rho) / dh, 1e-9)) exceed
    ``share``, and their Newton matrices with the evaluated drag (g, 3s, 3s), before inversion."""
    m, s = positions.shape[0], positions.shape[1]
    rho = node_density(np.arange(m), positions, r_ref, up, alt_ref, log_rho, stencil_m, 0.0, np.zeros(m, np.bool_))[0]
    scale = np.empty((m, s))
    for i in range(m):
        for j in range(s):
            slope = (log_rho[i, j, 0] - log_rho[i, j, 2]) / (2.0 * stencil_m)
            scale[i, j] = 1.0 / (slope if slope != slope else max(slope, 1e-9))
    drag, size = drag_share(positions, velocities, rho, bc, corotating, scale, h, speed2)
    g = np.flatnonzero(size > share)
    return g, newton_matrices(h[g], positions[g], velocities[g], rho[g], drag[g], up[g], scale[g], bc[g], corotating, abar, a)
