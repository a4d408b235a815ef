"""The synthetic measured run committed under bags/field_synthetic: readable by readers nobody
here wrote, and what its command makes (its first part regenerated and compared)."""

from __future__ import annotations

import datetime as dt
import shlex
from pathlib import Path

import numpy as np
import pytest
import yaml

from track_twin.bag.measured import read_measured_bag
from track_twin.scenario.field_simulation import SimulationSettings, simulate_run

RUN = Path(__file__).resolve().parents[2] / "bags" / "field_synthetic"
TOPICS = ("/field/survey", "/field/sensors", "/field/train_events")
#: Keys of truth.yaml that the seed draws before any traffic exists: a shorter run of the same
#: seed draws them identically.
DRAWN = ("alpha_mm", "beta", "alpha_si", "weak_sleeper", "ballast_stiffness", "noise", "survey_offsets_m")


START = dt.datetime(2026, 1, 5, tzinfo=dt.timezone.utc)


@pytest.fixture(scope="module")
def committed():
    """The committed run's first 3 days (decoding a year of trains takes seconds) and its truth."""
    if not RUN.exists():
        pytest.fail(f"{RUN} is missing: make it with the command in its truth.yaml")
    run = read_measured_bag(RUN, require=TOPICS, end=START + dt.timedelta(days=3))
    return run, yaml.safe_load((RUN / "truth.yaml").read_text())


def test_committed_run_holds_a_year(committed):
    from track_twin.bag import BagReader

    run, truth = committed
    with BagReader(RUN) as r:
        counts = {t: i.message_count for t, i in r.topics.items()}
        last = r.last("/field/train_events").decode()
        surveys = [m.decode().date for m in r.messages("/field/survey")]
    assert counts == {"/field/survey": 4, "/field/sensors": 4, "/field/train_events": 36_500}
    assert surveys == ["2026-01-05", "2026-05-06", "2026-09-05", "2027-01-05"]
    assert truth["traffic"]["cycles"] == 36_500 * len(last.axle_position_m) == 1_168_000
    assert run.surveys[0].date == dt.date(2026, 1, 5) and len(run.sensors.passages) == 1
    argv = shlex.split(truth["command"])
    assert argv[:4] == ["track-twin", "field", "simulate", "--out"] and argv[argv.index("--seed") + 1] == "1"


def test_decodes_with_rosbags():
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    counts: dict[str, int] = {}
    with AnyReader([RUN], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        conns = [c for c in reader.connections if c.topic != "/field/train_events"]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)  # strict: no trailing bytes allowed
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/field/sensors":
                assert len(msg.samples) == len(msg.sensor_id) * msg.n_samples
    assert counts == {"/field/survey": 4, "/field/sensors": 4}


def test_first_part_regenerates(committed):
    run, truth = committed
    # the same seed over 3 days: the same truth, the same first 3 days of trains, and the same
    # first recorded passage (the first train, on the initial geometry, with the first noise)
    short = simulate_run(SimulationSettings(seed=truth["seed"], days=3, increments=1))
    for key in DRAWN:
        assert short.truth[key] == truth[key], key
    n = len(short.events)
    assert n == 300
    for a, b in zip(short.events, run.events.events[:n]):
        assert a.time == b.time and a.speed_m_s == b.speed_m_s
        assert np.array_equal(a.static_axle_load_n, b.static_axle_load_n)
    assert [(s.sensor_id, s.chainage_m, s.quantity, s.si_unit) for s in short.sensors.table.sensors] == [
        (s.sensor_id, s.chainage_m, s.quantity, s.unit) for s in run.sensors.table.sensors]
    a, b = short.sensors.passages[0], run.sensors.passages[0]
    assert a.start == b.start and a.samples.shape == b.samples.shape
    # the same machine gives the same bits; 1e-9 leaves room for another BLAS or compiler
    np.testing.assert_allclose(a.samples, b.samples, rtol=1e-9, atol=1e-15)
    s, c = short.surveys[0], run.surveys[0]
    assert s.date == c.date and np.array_equal(s.chainage_m, c.chainage_m)
    np.testing.assert_allclose(s.left_m, c.left_m, rtol=0, atol=1e-9)  # 7 decimals: 1e-7 m rounding
    np.testing.assert_allclose(s.right_m, c.right_m, rtol=0, atol=1e-9)
