"""The orbit-averaged phase of many lifetimes, stepped together (the package docstring, steps 1-3)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ...constants import MU_EARTH, R_EARTH, SECONDS_PER_DAY
from ...errors import NumericalError, OrbitError
from ..mean_elements import _cross, _mean_state, _osculating_elements, j2_secular_rates
from ..orbit import DeorbitCase, DeorbitResult, TrackDensity, geodetic_from_cylindrical
from .kernels import drag_sums, orbit_samples
from .lifetime_result import LifetimeResult, LifetimeSettings, _finish

#: Step-size control of scipy's RK45 (scipy.integrate._ivp.rk), which the averaged phase repeats.
RK45_SAFETY, RK45_MIN_FACTOR, RK45_MAX_FACTOR = 0.9, 0.2, 10.0
#: Relative tolerance of the averaged phase (the absolute tolerances: :class:`LifetimeSettings`).
AVERAGED_RTOL = 1e-12


def _sum_samples(x: np.ndarray) -> np.ndarray:
    """Sum over axis 1 (the orbit samples), left to right, one addition at a time.

    A case's sum is then the same whatever the other cases of a batch and however many
    zero-weight samples pad it (numpy's pairwise sums depend on the length), so a case's
    lifetime does not depend on the company it is computed in.
    """
    total = x[:, 0].copy()
    for j in range(1, x.shape[1]):
        total += x[:, j]
    return total


def _combine(stages: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """sum_s coefficients[s] stages[:, s], left to right (as :func:`_sum_samples`)."""
    total = stages[:, 0] * coefficients[0]
    for s in range(1, len(coefficients)):
        total += stages[:, s] * coefficients[s]
    return total


def _col(x: np.ndarray) -> np.ndarray:
    """One value per row, against its samples."""
    return x[:, None]


@dataclass(frozen=True)
class _Samples:
    """The orbit samples of the rows ``w`` (of a rate evaluation's m rows) that are above the
    surface: their mean elements, the cases they belong to, the sample grid (``inside``: within a
    row's own K; ``rows``, ``cols``: its flat order), and the samples' ECI states and times."""

    w: np.ndarray
    a: np.ndarray
    e: np.ndarray
    inc: np.ndarray
    raan: np.ndarray
    phi: np.ndarray
    n: np.ndarray
    cases: np.ndarray
    inside: np.ndarray
    ecc_anomaly: np.ndarray
    kk: np.ndarray
    r: np.ndarray
    v: np.ndarray
    times: np.ndarray
    rows: np.ndarray
    cols: np.ndarray


class _AveragedBatch:
    """The orbit-averaged phases of many cases, stepped together.

    Each case keeps its own time, mean state, step size and step limit, and takes the steps
    of scipy's RK45 (the Dormand-Prince 5(4) pair of ``scipy.integrate.RK45``, its error norm,
    step-size factors and clipping; first step ten periods, no step past the horizon);
    every stage evaluates the mean-element rates of all the cases still running in one pass,
    with one atmosphere call. The cases share the atmosphere model, the force switches and
    the space-weather file (:func:`_batch_key`). Every sum runs case by case in a fixed order
    (:func:`_sum_samples`), and NRLMSIS is pointwise, so a case gets the same lifetime alone
    (:func:`estimate_lifetime`) as in any batch (:func:`estimate_lifetimes`).

    One rate evaluation (:meth:`rates`, module docstring step 2) samples each case's orbit at
    K points (K from a e / H), plus, at the end of a step, the altitude stencil (+-1 km) of
    the sample next to perigee, whose scale height sets the handover test and the step limit.
    """

    def __init__(self, cases: list[DeorbitCase], settings: LifetimeSettings) -> None:
        self.cases = cases
        self.settings = settings
        self.bc = np.array([c.ballistic_coefficient_m2_kg for c in cases])
        self.end_alt = np.array([c.end_alt_m for c in cases])
        self.include_j2 = cases[0].include_j2
        self.corotating = cases[0].corotating_atmosphere
        self.density = TrackDensity.for_cases(cases)
        self.evaluations = 0  # rate evaluations of one case, summed over the cases

    def samples(self, t: np.ndarray, y: np.ndarray, idx: np.ndarray, k: np.ndarray | None = None,
                shift: np.ndarray | None = None) -> "_Samples | None":
        """The K orbit samples of the rows of cases ``idx`` (m,) at times ``t`` (m,) and mean states
        ``y`` (m, 6) that are above the surface (module docstring, step 2), or None if none is.
        ``k`` (m,): each row's K (default: from its orbit); ``shift`` (m,): an offset of the
        samples' eccentric anomalies, rad (the trapezoid rule holds for any offset)."""
        a, kx, ky, inc, raan, phi = y.T
        e = np.hypot(kx, ky)
        with np.errstate(invalid="ignore"):
            ok = (a * (1.0 - e) > R_EARTH) & (e < 1.0)
        if not ok.any():
            return None
        w = np.flatnonzero(ok)
        a, e, inc, raan, phi, t_w, cases = a[w], e[w], inc[w], raan[w], phi[w], t[w], idx[w]
        argp = np.arctan2(ky[w], kx[w]) + phi
        k = self.sample_count(a, e, inc) if k is None else np.asarray(k, float)[w]
        kk = k[:, None]
        j = np.arange(int(k.max()), dtype=float)[None, :]
        inside = j < kk  # samples past a case's own K have weight 0
        shift = np.zeros(w.size) if shift is None else np.asarray(shift, float)[w]
        ecc_anomaly, r, v, times, n = orbit_samples(t_w, a, e, inc, raan, argp, k, int(k.max()), shift, self.include_j2)
        rows, cols = np.nonzero(inside)
        return _Samples(w, a, e, inc, raan, phi, n, cases, inside, ecc_anomaly, kk, r, v, times, rows, cols)

    def sample_count(self, a: np.ndarray, e: np.ndarray, inc: np.ndarray) -> np.ndarray:
        """K of orbits (a, e, i): at least ``min_samples`` and ``6 + 6 sin i`` (the density's
        structure in latitude and local time along an inclined orbit: the orbit-averaged rate of
        a is then within 5e-4 of 64 samples' at 300-800 km, inclinations 0-98 deg; 4 samples were
        6 % off at 800 km sun-synchronous), plus 2 a e / H: the integrand is ~exp((a e / H) cos E),
        whose trapezoid error decays once K >> a e / H; H = 40 km is a low-side scale height, so
        K depends on the orbit only."""
        s = self.settings
        low = np.maximum(s.min_samples, np.ceil(6.0 + 6.0 * np.abs(np.sin(inc)) - 1e-9))
        return np.clip(np.ceil(low + 2.0 * a * e / 40e3), s.min_samples, s.max_samples)

    def assemble(self, p: "_Samples", rho: np.ndarray):
        """The mean-element rates (m_w, 6) of the rows of ``p`` from the density (m_w, Kmax) at
        their samples (0 past a row's own K), and the rate of a."""
        e, inc, raan, phi, a = p.e, p.inc, p.raan, p.phi, p.a
        r, v = p.r, p.v
        power, e_dot, h_dot, h_vec = drag_sums(r, v, np.ascontiguousarray(rho, float), self.bc[p.cases], p.inside, e,
                                               p.ecc_anomaly, p.kk[:, 0], self.corotating)
        h_norm = np.sqrt(np.sum(h_vec * h_vec, axis=-1))
        a_dot = 2.0 * a * a / MU_EARTH * power
        node = np.stack([np.cos(raan), np.sin(raan), np.zeros_like(raan)], axis=-1)
        h_hat = h_vec / h_norm[:, None]
        q_hat = _cross(h_hat, node)
        ex_dot, ey_dot = np.sum(e_dot * node, axis=-1), np.sum(e_dot * q_hat, axis=-1)
        cp, sp = np.cos(phi), np.sin(phi)
        sin_i = np.sin(inc)
        hz_dot = (h_dot[:, 2] - np.sum(h_hat * h_dot, axis=-1) * h_hat[:, 2]) / h_norm
        polar = sin_i > 1e-9
        i_dot = np.where(polar, -hz_dot / np.where(polar, sin_i, 1.0), 0.0)
        if self.include_j2:
            raan_dot, argp_dot = j2_secular_rates(a, e, inc)
        else:
            raan_dot = argp_dot = np.zeros_like(a)
        return np.stack([a_dot, cp * ex_dot + sp * ey_dot, -sp * ex_dot + cp * ey_dot, i_dot, raan_dot, argp_dot], axis=-1), a_dot

    def rates(self, t: np.ndarray, y: np.ndarray, idx: np.ndarray, *, diagnostics: bool = True,
              span: tuple[np.ndarray, np.ndarray] | None = None):
        """Mean-element rates (m, 6) of cases ``idx`` (m,) at times ``t`` (m,) and mean states
        ``y`` (m, 6); their handover diagnostics (3, m): the density scale height at the sample
        next to perigee, the decay of a per revolution and the mean perigee altitude, m; and
        ``bad`` (m,): the air had no finite density (an error of the case).

        The rows of states below the surface are NaN, so that the step is rejected. Without
        ``diagnostics`` (the inner stages of a step, whose diagnostics nothing reads) the
        stencil is not evaluated and the diagnostics are NaN; the rates are the same. ``span``
        (start, end) (m,), s: the step the stage belongs to; observed space weather then enters
        as its means over the step (module docstring, step 2), not as the day of the stage.
        """
        m = len(idx)
        out = np.full((m, 6), np.nan)
        diag = np.full((3, m), np.nan)
        bad = np.zeros(m, bool)
        p = self.samples(t, y, idx)
        if p is None:
            return out, diag, bad
        w, rows, cols = p.w, p.rows, p.cols
        self.evaluations += w.size
        # one atmosphere call: every sample, and the stencil of the first one (next to perigee)
        copies = 2 if diagnostics else 0
        pr = np.concatenate([p.r[rows, cols], *[p.r[:, 0]] * copies])
        pt = np.concatenate([p.times[rows, cols], *[p.times[:, 0]] * copies])
        pc = np.concatenate([p.cases[rows], *[p.cases] * copies])
        d = self.density.stencil
        offset = np.concatenate([np.zeros(rows.size), *([np.full(w.size, -d), np.full(w.size, d)] if diagnostics else [])])
        lat, alt = geodetic_from_cylindrical(np.hypot(pr[:, 0], pr[:, 1]), pr[:, 2])
        if span is not None:
            span = tuple(np.concatenate([x[w][rows], *[x[w]] * copies]) for x in span)
        log_rho = self.density.log_density(pc, lat, np.arctan2(pr[:, 1], pr[:, 0]), pt, (alt + offset)[:, None], span)[:, 0]
        rho = np.zeros(p.inside.shape)
        rho[rows, cols] = np.exp(log_rho[:rows.size])
        finite = np.isfinite(rho).all(axis=1)
        if not finite.all():
            bad[w[~finite]] = True
            rho[~finite] = 0.0
        out[w], a_dot = self.assemble(p, rho)
        if diagnostics:
            low, high = log_rho[rows.size:rows.size + w.size], log_rho[rows.size + w.size:]
            diag[:, w] = [1.0 / np.maximum((low - high) / (2.0 * d), 1e-9), np.abs(a_dot) * 2.0 * np.pi / p.n, p.a * (1.0 - p.e) - R_EARTH]
        return out, diag, bad

    def _air_error(self, k: int, t: float) -> NumericalError:
        f107, f107a, _ = self.density.indices.at(k, t)
        return NumericalError(f"NRLMSIS gave a non-finite density at t = {t:.6g} s (F10.7 = {f107:g}, F10.7a = {f107a:g}): "
                              "the space-weather indices are outside the model's range", parameter="space_weather")

    def run(self, horizon: float) -> list[_AveragedPhase]:
        """The averaged phase of every case: its lifetime, the Cowell case that finishes it, or its error."""
        s = self.settings
        n = len(self.cases)
        from scipy.integrate import RK45  # here: scipy.integrate costs ~0.3 s to import, and a de-orbit sweep never needs it

        a_coef, b_coef, c_coef, e_coef = RK45.A, RK45.B, RK45.C, RK45.E
        exponent = -1.0 / (RK45.error_estimator_order + 1)
        atol = np.array([s.sma_tolerance_m, s.eccentricity_tolerance, s.eccentricity_tolerance,
                         s.angle_tolerance_rad, s.angle_tolerance_rad, s.angle_tolerance_rad])
        y = np.array([_mean_state(c) for c in self.cases]).reshape(n, 6)
        t = np.zeros(n)
        everyone = np.arange(n)
        f, diag, bad = self.rates(t, y, everyone)
        phases = [_AveragedPhase([0.0], [y[k].copy()], horizon) for k in range(n)]
        for k in np.flatnonzero(bad):
            phases[k].error = self._air_error(k, 0.0)
        running = ~bad & ~_handover_due(s, self.end_alt, diag[1], diag[0], diag[2])
        for k in np.flatnonzero(~bad & ~running):
            phases[k].hand_over(self.cases[k], 0.0, y[k])
        # the first step: ten periods (but not past the horizon); no step limit until the first step is taken
        h_abs = np.minimum(10.0 * 2.0 * np.pi * np.sqrt(y[:, 0] ** 3 / MU_EARTH), horizon)
        max_step = np.full(n, np.inf)
        fresh = np.ones(n, bool)  # the next attempt starts a step (RK45 clips the step size there)
        rejected = np.zeros(n, bool)  # a step of this attempt was rejected before (no growth on acceptance)
        while running.any():
            act = np.flatnonzero(running)
            ta, ya = t[act], y[act]
            min_step = 10.0 * np.abs(np.nextafter(ta, np.inf) - ta)
            h = h_abs[act]
            start = fresh[act]
            h = np.where(start & (h > max_step[act]), max_step[act], np.where(start & (h < min_step), min_step, h))
            too_small = h < min_step
            t_new = np.minimum(ta + h, horizon)
            h = t_new - ta
            stage = np.empty((act.size, RK45.n_stages + 1, 6))
            stage[:, 0] = f[act]
            failed_air = np.zeros(act.size, bool)
            span = (ta, t_new)
            for i in range(1, RK45.n_stages):
                stage[:, i], _, worse = self.rates(ta + c_coef[i] * h, ya + _combine(stage, a_coef[i, :i]) * h[:, None], act,
                                                   diagnostics=False, span=span)
                failed_air |= worse
            y_new = ya + h[:, None] * _combine(stage, b_coef)
            f_new, diag_new, worse = self.rates(ta + h, y_new, act, span=span)
            failed_air |= worse
            stage[:, -1] = f_new
            scale = atol + np.maximum(np.abs(ya), np.abs(y_new)) * AVERAGED_RTOL
            error = _combine(stage, e_coef) * h[:, None] / scale
            error_norm = np.sqrt(np.sum(error * error, axis=1) / 6.0)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                growth = RK45_SAFETY * error_norm**exponent
            accept = (error_norm < 1.0) & ~too_small & ~failed_air
            factor = np.where(error_norm == 0.0, RK45_MAX_FACTOR, np.minimum(RK45_MAX_FACTOR, growth))
            factor = np.where(rejected[act], np.minimum(1.0, factor), factor)
            shrink = np.where(np.isnan(growth), RK45_MIN_FACTOR, np.maximum(RK45_MIN_FACTOR, growth))
            h_abs[act] = np.abs(h) * np.where(accept, factor, shrink)
            rejected[act] = ~accept
            fresh[act] = accept
            for pos in np.flatnonzero(too_small | failed_air):
                k = act[pos]
                running[k] = False
                phases[k].error = (self._air_error(k, float(ta[pos])) if failed_air[pos] else OrbitError(
                    "the orbit-averaged integration failed: Required step size is less than spacing between numbers.",
                    parameter="case"))
            for pos in np.flatnonzero(accept):
                k = act[pos]
                t[k], y[k], f[k] = t_new[pos], y_new[pos], f_new[pos]
                phase = phases[k]
                phase.ts.append(float(t[k]))
                phase.ys.append(y[k].copy())
                scale_height, decay, perigee = diag_new[:, pos]
                if _handover_due(s, self.end_alt[k], decay, scale_height, perigee):
                    running[k] = False
                    phase.hand_over(self.cases[k], float(t[k]), y[k].copy())
                elif t[k] >= horizon:
                    running[k] = False
                    phase.result = _finish(phase.ts, phase.ys, None, horizon, "orbit-averaged", None, None)
                else:  # let a step decay a by at most a fraction of the scale height
                    a_dot = decay / (2.0 * math.pi * math.sqrt(y[k, 0] ** 3 / MU_EARTH))
                    max_step[k] = min(s.max_step_scale_heights * scale_height / max(a_dot, 1e-300), s.max_step_days * SECONDS_PER_DAY)
        return phases


def _handover_due(settings: LifetimeSettings, end_alt_m, decay_per_rev, scale_height, perigee_alt):
    """Whether averaging stops (scalars or arrays): the decay per revolution reached its fraction of
    the scale height at perigee, or the mean perigee is within the margin of the end altitude."""
    decay = np.asarray(decay_per_rev) >= settings.handover_decay_fraction * np.asarray(scale_height)
    low = np.asarray(perigee_alt) <= np.asarray(end_alt_m) + settings.handover_margin_m
    return decay | low


@dataclass
class _AveragedPhase:
    """The orbit-averaged phase of one lifetime, and what the Cowell phase must finish.

    ``result``: the lifetime when this phase alone decides it (no handover, or the averaged
    perigee already at the end altitude); else ``final``: the Cowell case from the handover;
    ``error``: the failure of the case (raised by :func:`estimate_lifetime`).
    """

    ts: list
    ys: list
    horizon: float
    t_hand: float = 0.0
    result: LifetimeResult | None = None
    final: DeorbitCase | None = None
    error: Exception | None = None

    def hand_over(self, case: DeorbitCase, t_hand: float, y_hand: np.ndarray) -> None:
        """End the averaged phase at ``t_hand`` (mean state ``y_hand``): the lifetime, or the Cowell case to finish."""
        self.t_hand = t_hand
        elements = _osculating_elements(y_hand, case.include_j2) if t_hand > 0.0 else case.elements
        # the averaged perigee already at the end altitude; at t = 0 Cowell starts from the case's own
        # state, which is above the end altitude unless the run starts at a perigee on it
        if t_hand > 0.0 and elements.perigee_alt_m <= case.end_alt_m:
            self.result = _finish(self.ts, self.ys, t_hand, self.horizon, "orbit-averaged", None, t_hand)
            return
        self.final = replace(
            case,
            elements=elements,
            epoch=case.epoch + np.timedelta64(int(round(t_hand * 1e9)), "ns"),
            space_weather=case.space_weather.shifted(t_hand),
            max_duration_s=self.horizon - t_hand if self.horizon - t_hand > 0 else 1.0,
        )

    def finish(self, cowell: DeorbitResult) -> None:
        """The lifetime once the Cowell phase (of ``final``) has run, or its failure."""
        if cowell.status == "failed":
            self.error = NumericalError(cowell.message, parameter=cowell.failed_parameter or "case")
            return
        method = "Cowell" if self.t_hand == 0.0 else "orbit-averaged + Cowell"
        lifetime = None if cowell.reentry_s is None else self.t_hand + cowell.reentry_s
        self.result = _finish(self.ts, self.ys, lifetime, self.horizon, method, cowell, self.t_hand)

