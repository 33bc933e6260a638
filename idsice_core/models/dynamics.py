"""Attitude dynamics relative to the orbit frame: linearised (Eqs. 27, 29) and nonlinear.

Linear model
    A zeta'' + B zeta' + C zeta = M_b with zeta = [roll, pitch, yaw] (Eq. 27), in state-space
    form X' = D X + E U with X = [zeta, zeta'] and U = M_b (Eq. 29).

Nonlinear model (beyond the paper, physics.md section 5)
    J w' + w x (J w) = M_aero + M_g, with w the inertial body rate in S_b,
    w = w_r + w_orb, w_orb = L_bO [0, -omega0, 0] (the orbit frame turns about -y_o at the
    orbital rate on a circular orbit), M_g from Eq. (23) and M_aero from the actual element
    angles with the flow r1_b = L_bO [-1, 0, 0] following the current attitude.

Attitude representation
    The attitude of S_b relative to S_o is a unit quaternion q = [w, x, y, z] (scalar first)
    with ``dcm_from_quaternion(q) == L_bO`` (Eq. 12, the passive matrix, v_b = L_bO v_o).
    Its kinematics q' = 1/2 q (x) [0, w_r] (Hamilton product, w_r in S_b) have no
    singularity at any attitude; q is renormalised after every step. The 1-2-3 Euler angles
    are only derived from q, for output and for the LQR feedback, through
    :func:`idsice_core.models.coordinate_frames.euler_from_dcm`; they (and the Euler rates) are singular only
    at pitch = +-90 deg, far outside the attitude-control envelope.

The float-only helpers prefixed ``_`` serve the 1 Hz closed loop (one call per control
period); tests check them against the vectorised public functions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from numba import njit

from ..errors import (
    ConfigurationError,
    ControlDesignError,
    check_finite,
    check_positive,
)
from .coordinate_frames import dcm_body_from_orbit, euler_from_dcm
from .loads import gravity_gradient_torque


def check_inertia(inertia_kgm2) -> np.ndarray:
    """Validate principal moments [Jx, Jy, Jz], kg m^2: positive, and each at most the sum of
    the other two (the triangle inequalities every rigid body obeys)."""
    j = check_finite("inertia_kgm2", inertia_kgm2, error=ConfigurationError)
    if j.shape != (3,):
        raise ConfigurationError(f"inertia_kgm2 must be the 3 principal moments [Jx, Jy, Jz], got shape {j.shape}", parameter="inertia_kgm2")
    check_positive("inertia_kgm2", j, unit="kg m^2", error=ConfigurationError)
    total = float(j.sum())
    for axis, value in zip("xyz", j):
        if value > total - value + 1e-12 * total:
            raise ConfigurationError(
                f"inertia_kgm2 breaks the triangle inequality: J{axis} = {value:g} must not exceed the sum of the other two ({total - value:g}) kg m^2",
                parameter="inertia_kgm2",
            )
    return j


@dataclass(frozen=True)
class LinearModel:
    """Linearised attitude model about the orbit frame (Eqs. 27, 29).

    inertia_kgm2 (3,), orbital_rate_rad_s omega0; A, B, C (3, 3) of Eq. (27); D (6, 6) and
    E (6, 3) of Eq. (29).
    """

    inertia_kgm2: np.ndarray
    orbital_rate_rad_s: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray


def linear_model(inertia_kgm2, orbital_rate_rad_s: float) -> LinearModel:
    """Build Eq. (27) and its state-space form Eq. (29) (gravity gradient included, mu/R0^3 = omega0^2)."""
    jx, jy, jz = check_inertia(inertia_kgm2)
    w0 = float(check_finite("orbital_rate_rad_s", orbital_rate_rad_s, error=ControlDesignError))
    if w0 < 0:
        raise ControlDesignError(f"orbital_rate_rad_s must be in [0, inf) rad/s, got {w0:g}", parameter="orbital_rate_rad_s")
    a = np.diag([jx, jy, jz])
    h = (jx - jy + jz) * w0
    # Eq. (27)
    b = np.array([[0.0, 0.0, -h], [0.0, 0.0, 0.0], [h, 0.0, 0.0]])
    c = np.diag([4 * w0**2 * (jy - jz), 3 * w0**2 * (jx - jz), w0**2 * (jy - jx)])
    a_inv = np.diag(1.0 / np.array([jx, jy, jz]))
    # Eq. (29)
    d = np.block([[np.zeros((3, 3)), np.eye(3)], [-a_inv @ c, -a_inv @ b]])
    e = np.vstack([np.zeros((3, 3)), a_inv])
    return LinearModel(np.array([jx, jy, jz]), w0, a, b, c, d, e)


# --- quaternion kinematics ---------------------------------------------------------------


def quaternion_from_euler(roll, pitch, yaw) -> np.ndarray:
    """Unit quaternion [w, x, y, z] with dcm_from_quaternion(q) = Eq. (12) L_bO, shape (*, 4).

    For the passive convention L(p (x) q) = L(q) L(p), so the 1-2-3 sequence is
    q = q_x(roll) (x) q_y(pitch) (x) q_z(yaw).
    """
    phi, theta, psi = (0.5 * np.asarray(v, float) for v in (roll, pitch, yaw))
    cf, sf, ct, st, cp, sp = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    return np.stack(
        [
            cf * ct * cp - sf * st * sp,
            sf * ct * cp + cf * st * sp,
            cf * st * cp - sf * ct * sp,
            cf * ct * sp + sf * st * cp,
        ],
        axis=-1,
    )


def dcm_from_quaternion(q) -> np.ndarray:
    """Passive direction-cosine matrix L_bO of the unit quaternion q = [w, x, y, z], shape (*, 3, 3)."""
    q = np.asarray(q, float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        [w * w + x * x - y * y - z * z, 2 * (x * y + w * z), 2 * (x * z - w * y)],
        [2 * (x * y - w * z), w * w - x * x + y * y - z * z, 2 * (y * z + w * x)],
        [2 * (x * z + w * y), 2 * (y * z - w * x), w * w - x * x - y * y + z * z],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def euler_from_quaternion(q) -> np.ndarray:
    """1-2-3 Euler angles (roll, pitch, yaw), rad, shape (*, 3) (via frames.euler_from_dcm)."""
    return euler_from_dcm(dcm_from_quaternion(q))


def body_rate_from_euler_rates(euler_rad, euler_rates_rad_s) -> np.ndarray:
    """Relative body rate w_r (S_b relative to S_o, in S_b) from 1-2-3 Euler angle rates, rad/s.

    w_r = R3(yaw) R2(pitch) [roll', 0, 0] + R3(yaw) [0, pitch', 0] + [0, 0, yaw'].
    """
    _, theta, psi = np.moveaxis(np.asarray(euler_rad, float), -1, 0)
    dphi, dtheta, dpsi = np.moveaxis(np.asarray(euler_rates_rad_s, float), -1, 0)
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    return np.stack([cp * ct * dphi + sp * dtheta, -sp * ct * dphi + cp * dtheta, st * dphi + dpsi], axis=-1)


def euler_rates_from_body_rate(euler_rad, body_rate_rad_s) -> np.ndarray:
    """Inverse of :func:`body_rate_from_euler_rates` (singular at pitch = +-90 deg), rad/s."""
    _, theta, psi = np.moveaxis(np.asarray(euler_rad, float), -1, 0)
    wx, wy, wz = np.moveaxis(np.asarray(body_rate_rad_s, float), -1, 0)
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    dphi = (cp * wx - sp * wy) / ct
    return np.stack([dphi, sp * wx + cp * wy, wz - st * dphi], axis=-1)


def orbit_rate_body(dcm_bo, orbital_rate_rad_s) -> np.ndarray:
    """Angular velocity of S_o (inertial) expressed in S_b: L_bO [0, -omega0, 0], rad/s."""
    return -float(orbital_rate_rad_s) * np.asarray(dcm_bo)[..., :, 1]


@dataclass(frozen=True)
class AttitudeState:
    """Nonlinear attitude state: quaternion q (4,) of S_b relative to S_o, inertial body rate
    body_rate_rad_s (3,) in S_b."""

    quaternion: np.ndarray
    body_rate_rad_s: np.ndarray

    def as_vector(self) -> np.ndarray:
        return np.concatenate([self.quaternion, self.body_rate_rad_s])


def initial_state(euler_rad, euler_rates_rad_s, orbital_rate_rad_s: float) -> AttitudeState:
    """State from 1-2-3 Euler angles and Euler angle rates relative to S_o (Table 1 style)."""
    euler = check_finite("initial_euler_rad", euler_rad, error=ControlDesignError)
    rates = check_finite("initial_rates_rad_s", euler_rates_rad_s, error=ControlDesignError)
    for name, arr in (("initial_euler_rad", euler), ("initial_rates_rad_s", rates)):
        if arr.shape != (3,):
            raise ControlDesignError(f"{name} must have shape (3,), got {arr.shape}", parameter=name)
    if abs(euler[1]) >= math.radians(89.0):
        raise ControlDesignError(f"initial_euler_rad pitch must be in (-89, 89) deg, got {math.degrees(euler[1]):g}", parameter="initial_euler_rad")
    q = quaternion_from_euler(*euler)
    w_r = body_rate_from_euler_rates(euler, rates)
    w = w_r + orbit_rate_body(dcm_body_from_orbit(*euler), orbital_rate_rad_s)
    return AttitudeState(q, w)


TorqueFunction = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def nonlinear_derivative(
    t: float,
    y: np.ndarray,
    inertia_kgm2: np.ndarray,
    orbital_rate_rad_s: float,
    orbit_radius_m: float,
    control_torque: TorqueFunction,
) -> np.ndarray:
    """y' for y = [q (4), w (3)]: q' = q (x) [0, w_r]/2, J w' = M - w x J w with M = M_g (Eq. 23) + M_control.

    control_torque(t, dcm_bo, w) returns the aerodynamic (control) torque in S_b, N m.
    """
    q, w = y[:4], y[4:]
    dcm = dcm_from_quaternion(q / np.linalg.norm(q))
    w_r = w - orbit_rate_body(dcm, orbital_rate_rad_s)
    j = np.asarray(inertia_kgm2, float)
    torque = gravity_gradient_torque(j, dcm[:, 2], orbit_radius_m) + control_torque(t, dcm, w)
    dq = 0.5 * _quaternion_product_vector(q, w_r)
    dw = (torque - np.cross(w, j * w)) / j
    return np.concatenate([dq, dw])


def _quaternion_product_vector(q, v) -> np.ndarray:
    """Hamilton product q (x) [0, v]."""
    w, x, y, z = q
    a, b, c = v
    return np.array([-x * a - y * b - z * c, w * a + y * c - z * b, w * b + z * a - x * c, w * c + x * b - y * a])


@dataclass(frozen=True)
class NonlinearTrajectory:
    """Nonlinear attitude history: t_s (N,), quaternion (N, 4), body_rate_rad_s (N, 3),
    euler_rad (N, 3), euler_rates_rad_s (N, 3)."""

    t_s: np.ndarray
    quaternion: np.ndarray
    body_rate_rad_s: np.ndarray
    euler_rad: np.ndarray
    euler_rates_rad_s: np.ndarray


def integrate_nonlinear(
    state: AttitudeState,
    t_eval_s,
    inertia_kgm2,
    orbital_rate_rad_s: float,
    orbit_radius_m: float,
    control_torque: TorqueFunction,
    *,
    rtol: float = 1e-10,
    max_step_s: float = 10.0,
) -> NonlinearTrajectory:
    """Integrate the nonlinear model with an adaptive Runge-Kutta method (reference accuracy).

    control_torque(t, dcm_bo, w) -> N m in S_b is evaluated continuously (no hold).
    """
    t_eval = check_finite("t_eval_s", t_eval_s, error=ControlDesignError)
    j = check_inertia(inertia_kgm2)
    from scipy.integrate import solve_ivp  # here: slow to import, and a sweep may never need it

    sol = solve_ivp(
        nonlinear_derivative, (float(t_eval[0]), float(t_eval[-1])), state.as_vector(), t_eval=t_eval,
        args=(j, orbital_rate_rad_s, orbit_radius_m, control_torque), rtol=rtol, atol=1e-14, max_step=max_step_s, method="DOP853",
    )
    if not sol.success:
        raise ControlDesignError(f"nonlinear attitude integration failed: {sol.message}", parameter="duration_s")
    q = sol.y[:4].T / np.linalg.norm(sol.y[:4].T, axis=1, keepdims=True)
    w = sol.y[4:].T
    return trajectory_from_states(sol.t, q, w, orbital_rate_rad_s)


def trajectory_from_states(t_s, quaternion, body_rate_rad_s, orbital_rate_rad_s: float) -> NonlinearTrajectory:
    """Derive Euler angles and Euler rates from quaternion and inertial body-rate histories."""
    dcm = dcm_from_quaternion(quaternion)
    euler = euler_from_dcm(dcm)
    w_r = body_rate_rad_s - orbit_rate_body(dcm, orbital_rate_rad_s)
    return NonlinearTrajectory(np.asarray(t_s, float), quaternion, body_rate_rad_s, euler, euler_rates_from_body_rate(euler, w_r))


# --- float-only path for the 1 Hz closed loop -----------------------------------------------


def gravity_gradient_tensor(inertia_kgm2, orbit_radius_m: float) -> np.ndarray:
    """T (3, 3, 3) with M_g[c] = sum_ij T[c, i, j] k_i k_j, identified from Eq. (23).

    Eq. (23) is quadratic in the nadir vector k, so polarisation of
    :func:`idsice_core.models.loads.gravity_gradient_torque` gives its coefficients exactly; the
    closed loop evaluates the quadratic form with floats instead of calling it per stage.
    """
    basis = np.eye(3)
    single = gravity_gradient_torque(inertia_kgm2, basis, orbit_radius_m)  # (3 k, 3 c)
    t = np.zeros((3, 3, 3))
    for i in range(3):
        t[:, i, i] = single[i]
        for j in range(i + 1, 3):
            pair = gravity_gradient_torque(inertia_kgm2, basis[i] + basis[j], orbit_radius_m)
            t[:, i, j] = t[:, j, i] = 0.5 * (pair - single[i] - single[j])
    return t


def _gg_coefficients(tensor: np.ndarray) -> tuple[float, float, float]:
    """(a, b, c) with M_g = (a ky kz, b kz kx, c kx ky): the quadratic form of a principal-axis inertia."""
    return (float(2 * tensor[0, 1, 2]), float(2 * tensor[1, 0, 2]), float(2 * tensor[2, 0, 1]))


@njit(cache=True)
def _derivative_floats(qw, qx, qy, qz, wx, wy, wz, mx, my, mz, jx, jy, jz, w0, gg):
    """(q', w') as 7 floats for the held control torque (mx, my, mz) plus Eq. (23).

    gg = (a, b, c) from :func:`_gg_coefficients`. The quaternion is taken as unit.
    """
    ga, gb, gc = gg
    # columns 2 and 3 of L_bO (dcm_from_quaternion): w_orb = -w0 L[:, 1], nadir k = L[:, 2]
    l01, l11, l21 = 2 * (qx * qy + qw * qz), qw * qw - qx * qx + qy * qy - qz * qz, 2 * (qy * qz - qw * qx)
    kx, ky, kz = 2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), qw * qw - qx * qx - qy * qy + qz * qz
    rx, ry, rz = wx + w0 * l01, wy + w0 * l11, wz + w0 * l21
    return (
        0.5 * (-qx * rx - qy * ry - qz * rz),
        0.5 * (qw * rx + qy * rz - qz * ry),
        0.5 * (qw * ry + qz * rx - qx * rz),
        0.5 * (qw * rz + qx * ry - qy * rx),
        (mx + ga * ky * kz - (jz - jy) * wy * wz) / jx,
        (my + gb * kz * kx - (jx - jz) * wz * wx) / jy,
        (mz + gc * kx * ky - (jy - jx) * wx * wy) / jz,
    )


@njit(cache=True)
def _midpoint_step_floats(state, torque, dt, jx, jy, jz, w0, gg):
    """One explicit-midpoint (2nd-order Runge-Kutta) step of the rigid body, control torque held.

    With |w| dt ~ 1e-3 rad per 1 s period the local error is ~1e-9 of the state, far below
    the controller's and the allocator's effects; the tests compare it with DOP853.
    state = (qw, qx, qy, qz, wx, wy, wz); returns the next state, quaternion renormalised.
    """
    mx, my, mz = torque
    qw, qx, qy, qz, wx, wy, wz = state
    a = _derivative_floats(qw, qx, qy, qz, wx, wy, wz, mx, my, mz, jx, jy, jz, w0, gg)
    h = 0.5 * dt
    b = _derivative_floats(
        qw + h * a[0], qx + h * a[1], qy + h * a[2], qz + h * a[3], wx + h * a[4], wy + h * a[5], wz + h * a[6],
        mx, my, mz, jx, jy, jz, w0, gg,
    )
    qw, qx, qy, qz = qw + dt * b[0], qx + dt * b[1], qy + dt * b[2], qz + dt * b[3]
    inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return (qw * inv, qx * inv, qy * inv, qz * inv, wx + dt * b[4], wy + dt * b[5], wz + dt * b[6])
