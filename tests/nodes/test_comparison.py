"""The comparison node composed in one process (isolated context): the measured run and the
engine's predictions of it published into it reproduce the engine's residuals.  Bounded: every
spin loop has a deadline."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
RUN = ROOT / "bags" / "field_synthetic"


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    """The one-process replay with the default model, and its bag (measured + predictions)."""
    from track_twin.bag.measured import read_measured_bag
    from track_twin.bag.replay_record import ReplayRecorder
    from track_twin.scenario.replay import model_from_config, replay

    out = tmp_path_factory.mktemp("engine") / "bag"
    rec = ReplayRecorder(RUN, out)
    try:
        result = replay(read_measured_bag(RUN), model_from_config({}), on_record=rec.record)
        rec.finish()
    finally:
        rec.close()
    return result, out


def _values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def _spin_until(executor, cond, timeout: float):
    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, "timed out"
        executor.spin_once(timeout_sec=0.05)


@pytest.mark.ros
def test_comparison_node_reproduces_the_engine(ros_context, engine):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from track_twin.bag.reader import BagReader
    from track_twin.nodes.comparison import COMPARISON_TOPICS, ComparisonNode
    from track_twin.nodes.topics import qos_profile
    from track_twin.scenario.prediction import build_prediction

    result, bag = engine
    node = ComparisonNode(build_prediction({}), context=ros_context)
    probe = Node("probe", context=ros_context)
    got: list = []
    probe.create_subscription(DiagnosticArray, "replay/residuals", got.append,
                              qos_profile(COMPARISON_TOPICS["replay/residuals"]))
    from track_twin_msgs.msg import TrackSurvey, WaysideSensors

    types = {"field/sensors": WaysideSensors, "field/survey": TrackSurvey, "replay/sensors": WaysideSensors,
             "replay/survey": TrackSurvey}
    pubs = {n: probe.create_publisher(t, n, qos_profile(COMPARISON_TOPICS[n])) for n, t in types.items()}
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(probe)
    try:
        _spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values())
                    and node._pub.get_subscription_count() >= 1, 20)
        # every measured and predicted message of the engine's bag, predictions first for the
        # passages (the node must wait for both halves, in either order)
        with BagReader(bag) as r:
            msgs = [(m.topic.lstrip("/"), m.decode()) for m in r.messages(["/field/survey", "/field/sensors",
                                                                           "/replay/sensors", "/replay/survey"])]
        for topic, msg in sorted(msgs, key=lambda tm: 0 if tm[0] == "replay/sensors" else 1):
            pubs[topic].publish(msg)
            ex.spin_once(timeout_sec=0.01)
        n_expected = len(result.passages) + len(result.surveys)
        assert n_expected == 8
        _spin_until(ex, lambda: len(got) >= n_expected, 60)
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()
    passages = [a for a in got if a.status[0].name.startswith("comparison: passage")]
    surveys = [a for a in got if a.status[0].name.startswith("comparison: survey")]
    assert len(passages) == 4 and len(surveys) == 4
    # the same arrays through the same functions: the residuals are the engine's to the last bit
    # (floats are sent as repr); only the order of arrival may differ
    for ref in result.passages:
        arr = next(a for a in passages if a.status[0].name.startswith(f"comparison: passage {ref.passage}:"))
        assert len(arr.status) == len(ref.sensors)
        for st, s in zip(arr.status, ref.sensors):
            v = _values(st)
            assert st.hardware_id == s.sensor_id
            assert float(v["rms_error"]) == s.rms_error and float(v["peak_error"]) == s.peak_error
            assert float(v["lag_s"]) == ref.lag_s
    for ref, offset in zip(result.surveys, result.survey_offsets_m):
        v = _values(next(a for a in surveys if a.status[0].name == f"comparison: survey {ref.date}").status[0])
        assert float(v["offset_m"]) == pytest.approx(offset, abs=1e-12)
        assert float(v["d1_correlation"]) == pytest.approx(ref.d1_correlation, abs=1e-12)
        sd = [float(v[f"segment_{k}_sd_predicted_m"]) for k in range(len(ref.sd_predicted_m))]
        np.testing.assert_allclose(sd, ref.sd_predicted_m, rtol=1e-12, atol=0)
        np.testing.assert_allclose([float(v[f"segment_{k}_sd_measured_m"]) for k in range(len(ref.sd_measured_m))],
                                   ref.sd_measured_m, rtol=1e-12, atol=0)
    assert [k for k, _ in node.results].count("passage") == 4
