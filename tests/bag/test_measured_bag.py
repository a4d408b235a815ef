"""Measured-run bags: field types -> /field/* topics -> field types, QoS, required topics."""

from __future__ import annotations

import numpy as np
import pytest

from track_twin.bag import BagError, BagReader
from track_twin.bag.measured import read_measured_bag, write_measured_bag
from track_twin.bag.qos import parse_profiles
from track_twin.scenario.field_simulation import SimulationSettings, simulate_run


@pytest.fixture(scope="module")
def run():
    return simulate_run(SimulationSettings(seed=5, days=3, trains_per_day=2, increments=1))


def test_round_trip(run, tmp_path):
    counts = write_measured_bag(tmp_path / "b", surveys=run.surveys, sensors=run.sensors, events=run.events)
    assert counts == {"/field/survey": 4, "/field/train_events": 6, "/field/sensors": len(run.sensors.passages)}
    back = read_measured_bag(tmp_path / "b", require=("/field/survey", "/field/train_events", "/field/sensors"))
    for a, b in zip(run.surveys, back.surveys):
        assert a.date == b.date and a.line_id == b.line_id and a.step_m == b.step_m and a.source == b.source
        assert np.array_equal(a.chainage_m, b.chainage_m)
        assert np.array_equal(a.left_m, b.left_m, equal_nan=True) and np.array_equal(a.right_m, b.right_m, equal_nan=True)
    assert back.sensors.table.ids == run.sensors.table.ids
    for a, b in zip(run.sensors.passages, back.sensors.passages):
        assert a.start == b.start and a.sample_rate_hz == b.sample_rate_hz
        assert np.array_equal(a.samples, b.samples)
    assert back.events.detector_chainage_m == run.events.detector_chainage_m
    for a, b in zip(run.events, back.events):
        assert a.time == b.time and a.speed_m_s == b.speed_m_s and a.train_type == b.train_type
        assert np.array_equal(a.axle_position_m, b.axle_position_m)
        assert np.array_equal(a.static_axle_load_n, b.static_axle_load_n)


def test_time_order_and_qos(run, tmp_path):
    write_measured_bag(tmp_path / "b", surveys=run.surveys, sensors=run.sensors, events=run.events)
    with BagReader(tmp_path / "b") as r:
        times = [m.log_time_ns for m in r.messages()]
        first = next(iter(r.messages()))
        qos = {t: parse_profiles(i.offered_qos_profiles)[0] for t, i in r.topics.items()}
    assert times == sorted(times) and first.topic == "/field/survey"
    assert qos["/field/survey"]["durability"] == "transient_local"
    assert qos["/field/train_events"]["durability"] == "volatile"
    assert all(q["reliability"] == "reliable" for q in qos.values())


def test_missing_topic_refused(run, tmp_path):
    write_measured_bag(tmp_path / "b", surveys=run.surveys)
    only = read_measured_bag(tmp_path / "b")
    assert len(only.surveys) == 4 and only.sensors is None and len(only.events) == 0
    with pytest.raises(BagError, match=r"no /field/train_events topic \(a measured run needs it\)"):
        read_measured_bag(tmp_path / "b", require=("/field/survey", "/field/train_events"))
    with pytest.raises(BagError, match="at least one survey"):
        write_measured_bag(tmp_path / "c")
