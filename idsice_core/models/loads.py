"""Aerodynamic loads on the twisted sails (Eqs. 14, 16-19) and the gravity gradient (Eqs. 23, 25).

Strip theory: a strip of sail i at height z has centre line r = [0, y_i, z], normal
n(z) = [cos d(z), sin d(z), 0] with the Eq. (14) twist d(z) = (d1 + d2)/2 + (d1 - d2) z / l,
and carries dF = q f(n, r1) w dz, where f is the flat-plate force per unit area divided by q
from :mod:`idsice_core.models.aero`. The torque about the centre of mass is dM = r x dF. Pressure is
uniform across a flat strip, so offsets across the width do not change the torque. The
integral over z uses Gauss-Legendre quadrature; by default the node count follows the
largest twist (8 nodes up to 0.6 rad, more beyond, see ``nodes_for_twist``), which keeps
the torque within ~1e-6 relative of a converged reference. The integration is one loop
compiled with numba (``_loads_kernel``): one call costs a few microseconds, which the 1 Hz
closed loop and the allocator need.

Element numbering and frames are those of :mod:`idsice_core.models.coordinate_frames`. This is the general
vector form: any attitude (through the body-frame flow direction r1_b) and any 2n angles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba import njit

from ..constants import MU_EARTH
from ..errors import ConfigurationError, IdsiceError, check_finite, check_positive
from .aero import FlowCondition, SurfaceModel, plate_law_point
from .geometry import Configuration

#: Gauss-Legendre nodes per sail against the largest twist |delta1 - delta2| (rad): the
#: section law varies on a scale of ~1/s rad, so larger twists need more nodes. Each rung
#: keeps the torque within ~1e-6 relative of a 64-node reference at s ~ 7.
_NODE_LADDER = ((0.6, 8), (1.0, 12), (1.2, 16), (1.8, 24), (2.4, 32), (3.2, 40), (4.0, 48))
MAX_NODES = 64


def nodes_for_twist(max_twist_rad: float) -> int:
    """Quadrature nodes that resolve a sail twisted by ``max_twist_rad`` (see _NODE_LADDER)."""
    for limit, nodes in _NODE_LADDER:
        if max_twist_rad <= limit:
            return nodes
    return MAX_NODES


@dataclass(frozen=True)
class Loads:
    """Aerodynamic force and torque on all sails, in S_b, with their Jacobians.

    force_N (3,), torque_Nm (3,); force_jacobian (3, 2n) = dF/d(delta) in N/rad and
    torque_jacobian (3, 2n) = dM/d(delta) in N m/rad, columns in the flat element order.
    """

    force_N: np.ndarray
    torque_Nm: np.ndarray
    force_jacobian: np.ndarray
    torque_jacobian: np.ndarray


@lru_cache(maxsize=64)
def _quadrature(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes u and weights on [-1/2, 1/2]; z = u l and dz = l du."""
    u, wts = np.polynomial.legendre.leggauss(n_nodes)
    nodes, weights = 0.5 * u, 0.5 * wts
    for arr in (nodes, weights):
        arr.setflags(write=False)
    return nodes, weights


def twist_angle(delta1, delta2, z, length):
    """Eq. (14): section angle d(z) = (d1 + d2)/2 + (d1 - d2) z / l, rad, for -l/2 <= z <= l/2.

    Floats or numpy arrays (z as an array gives the sections along a sail).
    """
    return 0.5 * (delta1 + delta2) + (delta1 - delta2) * z / length


_twist_angle = njit(cache=True)(twist_angle)


def sail_loads(
    config: Configuration,
    deltas,
    flow_body,
    flow: FlowCondition,
    surface: SurfaceModel = SurfaceModel(),
    *,
    n_nodes: int | None = None,
) -> Loads:
    """Force and torque on all sails and their analytic Jacobians (Eqs. 16-19).

    config: geometry. deltas: the 2n element angles, rad. flow_body: unit free-stream
    direction r1_b in S_b (see :func:`idsice_core.models.coordinate_frames.flow_direction_body`). flow: the
    free-stream condition. surface: gas-surface model (two faces by default).
    n_nodes: quadrature nodes per sail; None picks them from the twist (``nodes_for_twist``).
    """
    deltas = check_finite("deltas", deltas)
    if deltas.shape != (config.n_elements,):
        raise ConfigurationError(f"deltas must have shape ({config.n_elements},) for {config.n_sails} sails, got {deltas.shape}", parameter="deltas")
    r1 = check_finite("flow_body", flow_body)
    if r1.shape != (3,) or not 0.999 < float(np.linalg.norm(r1)) < 1.001:
        raise IdsiceError(f"flow_body must be a unit 3-vector, got {flow_body!r}", parameter="flow_body")
    if n_nodes is not None and not 1 <= int(n_nodes) <= MAX_NODES:
        raise IdsiceError(f"n_nodes must be in [1, {MAX_NODES}], got {n_nodes}", parameter="n_nodes")
    return sail_loads_unchecked(config, deltas, r1, flow, surface, None if n_nodes is None else int(n_nodes))


def _geometry_terms(config, flow) -> tuple:
    """(q w l, l, y) of :func:`_loads_kernel`: the strips' force scale, the sail length and the sails' centres y_b."""
    return flow.dynamic_pressure_Pa * config.sail_width_m * config.sail_length_m, config.sail_length_m, config.sail_centres_y_m


def _surface_terms(flow, surface) -> tuple:
    """(s, Tw/T, sigma_n, sigma_t, two faces) of :func:`_loads_kernel`: the plate law's inputs."""
    return flow.speed_ratio, flow.wall_to_gas_temperature, surface.sigma_n, surface.sigma_t, surface.faces == "two"


def sail_loads_unchecked(config, deltas, r1, flow, surface, n_nodes=None) -> Loads:
    """:func:`sail_loads` without input checks, for inner loops that already validated."""
    if n_nodes is None:
        n_nodes = nodes_for_twist(float(np.abs(deltas[0::2] - deltas[1::2]).max()))
    nodes, weights = _quadrature(n_nodes)
    force, torque, force_jac, torque_jac = _loads_kernel(deltas, r1, *_geometry_terms(config, flow), nodes, weights,
                                                         *_surface_terms(flow, surface))
    return Loads(force, torque, force_jac, torque_jac)


def kernel_inputs(config, flow, surface, n_nodes=None) -> tuple:
    """The inputs of :func:`sail_loads_unchecked` as one tuple for compiled callers
    (:func:`idsice_core.models.allocation_kernels.loads_at`), the quadrature ladder as tables:
    (q w l, l, y, twist limits, nodes, weights, node counts, s, Tw/T, sigma_n, sigma_t, two faces)."""
    if n_nodes is None:
        rungs = [*_NODE_LADDER, (math.inf, MAX_NODES)]
    else:
        rungs = [(math.inf, int(n_nodes))]
    table_nodes, table_weights = np.zeros((len(rungs), MAX_NODES)), np.zeros((len(rungs), MAX_NODES))
    for row, (_, count) in enumerate(rungs):
        table_nodes[row, :count], table_weights[row, :count] = _quadrature(count)
    qwl, length, y = _geometry_terms(config, flow)
    s, tw_over_t, sigma_n, sigma_t, two_faces = _surface_terms(flow, surface)
    return (
        float(qwl), float(length), np.array(y, float), np.array([limit for limit, _ in rungs[:-1]], float),
        table_nodes, table_weights, np.array([count for _, count in rungs], np.int64),
        float(s), float(tw_over_t), float(sigma_n), float(sigma_t), bool(two_faces),
    )


@njit(cache=True)
def _loads_kernel(deltas, r1, qwl, length, y, nodes, weights, s, tw_over_t, sigma_n, sigma_t, two_faces):
    """Strip integration of Eqs. (14), (16)-(19) with the chain rule for the Jacobians.

    Per node: section angle a (Eq. 14), n = [cos a, sin a, 0], u = r1 . n, plate force
    f = -g n + k r1 (:func:`idsice_core.models.aero.plate_law_point`), dF = f q w dz and
    dM = r x dF with r = [0, y_i, z]; d/d(delta1) and d/d(delta2) carry the twist shares
    1/2 + z/l and 1/2 - z/l.
    """
    n = y.size
    rx, ry, rz = r1[0], r1[1], r1[2]
    force = np.zeros(3)
    torque = np.zeros(3)
    force_jac = np.zeros((3, 2 * n))
    torque_jac = np.zeros((3, 2 * n))
    for i in range(n):
        d1, d2, yi = deltas[2 * i], deltas[2 * i + 1], y[i]
        for j in range(nodes.size):
            top, bottom = 0.5 + nodes[j], 0.5 - nodes[j]  # d(angle)/d(delta1), d(angle)/d(delta2)
            z = nodes[j] * length
            angle = _twist_angle(d1, d2, z, length)  # Eq. (14)
            c, sn = math.cos(angle), math.sin(angle)
            u = rx * c + ry * sn
            du = ry * c - rx * sn  # r1 . dn/d(angle)
            g, k, dg, dk = plate_law_point(u, s, tw_over_t, sigma_n, sigma_t, two_faces)
            dg *= du
            dk *= du
            dz = weights[j] * qwl  # q w dz, with dz = l du_node
            fx, fy, fz = (k * rx - g * c) * dz, (k * ry - g * sn) * dz, k * rz * dz
            force[0] += fx
            force[1] += fy
            force[2] += fz
            torque[0] += yi * fz - z * fy
            torque[1] += z * fx
            torque[2] -= yi * fx
            dfx = (dk * rx - dg * c + g * sn) * dz
            dfy = (dk * ry - dg * sn - g * c) * dz
            dfz = dk * rz * dz
            for e, share in ((2 * i, top), (2 * i + 1, bottom)):
                force_jac[0, e] += dfx * share
                force_jac[1, e] += dfy * share
                force_jac[2, e] += dfz * share
                torque_jac[0, e] += (yi * dfz - z * dfy) * share
                torque_jac[1, e] += z * dfx * share
                torque_jac[2, e] -= yi * dfx * share
    return force, torque, force_jac, torque_jac


def gravity_gradient_torque(inertia_kgm2, nadir_body, orbit_radius_m, mu=MU_EARTH) -> np.ndarray:
    """Gravity-gradient torque M_g = (3 mu / R0^3) k x (J k), N m, Eq. (23).

    inertia_kgm2: [Jx, Jy, Jz] or a (3, 3) tensor. nadir_body: unit nadir vector in S_b,
    shape (*, 3) (:func:`idsice_core.models.coordinate_frames.nadir_body`). orbit_radius_m: R0.
    """
    j = np.asarray(inertia_kgm2, float)
    j = np.diag(j) if j.shape == (3,) else j
    r0 = check_positive("orbit_radius_m", orbit_radius_m, unit="m")
    k = np.asarray(nadir_body, float)
    return (3.0 * mu / r0**3)[..., None] * np.cross(k, k @ j.T)


def gravity_gradient_torque_small_angle(inertia_kgm2, roll, pitch, orbit_radius_m, mu=MU_EARTH) -> np.ndarray:
    """Small-angle gravity gradient, Eq. (25): [(Jz-Jy) phi, (Jz-Jx) theta, 0] 3 mu / R0^3."""
    jx, jy, jz = np.asarray(inertia_kgm2, float)
    r0 = check_positive("orbit_radius_m", orbit_radius_m, unit="m")
    g = 3.0 * mu / r0**3
    roll, pitch = np.broadcast_arrays(np.asarray(roll, float), np.asarray(pitch, float))
    return np.stack([g * (jz - jy) * roll, g * (jz - jx) * pitch, np.zeros_like(roll)], axis=-1)
