"""Cowell propagation of de-orbit cases, one at a time or batched; the re-entry spread over solar activity."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from ...errors import NumericalError, OrbitError, check_range
from ..space_weather import SpaceWeather
from .case import DEFAULT_SETTINGS, DeorbitCase, IntegratorSettings
from .collocation import _Arc, _collocation, _first_crossing, _Nodes
from .density_kernels import track_points
from .kernels import corrector_iterations, lu_factor, node_density
from .step_kernels import corrector_sweeps, predictor_loop, predictor_start, refreshed_newton_matrices, step_sizes
from .deorbit_result import DeorbitResult, _format_duration, _result_of, _SeriesRecorder
from .track_density import TrackDensity

#: Before NRLMSIS is called, the nodes are converged with the drag guessed to this fraction of
#: ``density_refresh_m``.
PREDICTOR_TOLERANCE_FRACTION = 0.1
#: A fixed-point correction larger than this fraction of the radius means the iteration
#: diverges: the step is halved at once.
DIVERGENCE_FRACTION = 0.01
#: The Newton matrix is rebuilt with the evaluated drag when the drag's terms in it
#: (h^2 |a_drag| / H + 2 h |a_drag| / v) exceed this; below, the guessed drag's matrix is kept.
NEWTON_DRAG_SHARE = 1e-3


def propagate_deorbit(case: DeorbitCase, settings: IntegratorSettings = DEFAULT_SETTINGS) -> DeorbitResult:
    """Cowell propagation of one case to the end altitude or ``case.max_duration_s``.

    Raises :class:`NumericalError` if the integration fails (it should not for valid
    input); reaching the time limit is a result, not an error.
    """
    result = propagate_deorbit_batch([case], settings)[0]
    if result.status == "failed":
        raise NumericalError(result.message, parameter=result.failed_parameter or "case")
    return result


def propagate_deorbit_batch(cases: Sequence[DeorbitCase], settings: IntegratorSettings = DEFAULT_SETTINGS, *,
                            record_series: bool = True) -> list[DeorbitResult]:
    """Cowell propagation of many cases at once, vectorised with numpy.

    Each case keeps its own time, step and state; every fixed-point iteration evaluates
    the forces of all active cases' nodes together, and each step's densities come from
    one NRLMSIS call for the whole batch. Cases may differ in everything except the
    force-model switches and the atmosphere model, which group the batch. Results are
    in the order of ``cases``; a case that fails numerically gets status "failed".
    """
    cases = list(cases)
    if not cases:
        return []
    for k, case in enumerate(cases):
        if not isinstance(case, DeorbitCase):
            raise OrbitError(f"cases[{k}] must be a DeorbitCase, got {type(case).__name__}", parameter=f"cases[{k}]")
    if not isinstance(settings, IntegratorSettings):
        raise OrbitError("settings must be IntegratorSettings", parameter="settings")
    groups: dict[tuple, list[int]] = {}
    for k, case in enumerate(cases):
        # pymsis takes one storm-time switch per call, and one file of observed indices per batch
        weather = case.space_weather
        observed = (getattr(weather, "sha256", None), bool(getattr(weather, "storm_time", False)))
        groups.setdefault((case.atmosphere, case.include_j2, case.corotating_atmosphere, observed), []).append(k)
    results: list[DeorbitResult | None] = [None] * len(cases)
    # Fixed-point iterates of a step that is too long can overflow before the step is
    # rejected (finiteness and divergence are checked explicitly): no warnings for those.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for (_, j2, corot, _), idx in groups.items():
            for k, res in zip(idx, _Group([cases[k] for k in idx], settings, j2, corot, record_series).run()):
                results[k] = res
    return results  # type: ignore[return-value]


@dataclass(frozen=True)
class _Step:
    """A trial step of the active cases ``act`` (m,): start position r0 (m, 3), m, velocity
    v0 (m, 3), m/s, and time t0 (m,), s; the start radius rn, m, and squared speed speed2,
    m^2/s^2; Cd A / m bc, m^2/kg; the step h, s."""

    act: np.ndarray
    r0: np.ndarray
    v0: np.ndarray
    t0: np.ndarray
    rn: np.ndarray
    speed2: np.ndarray
    bc: np.ndarray
    h: np.ndarray


class _Group:
    """The propagation of cases that share the force-model switches and the atmosphere.

    Each case has its own state, time and step; the arrays here are per case (n,). Each
    pass of :meth:`run` tries one step for all active cases: step control, predictor,
    corrector, then the terminal event or the step's end.
    """

    def __init__(self, cases: Sequence[DeorbitCase], settings: IntegratorSettings, include_j2: bool, corotating: bool,
                 record_series: bool) -> None:
        n = len(cases)
        self.cases, self.settings = cases, settings
        self.include_j2, self.corotating = include_j2, corotating
        self.col = _collocation(int(settings.nodes))
        states = [c.elements.state_eci() for c in cases]
        self.r = np.array([x[0] for x in states])  # ECI position, m
        self.v = np.array([x[1] for x in states])  # ECI velocity, m/s
        self.t = np.zeros(n)  # time since the epoch, s
        self.bc = np.array([c.ballistic_coefficient_m2_kg if c.include_drag else 0.0 for c in cases])  # m^2/kg
        self.end_alt = np.array([float(c.end_alt_m) for c in cases])
        self.t_max = np.array([float(c.max_duration_s) for c in cases])
        self.density = TrackDensity.for_cases(cases, settings.density_stencil_m, settings.density_stencil_nodes)
        self.active = np.ones(n, bool)
        self.status = np.array(["running"] * n, dtype=object)
        self.reentry = np.full(n, np.nan)
        self.fail_reason = [""] * n
        self.fail_parameter: list[str | None] = [None] * n
        self.n_steps = np.zeros(n, int)
        self.h_cap = np.full(n, np.inf)  # s: halved by a rejected step, doubled by an accepted one
        self.bad_air = np.zeros(n, bool)  # NRLMSIS gave a non-finite density (indices outside its range)
        # step-control data from the end of the last step (or the start): density, kg/m^3, the
        # geodetic altitude where it was evaluated, m, its scale height, m, the local vertical
        self.rho_last, self.alt_last, self.scale_height, self.up_last = np.empty(n), np.empty(n), np.empty(n), np.empty((n, 3))
        start = (self._air(np.arange(n), self.r[:, None, :], self.t[:, None]) if np.any(self.bc > 0.0)
                 else self.density.vacuum(self.r[:, None, :]))
        self._keep_air(np.arange(n), start, start[1][:, 0])
        self.series = _SeriesRecorder(self.col, self.t, self.r, self.v, record_series, settings.series_points_per_step)

    def run(self) -> list[DeorbitResult]:
        """Steps until every case has re-entered, reached its time limit or failed."""
        while np.any(self.active):
            if self._fail_where_air_is_bad():
                continue
            step = self._choose_step()
            if step is None:  # some cases failed: the others start over without them
                continue
            nodes, ok = self._predict(step)
            stencil, node_alt, converged = self._correct(step, nodes, ok)
            accepted = self._halve_rejected(step, converged)
            if np.any(accepted):
                self._end_steps(step, nodes, stencil, node_alt, accepted)
        series = self.series.all_series(len(self.cases))
        return [_result_of(self.cases[k], self.status[k], self.reentry[k], self.fail_reason[k], self.n_steps[k],
                           series[k], self.fail_parameter[k]) for k in range(len(self.cases))]

    # --- the air ---------------------------------------------------------------------------------
    def _air(self, cases_idx, points, times):
        """The density stencil at ``points``; cases where it is not finite are flagged
        (and get a harmless stencil: they fail at the end of the step)."""
        stencil = self.density.evaluate(cases_idx, points, times)
        finite = np.isfinite(stencil[3]).all(axis=(1, 2))
        if not finite.all():
            self.bad_air[cases_idx[~finite]] = True
            stencil[3][~finite] = -1000.0
        return stencil

    def _keep_air(self, idx, stencil, up) -> None:
        """Keeps for the step control of cases ``idx`` the air of a one-point ``stencil``
        (k, 1, ...) and the local vertical ``up`` (k, 3)."""
        self.rho_last[idx] = np.exp(stencil[3][:, 0, 1])
        self.alt_last[idx] = stencil[2][:, 0]
        self.scale_height[idx] = self.density.scale_height(stencil)[:, 0]
        self.up_last[idx] = up

    # --- failures --------------------------------------------------------------------------------
    def _fail(self, idx, reasons, parameter: str | None = None) -> None:
        """Ends the cases ``idx`` as failed, each with its reason."""
        for k, reason in zip(idx, reasons):
            self.fail_reason[k] = reason
            if parameter is not None:
                self.fail_parameter[k] = parameter
        self.status[idx] = "failed"
        self.active[idx] = False

    def _fail_where_air_is_bad(self) -> bool:
        """Fails the active cases where NRLMSIS gave a non-finite density; True if any."""
        bad = np.flatnonzero(self.bad_air & self.active)
        if not bad.size:
            return False
        reasons = []
        for k in bad:
            f107, f107a, _ = self.density.indices.at(k, self.t[k])
            reasons.append(f"failed: NRLMSIS gave a non-finite density at t = {self.t[k]:.6g} s (F10.7 = {float(f107):g}, "
                           f"F10.7a = {float(f107a):g}): the indices are outside the model's range")
        self._fail(bad, reasons, "space_weather")
        return True

    # --- step control ----------------------------------------------------------------------------
    def _choose_step(self) -> _Step | None:
        """The next trial step of the active cases (its size: :func:`.kernels.step_sizes`), or None
        if some of them failed: the orbit became unbound, the step fell below ``min_step_s`` or
        the step budget is spent."""
        act = np.flatnonzero(self.active)
        settings = self.settings
        r0, v0, t0, rn, speed2, inv_a, period, h = step_sizes(
            act, self.r, self.v, self.t, self.rho_last, self.bc, self.up_last, self.alt_last, self.scale_height, self.h_cap,
            self.t_max, settings.steps_per_revolution, settings.drag_step_fraction, settings.plunge_alt_m,
            settings.plunge_scale_height_step_fraction, settings.scale_height_step_fraction)
        if np.any(inv_a <= 0.0):
            bad = act[inv_a <= 0.0]
            self._fail(bad, ["failed: the orbit became unbound"] * bad.size)
            return None
        if self._fail_below_floor(act, t0, h) or self._fail_over_budget(act, period):
            return None
        return _Step(act, r0, v0, t0, rn, speed2, self.bc[act], h)

    def _fail_below_floor(self, act, t0, h) -> bool:
        """Fails the cases whose step ``h`` (s) fell below ``min_step_s`` with more time than
        that left; True if any."""
        floor = self.settings.min_step_s
        below = (h < floor) & (self.t_max[act] - t0 > floor)
        if not np.any(below):
            return False
        bad = act[below]
        self._fail(bad, [f"failed: step size fell below {floor:g} s at t = {self.t[k]:.6g} s: the drag (Cd A / m = "
                         f"{self.bc[k]:.3g} m^2/kg) changes the orbit faster than the integrator can follow" for k in bad])
        return True

    def _fail_over_budget(self, act, period) -> bool:
        """Fails the cases that used up ``max_steps``, saying whether the drag forced short
        steps or the run is too long for the budget; True if any."""
        settings = self.settings
        spent = self.n_steps[act] >= settings.max_steps
        if not np.any(spent):
            return False
        bad = act[spent]
        reasons = []
        for k, free_step in zip(bad, period[spent] / settings.steps_per_revolution):
            mean_step = self.t[k] / self.n_steps[k]
            why = (f"the drag (Cd A / m = {self.bc[k]:.3g} m^2/kg) allows only short steps" if mean_step < 0.1 * free_step
                   else "the orbit decays too slowly for a step-by-step run of this length")
            reasons.append(f"failed: the budget of {settings.max_steps} integration steps was used up at t = {self.t[k]:.6g} s "
                           f"({_format_duration(self.t[k])}) before re-entry, {mean_step:.3g} s per step: {why}")
        self._fail(bad, reasons)
        return True

    def _halve_rejected(self, step: _Step, converged) -> np.ndarray:
        """Halves the step cap of the cases whose step did not converge or met bad air;
        returns which steps are accepted (m,)."""
        accepted = converged & ~self.bad_air[step.act]
        rejected = ~accepted
        if np.any(rejected):
            self.h_cap[step.act[rejected]] = 0.5 * step.h[rejected]
        return accepted

    # --- predictor -------------------------------------------------------------------------------
    def _predict(self, step: _Step) -> tuple[_Nodes, np.ndarray]:
        """Predictor: two-body arcs through the nodes and the drag there, with the last density
        carried to the arcs' altitudes by the last scale height, as the first guess; then the
        nodes converged with that guessed drag, so that one NRLMSIS call sees them.
        Simplified-Newton iterations (two-body gravity gradient, the guessed drag's Jacobians)
        stop once no node moves by more than PREDICTOR_TOLERANCE_FRACTION x ``density_refresh_m``.
        Returns the nodes and which cases stayed finite and between half and twice the start
        radius (m,); the others are reset."""
        act, settings, col = step.act, self.settings, self.col
        t, base, big_f, positions, velocities, drag_guess, matrices = predictor_start(
            step.r0, step.v0, step.t0, step.h, col.c, col.abar, col.a, self.rho_last[act], self.alt_last[act],
            self.scale_height[act], step.bc, self.corotating, self.include_j2)
        nodes = _Nodes.of_arrays(col, step.h, t, base, big_f, positions, velocities)
        nodes.newton, nodes.pivots = lu_factor(matrices)
        ok = np.ones(act.size, bool)
        predictor_loop(nodes.positions, nodes.velocities, nodes.big_f, nodes.newton, nodes.pivots, step.h, col.abar, col.a,
                       drag_guess, self.include_j2, step.rn, ok, PREDICTOR_TOLERANCE_FRACTION * settings.density_refresh_m,
                       settings.max_iterations)
        if not ok.all():
            nodes.reset(~ok, step.v0)
        return nodes, ok

    # --- corrector -------------------------------------------------------------------------------
    def _correct(self, step: _Step, nodes: _Nodes, ok: np.ndarray):
        """Corrector: NRLMSIS at the predicted nodes (one call), then simplified-Newton
        iterations with that density until no node moves by more than ``iteration_rtol``
        times the radius, or the iteration diverges (a move over DIVERGENCE_FRACTION of it).
        Returns the density stencil, the nodes' geodetic altitudes (m, (m, s)) and which
        steps converged (m,)."""
        settings = self.settings
        drag_on = step.bc > 0.0
        stencil = (self._air(step.act, nodes.positions, nodes.t) if drag_on.any()
                   else self.density.vacuum(nodes.positions))
        self._refresh_newton(step, nodes, stencil)
        m = step.act.size
        converged = np.zeros(m, bool)
        alt = np.empty(nodes.t.shape)
        live = ok & drag_on
        todo = np.arange(m)  # the steps still iterating: a converged step stops, whatever the others do
        col, left = self.col, settings.max_iterations
        while left > 0:
            todo, done, rho, alt_todo, stale, finished = corrector_sweeps(
                todo, left, nodes.positions, nodes.velocities, nodes.big_f, nodes.newton, nodes.pivots, step.h, col.abar, col.a,
                *stencil,
                self.density.stencil, settings.density_refresh_m, live, step.bc, self.include_j2, self.corotating, step.rn, ok,
                converged, DIVERGENCE_FRACTION, settings.iteration_rtol, alt)
            left -= done
            if finished:
                break
            # a live step's nodes left their stencil: NRLMSIS there afresh, then this iteration's corrector
            rho, alt[todo] = self._fresh_density(step, nodes, stencil, live, todo, rho, alt_todo, stale)
            going = corrector_iterations(todo, nodes.positions, nodes.velocities, nodes.big_f, nodes.newton, nodes.pivots, step.h,
                                         col.abar, col.a, rho, step.bc, self.include_j2, self.corotating, step.rn,
                                         ok, converged, DIVERGENCE_FRACTION, settings.iteration_rtol)
            left -= 1
            if not going.any():
                break
            todo = todo[going]
        return stencil, alt, converged

    def _refresh_newton(self, step: _Step, nodes: _Nodes, stencil) -> None:
        """Rebuilds the Newton matrix with the evaluated drag for the cases where the drag's
        terms in it (h^2 |a_drag| / H + 2 h |a_drag| / v) exceed NEWTON_DRAG_SHARE (each case
        on its own: its iterates do not depend on the rest of the batch)."""
        col = self.col
        g, matrices = refreshed_newton_matrices(nodes.positions, nodes.velocities, *stencil, self.density.stencil, step.bc,
                                                self.corotating, step.h, step.speed2, col.abar, col.a, NEWTON_DRAG_SHARE)
        if g.size:
            nodes.newton[g], nodes.pivots[g] = lu_factor(matrices)

    def _fresh_density(self, step: _Step, nodes: _Nodes, stencil, live, todo, rho, alt, stale):
        """Density (kg/m^3) and geodetic altitude (m) at the nodes of the steps ``todo`` (k,),
        each (k, s), from the stencil, where ``stale`` (k,) steps (``live`` steps with a node
        more than ``density_refresh_m`` horizontally, or twice the stencil vertically, from
        where its density was evaluated) get a fresh NRLMSIS stencil (written into ``stencil``)."""
        stencil_m, refresh_m = self.density.stencil, self.settings.density_refresh_m
        g = np.flatnonzero(stale)
        steps = todo[g]
        fresh = self._air(step.act[steps], nodes.positions[steps], nodes.t[steps])
        for part, new in zip(stencil, fresh):
            part[steps] = new
        rho[g], alt[g] = node_density(steps, nodes.positions, *stencil, stencil_m, refresh_m, live)[:2]
        return rho, alt

    # --- the end of a step -------------------------------------------------------------------------
    def _end_steps(self, step: _Step, nodes: _Nodes, stencil, node_alt, accepted) -> None:
        """Ends the accepted steps: at the re-entry where a step reaches the end altitude (at a
        node, whose interpolated altitude is mm-accurate, or at its end), else at the step's
        end, where the next step starts."""
        everyone = bool(accepted.all())  # the usual pass: no indexing of the steps' arrays
        g = np.arange(accepted.size) if everyone else np.flatnonzero(accepted)
        arc = (_Arc(step.act, step.r0, step.v0, step.t0, step.h, nodes.big_f) if everyone else
               _Arc(step.act[g], step.r0[g], step.v0[g], step.t0[g], step.h[g], nodes.big_f[g]))
        r1, v1, t1 = arc.end(self.col)
        _, alt1, _, up1 = (x[:, 0] for x in track_points(np.ascontiguousarray(r1)[:, None, :]))
        end_alt = self.end_alt[arc.idx]
        crossing = (np.min(node_alt if everyone else node_alt[g], axis=1) <= end_alt) | (alt1 <= end_alt)
        # step control from the last node (closest to the end of the step)
        if not crossing.any():
            self._advance(arc, r1, v1, t1, tuple(x[g, -1:] for x in stencil), up1)
            return
        self._reenter(arc[np.flatnonzero(crossing)])
        keep = np.flatnonzero(~crossing)
        last = tuple(x[g[keep], -1:] for x in stencil)
        self._advance(arc[keep], r1[keep], v1[keep], t1[keep], last, up1[keep])

    def _reenter(self, arc: _Arc) -> None:
        """Terminal event: the cases of ``arc`` end at the first time their geodetic altitude
        reaches the end altitude on the collocation polynomial; their series ends there."""
        theta = _first_crossing(self.col, arc.r0, arc.v0, arc.h, arc.big_f, self.end_alt[arc.idx])
        rc, vc = arc.state_at(self.col, theta)
        tc = arc.t0 + theta * arc.h
        self.reentry[arc.idx] = tc
        self.status[arc.idx] = "reentered"
        self.active[arc.idx] = False
        self.n_steps[arc.idx] += 1
        self.series.record_inside(arc, theta)
        self.series.record(arc.idx, tc, rc, vc)

    def _advance(self, arc: _Arc, r1, v1, t1, last, up1) -> None:
        """The cases of ``arc`` move to their steps' end (r1, m; v1, m/s; t1, s) and their step
        cap doubles; the air of the last node (``last``) and the vertical at the end (geodetic
        vertical ``up1`` (k, 3)) steer the next step. Cases at their time limit end there."""
        kk = arc.idx
        self.r[kk], self.v[kk], self.t[kk] = r1, v1, t1
        self.n_steps[kk] += 1
        self.h_cap[kk] = np.minimum(2.0 * self.h_cap[kk], np.inf)
        self._keep_air(kk, last, up1)
        self.series.record_inside(arc, np.ones(kk.size))
        self.series.record(kk, t1, r1, v1)
        out_of_time = kk[self.t[kk] >= self.t_max[kk] * (1.0 - 1e-12)]
        self.status[out_of_time] = "max_duration"
        self.active[out_of_time] = False


# --- studies ------------------------------------------------------------------------------------------
#: Solar-activity levels of the re-entry spread, sfu: low, moderate and high F10.7.
SPREAD_F107 = (70.0, 150.0, 250.0)


def spread_cases(case: DeorbitCase, f107_values=SPREAD_F107) -> list[DeorbitCase]:
    """The runs of the re-entry spread: ``case`` at constant F10.7 = F10.7a equal to each
    value, with the case's Ap (or its cycle's)."""
    values = [float(x) for x in np.atleast_1d(check_range("f107_values", f107_values, 0.0, 400.0, unit="sfu", error=OrbitError))]
    ap = case.space_weather.ap
    return [replace(case, space_weather=SpaceWeather(f107=f, f107a=f, ap=ap)) for f in values]


def reentry_spread(case: DeorbitCase, f107_values=SPREAD_F107,
                   settings: IntegratorSettings = DEFAULT_SETTINGS) -> dict[float, float | None]:
    """Re-entry time, s (None if not within the case's limit), of each run of
    :func:`spread_cases`, all in one batch."""
    runs = spread_cases(case, f107_values)
    results = propagate_deorbit_batch(runs, settings, record_series=False)
    return {run.space_weather.f107: res.reentry_s for run, res in zip(runs, results)}
