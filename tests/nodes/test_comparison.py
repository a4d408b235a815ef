"""The comparison node composed in one process (isolated context): the measured run and the
engine's predictions of it published into it reproduce the engine's residuals.  Bounded: every
spin loop has a deadline."""

from __future__ import annotations

import dataclasses
import datetime as dt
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


@pytest.mark.ros
def test_monitor_judges_a_measured_survey_on_the_line_chainage(ros_context):
    """irregularity_monitor on field/survey: field/quality holds survey_quality's D1 SD on the
    same 200 m segments of the line's chainage for every survey, D2 SD in its status; a survey
    with too long a gap is an ERROR status, not a quality."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from track_twin_msgs.msg import TrackQuality, TrackSurvey

    from track_twin.bag.measured import SURVEY, read_measured_bag, survey_msg
    from track_twin.field.survey import Survey
    from track_twin.field.survey_quality import survey_quality
    from track_twin.nodes.irregularity_monitor import IrregularityMonitorNode
    from track_twin.nodes.topics import TopicSpec, qos_profile, spec
    from track_twin.scenario.prediction import build_prediction

    setup = build_prediction({})
    surveys = read_measured_bag(RUN).surveys
    node = IrregularityMonitorNode(setup, context=ros_context)
    probe = Node("probe", context=ros_context)
    quals, diags = [], []
    probe.create_subscription(TrackQuality, "field/quality", quals.append, qos_profile(spec("field/quality")))
    probe.create_subscription(DiagnosticArray, "diagnostics", diags.append, qos_profile(spec("diagnostics")))
    pub = probe.create_publisher(TrackSurvey, "field/survey",
                                 qos_profile(TopicSpec(SURVEY.name, SURVEY.type, "reliable", SURVEY.durability, 16, "")))
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(node)
    ex.add_node(probe)
    # a survey with 30 m of rows missing (longer than the 4 m gap interpolated)
    s0 = surveys[0]
    cut = (s0.chainage_m < s0.start_m + 40) | (s0.chainage_m > s0.start_m + 70)
    holed = Survey(s0.chainage_m[cut], s0.left_m[cut], s0.right_m[cut], date=s0.date, step_m=s0.step_m, source="holed")
    try:
        _spin_until(ex, lambda: pub.get_subscription_count() >= 1 and node._field_pub.get_subscription_count() >= 1, 20)
        for s in surveys:
            pub.publish(survey_msg(s))
        pub.publish(survey_msg(holed))
        _spin_until(ex, lambda: len(quals) >= len(surveys) and any(
            st.name.endswith("survey") and st.level == b"\x02" for a in diags for st in a.status), 30)
    finally:
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()
    assert len(quals) == len(surveys) == 4 and {q.source for q in quals} == {"measured"}
    # one grid for every survey (the first's origin, 98 000 m): the last survey, which starts
    # 0.6 m before it, gets the partial segment 97 800-98 000 m more, not a shifted grid
    assert [list(q.segment_start_m) for q in quals] == [[98000.0]] * 3 + [[97800.0, 98000.0]]
    for q, s in zip(quals, surveys):
        cfg = dataclasses.replace(setup.base.quality, max_gap=4.0)  # the monitor's survey_max_gap_m
        ref = survey_quality(s, cfg, setup.line_speed_kmh, origin_m=98000.0).reports["mean"]
        np.testing.assert_allclose(q.segment_sd_m, [g.sd_m for g in ref.segments], rtol=1e-12, atol=0)
        assert q.d1_max_m == pytest.approx(ref.d1_max_m, rel=1e-12) and q.quality_class == ref.quality_class
        assert q.header.stamp.sec == int(dt.datetime(s.date.year, s.date.month, s.date.day,
                                                     tzinfo=dt.timezone.utc).timestamp())
    ok = [st for a in diags for st in a.status if st.name.endswith("survey") and st.level != b"\x02"]
    assert len(ok) == 4 and all("segment_0_d2_sd_m" in {kv.key for kv in st.values} for st in ok)
    bad = [st for a in diags for st in a.status if st.name.endswith("survey") and st.level == b"\x02"]
    assert len(bad) == 1 and "gap of 30.5 m" in bad[0].message
