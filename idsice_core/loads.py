"""Aerodynamic loads on the twisted sails (Eqs. 14, 16-19) and the gravity gradient (Eqs. 23, 25).

Strip theory: a strip of sail i at height z has centre line r = [0, y_i, z], normal
n(z) = [cos d(z), sin d(z), 0] with the Eq. (14) twist d(z) = (d1 + d2)/2 + (d1 - d2) z / l,
and carries dF = q f(n, r1) w dz, where f is the flat-plate force per unit area divided by q
from :mod:`idsice_core.aero`. The torque about the centre of mass is dM = r x dF. Pressure is
uniform across a flat strip, so offsets across the width do not change the torque. The
integral over z uses Gauss-Legendre quadrature; by default the node count follows the
largest twist (8 nodes up to 0.6 rad, more beyond, see ``nodes_for_twist``), which keeps
the torque within ~1e-6 relative of a converged reference.

Element numbering and frames are those of :mod:`idsice_core.frames`. This is the general
vector form: any attitude (through the body-frame flow direction r1_b) and any 2n angles.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .aero import FlowCondition, SurfaceModel, plate_law
from .constants import MU_EARTH
from .errors import ConfigurationError, IdsiceError, check_finite, check_positive
from .geometry import Configuration

#: Gauss-Legendre nodes per sail against the largest twist |delta1 - delta2| (rad): the
#: section law varies on a scale of ~1/s rad, so larger twists need more nodes. Each rung
#: keeps the torque within ~1e-6 relative of a 64-node reference at s ~ 7.
_NODE_LADDER = ((0.6, 8), (1.0, 12), (1.2, 16), (1.8, 24), (2.4, 32), (3.2, 40), (4.0, 48))
MAX_NODES = 64
_COS_SIN_SHIFT = np.array([0.0, np.pi / 2])[:, None, None]  # cos(a - pi/2) = sin(a)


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
def _quadrature(n_nodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes u and weights on [-1/2, 1/2] (z = u l), and the Eq. (14) twist map.

    ``twist`` (2, k) gives the section angles as deltas.reshape(n, 2) @ twist, i.e.
    d1 (1/2 + u) + d2 (1/2 - u); its rows are also d(angle)/d(delta1) and d(angle)/d(delta2).
    """
    u, wts = np.polynomial.legendre.leggauss(n_nodes)
    nodes, weights = 0.5 * u, 0.5 * wts
    twist = np.stack([0.5 + nodes, 0.5 - nodes])
    for arr in (nodes, weights, twist):
        arr.setflags(write=False)
    return nodes, weights, twist


@lru_cache(maxsize=256)
def _assembly(config: Configuration, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Linear maps from per-node plate-law terms to the loads and their Jacobians.

    Output rows, divided by q w: [F (3), M (3), dF/d(delta) (3 x 2n), dM/d(delta) (3 x 2n)].
    They apply dF = f w dz, dM = r x dF with r = [0, y_i, z] (Eqs. 16-19) and the chain
    rule through the Eq. (14) twist, so the hot path is two matrix products.

    With f = -g n + k r1 (:func:`idsice_core.aero.plate_law`), n = [cos, sin, 0] and
    primes for d/d(angle): fx = rx k - g cos, fy = ry k - g sin, fz = rz k and
    f'x = rx k' - g' cos + g sin, f'y = ry k' - g' sin - g cos, f'z = rz k'. So the outputs
    are ``fixed @ [g cos, g sin, g' cos, g' sin]`` plus ``r1 @ (flow @ [k, k'])``.
    """
    n, l = config.n_sails, config.sail_length_m
    nodes, weights, twist = _quadrature(n_nodes)
    k = n_nodes
    dz, z = weights * l, nodes * l
    y = config.sail_centres_y_m
    rows = 6 + 12 * n
    op = np.zeros((rows, 6, n, k))  # from (fx, fy, fz, f'x, f'y, f'z) per node
    # r x (Fx, Fy, Fz) = (y Fz - z Fy, z Fx, -y Fx): coefficients on (fx, fy, fz) per node
    moment = np.zeros((3, 3, n, k))
    moment[0, 2], moment[0, 1] = y[:, None], -z[None, :]
    moment[1, 0] = z[None, :]
    moment[2, 0] = -y[:, None]
    for c in range(3):
        op[c, c] = dz
        op[3 + c, :3] = moment[c] * dz
    for i in range(n):
        for e in range(2):
            col = 2 * i + e
            share = twist[e] * dz
            for c in range(3):
                op[6 + c * 2 * n + col, 3 + c, i] = share
                op[6 + 6 * n + c * 2 * n + col, 3:, i] = moment[c][:, i] * share
    op = op.reshape(rows, 6, n * k)
    fixed = np.concatenate([-(op[:, 0] + op[:, 4]), op[:, 3] - op[:, 1], -op[:, 3], -op[:, 4]], axis=1)
    flow = np.stack([np.concatenate([op[:, c], op[:, 3 + c]], axis=1) for c in range(3)]).reshape(3 * rows, 2 * n * k)
    for arr in (fixed, flow):
        arr.setflags(write=False)
    return fixed, flow


def twist_angle(delta1, delta2, z, length):
    """Eq. (14): section angle d(z) = (d1 + d2)/2 + (d1 - d2) z / l, rad, for -l/2 <= z <= l/2."""
    return 0.5 * (delta1 + delta2) + (delta1 - delta2) * np.asarray(z) / length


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
    direction r1_b in S_b (see :func:`idsice_core.frames.flow_direction_body`). flow: the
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


def sail_loads_unchecked(config, deltas, r1, flow, surface, n_nodes=None) -> Loads:
    """:func:`sail_loads` without input checks, for inner loops that already validated."""
    n = config.n_sails
    if n_nodes is None:
        n_nodes = nodes_for_twist(float(np.abs(deltas[0::2] - deltas[1::2]).max()))
    _, _, twist = _quadrature(n_nodes)
    angle = deltas.reshape(n, 2) @ twist  # Eq. (14), (n, k)
    cs = np.cos(angle - _COS_SIN_SHIFT)  # (2, n, k): cos and sin of the section angles
    rx, ry = float(r1[0]), float(r1[1])
    # u = r1 . n and du = r1 . dn/d(angle), with n = [cos, sin, 0]
    u, du = (np.array([[rx, ry], [ry, -rx]]) @ cs.reshape(2, -1)).reshape(cs.shape)
    g, k, dg, dk = plate_law(u, flow.speed_ratio, flow.wall_to_gas_temperature, surface)
    terms = np.empty((6,) + angle.shape)
    np.multiply(g, cs, out=terms[0:2])
    dg *= du
    np.multiply(dg, cs, out=terms[2:4])
    terms[4] = k
    np.multiply(dk, du, out=terms[5])
    fixed, flow_map = _assembly(config, n_nodes)
    out = fixed @ terms[:4].reshape(-1) + r1 @ (flow_map @ terms[4:].reshape(-1)).reshape(3, -1)
    out *= flow.dynamic_pressure_Pa * config.sail_width_m
    jac = out[6:].reshape(6, 2 * n)
    return Loads(out[:3], out[3:6], jac[:3], jac[3:])


def gravity_gradient_torque(inertia_kgm2, nadir_body, orbit_radius_m, mu=MU_EARTH) -> np.ndarray:
    """Gravity-gradient torque M_g = (3 mu / R0^3) k x (J k), N m, Eq. (23).

    inertia_kgm2: [Jx, Jy, Jz] or a (3, 3) tensor. nadir_body: unit nadir vector in S_b,
    shape (*, 3) (:func:`idsice_core.frames.nadir_body`). orbit_radius_m: R0.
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
