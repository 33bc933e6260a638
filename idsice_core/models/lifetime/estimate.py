"""Lifetimes of one case or many (:func:`estimate_lifetime`, :func:`estimate_lifetimes`), per mode
and against the launch date."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...constants import SECONDS_PER_JULIAN_YEAR
from ...errors import OrbitError, check_range
from ..aero import SurfaceModel
from ..environment import DEFAULT_EPOCH
from ..geometry import Configuration, Mode
from ..orbit import DEFAULT_SETTINGS, DeorbitCase, IntegratorSettings, OrbitElements, deorbit_attitude, propagate_deorbit_batch
from ..space_weather import SolarCycle, SpaceWeather
from .averaged import _AveragedBatch, _AveragedPhase
from .collocated import _CollocatedBatch
from .lifetime_result import DEFAULT_LIFETIME_SETTINGS, LifetimeResult, LifetimeSettings, _horizon

def _batch_key(case: DeorbitCase) -> tuple:
    """What the cases of one :class:`_AveragedBatch` (and one Cowell group) must share."""
    weather = case.space_weather
    return (case.atmosphere, case.include_j2, case.corotating_atmosphere, getattr(weather, "sha256", None),
            bool(getattr(weather, "storm_time", False)))


def _phases(cases, max_duration_s, settings: LifetimeSettings, cowell_settings: IntegratorSettings, series: bool,
            counter: list | None = None, propagate=None) -> list[_AveragedPhase]:
    """Every case's averaged phase, batched by :func:`_batch_key`, then all their Cowell phases in one batch
    (``propagate(finals)``, default :func:`propagate_deorbit_batch` with ``cowell_settings``: a caller that
    runs them in one batch with its own runs, whose results are the same, a case's being its own)."""
    cases = list(cases)
    for k, case in enumerate(cases):
        if not isinstance(case, DeorbitCase):
            raise OrbitError(f"case must be a DeorbitCase, got {type(case).__name__}", parameter="case")
    horizon = _horizon(max_duration_s)
    phases: list[_AveragedPhase | None] = [None] * len(cases)
    groups: dict[tuple, list[int]] = {}
    for k, case in enumerate(cases):
        groups.setdefault(_batch_key(case), []).append(k)
    for idx in groups.values():
        batch = (_CollocatedBatch if settings.method == "collocation" else _AveragedBatch)([cases[k] for k in idx], settings)
        # trial states of too long a step may overflow before the step is rejected (checked explicitly)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            for k, phase in zip(idx, batch.run(horizon)):
                phases[k] = phase
        if counter is not None:
            counter.append(batch.evaluations)
    open_ = [p for p in phases if p.error is None and p.result is None]
    finals = [p.final for p in open_]
    runs = propagate(finals) if propagate is not None else propagate_deorbit_batch(finals, cowell_settings, record_series=series)
    for phase, cowell in zip(open_, runs):
        phase.finish(cowell)
    return phases


def estimate_lifetime(case: DeorbitCase, *, max_duration_s: float | None = None,
                      settings: LifetimeSettings = DEFAULT_LIFETIME_SETTINGS,
                      cowell_settings: IntegratorSettings = DEFAULT_SETTINGS) -> LifetimeResult:
    """Lifetime of ``case`` (its spacecraft, orbit, space weather and end altitude).

    ``max_duration_s`` is the search horizon (default 100 years, beyond both rules; the
    case's own ``max_duration_s`` only bounds Cowell runs). Reaching it gives
    "did not re-enter within N days" and ``days = None``. The same computation as
    :func:`estimate_lifetimes` of one case.
    """
    phase = _phases([case], max_duration_s, settings, cowell_settings, True)[0]
    if phase.error is not None:
        raise phase.error
    return phase.result


def estimate_lifetimes(cases, *, max_duration_s: float | None = None, settings: LifetimeSettings = DEFAULT_LIFETIME_SETTINGS,
                       cowell_settings: IntegratorSettings = DEFAULT_SETTINGS, series: bool = True,
                       ) -> list[LifetimeResult | None]:
    """The lifetimes of many cases at once, each equal to :func:`estimate_lifetime` of it.

    The orbit-averaged phases are stepped together (one NRLMSIS call per RK stage for all
    the cases of one atmosphere and space-weather file), then the Cowell phases run in one
    batch (:func:`~idsice_core.models.orbit.propagate_deorbit_batch`). A case gets the same
    numbers alone as in any batch (tests: bit for bit). ``series=False`` leaves the Cowell
    phase out of the results' series (cheaper). A case that fails is None, and
    :func:`estimate_lifetime` of it raises the error that names the failure.
    """
    return [None if p.error is not None else p.result
            for p in _phases(cases, max_duration_s, settings, cowell_settings, series)]


# --- compliance per mode -----------------------------------------------------------------------------
COMPLIANCE_MODES = (Mode.OF, Mode.DO, Mode.CS)


def compliance_by_mode(config: Configuration, elements: OrbitElements, *, surface: SurfaceModel = SurfaceModel(),
                       space_weather: SpaceWeather | SolarCycle = SpaceWeather(), epoch=DEFAULT_EPOCH,
                       atmosphere: str = "nrlmsis2.1", end_alt_m: float = 100e3, modes=COMPLIANCE_MODES,
                       max_duration_s: float | None = None) -> dict[Mode | str, LifetimeResult]:
    """Lifetime and compliance of the spacecraft left in each mode for good.

    OF: sails deployed edge-on; DO: sails face-on; CS: the stowed 1U; ``"TUMBLE"`` (if
    asked for): random tumbling. Mass from the geometry, Cd and area from
    :func:`idsice_core.models.orbit.ballistic_properties`. Keyed by :class:`Mode`, or by
    ``"TUMBLE"``.
    """
    out: dict[Mode | str, LifetimeResult] = {}
    for mode in modes:
        case = DeorbitCase.for_mode(config, mode, elements, surface=surface, space_weather=space_weather, epoch=epoch,
                                    atmosphere=atmosphere, end_alt_m=end_alt_m)
        out[deorbit_attitude(mode)] = estimate_lifetime(case, max_duration_s=max_duration_s)
    return out


#: Launch dates of :func:`lifetimes_vs_launch` by default: 12 over one mean solar cycle (11 years).
DEFAULT_LAUNCH_DATES = 12
DEFAULT_LAUNCH_SPAN_S = 11.0 * SECONDS_PER_JULIAN_YEAR


def launch_offsets_s(count: int = DEFAULT_LAUNCH_DATES, span_s: float = DEFAULT_LAUNCH_SPAN_S) -> np.ndarray:
    """``count`` launch dates evenly over ``span_s`` from the epoch, s after it (the epoch first)."""
    if not isinstance(count, (int, np.integer)) or not 1 <= count <= 100:
        raise OrbitError(f"count must be an integer in [1, 100], got {count!r}", parameter="launch_dates")
    check_range("span_s", span_s, 0.0, 50.0 * SECONDS_PER_JULIAN_YEAR, unit="s", error=OrbitError)
    return np.arange(count) * (float(span_s) / count)


def lifetimes_vs_launch(case: DeorbitCase, offsets_s, *, max_duration_s: float | None = None,
                        settings: LifetimeSettings = DEFAULT_LIFETIME_SETTINGS,
                        cowell_settings: IntegratorSettings = DEFAULT_SETTINGS, propagate=None) -> list[LifetimeResult]:
    """The lifetime of ``case`` launched ``offsets_s`` later, all dates in one batch
    (:func:`estimate_lifetimes`: each equals :func:`estimate_lifetime` of its date).

    The spacecraft and its orbit are the same; the epoch moves, and with it the space weather:
    observed indices are those of the new dates, a solar cycle's phase advances with the
    date, constant indices stay. The first failure is raised. ``propagate``: as :func:`_phases`'s.
    """
    shifted = [replace(case, epoch=case.epoch + np.timedelta64(int(round(dt * 1e9)), "ns"),
                       space_weather=case.space_weather.shifted(float(dt)))
               for dt in np.asarray(offsets_s, float)]
    phases = _phases(shifted, max_duration_s, settings, cowell_settings, True, propagate=propagate)
    for phase in phases:
        if phase.error is not None:
            raise phase.error
    return [p.result for p in phases]
