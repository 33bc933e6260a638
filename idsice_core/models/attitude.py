"""Closed-loop attitude control in AC mode: LQR -> allocation -> sails -> nonlinear dynamics.

Two models of the same case (:class:`AttitudeCase`):

- the paper's: the linearised model (Eqs. 27, 29) with the LQR torque applied exactly
  (:func:`linear_response`, a closed form on a uniform time grid);
- IDSICE's: every control period (default 1 s) the LQR command U = -G X (Eqs. 31, 32) is
  computed from the nonlinear state, allocated to the 2n element angles
  (:mod:`idsice_core.models.allocation`), and the element angles are held (zero-order hold) while
  the nonlinear rigid body (:mod:`idsice_core.models.dynamics`) moves under the torque the sails
  really produce plus the gravity gradient (Eq. 23).

Within a period the aerodynamic torque is evaluated once, at the period's start attitude
(one loads call per period, which also gives the Jacobian for the next allocation); the
attitude moves by ~|w_r| dt ~ 1e-5 rad per period in the Table 1 case, so this is a small
first-order effect that the tests bound against a reference with the torque re-evaluated
continuously. The gravity gradient is evaluated at every integrator stage.

Settling time: the last time any |Euler angle| exceeds 1 % of the largest initial angle
(None if it still does at the end of the run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..constants import R_EARTH
from ..errors import (
    ConfigurationError,
    ControlDesignError,
    NumericalError,
    check_finite,
    check_range,
)
from .aero import FlowCondition, SurfaceModel
from .allocation import AllocationSettings, Allocator, stuck_indices
from .closed_loop import MAX_SUBSTEPS_PER_RUN, MAX_TURN_PER_STEP_RAD, BUDGET_USED, NOT_FINITE, RUNNING, advance, observe, run_periods
from .dynamics import (
    _gg_coefficients,
    check_inertia,
    gravity_gradient_tensor,
    initial_state,
    linear_model,
)
from .environment import orbital_rate
from .geometry import PAPER_TABLE1_INERTIA_KGM2, Configuration
from .lqr import LqrWeights, lqr_finite, lqr_infinite
from .motor import Motor, motor_energy

Horizon = Literal["infinite", "finite"]

#: Table 1 of the paper (AC mode): initial Euler angles 1 deg, Euler rates 0.001 deg/s, 500 km.
TABLE1_ALTITUDE_M = 500e3
TABLE1_INITIAL_EULER_RAD = np.radians([1.0, 1.0, 1.0])
TABLE1_INITIAL_RATES_RAD_S = np.radians([0.001, 0.001, 0.001])
#: Settling band, a fraction of the largest initial |Euler angle|.
SETTLING_FRACTION = 0.01
def _check_horizon(horizon) -> None:
    if horizon not in ("infinite", "finite"):
        raise ControlDesignError(f'horizon must be "infinite" or "finite", got {horizon!r}', parameter="horizon")


def _check_timing(duration_s, control_period_s) -> tuple[float, float, int]:
    duration = float(check_range("duration_s", duration_s, 0.0, 1e6, low_inclusive=False, unit="s", error=ControlDesignError))
    period = float(check_range("control_period_s", control_period_s, 0.0, duration, low_inclusive=False, unit="s", error=ControlDesignError))
    steps = int(math.floor(duration / period + 1e-9))
    if steps > 200_000:
        raise ControlDesignError(f"duration_s / control_period_s must be at most 200000 steps, got {steps}", parameter="control_period_s")
    return duration, period, steps


@dataclass(frozen=True)
class AttitudeCase:
    """One attitude-control case (SI units).

    config: geometry. inertia_kgm2 (3,): principal moments (Table 1 overrides Eq. 15).
    surface, flow: the aerodynamics (flow from :func:`idsice_core.models.environment.flow_condition`).
    altitude_m: circular-orbit altitude (orbital rate, gravity gradient).
    initial_euler_rad (3,), initial_rates_rad_s (3,): 1-2-3 Euler angles and Euler angle
    rates relative to S_o. duration_s, control_period_s: run length and zero-order-hold
    period. weights: LQR weights. horizon: "infinite" (algebraic Riccati) or "finite"
    (Eq. 33 with K(duration) = 0, the paper's). failed: StuckElement items. motor: Table 2.
    allocation: allocator settings. initial_deltas_rad (2n,): element angles at t = 0
    (None = the allocator's operating point, re-trimmed to zero torque around stuck elements). closed_loop_iterations: loads evaluations
    allowed per control period.
    """

    config: Configuration
    inertia_kgm2: np.ndarray
    surface: SurfaceModel
    flow: FlowCondition
    altitude_m: float
    initial_euler_rad: np.ndarray
    initial_rates_rad_s: np.ndarray
    duration_s: float = 3000.0
    control_period_s: float = 1.0
    weights: LqrWeights = LqrWeights()
    horizon: Horizon = "infinite"
    failed: tuple = ()
    motor: Motor = Motor()
    allocation: AllocationSettings = AllocationSettings()
    initial_deltas_rad: np.ndarray | None = None
    closed_loop_iterations: int = 4

    def __post_init__(self) -> None:
        check_inertia(self.inertia_kgm2)
        orbital_rate(self.altitude_m)
        _check_timing(self.duration_s, self.control_period_s)
        _check_horizon(self.horizon)
        for name in ("initial_euler_rad", "initial_rates_rad_s"):
            arr = check_finite(name, getattr(self, name), error=ControlDesignError)
            if arr.shape != (3,):
                raise ControlDesignError(f"{name} must have shape (3,), got {arr.shape}", parameter=name)
        stuck_indices(self.config, self.failed)
        if self.initial_deltas_rad is not None:
            d = check_finite("initial_deltas_rad", self.initial_deltas_rad, error=ConfigurationError)
            if d.shape != (self.config.n_elements,):
                raise ConfigurationError(f"initial_deltas_rad must have shape ({self.config.n_elements},), got {d.shape}", parameter="initial_deltas_rad")
        if not isinstance(self.closed_loop_iterations, int) or not 1 <= self.closed_loop_iterations <= 100:
            raise ConfigurationError(f"closed_loop_iterations must be an integer in [1, 100], got {self.closed_loop_iterations!r}", parameter="closed_loop_iterations")

    @property
    def orbital_rate_rad_s(self) -> float:
        return float(orbital_rate(self.altitude_m))

    @property
    def orbit_radius_m(self) -> float:
        return R_EARTH + float(self.altitude_m)


@dataclass(frozen=True)
class LinearResponse:
    """Linear-model LQR response on a uniform grid: t_s (N,), euler_rad (N, 3),
    rates_rad_s (N, 3) (Euler angle rates), torque_Nm (N, 3) = U, settle_s, peak_torque_Nm."""

    t_s: np.ndarray
    euler_rad: np.ndarray
    rates_rad_s: np.ndarray
    torque_Nm: np.ndarray
    settle_s: float | None
    peak_torque_Nm: float


@dataclass(frozen=True)
class AttitudeSeries:
    """Time series of the closed loop (N samples at the control instants, t_s[0] = 0).

    euler_rad (N, 3) and rates_rad_s (N, 3): 1-2-3 Euler angles and Euler angle rates
    relative to S_o. torque_cmd_Nm / torque_real_Nm (N, 3): LQR command and the
    aerodynamic torque the allocated angles produce, held over the period that starts at
    the sample. deltas_rad (N, 2n): element angles. drag_N (N,): aerodynamic force along the
    flow. energy_J (N,): cumulative motor energy. linear_*: the linear model's response.
    """

    t_s: np.ndarray
    euler_rad: np.ndarray
    rates_rad_s: np.ndarray
    torque_cmd_Nm: np.ndarray
    torque_real_Nm: np.ndarray
    deltas_rad: np.ndarray
    drag_N: np.ndarray
    energy_J: np.ndarray
    linear_t_s: np.ndarray
    linear_euler_rad: np.ndarray
    linear_torque_Nm: np.ndarray


@dataclass(frozen=True)
class AttitudeResult:
    """Summary and series of :func:`simulate_attitude`.

    linear_settle_s / settle_s: settling time of the linear model / the closed loop, s (None =
    not settled). peak_torque_Nm: largest |commanded torque| component of the closed loop.
    torque_error_rel: max |realised - commanded| / max |commanded| (vector norms).
    energy_J, energy_per_element_J (2n,): motor energy (paper's method). linear_peak_torque_Nm:
    the linear model's largest |U| component. allocation_iterations: loads evaluations per
    period (mean). converged_fraction: share of periods that met the allocation tolerance.
    """

    linear_settle_s: float | None
    settle_s: float | None
    peak_torque_Nm: float
    torque_error_rel: float
    energy_J: float
    energy_per_element_J: np.ndarray
    series: AttitudeSeries
    linear_peak_torque_Nm: float = 0.0
    allocation_iterations: float = 0.0
    converged_fraction: float = 1.0
    max_deflection_rad: float = 0.0


def settling_time(t_s, euler_rad, fraction: float = SETTLING_FRACTION, *, floor_rad: float = 1e-9) -> float | None:
    """Last time any |Euler angle| exceeds ``fraction`` of the largest initial |angle|, s.

    None if the last sample still exceeds it. If every initial angle is 0 the reference is
    the largest |angle| of the run. The band is never narrower than ``floor_rad`` (1e-9 rad,
    integration round-off), so a run that never leaves the orbit frame settles at t_s[0].
    """
    t = np.asarray(t_s, float)
    e = np.abs(np.asarray(euler_rad, float))
    reference = float(e[0].max())
    if reference == 0.0:
        reference = float(e.max())
    outside = np.nonzero((e > max(fraction * reference, floor_rad)).any(axis=1))[0]
    if outside.size == 0:
        return float(t[0])
    last = int(outside[-1])
    if last == t.size - 1:
        return None
    return float(t[last])


def _powers_response(phi: np.ndarray, x0: np.ndarray, n: int) -> np.ndarray:
    """X_k = phi^k x0 for k < n by doubling: log2(n) matrix products instead of n."""
    x = x0[None, :]
    p = phi
    while x.shape[0] < n:
        x = np.concatenate([x, x @ p.T])
        p = p @ p
    return x[:n]


def linear_response(
    inertia_kgm2,
    orbital_rate_rad_s: float,
    initial_euler_rad,
    initial_rates_rad_s,
    *,
    duration_s: float = 3000.0,
    step_s: float = 1.0,
    weights: LqrWeights = LqrWeights(),
    horizon: Horizon = "infinite",
) -> LinearResponse:
    """LQR response of the linear model (Eq. 29 with U = -G X), sampled every ``step_s``.

    Infinite horizon: X(t_k) = expm((D - E G) step)^k X0, one expm and ~log2(N) products
    (about 2 ms for 3000 s, the ARE solve included; usable by live sliders).
    Finite horizon (Eq. 33, K(duration) = 0): the time-varying loop is integrated (LSODA,
    stiff-capable: strong weights give fast closed-loop modes) with the gain interpolated
    from the Riccati solution (tens of ms).
    """
    import scipy.linalg  # here, as scipy.integrate: slow to import, and a de-orbit sweep never needs them
    from scipy.integrate import solve_ivp

    duration, step, steps = _check_timing(duration_s, step_s)
    _check_horizon(horizon)
    model = linear_model(inertia_kgm2, orbital_rate_rad_s)
    x0 = np.concatenate([
        check_finite("initial_euler_rad", initial_euler_rad, error=ControlDesignError).reshape(3),
        check_finite("initial_rates_rad_s", initial_rates_rad_s, error=ControlDesignError).reshape(3),
    ])
    t = np.arange(steps + 1) * step
    if horizon == "infinite":
        gain = lqr_infinite(model.D, model.E, weights.Q, weights.R)
        phi = scipy.linalg.expm((model.D - model.E @ gain.G) * step)
        x = _powers_response(phi, x0, t.size)
        u = -x @ gain.G.T
    else:
        finite = lqr_finite(model.D, model.E, weights.Q, weights.R, duration, t)
        gains = finite.G

        def rhs(time, state):
            k = min(max(time / step, 0.0), steps - 1e-9)
            i = int(k)
            g = gains[i] + (k - i) * (gains[min(i + 1, steps)] - gains[i])
            return model.D @ state - model.E @ (g @ state)

        sol = solve_ivp(rhs, (0.0, t[-1]), x0, t_eval=t, method="LSODA", rtol=1e-9, atol=1e-14 * max(float(np.abs(x0).max()), 1e-300))
        if not sol.success:
            raise ControlDesignError(f"finite-horizon linear response failed: {sol.message}", parameter="horizon")
        x = sol.y.T
        u = -np.einsum("tij,tj->ti", gains, x)
    return LinearResponse(t, x[:, :3], x[:, 3:], u, settling_time(t, x[:, :3]), float(np.abs(u).max()))


def _gain_rows(case: AttitudeCase, steps: int, period: float) -> np.ndarray:
    """LQR gains at the control instants, (steps + 1, 3, 6)."""
    model = linear_model(case.inertia_kgm2, case.orbital_rate_rad_s)
    if case.horizon == "infinite":
        g = lqr_infinite(model.D, model.E, case.weights.Q, case.weights.R).G
        return np.ascontiguousarray(np.broadcast_to(np.asarray(g, float), (steps + 1, 3, 6)))
    finite = lqr_finite(model.D, model.E, case.weights.Q, case.weights.R, steps * period, np.arange(steps + 1) * period)
    return np.ascontiguousarray(finite.G, dtype=float)


def _raise_loop_failure(status: int, k: int, value: float, period: float) -> None:
    """The NumericalError of a closed loop that stopped at period k (closed_loop's status codes)."""
    if status == NOT_FINITE:
        raise NumericalError(f"the attitude state became non-finite at t = {k * period:g} s", parameter="attitude")
    if status == BUDGET_USED:
        raise NumericalError(
            f"the budget of {MAX_SUBSTEPS_PER_RUN} rigid-body steps was used up at t = {k * period:g} s, where the body "
            f"turns by {value:.3g} rad per control period: the loop has lost the attitude (a shorter control_period_s keeps it)",
            parameter="control_period_s",
        )
    raise NumericalError(
        f"the attitude reached pitch = {math.degrees(value):.1f} deg at t = {k * period:g} s, where the Euler-angle LQR feedback is singular",
        parameter="initial_euler_rad",
    )


def simulate_attitude(case: AttitudeCase) -> AttitudeResult:
    """Run the closed loop of ``case`` and the linear model beside it (see the module text).

    The run covers duration_s rounded down to whole control periods; the periods after the
    first run compiled (:mod:`~idsice_core.models.closed_loop`). About 15 ms for the Table 1 case
    (3000 periods, one loads evaluation per period in steady tracking); see bench/bench_attitude.py. A period in which the body turns by more than
    MAX_TURN_PER_STEP_RAD is integrated in substeps. Raises NumericalError if the attitude
    reaches pitch = +-90 deg, where the Euler-angle feedback of Eq. (31) is singular, or tumbles
    until MAX_SUBSTEPS_PER_RUN is used up (the loop has lost the attitude).
    """
    duration, period, steps = _check_timing(case.duration_s, case.control_period_s)
    w0 = case.orbital_rate_rad_s
    jx, jy, jz = (float(v) for v in check_inertia(case.inertia_kgm2))
    j_min = min(jx, jy, jz)
    spin_gg = 3.0 * w0 * w0 * (max(jx, jy, jz) - j_min) / j_min  # bound of the gravity gradient's |J^-1 M_g|, Eq. (23)
    gg = _gg_coefficients(gravity_gradient_tensor(case.inertia_kgm2, case.orbit_radius_m))
    gains = _gain_rows(case, steps, period)
    linear = linear_response(case.inertia_kgm2, w0, case.initial_euler_rad, case.initial_rates_rad_s,
                             duration_s=steps * period, step_s=period, weights=case.weights, horizon=case.horizon)
    allocator = Allocator(case.config, case.flow, case.surface, failed=case.failed, motor=case.motor, period_s=period, settings=case.allocation)
    start = initial_state(case.initial_euler_rad, case.initial_rates_rad_s, w0)
    state = tuple(float(v) for v in start.as_vector())
    if case.initial_deltas_rad is None:
        # the operating point, re-trimmed for zero torque when stuck elements sit elsewhere
        deltas = allocator.start(None)
        if allocator.any_stuck:
            deltas = allocator.solve(np.zeros(3), np.array([-1.0, 0.0, 0.0]), deltas, max_iterations=200).deltas_rad
    else:
        deltas = allocator.start(case.initial_deltas_rad)
    limit = case.closed_loop_iterations

    n2 = deltas.size
    xs, u_arr, m_arr, f_arr, r_arr, d_arr = (np.zeros((steps + 1, width)) for width in (6, 3, 3, 3, 3, n2))
    counters = np.zeros(3, dtype=np.int64)  # loads evaluations, tracked periods, rigid-body substeps
    # the first period (steps >= 1) has no earlier loads to predict from: the allocator solves it outright
    status, x, u, r1, value = observe(state, w0, gains[0])
    if status == RUNNING:
        deltas, loads, n_iter, ok = allocator.track(u, r1, deltas, None, limit)
        counters[0], counters[1] = n_iter, ok
        xs[0], u_arr[0], m_arr[0], f_arr[0], r_arr[0], d_arr[0] = x, u, loads.torque_Nm, loads.force_N, r1, deltas
        status, state, counters[2], value = advance(state, loads.torque_Nm, period, jx, jy, jz, w0, gg, j_min, spin_gg, 0,
                                                    MAX_TURN_PER_STEP_RAD, MAX_SUBSTEPS_PER_RUN)
    if status != RUNNING:
        _raise_loop_failure(status, 0, value, period)
    status, k, value = run_periods(1, steps, state, deltas, loads.torque_Nm, np.ascontiguousarray(loads.torque_jacobian), gains,
                                   period, w0, jx, jy, jz, gg, j_min, spin_gg, MAX_TURN_PER_STEP_RAD, MAX_SUBSTEPS_PER_RUN,
                                   limit, allocator.kernel_context,
                                   allocator.loads_context, xs, u_arr, m_arr, f_arr, r_arr, d_arr, counters)
    if status != RUNNING:
        _raise_loop_failure(status, k, value, period)
    iterations, converged = int(counters[0]), int(counters[1])

    t = np.arange(steps + 1) * period
    drag = np.einsum("ti,ti->t", f_arr, r_arr)
    energy = motor_energy(d_arr, case.motor)
    cmd_norm = np.sqrt((u_arr[:-1] ** 2).sum(axis=1))
    err_norm = np.sqrt(((m_arr[:-1] - u_arr[:-1]) ** 2).sum(axis=1))
    scale = float(cmd_norm.max()) if cmd_norm.size else 0.0
    series = AttitudeSeries(t, xs[:, :3], xs[:, 3:], u_arr, m_arr, d_arr, drag, energy.cumulative_J, linear.t_s, linear.euler_rad, linear.torque_Nm)
    return AttitudeResult(
        linear_settle_s=linear.settle_s,
        settle_s=settling_time(t, xs[:, :3]),
        peak_torque_Nm=float(np.abs(u_arr).max()),
        torque_error_rel=float(err_norm.max() / scale) if scale > 0 else 0.0,
        energy_J=energy.total_J,
        energy_per_element_J=energy.per_element_J,
        series=series,
        linear_peak_torque_Nm=linear.peak_torque_Nm,
        allocation_iterations=iterations / max(steps, 1),
        converged_fraction=converged / max(steps, 1),
        max_deflection_rad=float(np.abs(d_arr - np.pi / 2).max()),
    )


def table1_case(**overrides) -> AttitudeCase:
    """The paper's Table 1 case: Jx, Jy, Jz = 1.93, 1.55, 0.39 kg m^2, 1 deg, 0.001 deg/s, 500 km,
    NRLMSIS 2.1 with F10.7 = F10.7a = 150, Ap = 4, two-face surface, paper geometry."""
    from .space_weather import SpaceWeather
    from .environment import flow_condition

    surface = overrides.pop("surface", SurfaceModel())
    altitude = overrides.pop("altitude_m", TABLE1_ALTITUDE_M)
    flow = overrides.pop("flow", None)
    if flow is None:
        flow = flow_condition(altitude, surface, SpaceWeather(f107=150.0, f107a=150.0, ap=4.0))
    base = dict(
        config=Configuration(), inertia_kgm2=PAPER_TABLE1_INERTIA_KGM2.copy(), surface=surface, flow=flow, altitude_m=altitude,
        initial_euler_rad=TABLE1_INITIAL_EULER_RAD.copy(), initial_rates_rad_s=TABLE1_INITIAL_RATES_RAD_S.copy(),
    )
    base.update(overrides)
    return AttitudeCase(**base)


def yaw_maneuver_case(**overrides) -> AttitudeCase:
    """The paper's energy example: yaw 1 deg -> 0 deg, the other angles and all rates 0 (Table 1 otherwise)."""
    overrides.setdefault("initial_euler_rad", np.radians([0.0, 0.0, 1.0]))
    overrides.setdefault("initial_rates_rad_s", np.zeros(3))
    return table1_case(**overrides)


# --- what the closed loop did, against what it was asked (beyond the paper) -------------------
#: A closed loop has lost the attitude when, over the last DIVERGED_TAIL of its run, its largest
#: |Euler angle| exceeds DIVERGED_FACTOR x the largest initial one.
DIVERGED_TAIL = 0.1
DIVERGED_FACTOR = 1.5
#: The linear model (Eqs. 27-33) describes the closed loop while their Euler angles stay within
#: LINEAR_AGREEMENT x the largest initial |angle| of each other.
LINEAR_AGREEMENT = 0.1


@dataclass(frozen=True)
class LoopDiagnostics:
    """The closed loop against its command and against the linear model.

    peak_realised_Nm: largest |realised torque| component. saturated: the commanded torque
    exceeds authority_Nm about some axis at some sample (the allocation cannot realise it);
    saturated_fraction: share of such samples. diverged: see DIVERGED_FACTOR. linear_gap_rad:
    largest |closed-loop - linear| Euler angle; linear_valid: within LINEAR_AGREEMENT.
    """

    peak_realised_Nm: float
    saturated: bool
    saturated_fraction: float
    diverged: bool
    linear_gap_rad: float
    linear_valid: bool


def loop_diagnostics(series: AttitudeSeries, authority_Nm) -> LoopDiagnostics:
    """:class:`LoopDiagnostics` of a run's series; authority_Nm (3,): the largest torque about each body axis, N m."""
    authority = np.asarray(authority_Nm, float)
    over = (np.abs(series.torque_cmd_Nm) > authority * (1.0 + 1e-9)).any(axis=1)
    euler = np.asarray(series.euler_rad)
    reference = max(float(np.abs(euler[0]).max()), 1e-9)
    tail = np.abs(euler[int((1.0 - DIVERGED_TAIL) * len(euler)):]).max()
    linear = np.column_stack([np.interp(series.t_s, series.linear_t_s, series.linear_euler_rad[:, j]) for j in range(3)])
    gap = float(np.abs(euler - linear).max())
    return LoopDiagnostics(
        peak_realised_Nm=float(np.abs(series.torque_real_Nm).max()), saturated=bool(over.any()), saturated_fraction=float(over.mean()),
        diverged=bool(tail > DIVERGED_FACTOR * reference), linear_gap_rad=gap, linear_valid=bool(gap <= LINEAR_AGREEMENT * reference),
    )
