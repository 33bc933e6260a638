"""The closed loop of :func:`idsice_core.models.attitude.simulate_attitude`, compiled.

One control period: the Euler angles and the flow from the attitude (Eq. 31's state), the LQR
command u = -G x, the allocation (:func:`idsice_core.models.allocation_kernels.track`), and the
rigid body under the held torque (:func:`idsice_core.models.dynamics._midpoint_step_floats`,
in substeps when the body turns fast). :func:`run_periods` runs every period after the first
without returning to Python: the first is solved outright by the allocator (``Allocator.solve``),
and it is the Python caller's, through the same :func:`observe` and :func:`advance`.

The Table 1 case (3000 periods) takes 14.6 ms in all, against 153 ms with the periods as a
Python loop over the allocator's numpy methods (bench/bench_attitude.py, one run each, 2026-12-25).
The numbers are that loop's to rounding: the Table 1 run agrees to 5e-14 relative, and the
allocator's step agrees with its numpy formulation (tests/core/models/test_allocation_kernels.py).
A loop whose allocation rides a rate or angle bound can grow such differences (a rate-limited
motor at 0.05 rpm: 1e-3 in the energy), since each period's choice of the bound elements is
discrete; a loop that has lost the attitude and tumbles is chaotic, and any rounding changes its
path.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .allocation_kernels import loads_at, track
from .dynamics import _midpoint_step_floats

#: Largest turn of the body in one rigid-body (midpoint) step, rad: a control period in which
#: it turns further (its rate, and the spin-up by the held torque and the gravity gradient) is
#: split into equal substeps. The explicit midpoint rule
#: is accurate for small turns per step and diverges for turns of order 1 rad (a 155 s control
#: period on Table 1 gave NaN).
MAX_TURN_PER_STEP_RAD = 0.02
#: Rigid-body steps allowed in one run (a work budget, ~1 s): a loop that has lost the
#: attitude and tumbles ever faster stops with a NumericalError when it is used up.
MAX_SUBSTEPS_PER_RUN = 200_000

#: Status codes of :func:`observe`, :func:`advance` and :func:`run_periods`.
RUNNING, NOT_FINITE, PITCH_SINGULAR, BUDGET_USED = 0, 1, 2, 3


@njit(cache=True)
def observe(state, w0, gain):
    """(status, x, u, r1_b, pitch) at the attitude ``state`` = (qw, qx, qy, qz, wx, wy, wz).

    x (6,): roll, pitch, yaw and their rates (frames.euler_from_dcm and
    dynamics.euler_rates_from_body_rate on floats); u (3,) = -gain x, N m; r1_b (3,): the flow
    direction L_bO [-1, 0, 0]. status NOT_FINITE or PITCH_SINGULAR (pitch = +-90 deg, where the
    Euler-angle feedback of Eq. (31) is singular) stops the run.
    """
    qw, qx, qy, qz, wx, wy, wz = state
    x, u, r1 = np.zeros(6), np.zeros(3), np.zeros(3)
    if not math.isfinite(qw + qx + qy + qz + wx + wy + wz):  # else NaN would pass for pitch = 90 deg below
        return NOT_FINITE, x, u, r1, 0.0
    # L_bO entries (dynamics.dcm_from_quaternion) needed for the Euler angles, the flow and w_orb
    l00 = qw * qw + qx * qx - qy * qy - qz * qz
    l10 = 2 * (qx * qy - qw * qz)
    l20 = 2 * (qx * qz + qw * qy)
    l01 = 2 * (qx * qy + qw * qz)
    l11 = qw * qw - qx * qx + qy * qy - qz * qz
    l21 = 2 * (qy * qz - qw * qx)
    l22 = qw * qw - qx * qx - qy * qy + qz * qz
    roll, pitch, yaw = math.atan2(-l21, l22), math.asin(max(-1.0, min(1.0, l20))), math.atan2(-l10, l00)
    rx, ry, rz = wx + w0 * l01, wy + w0 * l11, wz + w0 * l21
    cp, sp, ct, st = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    if ct < 1e-6:
        return PITCH_SINGULAR, x, u, r1, pitch
    droll = (cp * rx - sp * ry) / ct
    x[0], x[1], x[2], x[3], x[4], x[5] = roll, pitch, yaw, droll, sp * rx + cp * ry, rz - st * droll
    for i in range(3):
        u[i] = -(gain[i, 0] * x[0] + gain[i, 1] * x[1] + gain[i, 2] * x[2] + gain[i, 3] * x[3] + gain[i, 4] * x[4] + gain[i, 5] * x[5])
    r1[0], r1[1], r1[2] = -l00, -l10, -l20
    return RUNNING, x, u, r1, pitch


@njit(cache=True)
def advance(state, torque, period, jx, jy, jz, w0, gg, j_min, spin_gg, substeps, max_turn, max_substeps):
    """(status, state, substeps, turn): the body over one period under the held ``torque``.

    The period is split so that no substep turns the body by more than ``max_turn`` (rad;
    MAX_TURN_PER_STEP_RAD): its turn is bounded by the rate now plus what the torque and the
    gravity gradient (at most ``spin_gg``) add. status BUDGET_USED when the run's substeps pass
    ``max_substeps`` (MAX_SUBSTEPS_PER_RUN). Both are arguments, read by the caller at each run.
    """
    wx, wy, wz = state[4], state[5], state[6]
    t0, t1, t2 = torque[0], torque[1], torque[2]
    spin = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2) / j_min + spin_gg
    turn = math.sqrt(wx * wx + wy * wy + wz * wz) * period + 0.5 * spin * period * period
    parts = 1 if turn <= max_turn else int(math.ceil(min(turn / max_turn, max_substeps + 1.0)))
    substeps += parts
    if substeps > max_substeps:
        return BUDGET_USED, state, substeps, turn
    held = (t0, t1, t2)
    for _ in range(parts):
        state = _midpoint_step_floats(state, held, period / parts, jx, jy, jz, w0, gg)
    return RUNNING, state, substeps, turn


@njit(cache=True)
def run_periods(k_start, steps, state, deltas, predicted_torque, predicted_jacobian, gains, period, w0, jx, jy, jz, gg,
                j_min, spin_gg, max_turn, max_substeps, max_iterations, ctx, lctx, x_out, u_out, m_out, f_out, r_out, d_out,
                counters):
    """Periods k_start..steps of the loop, written to row k of the ``*_out`` histories; the last
    (k = steps) holds the angles at the final attitude. ``predicted_*``: the loads of period
    k_start - 1 at its angles ``deltas``. counters: [loads evaluations, tracked periods, substeps].

    Returns (status, k, value): RUNNING when every period ran, else the status of the period k
    that stopped, with the pitch (PITCH_SINGULAR) or the turn per period (BUDGET_USED).
    """
    for k in range(k_start, steps + 1):
        status, x, u, r1, pitch = observe(state, w0, gains[k])
        if status != RUNNING:
            return status, k, pitch
        if k < steps:
            deltas, force, torque, _, torque_jac, n_iter, ok = track(u, r1, deltas, predicted_torque, predicted_jacobian,
                                                                     max_iterations, ctx, lctx)
            counters[0] += n_iter
            counters[1] += ok
            predicted_torque, predicted_jacobian = torque, torque_jac
        else:
            force, torque, _, _ = loads_at(deltas, r1, lctx)
        x_out[k], u_out[k], m_out[k], f_out[k], r_out[k], d_out[k] = x, u, torque, force, r1, deltas
        if k < steps:
            status, state, counters[2], turn = advance(state, torque, period, jx, jy, jz, w0, gg, j_min, spin_gg, counters[2],
                                                       max_turn, max_substeps)
            if status != RUNNING:
                return status, k, turn
    return RUNNING, steps, 0.0
