"""The four nodes composed in one process (isolated context): the loop, services, the monitor's
arithmetic, and the shipped configs.  Bounded: every spin loop has a deadline."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from track_twin.nodes.irregularity_monitor import limit_cycles

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"prediction": {"n_max": 100000.0}}


@pytest.fixture(scope="module")
def short():
    from track_twin.scenario.prediction import build_prediction

    setup = build_prediction(SHORT)
    return setup, setup.run()


def _spin_until(executor, cond, timeout: float):
    end = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < end, "timed out"
        executor.spin_once(timeout_sec=0.05)


@pytest.mark.ros
def test_composed_loop_services_and_stop(ros_context, short):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from track_twin_msgs.msg import SettlementState
    from track_twin_msgs.srv import GetState, Reset

    from track_twin.nodes.composed import compose
    from track_twin.nodes.topics import qos_profile, spec

    setup, ref = short
    nodes = compose(setup, context=ros_context,
                    parameter_overrides={"settlement_accumulator": [Parameter("autostart", value=False)]})
    probe = Node("probe", context=ros_context)
    got: list = []
    probe.create_subscription(SettlementState, "track/settlement", got.append, qos_profile(spec("track/settlement")))
    get_state = probe.create_client(GetState, "/settlement_accumulator/get_state")
    reset = probe.create_client(Reset, "/settlement_accumulator/reset")
    ex = SingleThreadedExecutor(context=ros_context)
    for n in (*nodes, probe):
        ex.add_node(n)
    acc = nodes[0]
    try:
        _spin_until(ex, lambda: get_state.service_is_ready() and reset.service_is_ready(), 20)

        def call(client, req):
            fut = client.call_async(req)
            _spin_until(ex, fut.done, 20)
            return fut.result()

        assert not call(get_state, GetState.Request()).success  # nothing before the start
        assert not call(reset, Reset.Request(load_cycles=-1.0)).success
        assert call(reset, Reset.Request(load_cycles=0.0)).success
        refused = call(reset, Reset.Request(load_cycles=0.0))
        assert not refused.success and "a passage is running" in refused.message
        _spin_until(ex, lambda: acc.state == "finished", 60)
        _spin_until(ex, lambda: len(got) == ref.iterations, 10)
        assert [s.iteration for s in got] == [1, 2] and [s.stop for s in got] == [False, True]
        assert got[-1].stop_reason == "n_max" and got[-1].load_cycles == 100000.0
        np.testing.assert_allclose(got[-1].settlement_m, ref.records[-1].tau_m, rtol=1e-9, atol=0)
        state = call(get_state, GetState.Request())
        assert state.success and state.geometry.iteration == 2 and state.settlement.stop
        np.testing.assert_allclose(state.geometry.level_m, ref.records[-1].level_m, rtol=0, atol=1e-12)
        assert nodes[1].passages == ref.passages == 3  # the final passage ran
        # a reset after the end starts the loop again, from N = 50 000
        assert call(reset, Reset.Request(load_cycles=50000.0)).success
        _spin_until(ex, lambda: acc.state == "finished", 60)
        assert acc.acc.cycles == 100000.0 and acc.iteration == 1
    finally:
        for n in (*nodes, probe):
            n.destroy_node()


@pytest.mark.ros
def test_track_response_node_equals_the_coupled_passage(ros_context, short):
    """The linear track's response to the passage's forces is the coupled solution's (1e-12)."""
    from track_twin_msgs.msg import TrainPassage

    from track_twin.nodes.track_response import TrackResponseNode, forces_of

    setup, _ = short
    coupled = setup.respond(0, setup.initial_level_m)
    node = TrackResponseNode(setup, context=ros_context)
    try:
        out = []
        node._pub.publish = out.append  # capture instead of sending
        node._diag.report = lambda *a, **k: None
        F = coupled.contact_force_n
        msg = TrainPassage(iteration=0, component=0, vehicle=coupled.vehicle, speed_m_s=coupled.speed_m_s,
                           dt_s=coupled.dt_s, n_axles=F.shape[1], n_samples=F.shape[0])
        msg.time_s, msg.contact_force_n, msg.axle_x0_m = coupled.time_s.tolist(), F.T.ravel().tolist(), coupled.wheel_x_m[0].tolist()
        x, f = forces_of(msg)
        np.testing.assert_array_equal(f, F)
        np.testing.assert_allclose(x, coupled.wheel_x_m, rtol=0, atol=1e-12)
        node._on_passage(msg)
        (r,) = out
        for field in ("sleeper_deflection_max_m", "ballast_compression_max_m", "rail_seat_load_max_n"):
            a, b = np.asarray(getattr(r, field)), getattr(coupled, field)
            assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)), field
    finally:
        node.destroy_node()


def test_limit_cycles_interpolates_then_extrapolates():
    # reached in the history: linear interpolation between the bracketing points
    assert limit_cycles([0.0, 1e5, 2e5], [5e-3, 6e-3, 7e-3], 6.5e-3, 1e-8) == pytest.approx(1.5e5)
    # not yet: extrapolated along the trend from the last point
    assert limit_cycles([0.0, 1e5], [5e-3, 6e-3], 8e-3, 1e-8) == pytest.approx(3e5)
    # improving (settlement smoothing the level) or no trend: never
    assert math.isnan(limit_cycles([0.0, 1e5], [6e-3, 5e-3], 8e-3, -1e-8))
    assert math.isnan(limit_cycles([0.0], [6e-3], 8e-3, math.nan))


def test_paper_yaml_is_the_default_scenario():
    from track_twin.scenario.config import load_config
    from track_twin.scenario.prediction import build_prediction

    a, b = build_prediction(load_config(ROOT / "config" / "paper.yaml")), build_prediction({})
    assert a.config == b.config and a.law.to_dict() == b.law.to_dict()
    assert a.base.track.config == b.base.track.config and a.base.passage == b.base.passage
    assert a.base.integration == b.base.integration and a.base.vehicle.name == b.base.vehicle.name
    assert np.array_equal(a.initial_level_m, b.initial_level_m) and a.line_speed_kmh == b.line_speed_kmh


def test_params_file_names_every_declared_parameter():
    """config/track_twin.params.yaml holds exactly each node's parameters (a typo would be
    silently ignored by ROS, so the test checks it)."""
    from track_twin.nodes.comparison import ComparisonParams
    from track_twin.nodes.irregularity_monitor import MonitorParams
    from track_twin.nodes.player import PlayerConfig
    from track_twin.nodes.recorder import RecorderConfig
    from track_twin.nodes.settlement_accumulator import AccumulatorParams
    from track_twin.nodes.track_response import ResponseParams
    from track_twin.nodes.train_passage import TrainPassageParams

    params = yaml.safe_load((ROOT / "config" / "track_twin.params.yaml").read_text())
    tables = {"settlement_accumulator": AccumulatorParams, "train_passage": TrainPassageParams,
              "track_response": ResponseParams, "irregularity_monitor": MonitorParams, "comparison": ComparisonParams}
    assert set(params) == {*tables, "recorder", "player"}
    common = {"diagnostics_period_s"}  # declared by every node's DiagnosticsPublisher
    for node, cls in tables.items():
        assert set(params[node]["ros__parameters"]) == {s.name for s in cls.param_table()} | common, node
    assert set(params["recorder"]["ros__parameters"]) <= {s.name for s in RecorderConfig.param_table()} | common
    assert set(params["player"]["ros__parameters"]) <= {s.name for s in PlayerConfig.param_table()}


@pytest.mark.ros
def test_parameter_changes_apply_to_the_next_message(ros_context, short):
    """A running node takes an accepted ``ros2 param set`` from its next message on; a bad value
    or a read-only parameter (what shapes the section's state) is refused with the reason."""
    from rclpy.parameter import Parameter
    from track_twin_msgs.msg import TrackGeometry

    from track_twin.nodes.irregularity_monitor import IrregularityMonitorNode
    from track_twin.nodes.settlement_accumulator import SettlementAccumulatorNode

    setup, _ = short
    mon = IrregularityMonitorNode(setup, context=ros_context)
    acc = SettlementAccumulatorNode(setup, context=ros_context, parameter_overrides=[Parameter("autostart", value=False)])
    try:
        out = []
        mon._pub.publish = out.append  # capture instead of sending
        geo = TrackGeometry(iteration=0, load_cycles=0.0)
        geo.x_m, geo.level_m = setup.grid_x_m.tolist(), setup.initial_level_m.tolist()
        mon._on_geometry(geo)
        (r,) = mon.set_parameters([Parameter("line_speed_kmh", value=160.0)])
        assert r.successful
        mon._on_geometry(geo)
        before, after = out
        assert before.line_speed_m_s == pytest.approx(setup.line_speed_kmh / 3.6)
        assert after.line_speed_m_s == pytest.approx(160.0 / 3.6) and after.speed_row != before.speed_row
        assert after.intervention_limit_m != before.intervention_limit_m
        (r,) = mon.set_parameters([Parameter("trend_window", value=1)])
        assert not r.successful and "out of range" in r.reason  # the descriptor's range, checked by rclpy
        # the traffic rate and the start date are the graph's (the config's): read-only
        (r,) = mon.set_parameters([Parameter("start_date", value="2031-01-01")])
        assert not r.successful and "read-only" in r.reason
        (r,) = mon.set_parameters([Parameter("traffic_rate", value=1.0)])
        assert not r.successful and "read-only" in r.reason
        mon._on_geometry(geo)
        assert out[-1].line_speed_m_s == after.line_speed_m_s  # the refused values changed nothing
        (r,) = mon.set_parameters([Parameter("config_file", value="other.yaml")])
        assert not r.successful and "read-only" in r.reason
        (r,) = acc.set_parameters([Parameter("n_max", value=5.0e5)])
        assert not r.successful and "read-only" in r.reason
    finally:
        mon.destroy_node()
        acc.destroy_node()


@pytest.mark.ros
def test_traffic_rate_and_start_date_are_the_configs(ros_context):
    """One traffic rate and one start date for the whole graph: a node parameter may repeat the
    config's value, and a different one is refused at the start, naming both."""
    from rclpy.parameter import Parameter

    from track_twin.core.errors import ConfigError
    from track_twin.nodes.irregularity_monitor import IrregularityMonitorNode
    from track_twin.nodes.settlement_accumulator import SettlementAccumulatorNode
    from track_twin.scenario.prediction import build_prediction

    setup = build_prediction({"prediction": {"n_max": 1.0e5, "traffic_rate": 50000.0, "start_date": "2030-01-01"}})
    same = [Parameter("traffic_rate", value=50000.0), Parameter("start_date", value="2030-01-01")]
    mon = IrregularityMonitorNode(setup, context=ros_context, parameter_overrides=same)
    acc = SettlementAccumulatorNode(setup, context=ros_context, parameter_overrides=[
        Parameter("autostart", value=False), same[0]])
    try:
        assert mon._date(50000.0) == "2030-01-02" and acc.service_time(50000.0).sec == 86400
    finally:
        mon.destroy_node()
        acc.destroy_node()
    for cls, override, key in (
        (IrregularityMonitorNode, Parameter("traffic_rate", value=60000.0), "prediction.traffic_rate"),
        (IrregularityMonitorNode, Parameter("start_date", value="2031-01-01"), "prediction.start_date"),
        (SettlementAccumulatorNode, Parameter("traffic_rate", value=60000.0), "prediction.traffic_rate"),
    ):
        with pytest.raises(ConfigError, match=f"contradicts the config's `{key}`"):
            cls(setup, context=ros_context, parameter_overrides=[override, Parameter("autostart", value=False)]
                if cls is SettlementAccumulatorNode else [override])
