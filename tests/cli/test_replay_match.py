"""The checks that the graph's replay predicted what the engine did: they find a difference."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from track_twin.bag.measured import sensors_msg
from track_twin.bag.qos import profile
from track_twin.bag.replay_record import PREDICTION_TOPICS, predicted_survey_msg
from track_twin.bag.types import message_class
from track_twin.bag.writer import BagWriter
from track_twin.cli.verbs.replay import PREDICTION_RTOL, prediction_differences
from track_twin.field.sensors import Sensor, SensorPassage, SensorTable

T0 = dt.datetime(2026, 1, 5, 6, tzinfo=dt.timezone.utc)


def _bag(path, scale: float, ns: str = ""):
    table = SensorTable((Sensor("D01", 98040.0, "sleeper_displacement", "m"),))
    rng = np.random.default_rng(0)
    sig = 1e-3 * rng.standard_normal((1, 50))
    g = message_class(PREDICTION_TOPICS["/replay/geometry"][0])()
    g.iteration, g.x_m, g.level_m, g.sleeper_x_m = 0, [0.0, 1.0], [0.0, 0.0], [0.0]
    g.settlement_m = [2e-4 * scale]
    geo_topic = "/replay/geometry" if not ns else ns + "/track/geometry"
    with BagWriter(path) as w:
        for t, typ in ((ns + "/replay/sensors", "track_twin_msgs/msg/WaysideSensors"),
                       (ns + "/replay/survey", "track_twin_msgs/msg/TrackSurvey"),
                       (geo_topic, "track_twin_msgs/msg/TrackGeometry")):
            w.add_topic(t, typ, [profile(depth=10, reliability="reliable", durability="volatile")])
        m = sensors_msg(SensorPassage(0, T0, 2000.0, sig * scale), table)
        w.write_message(ns + "/replay/sensors", m, log_time_ns=1, publish_time_ns=1)
        s = predicted_survey_msg("2026-01-05", 1, [98000.0, 98000.25], [1e-3, -2e-3 * scale])
        w.write_message(ns + "/replay/survey", s, log_time_ns=2, publish_time_ns=2)
        w.write_message(geo_topic, g, log_time_ns=3, publish_time_ns=3)


@pytest.mark.parametrize("scale,match", [(1.0, True), (1.0 + 1e-6, False)])
def test_prediction_differences_find_a_difference(tmp_path, scale, match):
    _bag(tmp_path / "engine", 1.0)
    _bag(tmp_path / "graph", scale, ns="/sec")
    d = prediction_differences(tmp_path / "engine", tmp_path / "graph", ns="/sec")
    assert set(d) == {"sensors", "survey", "settlement", "level"}
    assert (max(d.values()) <= PREDICTION_RTOL) is match
    if not match:
        assert d["settlement"] == pytest.approx(1e-6, rel=1e-6) and d["survey"] == pytest.approx(1e-6, rel=1e-3)
