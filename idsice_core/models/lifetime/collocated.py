"""The orbit-averaged phase by Lobatto IIIA collocation: one NRLMSIS call per node and step.

:class:`_CollocatedBatch` integrates the same mean-element rates as :class:`~.averaged._AveragedBatch`
(the package docstring, step 2), with the same step limits, but not with RK45:

- each step is one polynomial of degree s - 1 through s Lobatto nodes in time (both ends
  among them: the first is the previous step's last, so a step evaluates s - 1 new nodes;
  order 2 s - 2, :func:`lobatto_iiia`). Its quadrature integrates the atmosphere's
  semiannual variation over a 90-day step as well as the Dormand-Prince pair does
  (worst-phase error 5.9e-4 against 9.0e-4 of a cosine over half its period);
- the nodes' orbits are sampled once per step, at a predicted state, with the density at
  three altitudes each (the stencil, ``stencil_m`` apart) in one NRLMSIS call for every node
  of every case; the fixed-point iterations of the collocation equations then interpolate
  log(rho) in altitude at the iterates' samples (:meth:`TrackDensity.interpolate`), and a node
  whose samples move further than the stencil allows is evaluated again;
- a step is as long as the limits allow: ``max_step_days``, ``max_step_scale_heights`` of
  decay of a, and the horizon. No step is rejected, so the step sequence is a continuous
  function of the inputs.

Per step this costs s - 1 = 3 density evaluations of the orbit's samples (and a fresh one for
the few nodes whose samples moved: ~0.3 a step), where RK45 took 6.4 (6 stages and its
rejections). Observed indices enter each node as their means over its share of the step (its
quadrature weight, centred on it), not over the whole step: the whole-step means of RK45 made
lifetimes 0.5 % too long on 90-day steps. Over the InflateSail flight (46 and 73 days, daily
indices) the lifetimes are 2.4 % and 0.2 % short of Cowell's (whole-step means: 1.9 % and 0.8 %;
RK45: 1.6 % and 0.8 %): NRLMSIS is concave in Ap, and no mean of the indices is the mean drag.

Measured (``python bench/bench_compliance.py --accuracy``, 2026-12-25):

- the multi-year case of issue 26 (the paper's sail at scale 0.08 on a 20 kg host from 800 km
  circular, i 9 deg, CelesTrak's indices from 2027; 40 of its Monte Carlo samples, lifetimes
  7-23 years) against a converged reference (RK45 with 32 samples, 15-day steps and 2 m on a;
  a second one, 24 samples and 10-day steps, is 1.9e-3 rms from it: the reference's own floor,
  the instants at which the samples meet the longitude and universal-time terms): 2.6e-3 rms,
  9.2e-3 at most, mean -9e-5. RK45 (16 samples, 90-day steps): 6.2e-3 rms, 1.5e-2 at most,
  mean +4.9e-3. The same cases in 187 node evaluations each instead of 403;
- against full Cowell (``bench/bench_orbit.py --accuracy``): 1.5 d -0.46 % (RK45 -0.44 %),
  3.8 d +0.01 % (-0.05 %), 17.6 d +0.06 % (+0.50 %), 302 d +0.09 % (-0.05 %);
- the sweeps' tolerance (:data:`SWEEP_TOLERANCE`) moves lifetimes by 1e-6 against 300 times
  tighter, the horizontal refresh distance (:data:`REFRESH_HORIZONTAL_M`) by 3e-4 rms against
  half of it (a node's orbit-averaged rate of a is within 3e-4 of a fresh evaluation for
  samples 20 km away, 7e-3 for 100 km).
"""

from __future__ import annotations

import math

import numpy as np

from ...constants import MU_EARTH, R_EARTH, SECONDS_PER_DAY
from ...errors import OrbitError
from ..mean_elements import _mean_state, j2_secular_rates
from ..orbit import DeorbitCase, TrackDensity
from ..orbit.epoch import _geodetic_up, geodetic_from_cylindrical
from .averaged import _AveragedBatch, _AveragedPhase, _handover_due, _Samples, _sum_samples
from .lifetime_result import LifetimeSettings, _finish

#: Most fixed-point sweeps of a step's collocation equations, and most fresh evaluations of a node.
MAX_SWEEPS = 30
MAX_REFRESHES = 3
#: Convergence of the sweeps: every change below these (a, m; the eccentricity vector and i; RAAN, phi, rad).
SWEEP_TOLERANCE = np.array([0.3, 3e-7, 3e-7, 3e-7, 3e-6, 3e-6])
#: A node is evaluated again when one of its samples moved further than this many stencil
#: spacings in altitude, or this far horizontally (m), from where its density was evaluated.
REFRESH_VERTICAL = 1.5
REFRESH_HORIZONTAL_M = 20e3


def _argp(y: np.ndarray) -> np.ndarray:
    """The argument of perigee of mean states (m, 6), rad."""
    return np.arctan2(y[:, 2], y[:, 1]) + y[:, 5]


def _wrap(angle: np.ndarray) -> np.ndarray:
    """An angle in [-pi, pi)."""
    return np.mod(angle + np.pi, 2.0 * np.pi) - np.pi


def lobatto_iiia(s: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes c (s,) and coefficients A (s, s) of the s-stage Lobatto IIIA collocation (order 2 s - 2).

    c: 0, the roots of P'_{s-1}(2 x - 1), 1 (Hairer, Wanner, Solving ODEs II, IV.5);
    A[i, j] = the integral from 0 to c[i] of the j-th Lagrange polynomial of the nodes; the last
    row is the quadrature's weights (the method is stiffly accurate) and the first is zero.
    """
    if not isinstance(s, (int, np.integer)) or not 3 <= s <= 8:
        raise OrbitError(f"collocation_nodes must be an integer in [3, 8], got {s!r}", parameter="collocation_nodes")
    interior = np.sort(np.polynomial.legendre.Legendre.basis(s - 1).deriv().roots().real)
    c = np.concatenate([[0.0], 0.5 * (interior + 1.0), [1.0]])
    powers = np.arange(s)
    lagrange = np.linalg.inv(np.vander(c, s, increasing=True))  # column j: the coefficients of l_j
    integrals = c[:, None] ** (powers + 1)[None, :] / (powers + 1)[None, :]
    return c, integrals @ lagrange


class _CollocatedBatch(_AveragedBatch):
    """The orbit-averaged phases of many cases by Lobatto IIIA collocation (the module docstring).

    As :class:`_AveragedBatch`: each case its own time, state and step; every evaluation of a
    round in one pass and one atmosphere call; each case stops sweeping once it has converged,
    its sums in a fixed order, so that a case gets the same lifetime alone as in any batch.
    """

    def __init__(self, cases: list[DeorbitCase], settings: LifetimeSettings) -> None:
        super().__init__(cases, settings)
        self.density = TrackDensity.for_cases(cases, stencil_m=settings.stencil_m)
        self.nodes, self.matrix = lobatto_iiia(settings.collocation_nodes)
        self.sweeps = 0  # fixed-point sweeps of one case, summed over the cases
        self.refreshes = 0  # nodes evaluated again
        self.retries = 0  # steps taken again, half as long

    # --- the density at the samples ---------------------------------------------------------
    def fresh(self, p: _Samples, span) -> tuple:
        """NRLMSIS at the samples of ``p``, at three altitudes each: the stencil, padded to
        (m_w, Kmax): reference positions, geodetic verticals, altitudes, log(rho) (..., 3)."""
        rows, cols = p.rows, p.cols
        pr = p.r[rows, cols]
        lat, alt = geodetic_from_cylindrical(np.hypot(pr[:, 0], pr[:, 1]), pr[:, 2])
        ra = np.arctan2(pr[:, 1], pr[:, 0])
        if span is not None:
            span = tuple(x[p.w][rows] for x in span)
        log_rho = self.density.log_density(p.cases[rows], lat, ra, p.times[rows, cols], alt[:, None] + self.density.offsets, span)
        self.evaluations += p.w.size
        shape = p.inside.shape
        r_ref = p.r.copy()
        up = np.zeros(shape + (3,))
        up[rows, cols] = _geodetic_up(lat, ra)
        altitude = np.zeros(shape)
        altitude[rows, cols] = alt
        padded = np.zeros(shape + (3,))
        padded[rows, cols] = log_rho
        return r_ref, up, altitude, padded

    def evaluate(self, p: _Samples, stencil: tuple):
        """Rates (m_w, 6) from the density interpolated in ``stencil`` at the samples of ``p``;
        the rate of a; whether every density was finite; each row's largest vertical (in
        stencil spacings) and horizontal (m) distance of a sample from where it was evaluated;
        and each row's d log(rho) / dh, 1/m, the samples' slopes weighted by their density."""
        rho, _, horizontal, vertical = self.density.interpolate(stencil, p.r)
        inside = p.inside
        rho = np.where(inside, rho, 0.0)
        finite = np.isfinite(rho).all(axis=1)
        rho[~finite] = 0.0
        rates, a_dot = self.assemble(p, rho)
        log_rho = stencil[3]
        slope = (log_rho[..., 2] - log_rho[..., 0]) / (2.0 * self.density.stencil)
        total = _sum_samples(rho)
        with np.errstate(invalid="ignore", divide="ignore"):
            gradient = np.where(total > 0.0, _sum_samples(rho * slope) / total, 0.0)
        return (rates, a_dot, finite, np.max(np.where(inside, vertical, 0.0), axis=1) / self.density.stencil,
                np.max(np.where(inside, horizontal, 0.0), axis=1), gradient)

    def _diagnostics(self, p: _Samples, stencil: tuple, a_dot: np.ndarray) -> np.ndarray:
        """(3, m_w): the scale height at the sample next to perigee (from its stencil), the decay
        of a per revolution and the mean perigee altitude, m (as :meth:`rates` gives them)."""
        log_rho = stencil[3][:, 0]
        scale_height = 1.0 / np.maximum((log_rho[:, 0] - log_rho[:, 2]) / (2.0 * self.density.stencil), 1e-9)
        return np.array([scale_height, np.abs(a_dot) * 2.0 * math.pi / p.n, p.a * (1.0 - p.e) - R_EARTH])

    # --- the steps --------------------------------------------------------------------------
    def _step_limit(self, y: np.ndarray, diag: np.ndarray) -> np.ndarray:
        """The longest step from each state: a decays by at most ``max_step_scale_heights`` scale
        heights and at most ``max_step_days`` pass (the limits of RK45's steps)."""
        s = self.settings
        a_dot = diag[1] / (2.0 * math.pi * np.sqrt(y[:, 0] ** 3 / MU_EARTH))
        with np.errstate(divide="ignore"):
            by_decay = s.max_step_scale_heights * diag[0] / np.maximum(a_dot, 1e-300)
        return np.minimum(by_decay, s.max_step_days * SECONDS_PER_DAY)

    def _predict(self, y0: np.ndarray, f0: np.ndarray, scale_height: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """States (m, q, 6) ``tau`` (m, q) s after ``y0`` (m, 6): a as if its rate grew as
        exp(-da / H) with the scale height H at perigee, the eccentricity vector and i in
        proportion, RAAN and phi at the mean of J2's rates at the start and at the predicted a."""
        a_dot = f0[:, None, 0]
        height = scale_height[:, None]
        da = height * np.log(np.maximum(1.0 + a_dot * tau / height, 0.2))
        with np.errstate(divide="ignore", invalid="ignore"):
            growth = np.where(a_dot * tau != 0.0, da / (a_dot * tau), 1.0)
        y = y0[:, None, :] + f0[:, None, :] * tau[..., None]
        y[..., 0] = y0[:, None, 0] + da
        y[..., 1:4] = y0[:, None, 1:4] + f0[:, None, 1:4] * (tau * growth)[..., None]
        if self.include_j2:
            raan_dot, argp_dot = j2_secular_rates(y[..., 0], np.hypot(y[..., 1], y[..., 2]), y[..., 3])
            y[..., 4] = y0[:, None, 4] + 0.5 * (f0[:, None, 4] + raan_dot) * tau
            y[..., 5] = y0[:, None, 5] + 0.5 * (f0[:, None, 5] + argp_dot) * tau
        return y

    def _start(self, y: np.ndarray):
        """Rates, diagnostics and failed air of every case at its initial state."""
        n = y.shape[0]
        f = np.full((n, 6), np.nan)
        diag = np.full((3, n), np.nan)
        bad = np.ones(n, bool)
        p = self.samples(np.zeros(n), y, np.arange(n))
        if p is not None:
            stencil = self.fresh(p, None)
            rates, a_dot, finite, *_ = self.evaluate(p, stencil)
            f[p.w], diag[:, p.w], bad[p.w] = rates, self._diagnostics(p, stencil, a_dot), ~finite
        return f, diag, bad

    def _collocate(self, t0, y0, f0, h, scale_height, act):
        """One step of every case ``act`` from (t0, y0) with rate f0 over h (module docstring):
        (end states (m, 6), end rates (m, 6), end diagnostics (3, m), failed air (m,), and
        retry (m,): the step must be taken again, half as long)."""
        c, matrix = self.nodes, self.matrix
        q = c.size - 1
        m = act.size
        tau = c[None, 1:] * h[:, None]
        states = self._predict(y0, f0, scale_height, tau).reshape(m * q, 6)
        cases = np.repeat(act, q)
        times = (t0[:, None] + tau).ravel()
        # observed indices: each node takes their means over its share of the step (its weight), centred on it
        half = 0.5 * matrix[-1, 1:][None, :] * h[:, None]
        span = ((t0[:, None] + tau - half).ravel(), (t0[:, None] + tau + half).ravel())
        k_count = self.sample_count(states[:, 0], np.hypot(states[:, 1], states[:, 2]), states[:, 3])
        width = int(k_count.max())
        stencil = (np.zeros((m * q, width, 3)), np.zeros((m * q, width, 3)), np.zeros((m * q, width)), np.zeros((m * q, width, 3)))
        rates = np.full((m * q, 6), np.nan)
        air = np.zeros(m, bool)
        settled = np.zeros(m, bool)
        stale = np.ones(m * q, bool)  # the node needs a fresh density
        # the argument of perigee where each node's density was evaluated: the samples of later
        # sweeps keep their places on the orbit (a near-circular orbit's perigee wanders)
        argp_ref = np.zeros(m * q)
        refreshes = np.zeros(m, int)
        retry_broken = np.zeros(m, bool)  # the iterates diverged: the step was too long
        node = np.arange(q)[None, :]
        for _ in range(MAX_SWEEPS + MAX_REFRESHES):
            todo = np.flatnonzero(~settled)
            if todo.size == 0:
                break
            rows = (todo[:, None] * q + node).ravel()
            need = stale[rows]
            argp_ref[rows[need]] = _argp(states[rows[need]])
            p = self.samples(times[rows], states[rows], cases[rows], k_count[rows], _wrap(argp_ref[rows] - _argp(states[rows])))
            if p is None or p.w.size < rows.size:  # a node below the surface: the step cannot be taken
                valid = np.zeros(rows.size, bool)
                if p is not None:
                    valid[p.w] = True
                lost = todo[~valid.reshape(todo.size, q).all(axis=1)]
                retry_broken[lost] = settled[lost] = True
                continue
            if need.any():
                sub = rows[need]
                part = self.samples(times[sub], states[sub], cases[sub], k_count[sub])
                new = self.fresh(part, tuple(x[sub] for x in span))
                w = new[2].shape[1]
                for x, y in zip(stencil, new):
                    x[sub, :w] = y
                stale[sub] = False
            w = p.inside.shape[1]
            got, _, finite, vertical, horizontal, gradient = self.evaluate(p, tuple(x[rows, :w] for x in stencil))
            rates[rows] = got
            air[todo] |= ~finite.reshape(todo.size, q).all(axis=1)
            old = states[rows].reshape(todo.size, q, 6)
            new_states = self._newton(y0[todo], f0[todo], h[todo], old, got.reshape(todo.size, q, 6),
                                      gradient.reshape(todo.size, q))
            with np.errstate(invalid="ignore"):
                change = np.max(np.abs(new_states - old) / SWEEP_TOLERANCE, axis=(1, 2))
            states[rows] = new_states.reshape(-1, 6)
            self.sweeps += todo.size
            broken = ~np.isfinite(change)
            done = (change <= 1.0) | air[todo] | broken
            moved = ((vertical > REFRESH_VERTICAL) | (horizontal > REFRESH_HORIZONTAL_M)).reshape(todo.size, q)
            again = done & moved.any(axis=1) & ~broken & ~air[todo] & (refreshes[todo] < MAX_REFRESHES)
            refreshes[todo[again]] += 1
            stale[rows[(moved & again[:, None]).ravel()]] = True
            self.refreshes += int((moved & again[:, None]).sum())
            settled[todo[done & ~again & ~broken]] = True
            done_broken = todo[broken]
            settled[done_broken] = True
            retry_broken[done_broken] = True
        retry = (~settled | retry_broken) & ~air  # did not converge: the step was too long
        end = np.full((m, 6), np.nan)
        end_rates = np.full((m, 6), np.nan)
        diag = np.full((3, m), np.nan)
        ok = np.flatnonzero(~air & ~retry)
        if ok.size:
            last = ok * q + (q - 1)
            p = self.samples(times[last], states[last], cases[last], k_count[last], _wrap(argp_ref[last] - _argp(states[last])))
            valid = np.zeros(last.size, bool)
            if p is not None:
                valid[p.w] = True
            retry[ok[~valid]] = True
            ok, last = ok[valid], last[valid]
            if ok.size:
                w = p.inside.shape[1]
                sten = tuple(x[last, :w] for x in stencil)
                end_rates[ok], a_dot, finite, *_ = self.evaluate(p, sten)
                air[ok] |= ~finite
                end[ok] = states[last]
                diag[:, ok] = self._diagnostics(p, sten, a_dot)
        # a decay past twice the step limit: the rate at the start (the step's limit) misjudged the step
        retry[ok] |= np.abs(end[ok, 0] - y0[ok, 0]) > 2.0 * self.settings.max_step_scale_heights * scale_height[ok]
        return end, end_rates, diag, air, retry

    def _newton(self, y0, f0, h, states, slopes, gradient) -> np.ndarray:
        """The next iterate (m, q, 6) of the collocation equations Y_i = y0 + h sum_j A[i, j] F(Y_j)
        from ``states`` (m, q, 6) and their rates ``slopes``: a simplified Newton step on a,
        with F's dependence on a through the density (d log(rho) / da = ``gradient``, (m, q), for
        a, the eccentricity vector and i) and J2's (RAAN and phi rates as a^-3.5); the other
        components follow. The sums run in a fixed order (a case alone = in a batch)."""
        matrix = self.matrix
        q = slopes.shape[1]
        d_slope = slopes * gradient[..., None]
        d_slope[..., 4:6] = -3.5 * slopes[..., 4:6] / states[..., 0:1]
        residual = np.empty(states.shape[:2])
        system = np.empty(states.shape[:2] + (q,))
        for i in range(q):
            total = matrix[i + 1, 0] * f0[:, 0]
            for j in range(q):
                total = total + matrix[i + 1, j + 1] * slopes[:, j, 0]
                system[:, i, j] = (1.0 if i == j else 0.0) - h * matrix[i + 1, j + 1] * d_slope[:, j, 0]
            residual[:, i] = y0[:, 0] + h * total - states[:, i, 0]
        with np.errstate(invalid="ignore", over="ignore"):
            step_a = np.linalg.solve(system, residual[..., None])[..., 0]
        out = np.empty_like(states)
        for i in range(q):
            total = matrix[i + 1, 0] * f0
            for j in range(q):
                total = total + matrix[i + 1, j + 1] * (slopes[:, j] + d_slope[:, j] * step_a[:, j, None])
            out[:, i] = y0 + h[:, None] * total
        return out

    def run(self, horizon: float) -> list[_AveragedPhase]:
        """The averaged phase of every case: its lifetime, the Cowell case that finishes it, or its error."""
        s = self.settings
        n = len(self.cases)
        y = np.array([_mean_state(case) for case in self.cases]).reshape(n, 6)
        t = np.zeros(n)
        phases = [_AveragedPhase([0.0], [y[k].copy()], horizon) for k in range(n)]
        f, diag, bad = self._start(y)
        for k in np.flatnonzero(bad):
            phases[k].error = self._air_error(k, 0.0)
        running = ~bad & ~_handover_due(s, self.end_alt, diag[1], diag[0], diag[2])
        for k in np.flatnonzero(~bad & ~running):
            phases[k].hand_over(self.cases[k], 0.0, y[k])
        max_step = self._step_limit(y, diag)
        scale_height = diag[0].copy()
        while running.any():
            act = np.flatnonzero(running)
            t0 = t[act]
            h = np.minimum(max_step[act], horizon - t0)
            too_small = h < 10.0 * np.abs(np.nextafter(t0, np.inf) - t0)
            for k in act[too_small]:
                running[k] = False
                phases[k].error = OrbitError("the orbit-averaged integration failed: its step is less than the spacing between "
                                             "numbers", parameter="case")
            act, t0, h = act[~too_small], t0[~too_small], h[~too_small]
            if act.size == 0:
                continue
            y_new, f_new, diag_new, air, retry = self._collocate(t0, y[act], f[act], h, scale_height[act], act)
            max_step[act[retry]] = 0.5 * h[retry]
            self.retries += int(retry.sum())
            for pos in np.flatnonzero(air):
                k = act[pos]
                running[k] = False
                phases[k].error = self._air_error(k, float(t0[pos]))
            accepted = np.flatnonzero(~air & ~retry)
            k = act[accepted]
            t[k], y[k], f[k] = t0[accepted] + h[accepted], y_new[accepted], f_new[accepted]
            scale, decay, perigee = diag_new[:, accepted]
            scale_height[k] = scale
            due = _handover_due(s, self.end_alt[k], decay, scale, perigee)
            max_step[k] = self._step_limit(y[k], diag_new[:, accepted])
            for j, case in enumerate(k):
                phase = phases[case]
                phase.ts.append(float(t[case]))
                phase.ys.append(y[case].copy())
                if due[j]:
                    running[case] = False
                    phase.hand_over(self.cases[case], float(t[case]), y[case].copy())
                elif t[case] >= horizon:
                    running[case] = False
                    phase.result = _finish(phase.ts, phase.ys, None, horizon, "orbit-averaged", None, None)
        return phases
