"""The synthetic measured run: its truth, its measurement errors, its physics, its determinism."""

from __future__ import annotations

import dataclasses
import datetime as dt

import numpy as np
import pytest

from track_twin.core.settlement import GUERIN_SETS
from track_twin.core.track import Track, TrackConfig
from track_twin.scenario.field_simulation import (
    CHAINAGE_ORIGIN_M,
    S103_AXLES_M,
    SimulationSettings,
    VariableSupportTrack,
    simulate_run,
)

SMALL = SimulationSettings(seed=3, days=6, trains_per_day=3, increments=1)


@pytest.fixture(scope="module")
def run():
    return simulate_run(SMALL)


def test_uniform_variable_track_is_the_plain_track():
    cfg = TrackConfig(length_m=30.0)
    n = cfg.n_bays + 1
    plain = Track(dataclasses.replace(cfg, ballast_stiffness_n_per_m=0.6e8))
    var = VariableSupportTrack(cfg, np.full(n, 0.6e8))
    assert abs(var.K - plain.K).max() <= 1e-6 * abs(plain.K).max()


def test_weak_sleeper_is_local_and_settlement_is_rigid_body():
    cfg = TrackConfig(length_m=60.0)
    n = cfg.n_bays + 1
    kb = np.full(n, cfg.ballast_stiffness_n_per_m)
    weak = 50  # x = 30 m
    kb[weak] *= 0.25
    var, plain = VariableSupportTrack(cfg, kb), Track(cfg)
    for tr in (var, plain):
        tr.f = tr.solve_static(tr.load_vector([30.0], [100e3]))
    d_var = var.sleeper_displacement(var.f)
    d_plain = plain.sleeper_displacement(plain.f)
    # the weak support deflects more under the load; 10 m away (12 characteristic lengths) the
    # static response of both tracks is the far field of the same load: the same to 1e-9 m
    assert d_var[weak] > 1.3 * d_plain[weak]
    far = np.abs(var.sleeper_x_m - 30.0) > 10.0
    np.testing.assert_allclose(d_var[far], d_plain[far], atol=1e-9)
    # a uniform settlement moves the unloaded rail down by the same amount whatever k_b is
    x = np.linspace(5.0, 55.0, 11)
    np.testing.assert_allclose(var.settled_rail_deflection(np.full(n, 2e-3), x), 2e-3, rtol=1e-9)


def test_truth_differs_from_default_inside_table_1(run):
    t = run.truth
    alphas = [c.alpha_mm for c in GUERIN_SETS.values()]
    betas = [c.beta for c in GUERIN_SETS.values()]
    assert min(alphas) <= t["alpha_mm"] <= max(alphas) and min(betas) <= t["beta"] <= max(betas)
    assert abs(t["beta"] - GUERIN_SETS["guerin"].beta) > 0.1
    assert t["alpha_si"] == pytest.approx(t["alpha_mm"] * 10 ** (-3 * (1 - t["beta"])))
    w = t["weak_sleeper"]
    kb = np.array(t["ballast_stiffness"]["per_sleeper_n_per_m"])
    assert kb[w["index"]] == w["ballast_stiffness_n_per_m"] and kb[w["index"]] < 0.5 * np.median(kb)
    assert np.ptp(np.delete(kb, w["index"])) > 0.3 * np.median(kb)  # +-20 % along the track
    maxima = [s["max"] for s in t["settlement_at_surveys_m"]]
    assert maxima[0] == 0.0 and all(b > a for a, b in zip(maxima, maxima[1:]))


def test_traffic_and_surveys(run):
    assert len(run.events) == 6 * 3 and run.events.total_cycles == 6 * 3 * len(S103_AXLES_M)
    speeds = np.array([e.speed_kmh for e in run.events])
    assert speeds.min() >= 290 and speeds.max() <= 310
    assert [s.date for s in run.surveys] == [dt.date(2026, 1, 5) + dt.timedelta(days=d) for d in (0, 2, 4, 6)]
    off = run.truth["survey_offsets_m"]
    assert off[0] == 0.0 and any(abs(o) > 0.1 for o in off[1:])
    for k in (0, 1, 3):  # surveys whose first row is kept: the file's chainage = true + offset
        assert run.surveys[k].chainage_m[0] == pytest.approx(CHAINAGE_ORIGIN_M + off[k], abs=1e-6)
    assert np.isnan(run.surveys[1].left_m).sum() == 12 and not np.isnan(run.surveys[0].left_m).any()
    assert np.diff(run.surveys[2].chainage_m).max() == pytest.approx(7 * 0.25)  # 6 rows dropped
    # the two rails carry independent noise of the stated sigma around the same level
    s0 = run.surveys[0]
    sigma = run.truth["noise"]["survey_level_m"]
    assert np.std(s0.left_m - s0.right_m) / np.sqrt(2) == pytest.approx(sigma, rel=0.1)


def test_sensor_record(run):
    rec = run.sensors
    assert len(rec.passages) == 3 and rec.table.ids == ["D01", "D02", "D03", "D04", "A01"]
    w = run.truth["weak_sleeper"]
    ids = [s.sensor_id for s in rec.table.sensors if abs(s.chainage_m - w["chainage_m"]) < 1e-6]
    assert "A01" in ids and len(ids) == 2
    weak_d = rec.table.ids.index(ids[0])
    sig = run.truth["noise"]
    for p, i in zip(rec.passages, run.sensor_events):
        assert p.start == run.events.events[i].time and p.sample_rate_hz == 2000.0
        # 32 axles over the sensors: a record of the whole train, 193 m at ~83 m/s plus the run
        assert p.duration_s > (S103_AXLES_M[-1] + 60.0) / 86.2
        peaks = p.samples[:4].max(axis=1)
        assert np.argmax(peaks) == weak_d  # the weak sleeper moves most
        assert 0.3e-3 < peaks.min() and peaks.max() < 3e-3
        # before the train reaches the sensors (leading axle < 20 m, sensors >= 30 m) a record
        # is noise alone: its spread is the stated sigma (0.1 s = 200 samples: +-10 % at 2 sigma)
        quiet = p.samples[:, : int(0.1 * 2000)]
        assert np.std(quiet[:4], axis=1) == pytest.approx(np.full(4, sig["sleeper_displacement_m"]), rel=0.15)
        assert np.std(quiet[4]) == pytest.approx(sig["acceleration_m_s2"], rel=0.15)


def test_same_seed_same_bits_other_seed_other_truth(run):
    again = simulate_run(SMALL)
    for a, b in zip(run.sensors.passages, again.sensors.passages):
        assert np.array_equal(a.samples, b.samples)
    for a, b in zip(run.surveys, again.surveys):
        assert np.array_equal(a.left_m, b.left_m, equal_nan=True) and np.array_equal(a.chainage_m, b.chainage_m)
    assert run.truth == again.truth
    other = simulate_run(dataclasses.replace(SMALL, seed=4, days=3))
    assert other.truth["alpha_mm"] != run.truth["alpha_mm"]
