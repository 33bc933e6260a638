"""The allocator's compiled core: the bounded Gauss-Newton step and one period of the closed loop.

:class:`~idsice_core.models.allocation.Allocator` holds an allocation's context and calls these
kernels; the closed loop (:mod:`~idsice_core.models.closed_loop`) calls them for every control
period without returning to Python. Their arithmetic is described once, on the allocator's
methods (:meth:`~idsice_core.models.allocation.Allocator.step_towards`, ``track``); the loops
below spell out the 3 x 2n products that numpy did, in a fixed order, so that a result can
differ from the numpy code it replaced only in the last bits (the tests compare them).

Two tuples carry the context (built once per allocator, see ``Allocator.kernel_context``):

- ``ctx``: (reference, free_float, stuck_index, stuck_angle, lower, upper, max_travel,
  rate_limited, step, any_stuck, plain, damping_rel, max_step_rad, bias_pull, mid, half_width,
  tracking_tol2, floor2), the allocator's attributes of the same names;
- ``lctx``: (q w l, l, sail centres y, twist limits, node table, weight table, node counts,
  speed ratio, wall-to-gas temperature, sigma_n, sigma_t, two faces): the loads' inputs
  (:func:`idsice_core.models.loads.sail_loads_unchecked`), with the quadrature ladder as tables.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .loads import _loads_kernel


@njit(cache=True)
def solve_symmetric3(normal, rhs, damping_rel):
    """Solve (N + mu I) y = rhs for a symmetric 3 x 3 N, mu = damping_rel tr(N)/3 (Cramer's rule).

    Returns (False, _) when N vanishes (no free element has any authority) or is singular.
    """
    y = np.zeros(3)
    a, b, c = normal[0, 0], normal[0, 1], normal[0, 2]
    e, f, i = normal[1, 1], normal[1, 2], normal[2, 2]
    mu = damping_rel * (a + e + i) / 3.0
    if not mu > 0.0 and not a + e + i > 0.0:
        return False, y
    a, e, i = a + mu, e + mu, i + mu
    ca, cb, cc = e * i - f * f, c * f - b * i, b * f - c * e
    det = a * ca + b * cb + c * cc
    if det == 0.0:
        return False, y
    ce, cf, ci = a * i - c * c, b * c - a * f, a * e - b * b
    r0, r1, r2 = rhs[0], rhs[1], rhs[2]
    inv = 1.0 / det
    y[0] = (ca * r0 + cb * r1 + cc * r2) * inv
    y[1] = (cb * r0 + ce * r1 + cf * r2) * inv
    y[2] = (cc * r0 + cf * r1 + ci * r2) * inv
    return True, y


@njit(cache=True)
def _gram(j):
    """J J^T (3 x 3) of a 3 x m matrix."""
    out = np.zeros((3, 3))
    for r in range(3):
        for c in range(r, 3):
            acc = 0.0
            for e in range(j.shape[1]):
                acc += j[r, e] * j[c, e]
            out[r, c] = acc
            out[c, r] = acc
    return out


@njit(cache=True)
def _times(j, v):
    """J v (3,) of a 3 x m matrix and an m-vector."""
    out = np.zeros(3)
    for r in range(3):
        acc = 0.0
        for e in range(v.size):
            acc += j[r, e] * v[e]
        out[r] = acc
    return out


@njit(cache=True)
def _transpose_times(j, y):
    """J^T y (m,) of a 3 x m matrix and a 3-vector."""
    out = np.zeros(j.shape[1])
    for e in range(j.shape[1]):
        out[e] = j[0, e] * y[0] + j[1, e] * y[1] + j[2, e] * y[2]
    return out


@njit(cache=True)
def _max_abs(v):
    """max |v|, NaN if any entry is NaN (numpy's reduction)."""
    out = 0.0
    for x in v:
        a = abs(x)
        if a != a:
            return a
        if a > out:
            out = a
    return out


@njit(cache=True)
def _clip(v, lo, hi):
    """minimum(maximum(v, lo), hi), NaN kept."""
    out = v.copy()
    for e in range(v.size):
        x = out[e]
        if x < lo[e]:
            x = lo[e]
        if x > hi[e]:
            x = hi[e]
        out[e] = x
    return out


@njit(cache=True)
def bounds(previous, ctx):
    """The period's bounds: the angle limits, within the rated travel of ``previous`` when rate-limited."""
    lower, upper, max_travel, rate_limited = ctx[4], ctx[5], ctx[6], ctx[7]
    if not rate_limited:
        return lower, upper
    lo, hi = lower.copy(), upper.copy()
    for e in range(previous.size):
        a, b = previous[e] - max_travel, previous[e] + max_travel
        if not lo[e] >= a:
            lo[e] = a
        if not hi[e] <= b:
            hi[e] = b
    return lo, hi


@njit(cache=True)
def step_towards(deltas, jacobian, torque, target, lo, hi, pull, ctx):
    """One bounded Gauss-Newton step from ``deltas`` towards M = target (``Allocator.step_towards``)."""
    reference, free, stuck_index, stuck_angle = ctx[0], ctx[1], ctx[2], ctx[3]
    step, any_stuck, damping, max_step = ctx[8], ctx[9], ctx[11], ctx[12]
    n2 = deltas.size
    jf = jacobian.copy()
    if any_stuck:
        for r in range(3):
            for e in range(n2):
                jf[r, e] *= free[e]
    d0 = np.zeros(n2)
    rhs = target - torque
    if pull != 0.0:
        for e in range(n2):
            d0[e] = (reference[e] - deltas[e]) * pull
            if any_stuck:
                d0[e] *= free[e]
        rhs = rhs - _times(jf, d0)
    new = deltas + d0
    for _ in range(3):
        ok, y = solve_symmetric3(_gram(jf), rhs, damping)
        if not ok:
            break
        new = deltas + d0 + _transpose_times(jf, y)
        outside = False  # any angle beyond [lo, hi]; a NaN ends the passes, as numpy's max did
        for e in range(n2):
            below, above = lo[e] - new[e], new[e] - hi[e]
            if below != below or above != above:
                outside = False
                break
            outside = outside or below > 0.0 or above > 0.0
        if not outside:
            break
        # freeze the violators at their bound; the others absorb their share
        moved = np.zeros(n2)
        fixed_d0 = d0.copy()
        for e in range(n2):
            if new[e] < lo[e] or new[e] > hi[e]:
                fixed_d0[e] = min(max(new[e], lo[e]), hi[e]) - deltas[e]
                moved[e] = fixed_d0[e] - d0[e]
        rhs = rhs - _times(jf, moved)
        for e in range(n2):
            if new[e] < lo[e] or new[e] > hi[e]:
                for r in range(3):
                    jf[r, e] = 0.0
        d0 = fixed_d0
    new = _clip(new, lo, hi)
    largest = _max_abs(new - deltas)
    if largest > max_step:  # trust region: keep the linearisation meaningful
        new = deltas + (new - deltas) * (max_step / largest)
    if step:
        # round to the motor step (Motor.quantise), stepping back inside the bounds where rounding left them
        for e in range(n2):
            counts = np.rint(new[e] / step)
            q = counts * step if math.isfinite(counts) else new[e]
            if q > hi[e] + 1e-12:
                q -= step
            if q < lo[e] - 1e-12:
                q += step
            new[e] = q
    if any_stuck:
        for m in range(stuck_index.size):
            new[stuck_index[m]] = stuck_angle[m]
    return new


@njit(cache=True)
def pull_step(previous, jacobian, torque, target, ctx):
    """The closed loop's first step of a period, with the pull towards the operating point; a lean
    path for the usual case (no stuck element, rate limit or quantisation, and no angle bound
    within reach), else :func:`step_towards`."""
    reference, lower, upper, plain = ctx[0], ctx[4], ctx[5], ctx[10]
    damping, max_step, bias_pull, mid, half_width = ctx[11], ctx[12], ctx[13], ctx[14], ctx[15]
    if not plain:
        lo, hi = bounds(previous, ctx)
        return step_towards(previous, jacobian, torque, target, lo, hi, bias_pull, ctx)
    d0 = (reference - previous) * bias_pull
    ok, y = solve_symmetric3(_gram(jacobian), target - torque - _times(jacobian, d0), damping)
    step = d0 + _transpose_times(jacobian, y) if ok else d0
    largest = _max_abs(step)
    if largest > max_step:
        step = step * (max_step / largest)
    new = previous + step
    if _max_abs(new - mid) > half_width:
        return step_towards(previous, jacobian, torque, target, lower, upper, bias_pull, ctx)
    return new


@njit(cache=True)
def loads_at(deltas, r1, lctx):
    """(force, torque, force Jacobian, torque Jacobian) at ``deltas`` (``loads.sail_loads_unchecked``),
    on the quadrature rung of the largest twist (``loads.nodes_for_twist``)."""
    qwl, length, y, limits, nodes, weights, counts = lctx[0], lctx[1], lctx[2], lctx[3], lctx[4], lctx[5], lctx[6]
    twist = 0.0
    for i in range(y.size):
        t = abs(deltas[2 * i] - deltas[2 * i + 1])
        if t > twist or t != t:
            twist = t
        if t != t:
            break
    row = limits.size
    for m in range(limits.size):
        if twist <= limits[m]:
            row = m
            break
    n = counts[row]
    return _loads_kernel(deltas, r1, qwl, length, y, nodes[row, :n], weights[row, :n], lctx[7], lctx[8], lctx[9], lctx[10], lctx[11])


@njit(cache=True)
def _squared_miss(torque, target):
    d0, d1, d2 = torque[0] - target[0], torque[1] - target[1], torque[2] - target[2]
    return d0 * d0 + d1 * d1 + d2 * d2


@njit(cache=True)
def track(target, r1, previous, predicted_torque, predicted_jacobian, max_iterations, ctx, lctx):
    """One control period after the first (``Allocator.track`` with a prediction): (angles, force,
    torque, force Jacobian, torque Jacobian, loads evaluations, within the tracking tolerance)."""
    tracking_tol2, floor2 = ctx[16], ctx[17]
    deltas = pull_step(previous, predicted_jacobian, predicted_torque, target, ctx)
    force, torque, force_jac, torque_jac = loads_at(deltas, r1, lctx)
    iterations = 1
    error2 = _squared_miss(torque, target)
    command2 = target[0] * target[0] + target[1] * target[1] + target[2] * target[2]
    tol2 = tracking_tol2 * (floor2 if floor2 > command2 else command2)
    if error2 > tol2 and iterations < max_iterations:
        lo, hi = bounds(previous, ctx)
        while error2 > tol2 and iterations < max_iterations:
            trial = step_towards(deltas, torque_jac, torque, target, lo, hi, 0.0, ctx)
            t_force, t_torque, t_force_jac, t_torque_jac = loads_at(trial, r1, lctx)
            iterations += 1
            trial2 = _squared_miss(t_torque, target)
            if trial2 >= error2:
                break
            deltas, force, torque, force_jac, torque_jac, error2 = trial, t_force, t_torque, t_force_jac, t_torque_jac, trial2
    return deltas, force, torque, force_jac, torque_jac, iterations, error2 <= tol2
