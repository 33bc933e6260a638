"""Control-torque authority of the sails: Eq. (38), the numerical maximum per axis, Fig. 14.

All torques are for the nominal attitude (S_b aligned with S_o, flow along -x_b).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import ConfigurationError, check_positive
from .aero import FlowCondition, SurfaceModel, face_pressures
from .geometry import Configuration
from .loads import sail_loads_unchecked

_FLOW_NOMINAL = np.array([-1.0, 0.0, 0.0])


def yaw_lever_arm_m(config: Configuration) -> float:
    """Sum of |y| of the sails on one side, m: a + 2w for n = 4 (Eq. 38's lever arm).

    In general sum_{k=1}^{n/2} (a/2 + (k - 1/2) w) = n a / 4 + n^2 w / 8.
    """
    n, a, w = config.n_sails, config.cubesat_edge_m, config.sail_width_m
    return n * a / 4 + n * n * w / 8


def max_yaw_torque_eq38(config: Configuration, flow: FlowCondition, surface: SurfaceModel = SurfaceModel()) -> float:
    """Largest yaw torque, N m, Eq. (38): M_max = w l (a + 2 w)(pn - pt) for n = 4.

    The sails on one side are face-on (pn at alpha = 90 deg) and those on the other
    edge-on (pt at alpha = 0). With ``surface.faces == "two"`` the edge-on sails carry
    shear on both faces, 2 pt (physics.md section 9). For other n the lever arm
    generalises as in :func:`yaw_lever_arm_m`.
    """
    pn, _ = face_pressures(1.0, flow.speed_ratio, flow.wall_to_gas_temperature, surface)
    _, pt = face_pressures(0.0, flow.speed_ratio, flow.wall_to_gas_temperature, surface)
    shear_faces = 2.0 if surface.faces == "two" else 1.0
    q = flow.dynamic_pressure_Pa
    # Eq. (38)
    return float(config.sail_width_m * config.sail_length_m * yaw_lever_arm_m(config) * q * (pn - shear_faces * pt))


def _starts(config: Configuration, axis: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Starting points for the torque maximisation on one axis."""
    n = config.n_sails
    half = np.pi / 2
    left = np.arange(n) < n // 2
    yaw = np.repeat(np.where(left, 0.0, half), 2)  # Eq. (38) configuration
    twist = np.tile([half / 2, -half / 2], n)  # roll: twist every sail
    pitch = np.tile([half / 2, 0.0], n)
    base = [yaw, twist, pitch][axis]
    return [base, -base + 0.0, *rng.uniform(-np.pi, np.pi, size=(4, 2 * n))]


def max_torque_numerical(config: Configuration, flow: FlowCondition, surface: SurfaceModel = SurfaceModel(), *, seed: int = 0) -> np.ndarray:
    """Largest |M| reachable on each body axis, N m, shape (3,), from the loads model.

    Remembered for the last 64 designs (the inputs are frozen values): an LQR weight or the
    frame's gas moves neither the geometry nor the flow of the torque search (~15-30 ms), and
    the attitude, the sizing and Fig. 14 ask for the same ones.
    """
    return np.array(_max_torque(config, flow, surface, seed))


@lru_cache(maxsize=64)
def _max_torque(config: Configuration, flow: FlowCondition, surface: SurfaceModel, seed: int) -> tuple[float, float, float]:
    """:func:`max_torque_numerical`, computed.

    Maximises each torque component over the 2n element angles (bounded to [-pi, pi]) with
    L-BFGS-B on the analytic Jacobian, from the Eq. (38) configuration, its mirror and a
    few seeded random starts; by the left/right mirror symmetry max M = -min M.
    """
    rng = np.random.default_rng(seed)
    scale = max(flow.dynamic_pressure_Pa * config.total_sail_area_m2 * config.frame_width_m, 1e-300)
    bounds = [(-np.pi, np.pi)] * config.n_elements
    best = np.zeros(3)
    from scipy.optimize import minimize  # here: scipy.optimize is slow to import, and a sweep may never need it

    for axis in range(3):
        def objective(deltas, axis=axis):
            loads = sail_loads_unchecked(config, deltas, _FLOW_NOMINAL, flow, surface)
            return -loads.torque_Nm[axis] / scale, -loads.torque_jacobian[axis] / scale

        for start in _starts(config, axis, rng):
            res = minimize(objective, start, jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter": 200, "gtol": 1e-10})
            best[axis] = max(best[axis], -res.fun * scale)
    return tuple(float(v) for v in best)


@dataclass(frozen=True)
class TorqueScaleCurve:
    """Maximum torque against sail scale (Fig. 14).

    scales: area multipliers on the given design; area_m2: total sail area n l w;
    max_torque_Nm (k, 3): numerical maximum per axis; eq38_Nm (k,): Eq. (38).
    """

    scales: np.ndarray
    area_m2: np.ndarray
    max_torque_Nm: np.ndarray
    eq38_Nm: np.ndarray


def torque_vs_sail_scale(config: Configuration, flow: FlowCondition, surface: SurfaceModel = SurfaceModel(), scales=None) -> TorqueScaleCurve:
    """Fig. 14: maximum torque as the sails are scaled (aspect ratio kept, see Configuration.scaled).

    ``scales`` defaults to 0.25..2 in 8 steps (16 to 128 m^2 for the paper's design).
    """
    scales = np.linspace(0.25, 2.0, 8) if scales is None else check_positive("scales", scales, error=ConfigurationError)
    scales = np.atleast_1d(scales).astype(float)
    if scales.size > 200:
        raise ConfigurationError(f"scales must have at most 200 values, got {scales.size}", parameter="scales")
    configs = [config.scaled(s) for s in scales]
    return TorqueScaleCurve(
        scales=scales,
        area_m2=np.array([c.total_sail_area_m2 for c in configs]),
        max_torque_Nm=np.array([max_torque_numerical(c, flow, surface) for c in configs]),
        eq38_Nm=np.array([max_yaw_torque_eq38(c, flow, surface) for c in configs]),
    )
