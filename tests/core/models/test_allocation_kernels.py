"""The compiled allocator (models/allocation_kernels.py) against the numpy formulation it replaced,
and its loads against sail_loads.

The reference below is the bounded Gauss-Newton step as it was written with numpy before it
was compiled (Allocator.step_towards up to 2026-12-25): the kernel spells out the same products
in loops, so the two agree to rounding. Each context is one the closed loop meets: all elements
free, a stuck element, a rate limit, a quantising motor.
"""

from __future__ import annotations

import numpy as np
import pytest

from idsice_core.models import allocation as al
from idsice_core.models import allocation_kernels as kernels
from idsice_core.models.aero import FlowCondition
from idsice_core.models.geometry import Configuration
from idsice_core.models.loads import sail_loads
from idsice_core.models.motor import Motor

FLOW_500KM = FlowCondition(dynamic_pressure_Pa=1.1685876838520009e-05, speed_ratio=7.379243531210757, wall_to_gas_temperature=0.31804359705289437)
CONTEXTS = {
    "free": {},
    "stuck": {"failed": (al.StuckElement(1, 2, 1.2),)},
    "rate-limited": {"motor": Motor(rated_speed_rpm=0.5)},
    "quantised": {"motor": Motor(step_deg=0.9)},
}


def numpy_solve_symmetric3(normal, rhs, damping_rel):
    """(N + mu I) y = rhs by Cramer's rule, mu = damping_rel tr(N) / 3 (the reference's solve).

    By the cofactors, as the allocator always did: a column-frozen Jacobian leaves N nearly
    singular, and another elimination order (LU) then moves y far beyond rounding."""
    (a, b, c), (_, e, f), (_, _, i) = normal.tolist()
    mu = damping_rel * (a + e + i) / 3.0
    if not mu > 0.0 and not a + e + i > 0.0:
        return None
    a, e, i = a + mu, e + mu, i + mu
    ca, cb, cc = e * i - f * f, c * f - b * i, b * f - c * e
    det = a * ca + b * cb + c * cc
    if det == 0.0:
        return None
    ce, cf, ci = a * i - c * c, b * c - a * f, a * e - b * b
    return np.array([ca * rhs[0] + cb * rhs[1] + cc * rhs[2], cb * rhs[0] + ce * rhs[1] + cf * rhs[2],
                     cc * rhs[0] + cf * rhs[1] + ci * rhs[2]]) / det


def numpy_step_towards(allocator, deltas, jacobian, torque, target, lo, hi, pull):
    """The numpy formulation of Allocator.step_towards (the reference)."""
    damping = allocator.settings.damping_rel
    if allocator.any_stuck:
        jacobian = jacobian * allocator.free_float
    if pull:
        d0 = (allocator.reference - deltas) * pull
        if allocator.any_stuck:
            d0 *= allocator.free_float
        rhs = target - torque - jacobian @ d0
    else:
        d0 = 0.0
        rhs = target - torque
    jf, new = jacobian, deltas + d0
    for _ in range(3):
        y = numpy_solve_symmetric3(jf @ jf.T, rhs, damping)
        if y is None:
            break
        new = deltas + d0 + jf.T @ y
        if not np.maximum(lo - new, new - hi).max() > 0.0:
            break
        fixed = (new < lo) | (new > hi)
        d_fixed = np.where(fixed, np.clip(new, lo, hi) - deltas, d0)
        rhs = rhs - jf @ (np.where(fixed, d_fixed, 0.0) - np.where(fixed, d0, 0.0))
        d0, jf = d_fixed, jf * ~fixed
    new = np.clip(new, lo, hi)
    largest = float(np.abs(new - deltas).max())
    if largest > allocator.settings.max_step_rad:
        new = deltas + (new - deltas) * (allocator.settings.max_step_rad / largest)
    if allocator.step:
        q = allocator.motor.quantise(new)
        q = np.where(q > hi + 1e-12, q - allocator.step, q)
        new = np.where(q < lo - 1e-12, q + allocator.step, q)
    if allocator.any_stuck:
        new[allocator.stuck_index] = allocator.stuck_angle
    return new


def _draws(rng, count, n2):
    for _ in range(count):
        deltas = np.pi / 2 + rng.normal(0.0, 0.3, n2)
        yield (deltas, rng.normal(0.0, 1e-5, (3, n2)), rng.normal(0.0, 1e-6, 3), rng.normal(0.0, 3e-6, 3),
               float(rng.choice([0.0, 0.2, 1.0])))


@pytest.mark.parametrize("name", CONTEXTS)
def test_the_compiled_step_is_the_numpy_step(name):
    allocator = al.Allocator(Configuration(), FLOW_500KM, **CONTEXTS[name])
    rng = np.random.default_rng(7)
    worst, moved = 0.0, 0
    for deltas, jacobian, torque, target, pull in _draws(rng, 300, allocator.config.n_elements):
        lo, hi = allocator.bounds(deltas)
        got = allocator.step_towards(deltas, jacobian, torque, target, lo, hi, pull)
        want = numpy_step_towards(allocator, deltas, jacobian, torque, target, lo, hi, pull)
        worst = max(worst, float(np.abs(got - want).max()))
        moved += bool(np.abs(want - deltas).max() > 1e-3)
    assert moved > 100  # the draws exercise the step, not a no-op
    # rounding, amplified where all but one element are frozen at a bound: the damped normal
    # matrix of the rank-one Jacobian left (damping 1e-8) multiplies it by ~1e8 (3e-8 rad seen)
    assert worst < 1e-6


@pytest.mark.parametrize("twist", [0.0, 0.7, 1.5, 3.5, 5.0])
def test_the_compiled_loads_are_sail_loads(twist):
    """loads_at picks the quadrature rung of the largest twist (nodes_for_twist), as sail_loads does."""
    allocator = al.Allocator(Configuration(), FLOW_500KM)
    deltas = np.tile([np.pi / 2 + twist / 2, np.pi / 2 - twist / 2], 4)
    flow = np.array([-0.96, 0.2, np.sqrt(1 - 0.96**2 - 0.04)])
    force, torque, force_jac, torque_jac = kernels.loads_at(deltas, flow, allocator.loads_context)
    reference = sail_loads(allocator.config, deltas, flow, FLOW_500KM)
    for got, want in ((force, reference.force_N), (torque, reference.torque_Nm), (force_jac, reference.force_jacobian),
                      (torque_jac, reference.torque_jacobian)):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13 * float(np.abs(want).max()))
