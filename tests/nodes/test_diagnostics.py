"""``/diagnostics`` messages as users expect them."""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticStatus

from track_twin.nodes.diagnostics import Level, diagnostic_array, diagnostic_status, format_value


def test_levels_match_diagnostic_msgs():
    for level in Level:
        assert bytes([int(level)]) == getattr(DiagnosticStatus, level.name)


def test_status_name_level_values():
    s = diagnostic_status("irregularity_monitor", "segment 200-400 m", Level.ERROR, "intervention limit exceeded",
                          {"sd_m": 1.23456789e-3, "exceeded": True, "segments": 3, "cycles": math.nan})
    assert s.name == "irregularity_monitor: segment 200-400 m"
    assert s.level == DiagnosticStatus.ERROR
    assert [(kv.key, kv.value) for kv in s.values] == [
        ("sd_m", "0.00123457"), ("exceeded", "true"), ("segments", "3"), ("cycles", "nan")]
    arr = diagnostic_array([s, diagnostic_status("n", "t", 0, "ok")])
    assert [x.name for x in arr.status] == ["irregularity_monitor: segment 200-400 m", "n: t"]
    assert format_value(False) == "false"


def _collect(ctx, node, topic: str, seconds: float) -> list[tuple[float, object]]:
    """(receive time, DiagnosticArray) on ``topic`` during ``seconds``, spinning ``node``."""
    import time

    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    from track_twin.nodes.topics import qos_profile, spec

    got = []
    node.create_subscription(DiagnosticArray, topic, lambda m: got.append((time.monotonic(), m)),
                             qos_profile(spec("diagnostics")))
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.02)
    ex.remove_node(node)
    return got


def test_heartbeat_at_a_steady_rate_with_the_run_id(ros_context):
    """Every DiagnosticsPublisher beats every diagnostics_period_s, with hardware_id = run id and
    the node's namespace in the status name; the topic is relative to the namespace."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from track_twin.nodes.diagnostics import DiagnosticsPublisher

    period = 0.2
    node = Node("beating", namespace="/section_a", context=ros_context, parameter_overrides=[
        Parameter("run_id", value="run-test-1"), Parameter("diagnostics_period_s", value=period)])
    listener = Node("listener", context=ros_context)
    try:
        diag = DiagnosticsPublisher(node)
        assert diag.hardware_id == "run-test-1" and diag.period_s == period
        got = _collect(ros_context, listener, "/section_a/diagnostics", 2.0)
        beats = [(t, s) for t, m in got for s in m.status if s.name == "section_a/beating: heartbeat"]
        # 2 s at 0.2 s (discovery takes the first few hundred ms): >= 5 beats, never a gap > 2 periods
        assert len(beats) >= 5, len(got)
        gaps = [b[0] - a[0] for a, b in zip(beats, beats[1:])]
        assert max(gaps) < 2 * period, gaps
        assert {s.hardware_id for _, s in beats} == {"run-test-1"}
        assert {s.level for _, s in beats} == {DiagnosticStatus.OK}
        values = {kv.key: kv.value for kv in beats[-1][1].values}
        assert values["run_id"] == "run-test-1" and values["period_s"] == "0.2"
        diag.close()
    finally:
        node.destroy_node()
        listener.destroy_node()


def test_without_a_run_id_the_hardware_id_names_the_section(ros_context):
    from rclpy.node import Node

    from track_twin.nodes.diagnostics import DiagnosticsPublisher

    root = Node("plain", context=ros_context, parameter_overrides=[])
    sec = Node("plain", namespace="/section_b", context=ros_context)
    try:
        a, b = DiagnosticsPublisher(root, heartbeat=False), DiagnosticsPublisher(sec, heartbeat=False)
        assert (a.hardware_id, a.node_name, a.period_s) == ("track_twin", "plain", 1.0)
        assert (b.hardware_id, b.node_name) == ("track_twin/section_b", "section_b/plain")
        assert a.publisher.topic_name == "/diagnostics" and b.publisher.topic_name == "/section_b/diagnostics"
        assert a.status("t", 0, "ok").hardware_id == "track_twin"
    finally:
        root.destroy_node()
        sec.destroy_node()


def test_a_bad_heartbeat_period_is_one_clear_error(ros_context):
    import pytest
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from track_twin.core.errors import ConfigError
    from track_twin.nodes.diagnostics import DiagnosticsPublisher

    node = Node("bad_period", context=ros_context, parameter_overrides=[Parameter("diagnostics_period_s", value=-1.0)])
    try:
        with pytest.raises(ConfigError, match=r"parameter `diagnostics_period_s` must be a number >= 0 and <= 3600 s, got -1"):
            DiagnosticsPublisher(node)
    finally:
        node.destroy_node()


def test_messages_of_another_run_are_ignored(ros_context):
    """A node with a run id accepts only messages whose frame_id carries it; without one, all."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from track_twin_msgs.msg import TrackGeometry

    from track_twin.nodes.common import frame_id, header, run_id_of_frame, same_run

    mine = Node("mine", context=ros_context, parameter_overrides=[Parameter("run_id", value="run-a")])
    free = Node("free", context=ros_context)
    try:
        ours = header(mine, TrackGeometry())
        assert ours.header.frame_id == "run-a/track" and run_id_of_frame(ours.header.frame_id) == "run-a"
        theirs = TrackGeometry()
        theirs.header.frame_id = frame_id("run-b")
        plain = header(free, TrackGeometry())
        assert plain.header.frame_id == "track"
        assert same_run(mine, ours) and not same_run(mine, theirs) and not same_run(mine, plain)
        assert same_run(free, ours) and same_run(free, theirs) and same_run(free, plain)
    finally:
        mine.destroy_node()
        free.destroy_node()
