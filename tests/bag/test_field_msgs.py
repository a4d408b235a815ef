"""The measured-run message types (survey, wayside sensors, train event) round-trip through a bag.

Needs ``track_twin_msgs`` built from this tree's ``msg_defs/`` (``tools/build_msgs.sh``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from track_twin.bag import BagReader, BagWriter, message_definition, type_hash

MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"


def _messages():
    from track_twin_msgs.msg import TrackSurvey, TrainEvent, WaysideSensors

    s = TrackSurvey(line_id="LAV", track_id="1", date="2026-03-02", source="car 7", step_m=0.25)
    s.header.stamp.sec = 1_772_409_600
    s.chainage_m = [98000.0, 98000.25, 98000.5]
    s.left_level_m = [1.2e-3, math.nan, -0.4e-3]
    s.right_level_m = []  # right rail not measured
    w = WaysideSensors(passage=2, sample_rate_hz=2000.0, n_samples=3)
    w.sensor_id = ["S01", "A01"]
    w.chainage_m = [98030.0, 98030.0]
    w.quantity = ["sleeper_displacement", "acceleration"]
    w.unit = ["m", "m/s^2"]
    w.samples = [1e-5, 7e-4, 2e-5, 0.1, -3.5, 0.2]
    e = TrainEvent(train_type="S103", speed_m_s=83.3, detector_chainage_m=97990.0)
    e.axle_position_m = [0.0, 2.5, 17.375, 19.875]
    e.static_axle_load_n = [160e3, 160e3, 150e3, 150e3]
    return [("/field/survey", s), ("/field/sensors", w), ("/field/train_events", e)]


def _plain(msg):
    out = {}
    for name in type(msg).get_fields_and_field_types():
        v = getattr(msg, name)
        if name == "header":
            v = (v.stamp.sec, v.stamp.nanosec, v.frame_id)
        elif hasattr(v, "__len__") and not isinstance(v, str):
            v = [float(x) if not isinstance(x, str) else x for x in v]
        out[name] = v
    return out


def test_field_types_round_trip(tmp_path):
    msgs = _messages()
    with BagWriter(tmp_path / "b") as w:
        for i, (topic, m) in enumerate(msgs):
            w.write_message(topic, m, log_time_ns=10**18 + i)
    with BagReader(tmp_path / "b") as r:
        got = {m.topic: m.decode() for m in r.messages()}
    for topic, m in msgs:
        a, b = _plain(got[topic]), _plain(m)
        assert a.keys() == b.keys()
        for k in a:
            if isinstance(a[k], list) and a[k] and isinstance(a[k][0], float):
                np.testing.assert_array_equal(np.array(a[k]), np.array(b[k]))  # NaN == NaN here
            else:
                assert a[k] == b[k], (topic, k)


def test_schemas_are_this_trees_definitions():
    for name in ("TrackSurvey", "WaysideSensors", "TrainEvent"):
        text = message_definition(f"track_twin_msgs/msg/{name}")
        assert text.startswith((MSG_DIR / f"{name}.msg").read_text())
        assert "MSG: std_msgs/Header" in text
        assert type_hash(f"track_twin_msgs/msg/{name}").startswith("RIHS01_")


def test_serialize_zeroes_the_padding():
    """rclpy leaves CDR alignment padding uninitialised; serialize() zeroes it, so the same
    message always gives the same bytes and decodes unchanged."""
    from rclpy.serialization import deserialize_message

    from track_twin.bag import serialize
    from track_twin.bag.cdr import _struct

    for _, m in _messages():
        a = serialize(m)
        assert a == serialize(m)
        pads: list = []
        _struct(0, m, pads)
        assert pads, "these messages have padding (string then float64)"
        for lo, hi in pads:
            assert a[4 + lo : 4 + hi] == bytes(hi - lo)
        assert _plain(deserialize_message(a, type(m))).keys() == _plain(m).keys()
