r"""What a calibration needs from the twin: registered surveys, traffic, deflections, carry-over.

:func:`calibration_data` builds a :class:`track_twin.calibration.CalibrationData` from the
surveys of one section and the train events:

* the surveys, in date order, are registered on the first (the replay's registration: a start,
  which :func:`track_twin.calibration.calibrate` refines), their mean rail low-passed at four
  survey steps (:func:`track_twin.calibration.posterior.smoothed_survey`) and interpolated
  linearly onto every second sample of the first survey's grid (0.5 m for 0.25 m surveys: the
  low-passed noise is then nearly independent from point to point, which the likelihood
  assumes);
* the load cycles between two surveys are the axles of the trains between their dates
  (midnight UTC, as the replay);
* the sleeper deflections d of each interval: **one passage** of the twin's vehicle on the
  geometry measured at the interval's first survey (band-passed to the irregularity band, as
  the replay's assimilation), at the interval's mean measured speed, scaled by its mean static
  axle load over the vehicle's (linear track).  d does not depend on α, β or the factors, so it
  is computed once — the likelihood never runs a passage;
* the carry-over G: the rail line's static settlement line
  (:meth:`track_twin.core.track.Track.settled_rail_deflection`, the ``bending`` carry-over the
  replay and the field simulator use) of a unit settlement at each sleeper — the operator is
  linear in τ, so its columns are its whole action.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
from typing import Any, Mapping, Sequence

import numpy as np

from ..calibration.posterior import CalibrationData, smoothed_survey, survey_on_grid
from ..core.en13848 import limits_for
from ..core.errors import InputError
from ..field.registration import register
from ..field.survey import Survey
from ..field.traffic import TrainEvents
from .replay import model_from_config, survey_level

__all__ = ["calibration_data"]


def _midnight(d: dt.date) -> dt.datetime:
    return dt.datetime(d.year, d.month, d.day, tzinfo=dt.timezone.utc)


def calibration_data(
    surveys: Sequence[Survey],
    events: TrainEvents,
    config: Mapping[str, Any] | None = None,
    *,
    search_m: float = 5.0,
    model=None,
) -> CalibrationData:
    """Surveys (in date order), their traffic and the twin of ``config`` → calibration data.

    ``model`` (a :class:`track_twin.scenario.replay.ReplayModel`, e.g. of a synthetic run's
    truth) replaces the twin of ``config``: the check of the approximations with the right track.

    Raises
    ------
    InputError
        Fewer than two surveys, a survey without a date, surveys out of date order, no train
        between two surveys, a survey shorter than the twin's section.
    """
    surveys = list(surveys)
    if len(surveys) < 2:
        raise InputError(f"a calibration needs at least 2 surveys of the section, got {len(surveys)}")
    for k, s in enumerate(surveys):
        if s.date is None:
            raise InputError(f"survey {k + 1} has no date: the traffic between surveys is counted by date")
    for k in range(1, len(surveys)):
        if surveys[k].date <= surveys[k - 1].date:
            raise InputError(f"surveys out of date order: survey {k + 1} ({surveys[k].date}) is not after "
                             f"survey {k} ({surveys[k - 1].date})")
    if len(events) == 0:
        raise InputError("no train events: nothing drives the settlement")
    model = model or model_from_config(config, label="calibration")
    setup, scn = model.setup, model.scenario
    track = scn.track
    ref = surveys[0]
    origin = float(ref.start_m)
    step = float(ref.step_m) if math.isfinite(ref.step_m) else float(np.median(np.diff(ref.chainage_m)))
    length = float(model.grid_x_m[-1])
    if ref.end_m - origin < length - step:
        raise InputError(f"survey 1 covers {ref.end_m - origin:.1f} m, the twin's section {length:.1f} m "
                         "(set the config's track length to the surveyed one)")
    # observations every two survey steps of the survey low-passed at four steps (wavelength):
    # the noise at that spacing is nearly independent, the signal (>= 3 m) untouched
    x = np.arange(0.0, length + 1e-9, 2.0 * step)
    notes: list[str] = []
    offsets = [0.0]
    for k, s in enumerate(surveys[1:], start=2):
        reg = register(ref, s, rail="mean", search_m=search_m,
                       min_overlap_m=min(100.0, 0.5 * (ref.end_m - ref.start_m)), null_z=0.0, max_gap_m=4.0)
        offsets.append(float(reg.offset_m))
        notes.append(f"survey {k} registered {reg.offset_m:+.3f} m (D1 correlation {reg.correlation:.3f})")
    raw_c, raw_z = zip(*(smoothed_survey(s.chainage_m, s.level("mean"), step, 4.0 * step) for s in surveys))
    lev = [survey_on_grid(c, z, o, origin + x, step, smooth=True)[0] for c, z, o in zip(raw_c, raw_z, offsets)]
    fac = [np.ones(x.size)] * len(lev)  # smooth series: interpolation does not average the noise
    times = [_midnight(s.date) for s in surveys]
    cycles = [0.0]
    defl = []
    for m, (a, b) in enumerate(zip(times, times[1:])):
        ev = events.between(a, b)
        n = float(ev.cycles_between(a, b)) if len(ev) else 0.0
        if n <= 0:
            raise InputError(f"no traffic between survey {m + 1} ({surveys[m].date}) and survey {m + 2} "
                             f"({surveys[m + 1].date}): nothing to calibrate the settlement on")
        cycles.append(cycles[-1] + n)
        defl.append(_deflection(model, surveys[m], offsets[m], origin, ev))
    last_ev = events.between(times[-2], times[-1])
    d_last = _deflection(model, surveys[-1], offsets[-1], origin, last_ev)
    n_sl = track.sleeper_x_m.size
    G = np.empty((x.size, n_sl))
    unit = np.zeros(n_sl)
    for j in range(n_sl):
        unit[j] = 1.0
        G[:, j] = -track.settled_rail_deflection(unit, x)  # level change, m up, per m of settlement
        unit[j] = 0.0
    days = (times[-1] - times[0]).total_seconds() / 86400.0
    q = scn.quality
    lim = limits_for(setup.line_speed_kmh, q)
    quality = {"band_m": [float(v) for v in q.d1_band], "filter_order": int(q.filter_order),
               "segment_m": float(q.segment_length), "line_speed_kmh": float(setup.line_speed_kmh),
               "al_m": lim.al_m, "il_m": lim.il_m, "ial_m": lim.ial_m, "sd_alert_m": lim.sd_alert_m,
               "limit_row": lim.row}
    return CalibrationData(
        x_m=x, levels_m=np.vstack(lev), noise_factor=np.vstack(fac), dates=tuple(s.date.isoformat() for s in surveys),
        cycles=np.asarray(cycles), deflection_m=np.vstack(defl), forecast_deflection_m=d_last, carry=G,
        sleeper_x_m=np.asarray(track.sleeper_x_m, dtype=float), origin_m=origin, cycles_per_day=cycles[-1] / days,
        quality=quality, notes=notes, raw_chainage_m=raw_c, raw_level_m=raw_z, offsets_m=np.asarray(offsets),
        step_m=step,
    )


def _deflection(model, survey: Survey, offset_m: float, origin_m: float, events: TrainEvents) -> np.ndarray:
    """d per sleeper (m): one passage on the survey's band-passed geometry at the events' mean
    speed, scaled by their mean axle load over the twin vehicle's."""
    scn = model.scenario
    level = survey_level(survey, offset_m, origin_m, model.grid_x_m, "mean", model.band_m)
    speed = float(np.mean([e.speed_m_s for e in events]))
    load = float(np.mean([np.mean(e.static_axle_load_n) for e in events]))
    out = dataclasses.replace(scn, passage=scn.passage.replace(speed_m_s=speed)).run(level)
    if not out.success:
        raise InputError(f"passage on the geometry of survey {survey.date} at {speed * 3.6:.1f} km/h failed: {out.message}")
    return (load / model.vehicle_axle_load_n) * np.asarray(out.sleeper_deflection_max_m, dtype=float)


def synthetic_campaign(
    seed: int,
    *,
    days: int = 360,
    trains_per_day: int = 100,
    n_surveys: int = 4,
    weak_factor: float = 3.0,
    noise_m: float = 0.15e-3,
    alpha_mm: float | None = None,
    beta: float | None = None,
    law=None,
    cycles_before: float = 0.0,
):
    r"""Surveys and traffic from a known truth on the calibration's own forward model.

    ``law`` (a :class:`track_twin.core.settlement.SettlementLaw`, e.g. Shenton's) replaces
    Guérin's: each sleeper settles by its factor times the law's own ``settle`` over the
    interval, from the state at ``cycles_before`` + the cycles since the first survey.

    The closed-form counterpart of ``track-twin field simulate``: the twin's nominal track, an
    initial irregularity of its own seed (D1 max 2.5 mm), Guérin's law with α, β drawn as the
    field simulator draws them (α log-uniform 1e-6…4e-6 mm^(1-β)/cycle, β uniform 1.3…2.3),
    a factor on α per sleeper (a smooth ±20 % variation and one weak sleeper of
    ``weak_factor`` between 35 and 55 m), one passage per survey interval on the true geometry at
    its start (the explicit scheme), the static carry-over; surveys at 0.25 m with independent
    noise on each rail, a chainage offset each (±2 m) and, in the second survey, a run of missing
    samples.  What it leaves out is what the calibration approximates too (the loads held within
    an interval, the nominal support stiffness): it tests the inference, the simulator tests
    the model.

    Returns
    -------
    (surveys, events, truth) : the surveys in date order, the train events, and the truth
    (``alpha_mm``, ``alpha_si``, ``beta``, ``weak_sleeper``, ``factor``, ``offsets_m``)
    """
    from ..core.settlement import guerin_alpha_si
    from ..field.traffic import TrainEvents
    from .field_simulation import ALPHA_MM_RANGE, BETA_RANGE, CHAINAGE_ORIGIN_M, SimulationSettings, _events, _truth_config

    rng_truth, rng_traffic, rng_survey = (np.random.default_rng(q) for q in np.random.SeedSequence(int(seed)).spawn(3))
    a_mm = float(math.exp(rng_truth.uniform(*np.log(ALPHA_MM_RANGE)))) if alpha_mm is None else float(alpha_mm)
    b = float(rng_truth.uniform(*BETA_RANGE)) if beta is None else float(beta)
    settings = SimulationSettings(seed=int(seed), days=int(days), trains_per_day=int(trains_per_day))
    model = model_from_config(_truth_config(int(seed), a_mm, b, 300.0, []), label="synthetic truth")
    scn, track, grid = model.scenario, model.scenario.track, model.grid_x_m
    xs_sl = track.sleeper_x_m
    weak = int(rng_truth.integers(round(35.0 / 0.6), round(55.0 / 0.6) + 1))
    wl, ph = float(rng_truth.uniform(15.0, 40.0)), float(rng_truth.uniform(0.0, 2.0 * math.pi))
    factor = np.exp(0.2 * np.sin(2.0 * math.pi * xs_sl / wl + ph))
    factor[weak] *= float(weak_factor)
    rate_mm = a_mm * factor
    axle = model.vehicle_axle_load_n
    events = TrainEvents(_events(settings, rng_traffic, axle).events, CHAINAGE_ORIGIN_M + scn.passage.start_x_m)
    start = settings.start
    survey_days = np.round(np.linspace(0, int(days), int(n_surveys))).astype(int)
    times = [start + dt.timedelta(days=int(d)) for d in survey_days]
    level0 = np.asarray(model.level0_m, dtype=float)
    tau = np.zeros(xs_sl.size)
    taus = [tau.copy()]
    for a, bnd in zip(times, times[1:]):
        ev = events.between(a, bnd)
        speed = float(np.mean([e.speed_m_s for e in ev]))
        level = level0 - track.settled_rail_deflection(tau, grid)
        out = dataclasses.replace(scn, passage=scn.passage.replace(speed_m_s=speed)).run(level)
        if not out.success:
            raise InputError(f"synthetic truth passage failed: {out.message}")
        d_mm = 1e3 * np.maximum(np.asarray(out.sleeper_deflection_max_m, dtype=float), 0.0)
        if law is None:
            tau = tau + 1e-3 * rate_mm * d_mm**b * ev.total_cycles
        else:
            from ..core.settlement import AccumulatedSettlement

            state = AccumulatedSettlement(float(cycles_before) + events.between(times[0], a).total_cycles, tau.copy())
            tau = tau + factor * law.settle(np.asarray(out.sleeper_deflection_max_m, dtype=float), ev.total_cycles, state)
        taus.append(tau.copy())
    step = 0.25
    xs = np.arange(0.0, grid[-1] + 1e-9, step)
    offsets = [0.0] + [float(np.round(rng_survey.uniform(-2.0, 2.0), 3)) for _ in range(int(n_surveys) - 1)]
    surveys = []
    for k, (t, tk) in enumerate(zip(times, taus)):
        lev = np.interp(xs, grid, level0 - track.settled_rail_deflection(tk, grid))
        left = lev + noise_m * rng_survey.standard_normal(xs.size)
        right = lev + noise_m * rng_survey.standard_normal(xs.size)
        if k == 1:
            j = int(rng_survey.integers(40, xs.size - 60))
            left[j:j + 12] = np.nan
            right[j:j + 12] = np.nan
        surveys.append(Survey(np.round(CHAINAGE_ORIGIN_M + xs + offsets[k], 4), left, right, date=t.date(),
                              line_id="SYNTH", track_id="1", step_m=step, source=f"synthetic_campaign seed {seed}"))
    truth = {"law": None if law is None else law.to_dict(), "alpha_mm": a_mm, "beta": b, "alpha_si": guerin_alpha_si(a_mm, b), "weak_sleeper": weak,
             "factor": factor.tolist(), "offsets_m": offsets, "settlement_max_m": float(np.max(tau))}
    return surveys, events, truth
