"""Orbital lifetime from days to centuries: orbit-averaged drag handing over to Cowell.

Method
------
1. **Mean elements.** The state is the mean semi-major axis a, the eccentricity vector in
   a frame that turns with the J2 apsidal motion, k = e (cos(w - phi), sin(w - phi)),
   the inclination i, the node RAAN and the accumulated apsidal angle phi (so
   w = atan2(k_y, k_x) + phi). This is non-singular at e = 0, which drag crosses.
   The initial mean elements are the time means of the osculating ones over one
   drag-free Cowell revolution; J2's secular rates move RAAN and w (Vallado Eq. 9-41,
   9-42). These J2 terms and the mean state live in :mod:`idsice_core.models.mean_elements`.
2. **Orbit-averaged drag.** The rates of a, of the eccentricity vector and of i are the
   means over one orbit, in mean anomaly, of the exact Gauss-vector forms
   da/dt = 2 a^2 (v . f) / mu and de/dt = (f x h + v x (r x f)) / mu, with the drag f of
   :func:`idsice_core.models.orbit.drag_acceleration` in co-rotating air. The orbit is sampled
   at K points evenly spaced in eccentric anomaly (the trapezoid rule, spectrally
   accurate for this periodic integrand; K grows with a e / H for eccentric orbits), at
   the times along that orbit, so NRLMSIS sees the real latitudes, longitudes and
   local times -- one NRLMSIS call per rate evaluation. The sampled radius is that of
   the J2-perturbed orbit, not of the mean ellipse (:func:`j2_radius_offset`: the mean
   radius of a circular orbit lies 1.5 J2 R^2/a (1 - 1.5 sin^2 i) below a, 10 km at
   low inclination, which is 20 % in density). K is at least 6 + 6 sin i (the density's
   structure in latitude and local time), which keeps the rate of a within 5e-4 of 64
   samples'. Lobatto IIIA collocation (:mod:`.collocated`; order 6, one NRLMSIS call per node
   and step, the iterations interpolating in an altitude stencil) integrates the mean
   elements, no step longer than 90 days nor letting a decay by more than half a scale height;
   ``method="rk45"`` (the Dormand-Prince 5(4) pair with scipy's step control and absolute
   tolerances, a density evaluation per stage) is the reference it is measured against.
   Many cases are stepped together (:class:`_CollocatedBatch`, :func:`estimate_lifetimes`):
   each takes its own steps, and every round evaluates all their nodes in one NRLMSIS call;
   one case alone (:func:`estimate_lifetime`) is a batch of one and gets the same numbers.
3. **Handover.** When the decay per revolution reaches ``handover_decay_fraction`` of the
   density scale height at perigee (or the perigee comes within ``handover_margin_m`` of
   the end altitude), averaging stops being valid; the mean state is turned back into an
   osculating one (at perigee, first order in J2) and
   :func:`idsice_core.models.orbit.propagate_deorbit` (Cowell) finishes the run. Cases that
   start past this point go straight to Cowell.

Accuracy: within 5 % of Cowell from hours to a year (tests; measured within 0.5 % on the
four test cases from 1.5 days to 300 days, :mod:`.collocated`), while the atmosphere's own uncertainty is
tens of percent. Two things keep the lifetime a continuous function of the inputs (a 1e-5
change of the area moves it by about 1e-5, not by the percent that a changed step sequence
would):

- no step spans more than ``max_step_days`` (90 days), half the period of the atmosphere's
  semiannual variation. Longer steps sampled the season at their stages: a 34-year lifetime
  (constant indices) then moved by up to 2.2 % between areas 1e-5 apart, 0.02 % at 90 days;
- with observed (CelesTrak) indices, every stage of a step takes the exact means of the daily
  indices over the step's span (:meth:`CaseIndices.span_means`), not the values of the day it
  falls on: a step of weeks sampled the day-to-day F10.7 and Ap at six instants, and a
  41-year lifetime moved by up to 4.9 % between areas 1e-5 apart (0.01 % with the means).
  The means are not free: NRLMSIS is concave in Ap, so the drag at the mean indices of a
  15-day step is 1-2 % above the mean of the daily drags (450 km, measured); over the
  InflateSail flight (72 d, 2017) the lifetimes are 0.8-1.5 % shorter than Cowell's (the
  single days gave 1.1-4.7 % longer).

Speed: a batch of a thousand multi-year cases, ~25 ms of CPU a case; a thousand lifetimes of hours, ~2 ms (bench/bench_compliance.py).

Compliance
----------
The lifetime is set against the 25-year guideline (IADC Space Debris Mitigation
Guidelines, 2007/2020; ISO 24113) and the 5-year rule (FCC 22-74, 2022, for US-licensed
LEO missions). A run that does not re-enter within its horizon fails both rules when the
horizon reaches them, and leaves them undetermined (None) when it does not.

Modules: :mod:`.lifetime_result` (settings, results, the rules), :mod:`.averaged` (the orbit-averaged
phase of a batch), :mod:`.estimate` (the entry points: one case, many, per mode, per launch date).
"""

from ..mean_elements import (  # the J2 terms are part of this module's API
    j2_radius_offset,
    j2_secular_rates,
    j2_short_period_sma,
)
from .averaged import AVERAGED_RTOL, _AveragedBatch, _AveragedPhase
from .collocated import _CollocatedBatch, lobatto_iiia
from .estimate import (
    COMPLIANCE_MODES,
    DEFAULT_LAUNCH_DATES,
    DEFAULT_LAUNCH_SPAN_S,
    compliance_by_mode,
    estimate_lifetime,
    estimate_lifetimes,
    launch_offsets_s,
    lifetimes_vs_launch,
)
from .lifetime_result import (
    DEFAULT_HORIZON_S,
    DEFAULT_LIFETIME_SETTINGS,
    RK45_REFERENCE_SETTINGS,
    RULE_5Y_S,
    RULE_25Y_S,
    Compliance,
    LifetimeResult,
    LifetimeSeries,
    LifetimeSettings,
    compliance_for,
)

__all__ = [
    "AVERAGED_RTOL", "COMPLIANCE_MODES", "Compliance", "DEFAULT_HORIZON_S", "DEFAULT_LAUNCH_DATES", "DEFAULT_LAUNCH_SPAN_S",
    "DEFAULT_LIFETIME_SETTINGS", "LifetimeResult", "RK45_REFERENCE_SETTINGS", "_CollocatedBatch", "lobatto_iiia", "LifetimeSeries", "LifetimeSettings", "RULE_25Y_S", "RULE_5Y_S",
    "_AveragedBatch", "_AveragedPhase", "compliance_by_mode", "compliance_for", "estimate_lifetime", "estimate_lifetimes",
    "j2_radius_offset", "j2_secular_rates", "j2_short_period_sma", "launch_offsets_s", "lifetimes_vs_launch",
]
