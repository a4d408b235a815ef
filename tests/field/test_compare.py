"""Predicted against measured: on the committed synthetic run the truth's prediction leaves the
sensor noise and nothing else; the default model does not."""

from __future__ import annotations

import dataclasses
import datetime as dt
from pathlib import Path

import numpy as np
import pytest
import yaml

from track_twin.core.errors import InputError
from track_twin.field.compare import align_lag, compare_passage, compare_survey
from track_twin.field.sensor_model import sensor_response
from track_twin.field.sensors import Sensor, SensorPassage, SensorTable
from track_twin.scenario.field_simulation import truth_scenario

RUN = Path(__file__).resolve().parents[2] / "bags" / "field_synthetic"
UTC = dt.timezone.utc


@pytest.fixture(scope="module")
def committed():
    from track_twin.bag.measured import read_measured_bag

    truth = yaml.safe_load((RUN / "truth.yaml").read_text())
    run = read_measured_bag(RUN, end=dt.datetime(2026, 1, 6, tzinfo=UTC))  # the first day
    return run, truth


def _predict(scenario, level, run, truth):
    p = run.sensors.passages[0]
    ev = run.events.events[truth["recorded_passages"][0]["event"]]
    assert ev.time == p.start
    table = run.sensors.table
    x = table.chainage_m - truth["chainage_origin_m"]
    return sensor_response(scenario, level, ev.speed_m_s, ev.axle_position_m, x,
                           [s.quantity for s in table.sensors], p.sample_rate_hz)


def _sigma(truth, quantity):
    n = truth["noise"]
    return n["sleeper_displacement_m"] if quantity == "sleeper_displacement" else n["acceleration_m_s2"]


def test_truth_prediction_leaves_the_noise(committed):
    run, truth = committed
    scenario, level0 = truth_scenario(truth)
    cmp = compare_passage(run.sensors.passages[0], run.sensors.table, _predict(scenario, level0, run, truth))
    assert cmp.lag_samples == 0
    for s in cmp.sensors:
        ratio = s.rms_error / _sigma(truth, s.quantity)
        assert 0.8 <= ratio <= 1.25, (s.sensor_id, ratio)
        # 6 000+ samples of noise: the peak carries one noise sample, a few sigma at most
        assert abs(s.peak_error) < 5 * _sigma(truth, s.quantity), s.sensor_id


def test_default_track_is_clearly_wrong(committed):
    run, truth = committed
    scenario, level0 = truth_scenario(truth)
    from track_twin.core.track import Track

    plain = dataclasses.replace(scenario, track=Track(scenario.track.config))  # uniform k_b, no weak sleeper
    cmp = compare_passage(run.sensors.passages[0], run.sensors.table, _predict(plain, level0, run, truth))
    ratios = {s.sensor_id: s.rms_error / _sigma(truth, s.quantity) for s in cmp.sensors}
    weak = [s.sensor_id for s in run.sensors.table.sensors
            if abs(s.chainage_m - truth["weak_sleeper"]["chainage_m"]) < 1e-6 and s.quantity == "sleeper_displacement"]
    # the voided sleeper's own sensors are off by tens of sigma; a sensor where the truth's
    # stiffness sinusoid passes near the mean may be near the noise (D02 here: 1.1 sigma)
    assert ratios[weak[0]] > 10.0 and ratios["A01"] > 10.0 and np.mean(list(ratios.values())) > 3.0, ratios
    assert cmp.by_id(weak[0]).peak_error < 0  # the default track holds the voided sleeper up


def test_alignment_recovers_a_shift_and_skips_missing_samples():
    rate = 2000.0
    t = np.arange(3000) / rate
    pulses = np.array([np.exp(-(((t - c) / 0.01) ** 2)) for c in (0.4, 0.6)]) * 1e-3
    rng = np.random.default_rng(0)
    sigma = 5e-6
    measured = np.roll(pulses, 7, axis=1) + sigma * rng.standard_normal(pulses.shape)
    measured[1, 100:120] = np.nan
    table = SensorTable((Sensor("a", 0.0, "sleeper_displacement", "m"), Sensor("b", 1.0, "sleeper_displacement", "m")))
    p = SensorPassage(0, dt.datetime(2026, 1, 1, tzinfo=UTC), rate, measured)
    assert align_lag(measured, pulses, 20) == 7
    cmp = compare_passage(p, table, pulses)
    assert cmp.lag_samples == 7 and cmp.lag_s == pytest.approx(7 / rate)
    for s in cmp.sensors:
        assert s.rms_error == pytest.approx(sigma, rel=0.1)
    assert cmp.by_id("b").n_samples == 3000 - 7 - 20
    cmp2 = compare_passage(p, table, 1.1 * pulses)
    assert cmp2.by_id("a").peak_error == pytest.approx(0.1e-3, abs=4 * sigma)
    with pytest.raises(InputError, match="expected \\(2, n\\)"):
        compare_passage(p, table, pulses[:1])


def test_survey_against_the_truth_geometry(committed):
    run, truth = committed
    scenario, level0 = truth_scenario(truth)
    chain = truth["chainage_origin_m"] + scenario.profile.x_m
    s1 = run.surveys[0]
    c = compare_survey(s1, chain, level0, speed_kmh=300.0)
    # survey noise 0.15 mm per rail is ~0.04 mm after the D1 band and the mean of two rails,
    # against an SD of D1 near 0.7 mm: the SD agrees to well within 5 %
    assert all(abs(e) < 0.05 for e in c.sd_relative_error), c.sd_relative_error
    assert c.d1_max_predicted_m == pytest.approx(c.d1_max_measured_m, rel=0.05)
    assert c.d1_correlation > 0.99
    # a survey 1 m off in chainage correlates worse; registered (offset given) it is back
    off = s1.shifted(1.0)
    assert compare_survey(off, chain, level0).d1_correlation < 0.9
    assert compare_survey(off, chain, level0, offset_m=-1.0).d1_correlation == pytest.approx(c.d1_correlation, abs=1e-9)
    with pytest.raises(InputError, match="overlap over less than 25 m"):
        compare_survey(s1.shifted(80.0), chain, level0)
