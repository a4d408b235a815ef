r"""A synthetic measured run: what the field would record on a track whose truth is known.

A hidden *truth* scenario, different from the twin's defaults, is run through the twin's own
physics (:func:`track_twin.scenario.prediction.build_prediction`, the coupled passage of
:mod:`track_twin.core.passage`, Guérin's law, the static carry-over of settlement to the rail
line), and what a field campaign would record over it is written out:

* **train events** — ``trains_per_day`` trains a day for ``days`` days, one train type (the
  S103's 32-axle layout, each axle at twice the twin vehicle's static wheel load) in a speed
  band; one axle passage is one load cycle;
* **four surveys** (first day, two in between, last day) of the left and right rail level at
  0.25 m, each with its own noise, a chainage offset (the survey's odometer error) and gaps
  (a run of missing samples in the second survey, missing rows in the third);
* **wayside sensors** (sleeper displacement at four sleepers, one of them the weak sleeper, and
  sleeper acceleration at the weak sleeper) for four passages spread over the period, with
  noise.

The truth differs from the default in: the Guérin coefficients α, β (drawn inside the seed
paper's Table 1 range), a ballast stiffness that varies along the track (a sinusoid of ±20 %)
with one weak sleeper (a tenth of the stiffness: a voided, hanging sleeper), the initial
irregularity (another seed, D1 max 2.5 mm: a well-maintained line), and the measurement errors above.  Everything is drawn
from streams spawned from ``numpy.random.SeedSequence(seed)`` (truth, traffic, sensor noise,
surveys): the same seed gives the same bits, and a shorter run of the same seed the same
truth, first days of trains, first recorded passage and first survey.

How the physics is sampled
--------------------------
The settlement loop runs ``increments`` blocks of ΔN cycles between consecutive surveys (ΔN =
the axles counted in the block), each with one passage of the twin's vehicle (one axle, the
paper's 1/4 bogie) at the block's mean train speed on the geometry at the start of the block
(the loop's explicit scheme).  A recorded passage is the first train of a block, on that
block's geometry, at its own speed.  Its sensor signals are the single-axle passage's sleeper
response superposed once per axle, shifted by the axle's distance over the speed: exact for the
linear track given the axle forces; it neglects how the axles of one train interact through the
vehicle and through each other's rail deflection (they are 2.5 m and more apart, three
characteristic lengths of the rail on its supports).  Each sensor sample is the mean of the
10 kHz response over its sample period (an integrating acquisition, which is also its
anti-alias filter), then Gaussian noise is added.

Positions: the model's x = 0 is at chainage :data:`CHAINAGE_ORIGIN_M`; the detector that times
the trains is at the passage's start (x = ``passage.start_x_m``), so a train's event time is
the time its leading axle is there.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..core.errors import ConfigError, InputError
from ..core.settlement import GuerinLaw, guerin_alpha_si
from ..core.track import Track, TrackConfig
from ..field.sensor_model import sensor_response
from ..field.sensors import Sensor, SensorPassage, SensorRecord, SensorTable
from ..field.survey import Survey
from ..field.traffic import TrainEvent, TrainEvents

__all__ = [
    "CHAINAGE_ORIGIN_M",
    "SimulationSettings",
    "SyntheticRun",
    "VariableSupportTrack",
    "simulate_run",
    "truth_scenario",
    "write_run_csvs",
]

#: The ``noise`` key (truth.yaml) of each sensor quantity's sigma, SI.
NOISE_KEYS = {"sleeper_displacement": "sleeper_displacement_m", "acceleration": "acceleration_m_s2",
              "rail_displacement": "rail_displacement_m", "rail_seat_load": "rail_seat_load_n"}
#: Chainage of the model's x = 0 (km 98.000).
CHAINAGE_ORIGIN_M = 98_000.0
#: The S103 (ICE 3) axle layout of the ``ice3`` preset's 8-car train: distance of each axle
#: behind the leading one, m.
S103_AXLES_M = (
    0.0, 2.5, 17.375, 19.875, 24.775, 27.275, 42.15, 44.65, 49.55, 52.05, 66.925, 69.425,
    74.325, 76.825, 91.7, 94.2, 99.1, 101.6, 116.475, 118.975, 123.875, 126.375, 141.25,
    143.75, 148.65, 151.15, 166.025, 168.525, 173.425, 175.925, 190.8, 193.3,
)  # fmt: skip
#: Guérin ranges the truth is drawn from, inside the seed paper's Table 1 (α 0.48e-6 to
#: 9.67e-6 mm^(1-β)/cycle, β 1.17 to 2.51): α log-uniform, β uniform.  The bounds keep a
#: year of 100 trains a day between about 1 and 10 mm of settlement, and β clear of the
#: default set's 2.51 so that the default is measurably wrong.
ALPHA_MM_RANGE = (1.0e-6, 4.0e-6)
BETA_RANGE = (1.3, 2.3)
SENSOR_RATE_HZ = 2000.0
#: D1 max (mean-to-peak) the truth's initial irregularity is scaled to: a well-maintained line
#: (half the alert limit of 230-300 km/h), where a weak support shows against the dynamics.
TRUTH_D1_MAX_M = 2.5e-3


class VariableSupportTrack(Track):
    """A :class:`~track_twin.core.track.Track` whose ballast stiffness differs per sleeper.

    Parameters
    ----------
    config : TrackConfig
        The track; ``ballast_stiffness_n_per_m`` is replaced per sleeper.  A subgrade spring is
        required (with rigid subgrade the settlement carry-over would need the varying ballast
        stiffness, which :meth:`Track.settled_rail_deflection` does not know).
    ballast_stiffness_n_per_m : array_like, shape (n_sleepers,)
        k_b of each support, N/m, > 0.

    The damping and every other matrix entry are the base track's; only the ballast springs'
    stiffness terms change, so the banded layout, the C kernel and the settlement carry-over
    (which loads the subgrade springs) work unchanged.
    """

    def __init__(self, config: TrackConfig, ballast_stiffness_n_per_m):
        if config.subgrade_stiffness_n_per_m is None:
            raise ConfigError("a varying ballast stiffness needs a subgrade spring (`track.subgrade_stiffness_n_per_m`)")
        super().__init__(config)
        kb = np.asarray(ballast_stiffness_n_per_m, dtype=float)
        if kb.shape != self.sleeper_x_m.shape or not np.all(np.isfinite(kb)) or np.any(kb <= 0):
            raise InputError(
                f"ballast stiffness must be {self.sleeper_x_m.size} finite values > 0 N/m (one per sleeper), got shape {kb.shape}"
            )
        dk = kb - config.ballast_stiffness_n_per_m
        sl, bl = self.sleeper_dof, self.ballast_dof
        rows = np.concatenate([sl, bl, sl, bl])
        cols = np.concatenate([sl, bl, bl, sl])
        vals = np.concatenate([dk, dk, -dk, -dk])
        delta = sp.csr_matrix((vals, (rows, cols)), shape=self.K.shape)
        K = (self.K + delta).tocsr()
        K.sum_duplicates()
        self.K = K
        self.ballast_stiffness_n_per_m = kb


@dataclass(frozen=True)
class SimulationSettings:
    """What the synthetic campaign looks like (not the hidden truth, which the seed draws).

    Attributes
    ----------
    seed : int
        Seed of every random draw (truth and measurement errors).
    days : int
        Days of traffic; the surveys are on day 0, days/3, 2 days/3 and ``days``.
    trains_per_day : int
        Trains a day (each of 32 axles).
    speed_band_kmh : (float, float)
        Train speeds, uniform in the band, km/h.
    increments : int
        Blocks of ΔN (one passage each) between two surveys.
    rail_sensors : bool
        Also record the rail above the weak sleeper (``R01``, rail displacement) and the rail-seat
        load there and at the first other displacement sensor's sleeper (``P01``, ``P02``), with
        their own noise (after the other sensors: the rest of the run is drawn as without them).
    start : datetime
        Day 0 (UTC midnight); the surveys are taken at midnight, trains run 06:00-23:00.
    """

    seed: int = 1
    days: int = 365
    trains_per_day: int = 100
    speed_band_kmh: tuple[float, float] = (290.0, 310.0)
    increments: int = 3
    start: dt.datetime = dt.datetime(2026, 1, 5, tzinfo=dt.timezone.utc)
    rail_sensors: bool = False

    def __post_init__(self) -> None:
        if int(self.seed) < 0:
            raise ConfigError(f"`seed` must be >= 0, got {self.seed}")
        if not 3 <= int(self.days) <= 3650:
            raise ConfigError(f"`days` must be 3 to 3650, got {self.days}")
        if not 1 <= int(self.trains_per_day) <= 1000:
            raise ConfigError(f"`trains_per_day` must be 1 to 1000, got {self.trains_per_day}")
        lo, hi = self.speed_band_kmh
        if not 50.0 <= lo <= hi <= 360.0:
            raise ConfigError(f"`speed_band_kmh` must be 50 <= low <= high <= 360 km/h, got {lo:g}-{hi:g}")
        if not 1 <= int(self.increments) <= 50:
            raise ConfigError(f"`increments` must be 1 to 50, got {self.increments}")


@dataclass(frozen=True, eq=False)
class SyntheticRun:
    """A synthetic measured run and its hidden truth.

    Attributes
    ----------
    surveys : the four surveys, in date order, with their imposed chainage offsets and gaps
    survey_times : when each survey was taken (aware, UTC)
    sensors : the wayside record (sensor table and the recorded passages)
    sensor_events : index into ``events`` of the train of each recorded passage
    events : every train
    truth : plain mapping written as ``truth.yaml`` (see :meth:`truth_yaml_dict`)
    """

    surveys: tuple[Survey, ...]
    survey_times: tuple[dt.datetime, ...]
    sensors: SensorRecord
    sensor_events: tuple[int, ...]
    events: TrainEvents
    truth: dict[str, Any]


def _truth_config(seed: int, alpha_mm: float, beta: float, speed_kmh: float, monitor_x: list[float]) -> dict:
    """The config sections of the truth (all but the varying support, which no config holds)."""
    return {
        "settlement": {"law": "guerin", "alpha": alpha_mm, "beta": beta},
        "irregularity": {"seed": int(seed) + 1000, "line_speed_kmh": 300.0, "scale_to": None,
                         "scale_value": TRUTH_D1_MAX_M},
        "passage": {"speed_m_s": speed_kmh / 3.6, "monitor_x_m": [float(x) for x in monitor_x]},
    }


def _events(settings: SimulationSettings, rng: np.random.Generator, axle_load_n: float) -> TrainEvents:
    """``trains_per_day`` trains a day between 06:00 and 23:00 UTC, speeds in the band."""
    out = []
    lo, hi = settings.speed_band_kmh
    axles = np.array(S103_AXLES_M)
    loads = np.full(axles.size, axle_load_n)
    for day in range(int(settings.days)):
        secs = np.sort(rng.uniform(6 * 3600.0, 23 * 3600.0, int(settings.trains_per_day)))
        # whole milliseconds, as the CSV writes them, so that CSV and bag agree to the bit
        secs = np.round(secs, 3)
        speeds = np.round(rng.uniform(lo, hi, secs.size), 2)
        base = settings.start + dt.timedelta(days=day)
        for s, v in zip(secs, speeds):
            t = base + dt.timedelta(milliseconds=int(round(s * 1000)))
            out.append(TrainEvent(t, "S103", v / 3.6, axles, loads))
    return TrainEvents(tuple(out))


def simulate_run(settings: SimulationSettings | None = None, progress=None) -> SyntheticRun:
    """Make a synthetic measured run (module docstring).

    Parameters
    ----------
    settings : what the campaign looks like; its seed draws the truth
    progress : optional callable ``progress(done, total, note)`` called after each passage

    Returns
    -------
    SyntheticRun
    """
    from .prediction import build_prediction

    s = settings or SimulationSettings()
    # independent streams for the truth, the traffic, the sensor noise and the surveys: a shorter
    # run of the same seed draws the same truth, the same first days of trains, the same first
    # recorded passage and the same first survey
    # (a fifth stream, the rail sensors' noise: SeedSequence children are by index, so the four
    # first are those of a run without it)
    rng, rng_traffic, rng_sensor, rng_survey, rng_rail = (
        np.random.default_rng(q) for q in np.random.SeedSequence(int(s.seed)).spawn(5)
    )
    # -- the hidden truth ------------------------------------------------------------------
    alpha_mm = float(math.exp(rng.uniform(*np.log(ALPHA_MM_RANGE))))
    beta = float(rng.uniform(*BETA_RANGE))
    band_mid = 0.5 * (s.speed_band_kmh[0] + s.speed_band_kmh[1])
    cfg0 = TrackConfig()
    n_sl = cfg0.n_bays + 1
    x_sl = np.round(np.arange(n_sl) * cfg0.sleeper_spacing_m, 9)  # 52.2, not 52.199999999999996
    weak = int(rng.integers(round(35.0 / cfg0.sleeper_spacing_m), round(55.0 / cfg0.sleeper_spacing_m) + 1))
    weak_factor = 0.1
    wavelength = float(rng.uniform(15.0, 40.0))
    phase = float(rng.uniform(0.0, 2.0 * math.pi))
    kb = cfg0.ballast_stiffness_n_per_m * (1.0 + 0.2 * np.sin(2.0 * math.pi * x_sl / wavelength + phase))
    kb[weak] *= weak_factor
    # sensors: the weak sleeper and three others 30-60 m, sleeper displacement; one accelerometer
    others = sorted(rng.choice([j for j in range(int(30 / 0.6), int(60 / 0.6) + 1) if abs(j - weak) > 5], 3, replace=False))
    disp_sleepers = sorted([weak, *[int(j) for j in others]])
    sensors = [Sensor(f"D{k + 1:02d}", CHAINAGE_ORIGIN_M + x_sl[j], "sleeper_displacement", "mm")
               for k, j in enumerate(disp_sleepers)]
    sensors.append(Sensor("A01", CHAINAGE_ORIGIN_M + x_sl[weak], "acceleration", "m/s^2"))
    noise = {"survey_level_m": 0.15e-3, "sleeper_displacement_m": 8.0e-6, "acceleration_m_s2": 0.4}
    if s.rail_sensors:
        other = next(j for j in disp_sleepers if j != weak)
        sensors += [Sensor("R01", CHAINAGE_ORIGIN_M + x_sl[weak], "rail_displacement", "mm"),
                    Sensor("P01", CHAINAGE_ORIGIN_M + x_sl[weak], "rail_seat_load", "kN"),
                    Sensor("P02", CHAINAGE_ORIGIN_M + x_sl[other], "rail_seat_load", "kN")]
        noise.update({"rail_displacement_m": 8.0e-6, "rail_seat_load_n": 0.5e3})
    table = SensorTable(tuple(sensors))
    offsets = [0.0] + [float(np.round(rng.uniform(-2.0, 2.0), 3)) for _ in range(3)]

    config = _truth_config(s.seed, alpha_mm, beta, band_mid, list(x_sl[disp_sleepers]))
    setup = build_prediction(config)
    base = setup.scenarios[0]
    track = VariableSupportTrack(base.track.config, kb)
    base = dataclasses.replace(base, track=track)
    law = GuerinLaw(alpha_mm, beta, label="truth")
    grid = base.profile.x_m
    level0 = np.asarray(base.profile.level_m, dtype=float)
    axle_load = 2.0 * float(np.asarray(base.vehicle.static_wheel_loads_n)[0])

    def level_of(tau):
        return level0 - track.settled_rail_deflection(tau, grid)

    def passage(level, speed_m_s):
        scn = dataclasses.replace(base, passage=base.passage.replace(speed_m_s=speed_m_s))
        res = scn.run(level)
        if not res.success:
            raise InputError(f"truth passage failed: {res.message}")
        return res

    # -- traffic and the loop ----------------------------------------------------------------
    events = TrainEvents(_events(s, rng_traffic, axle_load).events, CHAINAGE_ORIGIN_M + base.passage.start_x_m)
    days = int(s.days)
    survey_days = [0, days // 3, (2 * days) // 3, days]
    survey_times = tuple(s.start + dt.timedelta(days=d) for d in survey_days)  # midnight, before traffic
    ev_times = np.array([e.time.timestamp() for e in events])
    tau = np.zeros(n_sl)
    taus = [tau.copy()]
    blocks: list[tuple[int, int]] = []  # event index ranges of the loop's blocks
    for a, b in zip(survey_times, survey_times[1:]):
        i0 = int(np.searchsorted(ev_times, a.timestamp()))
        i1 = int(np.searchsorted(ev_times, b.timestamp()))
        edges = np.linspace(i0, i1, int(s.increments) + 1).round().astype(int)
        blocks += [(int(p), int(q)) for p, q in zip(edges, edges[1:]) if q > p]
    # recorded passages: the first train of the first block, of two blocks spread in between,
    # and of the last block
    chosen_blocks = sorted({0, len(blocks) // 3, (2 * len(blocks)) // 3, len(blocks) - 1})
    total = len(blocks) + len(chosen_blocks)
    done = 0
    passages: list[SensorPassage] = []
    sensor_events: list[int] = []
    tau_at_block: list[np.ndarray] = []
    k_block = 0
    for b in survey_times[1:]:
        i1 = int(np.searchsorted(ev_times, b.timestamp()))
        while k_block < len(blocks) and blocks[k_block][1] <= i1:
            p, q = blocks[k_block]
            tau_at_block.append(tau.copy())
            speed = float(np.mean([events.events[i].speed_m_s for i in range(p, q)]))
            res = passage(level_of(tau), speed)
            cycles = int(sum(events.events[i].n_axles for i in range(p, q)))
            tau = tau + law.settle(res.sleeper_deflection_max_m, cycles)
            done += 1
            if progress:
                progress(done, total, f"block {k_block + 1}/{len(blocks)}")
            k_block += 1
        taus.append(tau.copy())
    sensor_x = [s_.chainage_m - CHAINAGE_ORIGIN_M for s_ in table.sensors]
    sensor_q = [s_.quantity for s_ in table.sensors]
    sigma = np.array([noise[NOISE_KEYS[q]] for q in sensor_q])
    for k in chosen_blocks:
        i = blocks[k][0]
        ev = events.events[i]
        clean = sensor_response(base, level_of(tau_at_block[k]), ev.speed_m_s, ev.axle_position_m, sensor_x,
                                sensor_q, SENSOR_RATE_HZ)
        noisy = clean.copy()
        n0 = 5  # the first five sensors' noise first: the same draws with or without rail sensors
        noisy[:n0] += sigma[:n0, None] * rng_sensor.standard_normal(clean[:n0].shape)
        if clean.shape[0] > n0:
            noisy[n0:] += sigma[n0:, None] * rng_rail.standard_normal(clean[n0:].shape)
        passages.append(SensorPassage(len(passages), ev.time, SENSOR_RATE_HZ, noisy))
        sensor_events.append(i)
        done += 1
        if progress:
            progress(done, total, f"recorded passage {len(passages)}")
    record = SensorRecord(table, tuple(passages))

    # -- the surveys -------------------------------------------------------------------------
    step = 0.25
    xs = np.arange(0.0, grid[-1] + 1e-9, step)
    surveys = []
    gaps: list[dict[str, Any]] = []
    for k, (t, tau_k) in enumerate(zip(survey_times, taus)):
        truth_level = np.interp(xs, grid, level_of(tau_k))
        left = truth_level + noise["survey_level_m"] * rng_survey.standard_normal(xs.size)
        right = truth_level + noise["survey_level_m"] * rng_survey.standard_normal(xs.size)
        keep = np.ones(xs.size, bool)
        if k == 1:  # a run of missing samples (the car's sensor dropped out)
            j = int(rng_survey.integers(40, xs.size - 60))
            left[j:j + 12] = np.nan
            right[j:j + 12] = np.nan
            gaps.append({"survey": k + 1, "kind": "missing samples (nan)", "from_x_m": float(xs[j]), "to_x_m": float(xs[j + 11])})
        if k == 2:  # missing rows (the export skipped them)
            j = int(rng_survey.integers(40, xs.size - 60))
            keep[j:j + 6] = False
            gaps.append({"survey": k + 1, "kind": "missing rows", "from_x_m": float(xs[j]), "to_x_m": float(xs[j + 5])})
        chain = np.round(CHAINAGE_ORIGIN_M + xs + offsets[k], 4)
        surveys.append(Survey(chain[keep], np.round(left[keep], 7), np.round(right[keep], 7), date=t.date(),
                              line_id="LGV-SYNTH", track_id="1", step_m=step,
                              source=f"track-twin field simulate --seed {s.seed}, survey {k + 1}"))

    truth = {
        "seed": int(s.seed),
        "settlement": {"law": "guerin", "alpha": alpha_mm, "beta": beta},
        "alpha_si": guerin_alpha_si(alpha_mm, beta),
        "alpha_mm": alpha_mm,
        "beta": beta,
        "law_note": "alpha is alpha_si [m^(1-beta)/cycle] = alpha_mm [mm^(1-beta)/cycle] * 10^(-3(1-beta)); "
                    "settlement.alpha is the config's own (mm) form",
        "chainage_origin_m": CHAINAGE_ORIGIN_M,
        "weak_sleeper": {"index": weak, "x_m": float(x_sl[weak]), "chainage_m": CHAINAGE_ORIGIN_M + float(x_sl[weak]),
                         "ballast_stiffness_n_per_m": float(kb[weak]), "factor": weak_factor},
        "ballast_stiffness": {"mean_n_per_m": cfg0.ballast_stiffness_n_per_m, "amplitude": 0.2,
                              "wavelength_m": wavelength, "phase_rad": phase,
                              "per_sleeper_n_per_m": [float(v) for v in kb]},
        "noise": noise,
        "survey_offsets_m": offsets,
        "survey_offsets_note": "added to the true chainage in each survey file: subtract to line the surveys up",
        "gaps": gaps,
        "traffic": {"days": days, "trains_per_day": int(s.trains_per_day), "train_type": "S103",
                    "axles_per_train": len(S103_AXLES_M), "static_axle_load_n": axle_load,
                    "speed_band_kmh": list(s.speed_band_kmh), "cycles": events.total_cycles},
        "loop": {"blocks": len(blocks), "increments_per_interval": int(s.increments),
                 "vehicle": base.vehicle.name, "scheme": "explicit (deflection at the start of each block)"},
        "recorded_passages": [{"passage": k, "event": int(i), "time": events.events[i].time.isoformat(),
                               "speed_kmh": events.events[i].speed_kmh}
                              for k, i in enumerate(sensor_events)],
        "sensor_rate_hz": SENSOR_RATE_HZ,
        "detector_chainage_m": CHAINAGE_ORIGIN_M + base.passage.start_x_m,
        "settlement_at_surveys_m": [
            {"date": t.date().isoformat(), "max": float(np.max(tk)), "mean": float(np.mean(tk))}
            for t, tk in zip(survey_times, taus)
        ],
        "config": config,
    }
    return SyntheticRun(tuple(surveys), survey_times, record, tuple(sensor_events), events, truth)


def write_run_csvs(run: SyntheticRun, out_dir) -> dict[str, str]:
    """Write the run's measurements as the project's CSVs into ``out_dir`` (created).

    Files: ``survey_1.csv`` … ``survey_4.csv``, ``sensor_table.csv``, ``sensors.csv``,
    ``train_events.csv``.  Returns ``{what: path}``.
    """
    from pathlib import Path

    from ..field.sensors import write_sensor_csv, write_sensor_table
    from ..field.survey import write_survey_csv
    from ..field.traffic import write_train_events_csv

    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    out: dict[str, str] = {}
    for k, sv in enumerate(run.surveys, start=1):
        p = d / f"survey_{k}.csv"
        write_survey_csv(p, sv)
        out[f"survey_{k}"] = str(p)
    write_sensor_table(d / "sensor_table.csv", run.sensors.table)
    out["sensor_table"] = str(d / "sensor_table.csv")
    t0 = run.survey_times[0]
    write_sensor_csv(d / "sensors.csv", run.sensors, t0=t0)
    out["sensors"] = str(d / "sensors.csv")
    write_train_events_csv(d / "train_events.csv", run.events)
    out["train_events"] = str(d / "train_events.csv")
    return out


def truth_scenario(truth):
    """The passage scenario of a run's truth (a ``truth.yaml`` mapping): the truth config's
    track, vehicle, passage and initial irregularity, with the per-sleeper ballast stiffness.

    Returns ``(scenario, level0_m)``: the :class:`~track_twin.scenario.assemble.Scenario` and
    the initial rail level on its profile grid (m, up; the geometry of the first survey).
    """
    from .prediction import build_prediction

    base = build_prediction(dict(truth["config"])).scenarios[0]
    track = VariableSupportTrack(base.track.config, truth["ballast_stiffness"]["per_sleeper_n_per_m"])
    return dataclasses.replace(base, track=track), np.asarray(base.profile.level_m, dtype=float)
