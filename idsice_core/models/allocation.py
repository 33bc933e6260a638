"""Torque allocation: commanded body torque -> the 2n element angles (paper section 4.1).

The paper only says "solve Eq. (19) with Eq. (27)"; this module is IDSICE's method.

Operating point
    Edge-on (every delta = pi/2) makes the torque map rank 2: pitch torque needs the sails'
    drag to change with twist, and the drag of an edge-on strip is stationary in delta
    (physics.md section 6). A small symmetric pre-deflection ``bias_rad`` restores rank 3
    without any trim torque: sail i sits at pi/2 - s_i b with signs that make the drag the
    same on every sail. For n >= 4 the signs alternate from the outermost sail inwards on
    each side and are mirrored left/right (n = 4: +, -, -, +), which also cancels the yaw
    weathercock stiffness that an antisymmetric pattern would create; n = 2 uses (+, -).
    At 500 km and b = 2 deg the Jacobian's singular values are (3.5, 2.1, 1.0)e-4 N m/rad.

Method (Gauss-Newton on the analytic Jacobian of :func:`idsice_core.models.loads.sail_loads`)
    Each iteration linearises M(delta) at the current angles and takes the least-change
    solution of M + J d = M_cmd that also minimises the distance to the operating point
    (a minimum-norm step with a pull ``bias_pull`` towards it; 1 = the minimum-deflection
    solution). A small Levenberg damping keeps the 3 x 3 normal matrix invertible.
    Bounds: the element angle limits, the rated-speed travel per control period around the
    previous period's angles, and stuck elements (their columns removed, angles held).
    Angles that hit a bound are frozen and the step is re-solved with the rest (active set);
    a trust region (``max_step_rad``) and backtracking on the residual keep large commands
    convergent. Optional quantisation rounds to the motor step. Warm start: the previous
    angles. A single allocation (:func:`allocate`) first reaches the command with
    least-change steps, then "polishes": it moves along the torque constraint towards the
    operating point (Newton steps restore the torque). In the 1 Hz closed loop
    (:meth:`Allocator.track`) one step per period with a partial pull, evaluated once,
    usually meets the 1 % tracking tolerance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import ConfigurationError, IdsiceError, check_finite, check_range
from .aero import FlowCondition, SurfaceModel
from .coordinate_frames import element_index
from .geometry import Configuration
from . import allocation_kernels as _kernels
from .loads import Loads, kernel_inputs, sail_loads_unchecked
from .motor import Motor


@dataclass(frozen=True)
class StuckElement:
    """A failed element, held at ``stuck_rad``. sail in 0..n-1, element 1 (z = +l/2) or 2 (z = -l/2)."""

    sail: int
    element: int
    stuck_rad: float

    def __post_init__(self) -> None:
        if isinstance(self.sail, bool) or not isinstance(self.sail, (int, np.integer)) or self.sail < 0:
            raise ConfigurationError(f"sail must be an integer in [0, n_sails - 1], got {self.sail!r}", parameter="failed.sail")
        if self.element not in (1, 2):
            raise ConfigurationError(f"element must be 1 (top, z=+l/2) or 2 (bottom, z=-l/2), got {self.element!r}", parameter="failed.element")
        check_range("failed.stuck_rad", self.stuck_rad, -2 * math.pi, 2 * math.pi, unit="rad", error=ConfigurationError)

    def index(self, n_sails: int) -> int:
        """Flat element index (frames convention); raises if the sail is out of range."""
        try:
            return element_index(self.sail, self.element, n_sails)
        except IdsiceError as exc:
            raise ConfigurationError(f"failed element: {exc}", parameter="failed.sail") from exc


@dataclass(frozen=True)
class AllocationSettings:
    """Allocator options (SI).

    bias_rad: pre-deflection of the operating point from edge-on, rad (default 2 deg).
    angle_limits_rad: (low, high) element angle limits, rad (default [0, pi]: face-on to
    face-on through edge-on). bias_pull: pull towards the operating point per iteration, in
    [0, 1], in the 1 Hz closed loop (the null-space part of the angles decays by this
    fraction per period). max_iterations: loads evaluations per allocation. tolerance_rel: stop when
    |residual| <= tolerance_rel * max(|M_cmd|, torque_floor_Nm) (None = 1e-9 q A (a + n w),
    ~6e-12 N m at 500 km); tracking_tolerance_rel is the
    same for one period of the closed loop, where the next period corrects what is left. damping_rel: Levenberg
    damping relative to the mean squared Jacobian row norm. max_step_rad: trust region of
    one Gauss-Newton step (largest element change), rad.
    """

    bias_rad: float = math.radians(2.0)
    angle_limits_rad: tuple[float, float] = (0.0, math.pi)
    bias_pull: float = 0.2
    max_iterations: int = 50
    tolerance_rel: float = 1e-3
    tracking_tolerance_rel: float = 0.01
    torque_floor_Nm: float | None = None
    damping_rel: float = 1e-8
    max_step_rad: float = 0.25

    def __post_init__(self) -> None:
        check_range("bias_rad", self.bias_rad, 0.0, math.pi / 4, unit="rad", error=ConfigurationError)
        lo, hi = (float(v) for v in check_range("angle_limits_rad", self.angle_limits_rad, -2 * math.pi, 2 * math.pi, unit="rad", error=ConfigurationError))
        if not (lo < math.pi / 2 - self.bias_rad and math.pi / 2 + self.bias_rad < hi):
            raise ConfigurationError(
                f"angle_limits_rad must contain the operating point pi/2 +- bias_rad, got ({lo:g}, {hi:g})", parameter="angle_limits_rad"
            )
        check_range("bias_pull", self.bias_pull, 0.0, 1.0, error=ConfigurationError)
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, (int, np.integer)) or not 1 <= self.max_iterations <= 100:
            raise ConfigurationError(f"max_iterations must be an integer in [1, 100], got {self.max_iterations!r}", parameter="max_iterations")
        check_range("tolerance_rel", self.tolerance_rel, 0.0, 1.0, low_inclusive=False, error=ConfigurationError)
        check_range("tracking_tolerance_rel", self.tracking_tolerance_rel, 0.0, 1.0, low_inclusive=False, error=ConfigurationError)
        if self.torque_floor_Nm is not None:
            check_range("torque_floor_Nm", self.torque_floor_Nm, 0.0, 1.0, low_inclusive=False, unit="N m", error=ConfigurationError)
        check_range("damping_rel", self.damping_rel, 0.0, 1.0, error=ConfigurationError)
        check_range("max_step_rad", self.max_step_rad, 0.0, math.pi, low_inclusive=False, unit="rad", error=ConfigurationError)


def bias_signs(n_sails: int) -> np.ndarray:
    """Signs s_i of the operating point's pre-deflection, one per sail (see the module text)."""
    if n_sails == 2:
        return np.array([1.0, -1.0])
    half = n_sails // 2
    left = np.where(np.arange(half) % 2 == 0, 1.0, -1.0)  # outermost first
    return np.concatenate([left, left[::-1]])


def operating_point(config: Configuration, bias_rad: float = AllocationSettings.bias_rad) -> np.ndarray:
    """Element angles of the torque-free operating point, pi/2 - s_i bias on both elements, rad (2n,)."""
    return np.repeat(math.pi / 2 - bias_signs(config.n_sails) * float(bias_rad), 2)


def stuck_indices(config: Configuration, failed) -> tuple[np.ndarray, np.ndarray]:
    """(flat indices, angles) of the stuck elements; raises on an out-of-range or repeated element."""
    idx, angles = [], []
    for item in failed:
        if not isinstance(item, StuckElement):
            raise ConfigurationError(f"failed must hold StuckElement items, got {item!r}", parameter="failed")
        i = item.index(config.n_sails)
        if i in idx:
            raise ConfigurationError(f"element (sail {item.sail}, element {item.element}) is listed twice in failed", parameter="failed")
        idx.append(i)
        angles.append(float(item.stuck_rad))
    return np.array(idx, dtype=int), np.array(angles, dtype=float)


@dataclass(frozen=True)
class Allocation:
    """Result of one allocation.

    deltas_rad (2n,): allocated angles. torque_Nm (3,): torque they realise. residual_Nm (3,):
    torque_Nm - commanded. saturated: the command was not reached (beyond the torque the free
    elements can make, or cut by a bound). at_bound (2n,) bool: free elements sitting on an
    angle or rate bound. iterations:
    Gauss-Newton iterations used. converged: |residual| within tolerance. loads: the
    :class:`idsice_core.models.loads.Loads` at the allocated angles.
    """

    deltas_rad: np.ndarray
    torque_Nm: np.ndarray
    residual_Nm: np.ndarray
    saturated: bool
    at_bound: np.ndarray
    iterations: int
    converged: bool
    loads: Loads


class Allocator:
    """Allocation context for one configuration, flow and set of failures (immutable after init).

    It holds the bounds, the operating point and the stuck mask so that the 1 Hz closed loop
    and :func:`allocate` share one Gauss-Newton step. Use :func:`allocate` for single calls.
    """

    def __init__(
        self,
        config: Configuration,
        flow: FlowCondition,
        surface: SurfaceModel = SurfaceModel(),
        *,
        failed=(),
        motor: Motor = Motor(),
        period_s: float = 1.0,
        settings: AllocationSettings = AllocationSettings(),
        n_nodes: int | None = None,
    ) -> None:
        check_range("period_s", period_s, 0.0, 1e6, low_inclusive=False, unit="s", error=ConfigurationError)
        self.config, self.flow, self.surface, self.motor, self.settings = config, flow, surface, motor, settings
        self.n_nodes = None if n_nodes is None else int(n_nodes)
        n2 = config.n_elements
        self.stuck_index, self.stuck_angle = stuck_indices(config, failed)
        self.free = np.ones(n2, dtype=bool)
        self.free[self.stuck_index] = False
        self.free_float = self.free.astype(float)
        self.any_stuck = bool(self.stuck_index.size)
        self.reference = operating_point(config, settings.bias_rad)
        self.reference[self.stuck_index] = self.stuck_angle
        lo, hi = settings.angle_limits_rad
        self.lower = np.full(n2, float(lo))
        self.upper = np.full(n2, float(hi))
        self.lower[self.stuck_index] = self.upper[self.stuck_index] = self.stuck_angle
        self.max_travel = motor.max_travel_rad(period_s)
        self.rate_limited = bool(self.max_travel < float((self.upper - self.lower).max()))
        self.step = motor.step_rad
        # the lean closed-loop path applies when only the (uniform) angle limits can bind
        self.plain = not (self.any_stuck or self.rate_limited or self.step)
        self.mid, self.half_width = 0.5 * (float(lo) + float(hi)), 0.5 * (float(hi) - float(lo))
        self.tracking_tol2 = settings.tracking_tolerance_rel**2
        # tolerances never go below 1e-9 of the sails' torque scale q A (a + n w)
        scale = flow.dynamic_pressure_Pa * config.total_sail_area_m2 * config.frame_width_m
        self.floor = settings.torque_floor_Nm if settings.torque_floor_Nm is not None else max(1e-9 * scale, 1e-300)
        self.floor2 = self.floor**2
        # the compiled kernels' view of this context (idsice_core.models.allocation_kernels)
        self.kernel_context = (
            self.reference, self.free_float, self.stuck_index.astype(np.int64), self.stuck_angle, self.lower, self.upper,
            float(self.max_travel), self.rate_limited, float(self.step), self.any_stuck, self.plain, float(settings.damping_rel),
            float(settings.max_step_rad), float(settings.bias_pull), self.mid, self.half_width, float(self.tracking_tol2), float(self.floor2),
        )
        self.loads_context = kernel_inputs(config, flow, surface, self.n_nodes)

    def loads(self, deltas: np.ndarray, flow_body: np.ndarray) -> Loads:
        """Loads at ``deltas`` for the flow r1_b (the analytic-Jacobian core call)."""
        return sail_loads_unchecked(self.config, deltas, flow_body, self.flow, self.surface, self.n_nodes)

    def start(self, previous_deltas=None) -> np.ndarray:
        """Warm start: the previous angles (operating point if None), stuck elements set, clipped to the limits."""
        if previous_deltas is None:
            d = self.reference.copy()
        else:
            d = check_finite("previous_deltas_rad", previous_deltas, error=ConfigurationError).astype(float).copy()
            if d.shape != (self.config.n_elements,):
                raise ConfigurationError(f"previous_deltas_rad must have shape ({self.config.n_elements},), got {d.shape}", parameter="previous_deltas_rad")
        d[self.stuck_index] = self.stuck_angle
        return np.minimum(np.maximum(d, self.lower), self.upper)

    def bounds(self, previous: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-period bounds: angle limits intersected with the rated-speed travel around ``previous``."""
        lo = np.maximum(self.lower, previous - self.max_travel)
        hi = np.minimum(self.upper, previous + self.max_travel)
        return lo, hi

    def step_towards(self, deltas, jacobian, torque, target, lo, hi, pull: float) -> np.ndarray:
        """One bounded Gauss-Newton step from ``deltas`` towards M = target.

        Minimises |d - d0| subject to M + J d = target with d0 = -pull (deltas - reference)
        on the free elements: the least change for pull = 0, the minimum deviation from the
        operating point for pull = 1. Angles that leave [lo, hi] are frozen at the bound and
        the rest re-solved (at most three passes).
        """
        return _kernels.step_towards(deltas, np.ascontiguousarray(jacobian, float), np.asarray(torque, float), np.asarray(target, float),
                                     np.asarray(lo, float), np.asarray(hi, float), float(pull), self.kernel_context)

    def tolerance(self, target: np.ndarray) -> float:
        """Residual tolerance for ``target``, N m."""
        return self.settings.tolerance_rel * max(math.sqrt(float(target @ target)), self.floor)

    def track(self, target: np.ndarray, flow_body: np.ndarray, previous: np.ndarray, predicted: Loads | None, max_iterations: int):
        """One control period of the closed loop: (angles, loads at them, loads evaluations, within tolerance).

        The first step uses ``predicted`` (the loads at ``previous`` from the last period,
        i.e. at the previous attitude) with the pull towards the operating point, then the
        loads are evaluated at ``flow_body``; more least-change Newton steps follow only if
        the realised torque misses the command by more than ``tracking_tolerance_rel``.
        Without ``predicted`` (the first period) the command is solved with :meth:`solve`.
        """
        if predicted is None:  # first period: no earlier evaluation, solve it outright
            result = self.solve(target, flow_body, previous, polish=False)
            tol = self.settings.tracking_tolerance_rel * max(math.sqrt(float(target @ target)), self.floor)
            return result.deltas_rad, result.loads, max(result.iterations, 1), bool(np.linalg.norm(result.residual_Nm) <= tol)
        deltas, force, torque, force_jac, torque_jac, iterations, ok = _kernels.track(
            np.asarray(target, float), np.asarray(flow_body, float), np.asarray(previous, float), predicted.torque_Nm,
            np.ascontiguousarray(predicted.torque_jacobian), int(max_iterations), self.kernel_context, self.loads_context)
        return deltas, Loads(force, torque, force_jac, torque_jac), iterations, ok

    def solve(self, target, flow_body, previous, *, predicted: Loads | None = None, max_iterations: int | None = None,
              polish: bool = True, start=None) -> Allocation:
        """Allocate ``target`` (3,) N m for the flow r1_b ``flow_body``.

        previous: last period's angles: the warm start and the centre of the rate limit.
        start: another warm start (the rate limit stays centred on ``previous``).
        predicted: loads already evaluated at ``previous`` (e.g. at the previous attitude);
        then the first step, with the pull towards the operating point, uses them and the
        result is re-evaluated at ``flow_body``. Then Newton steps (least change, halved when
        the residual grows) until the tolerance is met; with ``polish`` further steps move
        towards the operating point while the tolerance holds.
        Every iteration is one loads evaluation.
        """
        limit = self.settings.max_iterations if max_iterations is None else int(max_iterations)
        lo, hi = self.bounds(previous)
        deltas = np.minimum(np.maximum(previous if start is None else start, lo), hi)
        tol = self.tolerance(target)
        iterations = 0
        if predicted is None:
            loads = self.loads(deltas, flow_body)
        else:
            deltas = self.step_towards(deltas, predicted.torque_jacobian, predicted.torque_Nm, target, lo, hi, self.settings.bias_pull)
            loads = self.loads(deltas, flow_body)
            iterations = 1
        residual = loads.torque_Nm - target
        error = math.sqrt(float(residual @ residual))
        while iterations < limit and error > tol:
            trial = self.step_towards(deltas, loads.torque_jacobian, loads.torque_Nm, target, lo, hi, 0.0)
            trial_loads = self.loads(trial, flow_body)
            iterations += 1
            trial_residual = trial_loads.torque_Nm - target
            trial_error = math.sqrt(float(trial_residual @ trial_residual))
            while trial_error >= error and iterations < limit:  # backtrack on the residual
                trial = deltas + 0.5 * (trial - deltas)
                trial_loads = self.loads(trial, flow_body)
                iterations += 1
                trial_residual = trial_loads.torque_Nm - target
                trial_error = math.sqrt(float(trial_residual @ trial_residual))
            if trial_error >= error:
                break
            deltas, loads, residual, error = trial, trial_loads, trial_residual, trial_error
        if polish and error <= tol:
            # move towards the operating point, restore the torque with up to six Newton
            # corrections, keep the move if it got closer; halve the pull when it did not
            distance = float(np.abs(deltas - self.reference).sum())
            pull = 1.0
            while iterations < limit and pull >= 1.0 / 16:
                trial = self.step_towards(deltas, loads.torque_jacobian, loads.torque_Nm, target, lo, hi, pull)
                trial_loads = self.loads(trial, flow_body)
                iterations += 1
                trial_residual = trial_loads.torque_Nm - target
                trial_error = math.sqrt(float(trial_residual @ trial_residual))
                for _ in range(6):
                    if trial_error <= tol or iterations >= limit:
                        break
                    trial = self.step_towards(trial, trial_loads.torque_jacobian, trial_loads.torque_Nm, target, lo, hi, 0.0)
                    trial_loads = self.loads(trial, flow_body)
                    iterations += 1
                    trial_residual = trial_loads.torque_Nm - target
                    trial_error = math.sqrt(float(trial_residual @ trial_residual))
                trial_distance = float(np.abs(trial - self.reference).sum())
                if trial_error > tol or trial_distance >= distance * (1 - 1e-4):
                    pull *= 0.5
                    continue
                deltas, loads, residual, error, distance = trial, trial_loads, trial_residual, trial_error, trial_distance
        converged = error <= tol
        at_bound = ((deltas <= lo + 1e-12) | (deltas >= hi - 1e-12)) & self.free
        return Allocation(deltas, loads.torque_Nm, residual, not converged, at_bound, iterations, converged, loads)


def allocate(
    config: Configuration,
    flow: FlowCondition,
    torque_cmd_Nm,
    flow_body,
    *,
    surface: SurfaceModel = SurfaceModel(),
    previous_deltas_rad=None,
    failed=(),
    motor: Motor = Motor(),
    period_s: float = 1.0,
    settings: AllocationSettings = AllocationSettings(),
    n_nodes: int | None = None,
    polish: bool = True,
) -> Allocation:
    """Element angles that realise ``torque_cmd_Nm`` (3,) N m in S_b for the flow r1_b ``flow_body``.

    previous_deltas_rad (2n,): last period's angles, the warm start and the centre of the
    rate limit (None = the operating point). failed: StuckElement items held at their angle.
    polish: after reaching the command, move along it towards the operating point.
    """
    target = check_finite("torque_cmd_Nm", torque_cmd_Nm, error=ConfigurationError)
    if target.shape != (3,):
        raise ConfigurationError(f"torque_cmd_Nm must have shape (3,), got {target.shape}", parameter="torque_cmd_Nm")
    r1 = check_finite("flow_body", flow_body, error=ConfigurationError)
    if r1.shape != (3,) or not 0.999 < float(np.linalg.norm(r1)) < 1.001:
        raise ConfigurationError(f"flow_body must be a unit 3-vector, got {flow_body!r}", parameter="flow_body")
    allocator = Allocator(config, flow, surface, failed=failed, motor=motor, period_s=period_s, settings=settings, n_nodes=n_nodes)
    previous = allocator.start(previous_deltas_rad)
    result = allocator.solve(target, r1, previous, polish=polish)
    if result.converged:
        return result
    # From the operating point the least-change steps can run into an angle bound and stall
    # short of a command they could reach (a roll-pitch command at 91 % of the envelope's hull:
    # 19 % left). Half the command first, then the whole from there, reaches it.
    half = allocator.solve(0.5 * target, r1, previous, polish=False)
    if not half.converged:
        return result
    again = allocator.solve(target, r1, previous, polish=polish, start=half.deltas_rad)
    if not again.converged and again.residual_Nm @ again.residual_Nm >= result.residual_Nm @ result.residual_Nm:
        return result
    return replace(again, iterations=result.iterations + half.iterations + again.iterations)
