"""Player: the pure schedule and QoS choice (no ROS graph), then end to end in an isolated graph.

Time bounds: the pure tests take milliseconds; every ROS test waits at most 20 s for anything
(the player processes play 0.3 to 1.8 s of messages, then wait up to Fast DDS's 3 s heartbeat
period for the acknowledgements) and the file runs in about 20 s.
The probe is a node in this process, in the graph of the ``ros_procs`` processes (same
``ROS_DOMAIN_ID``, localhost discovery).
"""

from __future__ import annotations

import math
import shutil
import signal
import time
from collections import defaultdict
from pathlib import Path

import pytest

from track_twin.core.errors import InputError
from track_twin.nodes.player import Due, choose_qos, make_schedule, select_topics

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "bags" / "sample_prediction"


def _offset_s() -> float:
    """A start offset 65 % into the sample (its last iteration and its end), in whole ms."""
    from track_twin.bag import BagReader

    with BagReader(SAMPLE) as r:
        return round(0.65 * r.duration_ns / 1e9, 3)


#: Start offset of the window tests (s): the sample is re-recorded now and then, so it is not fixed.
OFFSET_S = _offset_s()
S = 1_000_000_000  # ns per s
T0 = 1_700_000_000 * S
#: /a at 0, 2, 4 s; /b at 1, 3 s (log time after T0)
MSGS = [("/a", T0), ("/b", T0 + 1 * S), ("/a", T0 + 2 * S), ("/b", T0 + 3 * S), ("/a", T0 + 4 * S)]


def _plan(sched, passes=1):
    """``(index, due_s)`` of the first ``passes`` passes."""
    out = []
    for d in sched.iter(loop=passes > 1):
        if d.pass_index >= passes:
            break
        out.append((d.slot.index, d.due_ns / S))
    return out


# -- the pure schedule (bound: milliseconds) ------------------------------------------------------
def test_schedule_rate_scales_log_time():
    assert _plan(make_schedule(MSGS)) == [(0, 0.0), (1, 1.0), (2, 2.0), (3, 3.0), (4, 4.0)]
    assert _plan(make_schedule(MSGS, rate=2.0)) == [(0, 0.0), (1, 0.5), (2, 1.0), (3, 1.5), (4, 2.0)]
    assert _plan(make_schedule(MSGS, rate=0.5)) == [(0, 0.0), (1, 2.0), (2, 4.0), (3, 6.0), (4, 8.0)]
    fast = make_schedule(MSGS, rate=0.0)  # as fast as possible
    assert _plan(fast) == [(i, 0.0) for i in range(5)] and fast.pass_ns == 0
    assert make_schedule(MSGS, rate=2.0).span_ns == 4 * S


def test_schedule_start_offset_and_duration():
    # the window starts 1.5 s after the bag's first message: the wait before /a at 2 s is kept
    assert _plan(make_schedule(MSGS, start_offset_s=1.5)) == [(2, 0.5), (3, 1.5), (4, 2.5)]
    # [1 s, 3 s): the end is exclusive
    s = make_schedule(MSGS, start_offset_s=1.0, duration_s=2.0)
    assert _plan(s) == [(1, 0.0), (2, 1.0)] and (s.window_start_ns, s.window_end_ns) == (T0 + S, T0 + 3 * S)
    assert _plan(make_schedule(MSGS, start_offset_s=1.0, duration_s=2.0, rate=4.0)) == [(1, 0.0), (2, 0.25)]
    # the offset counts from the bag's start, not from the first message given
    assert _plan(make_schedule(MSGS[2:], bag_start_ns=T0, start_offset_s=1.0)) == [(0, 1.0), (1, 2.0), (2, 3.0)]
    with pytest.raises(InputError, match="no messages on any topic between 5 s and the end of the bag"):
        make_schedule(MSGS, start_offset_s=5.0)
    with pytest.raises(InputError, match="between 0.1 s and 0.6 s"):
        make_schedule(MSGS, start_offset_s=0.1, duration_s=0.5)


def test_schedule_topic_selection():
    s = make_schedule(MSGS, topics={"/b"})
    assert _plan(s) == [(1, 1.0), (3, 3.0)] and s.topics == ["/b"]  # timed from the bag's start
    assert _plan(make_schedule(MSGS, topics={"/a", "/b"}, rate=2.0)) == _plan(make_schedule(MSGS, rate=2.0))
    with pytest.raises(InputError, match="no messages on /c"):
        make_schedule(MSGS, topics={"/c"})
    with pytest.raises(InputError, match="not in log-time order"):
        make_schedule(list(reversed(MSGS)))


def test_schedule_loop_restarts_right_after_the_last_message():
    s = make_schedule(MSGS, rate=2.0)
    assert s.pass_ns == 2 * S
    assert _plan(s, passes=3) == [(0, 0.0), (1, 0.5), (2, 1.0), (3, 1.5), (4, 2.0),
                                  (0, 2.0), (1, 2.5), (2, 3.0), (3, 3.5), (4, 4.0),
                                  (0, 4.0), (1, 4.5), (2, 5.0), (3, 5.5), (4, 6.0)]
    # with an offset, every pass keeps the wait from the window's start to its first message
    s = make_schedule(MSGS, start_offset_s=1.5, topics={"/a"})
    assert _plan(s, passes=2) == [(2, 0.5), (4, 2.5), (2, 3.0), (4, 5.0)]
    assert len(list(s.iter(loop=False))) == 2


def test_clock_is_interpolated_log_time_never_past_the_next_message():
    s = make_schedule(MSGS, rate=2.0)
    nxt = Due(0, s.slots[1], s.slots[1].offset_ns)
    assert s.clock_ns(nxt, 0) == T0
    assert s.clock_ns(nxt, S // 4) == T0 + S // 2  # 0.25 s of wall at rate 2
    assert s.clock_ns(nxt, S) == T0 + S  # late: held at the next message's log time
    second_pass = Due(1, s.slots[1], 2 * S + S // 2)
    assert s.clock_ns(second_pass, 2 * S + S // 4) == T0 + S // 2  # back to the start on a loop
    assert make_schedule(MSGS, rate=0.0).clock_ns(nxt, 123) == T0 + S


def test_select_topics():
    bag = ["/diagnostics", "/track/geometry", "/train/passage", "/clock"]
    assert select_topics(bag) == bag
    assert select_topics(bag, ["track/geometry", "/train/passage"]) == ["/track/geometry", "/train/passage"]
    assert select_topics(bag, exclude=["/diagnostics"], skip=["/clock"]) == ["/track/geometry", "/train/passage"]
    with pytest.raises(InputError, match=r"topic /nope is not in the bag \(its topics: /diagnostics, /track/geometry"):
        select_topics(bag, ["/track/geometry", "/nope"])
    with pytest.raises(InputError, match="topic /x is not in the bag"):
        select_topics(bag, exclude=["/x"])


def test_qos_from_the_offer_then_the_topic_table_then_the_default():
    from track_twin.bag import BagReader
    from track_twin.bag.qos import profile, profiles_yaml

    with BagReader(SAMPLE) as r:  # discovered offers: reliability and durability, "unknown, depth 0"
        got = {t: choose_qos(t, i.offered_qos_profiles) for t, i in r.topics.items()}
    assert (got["/track/geometry"].reliability, got["/track/geometry"].durability, got["/track/geometry"].depth) == (
        "reliable", "transient_local", 1)
    assert got["/track/geometry"].source == "bag" and not got["/track/geometry"].note
    assert (got["/train/passage"].durability, got["/train/passage"].depth) == ("volatile", 10)
    assert got["/vehicle/state"].reliability == "best_effort"
    tl = profile(reliability="reliable", durability="transient_local", depth=5)
    assert choose_qos("/other", profiles_yaml([tl])).depth == 5  # keep_last 5 offered
    unknown = dict(tl, history="unknown", depth=0)
    c = choose_qos("/other", profiles_yaml([unknown]))
    assert (c.durability, c.depth, c.source) == ("transient_local", 1, "bag")
    be = profile(reliability="best_effort")
    mixed = choose_qos("/track/settlement", profiles_yaml([tl, be]))
    assert (mixed.source, mixed.durability, mixed.depth) == ("topic table", "transient_local", 1) and "different" in mixed.note
    assert choose_qos("/other", "") == choose_qos("/other", "  ")
    d = choose_qos("/other", "")
    assert (d.reliability, d.durability, d.depth, d.source, d.note) == ("reliable", "volatile", 10, "default", "")
    assert "YAML" in choose_qos("/other", "- [unclosed").note


# -- end to end -----------------------------------------------------------------------------------
def _plain(obj):
    """A decoded message as nested lists/dicts, NaN as 'nan' (NaN != NaN)."""
    if hasattr(type(obj), "get_fields_and_field_types"):
        return {f: _plain(getattr(obj, f)) for f in type(obj).get_fields_and_field_types()}
    if isinstance(obj, float):
        return "nan" if math.isnan(obj) else obj
    if isinstance(obj, (str, bytes, int)):
        return obj
    if hasattr(obj, "tolist"):
        return _plain(obj.tolist())
    if isinstance(obj, (list, tuple)) or hasattr(obj, "__getitem__"):
        return [_plain(x) for x in obj]
    return obj


class Probe:
    """Raw subscriptions in this process; messages as ``(source_timestamp_ns, bytes)``."""

    def __init__(self, context):
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        self.node = Node("probe", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.got: dict[str, list[tuple[int, bytes]]] = defaultdict(list)

    def subscribe(self, topic: str, type_name: str, *, latched=False, best_effort=False, depth=1000):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        from track_twin.bag import message_class

        qos = QoSProfile(
            depth=depth,
            reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )

        def on_message(data, info, topic=topic):
            self.got[topic].append((info["source_timestamp"], data))

        self.node.create_subscription(message_class(type_name), topic, on_message, qos, raw=True)

    def spin_until(self, cond, timeout: float, why: str = "") -> None:
        end = time.monotonic() + timeout
        while not cond():
            assert time.monotonic() < end, f"timed out after {timeout} s {why}"
            self.executor.spin_once(timeout_sec=0.02)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def decoded(self, topic: str, type_name: str) -> list:
        from track_twin.bag import deserialize

        return [_plain(deserialize(data, type_name)) for _, data in self.got[topic]]


@pytest.fixture
def probe(ros_procs, monkeypatch):
    """A probe node in the graph of ``ros_procs`` (its ROS_DOMAIN_ID, localhost discovery)."""
    from track_twin.ros_env import GRAPH_KEYS

    for key in GRAPH_KEYS:
        if key in ros_procs.env:
            monkeypatch.setenv(key, ros_procs.env[key])
    assert ros_procs.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    p = Probe(ctx)
    try:
        yield p
    finally:
        p.node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _player(procs, *params: str, bag=SAMPLE, remap: tuple[str, ...] = (), name: str = "player"):
    args = ["-m", "track_twin.nodes.player", "--ros-args", "-p", f"bag:={bag}"]
    for p in params:
        args += ["-p", p]
    for r in remap:
        args += ["-r", r]
    return procs.start(*args, name=name)


def _expected(offset_s=0.0, exclude=(), topics=None):
    from track_twin.bag import BagReader

    with BagReader(SAMPLE) as r:
        start = r.start_ns + int(offset_s * S)
        msgs = [m for m in r.messages(start_ns=start) if m.topic not in exclude and (topics is None or m.topic in topics)]
        types = {t: i.type for t, i in r.topics.items()}
    return msgs, types


def _latched_before(offset_s, exclude=()):
    """The last message before ``offset_s`` of each transient-local topic of the sample."""
    from track_twin.bag import BagReader

    with BagReader(SAMPLE) as r:
        start = r.start_ns + int(offset_s * S)
        latched = [t for t, i in r.topics.items()
                   if t not in exclude and choose_qos(t, i.offered_qos_profiles).durability == "transient_local"]
        out = {}
        for m in r.messages(latched, end_ns=start, reverse=True):
            out.setdefault(m.topic, m)
    return out


def _player_statuses(probe: Probe) -> list[dict]:
    """The player's own ``player: playback`` statuses among the /diagnostics received."""
    out = []
    for arr in probe.decoded("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"):
        for st in arr["status"]:
            if st["name"] == "player: playback":
                out.append({kv["key"]: kv["value"] for kv in st["values"]})
    return out


def _exit_code(procs, p, timeout=20.0) -> int:
    try:
        return p.wait(timeout=timeout)
    except Exception:  # noqa: BLE001 - report its output
        pytest.fail(f"{p.name} still running after {timeout} s:\n" + "\n".join(procs.output(p)))


@pytest.mark.ros
def test_plays_every_selected_message_in_order_with_remap(ros_procs, probe):
    """Bound: 20 s.  The last 35 % of the sample's log time (every topic but /vehicle/state) at
    rate 4, one topic remapped."""
    msgs, types = _expected(offset_s=OFFSET_S, exclude={"/vehicle/state"})
    remap = {"/track/quality": "/replayed/quality"}
    for topic in {m.topic for m in msgs}:
        probe.subscribe(remap.get(topic, topic), types[topic])
    player = _player(ros_procs, f"start_offset_s:={OFFSET_S}", "exclude_topics:=[/vehicle/state]", "rate:=4.0",
                     "wait_subscribers:=1", remap=("/track/quality:=/replayed/quality",))
    want = defaultdict(list)
    for topic, m in _latched_before(OFFSET_S, exclude={"/vehicle/state"}).items():
        want[topic].append(_plain(m.decode()))  # the state at the start point comes first
    assert set(want) == {"/track/geometry", "/track/settlement", "/track/quality"}
    for m in msgs:
        want[m.topic].append(_plain(m.decode()))
    n = len(msgs)
    assert n >= 10 and len(want) == 6

    probe.spin_until(lambda: player.poll() is not None, 20, "for the player to finish")
    probe.spin_for(0.2)
    assert player.returncode == 0, ros_procs.output(player)
    out, err = ros_procs.output(player)
    assert f"played {n} messages on 6 topics in" in err and "Traceback" not in err, err
    assert not probe.got["/track/quality"]  # played under its new name only
    for topic, values in want.items():
        got = probe.decoded(remap.get(topic, topic), types[topic])
        if topic == "/diagnostics":  # the player's own status is on /diagnostics too
            got = [a for a in got if not all(s["name"].startswith("player: ") for s in a["status"])]
        assert got == values, topic  # same content, same order
    final = _player_statuses(probe)[-1]
    assert final["state"] == "finished" and final["played"] == final["total"] == str(n), final


@pytest.mark.ros
def test_latched_topic_reaches_a_late_joiner_and_sigint_exits_0(ros_procs, probe):
    """Bound: 20 s.  Plays the 4 geometries as fast as possible, lingers, and a subscription
    created after the end gets exactly the last one (reliable + transient-local, depth 1)."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    msgs, types = _expected(topics={"/track/geometry", "/vehicle/state"})
    last_geometry = [m for m in msgs if m.topic == "/track/geometry"][-1]
    player = _player(ros_procs, "topics:=[/track/geometry,/vehicle/state]", "rate:=0.0", "linger_s:=15.0")
    ros_procs.wait_for(player, "played 84 messages on 2 topics", timeout=20)
    probe.subscribe("/track/geometry", types["/track/geometry"], latched=True, depth=10)
    probe.spin_until(lambda: probe.got["/track/geometry"], 10, "for the latched geometry")
    probe.spin_for(0.3)
    assert probe.decoded("/track/geometry", types["/track/geometry"]) == [_plain(last_geometry.decode())]
    qos = {t: probe.node.get_publishers_info_by_topic(t) for t in ("/track/geometry", "/vehicle/state")}
    assert [(i.qos_profile.reliability, i.qos_profile.durability) for i in qos["/track/geometry"]] == [
        (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)]
    assert [(i.qos_profile.reliability, i.qos_profile.durability) for i in qos["/vehicle/state"]] == [
        (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)]
    assert player.poll() is None  # still lingering
    player.send_signal(signal.SIGINT)
    assert _exit_code(ros_procs, player, 10) == 0, ros_procs.output(player)


@pytest.mark.ros
def test_rate_2_halves_the_gaps(ros_procs, probe):
    """Bound: 20 s.  The whole sample (every message but /vehicle/state)
    at rate 2.  The send times (``source_timestamp``, the player's clock) of every message are
    checked against log time / 2: each within 40 ms, and so the whole span.  The pacing
    error is ~1 ms on an idle machine; 40 ms leaves room for a shared 2-core machine under load
    (a descheduled player publishes late, never early)."""
    msgs, types = _expected(exclude={"/vehicle/state"})
    for topic in {m.topic for m in msgs}:
        probe.subscribe(topic, types[topic])
    player = _player(ros_procs, "exclude_topics:=[/vehicle/state]", "rate:=2.0", "wait_subscribers:=1")
    probe.spin_until(lambda: player.poll() is not None, 20, "for the player to finish")
    probe.spin_for(0.2)
    assert player.returncode == 0, ros_procs.output(player)
    # recorded messages by content (the player's own diagnostics are none of them); the bytes
    # received may differ from the recorded ones in the CDR padding at the end
    log_of = {(m.topic, repr(_plain(m.decode()))): m.log_time_ns for m in msgs}
    sent = []
    for topic, items in probe.got.items():
        for (src, _), value in zip(items, probe.decoded(topic, types[topic])):
            log = log_of.get((topic, repr(value)))
            if log is not None:
                sent.append((log, src))
    assert len(sent) == len(msgs)
    sent.sort()
    log0, src0 = sent[0]
    err_s = [((src - src0) - (log - log0) / 2.0) / S for log, src in sent]
    print(f"pacing error at rate 2: max {max(map(abs, err_s)) * 1e3:.2f} ms, "
          f"median {sorted(map(abs, err_s))[len(err_s) // 2] * 1e3:.2f} ms")
    assert max(map(abs, err_s)) < 0.040, err_s
    span_log, span_wall = (sent[-1][0] - log0) / S, (sent[-1][1] - src0) / S
    # the whole span: within the per-message bound (a wrong rate, 1 or 4, is off by 50 % or more)
    assert span_wall == pytest.approx(span_log / 2.0, abs=0.040)


@pytest.mark.ros
def test_clock_publishes_the_log_times(ros_procs, probe):
    """Bound: 20 s.  With clock, /clock carries every played message's log time (just before
    it), interpolated log time between messages, non-decreasing, within the window."""
    msgs, types = _expected(offset_s=OFFSET_S, exclude={"/vehicle/state"})
    for topic in {m.topic for m in msgs}:
        probe.subscribe(topic, types[topic])
    probe.subscribe("/clock", "rosgraph_msgs/msg/Clock")
    player = _player(ros_procs, f"start_offset_s:={OFFSET_S}", "exclude_topics:=[/vehicle/state]", "rate:=2.0",
                     "clock:=true", "wait_subscribers:=1")
    probe.spin_until(lambda: player.poll() is not None, 20, "for the player to finish")
    probe.spin_for(0.2)
    assert player.returncode == 0, ros_procs.output(player)
    clock = [(src, c["clock"]["sec"] * S + c["clock"]["nanosec"])
             for (src, _), c in zip(probe.got["/clock"], probe.decoded("/clock", "rosgraph_msgs/msg/Clock"))]
    values = [v for _, v in clock]
    assert values == sorted(values)  # non-decreasing
    from track_twin.bag import BagReader

    with BagReader(SAMPLE) as r:
        window_start = r.start_ns + int(OFFSET_S * S)
    assert window_start <= values[0] and values[-1] == msgs[-1].log_time_ns
    logs = {m.log_time_ns for m in msgs}
    assert logs <= set(values)  # one tick per message, with its log time
    between = [v for v in values if v not in logs]
    playback_s = (msgs[-1].log_time_ns - window_start) / S / 2.0  # rate 2
    # 40 Hz ticks between messages; at least half of them (ticks stop at a message's own)
    assert len(between) >= 0.5 * 40.0 * playback_s >= 4, (len(between), playback_s)
    first_tick = {}
    for src, v in clock:
        first_tick.setdefault(v, src)
    log_of = {(m.topic, repr(_plain(m.decode()))): m.log_time_ns for m in msgs}
    checked = 0
    for topic in {m.topic for m in msgs}:
        for (src, _), value in zip(probe.got[topic], probe.decoded(topic, types[topic])):
            log = log_of.get((topic, repr(value)))
            if log is not None:
                assert first_tick[log] <= src  # the tick went out before the message
                checked += 1
    assert checked == len(msgs)


def _unknown_type_bag(path: Path) -> Path:
    from track_twin.bag import BagWriter

    with BagWriter(path) as w:
        w.add_topic("/odd", "nope_msgs/msg/Nope", definition="int32 x", type_description_hash="")
        w.write("/odd", b"\x00\x01\x00\x00\x05\x00\x00\x00", log_time_ns=T0)
    return path


@pytest.mark.ros
def test_bad_input_is_one_fatal_line_and_exit_1(ros_procs, tmp_path):
    """Bound: 20 s for all cases, started together (each fails before playing)."""
    truncated = tmp_path / "truncated.mcap"
    data = (SAMPLE / "sample_prediction_0.mcap").read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    shutil.copy(SAMPLE / "sample_prediction_0.mcap", tmp_path / "whole.mcap")
    cases = {  # name: (bag, parameters, text of the line)
        "missing": (tmp_path / "nowhere", [], "no bag at"),
        "empty_bag": ("''", [], "`bag` must name a bag"),
        "topic": (SAMPLE, ["topics:=[/track/geometry,/nope]"], "topic /nope is not in the bag (its topics: /diagnostics"),
        "truncated": (truncated, [], "is truncated or was not closed"),
        "rate": (SAMPLE, ["rate:=-1.0"], "`rate` must be >= 0"),
        "rate_nan": (SAMPLE, ["rate:=.nan"], "`rate` must be"),
        "window": (tmp_path / "whole.mcap", ["start_offset_s:=10.0"], "no messages on"),
        "type": (_unknown_type_bag(tmp_path / "odd"), [], "`nope_msgs/msg/Nope` is not installed"),
    }
    procs = {name: _player(ros_procs, *params, bag=bag, name=name) for name, (bag, params, _) in cases.items()}
    for name, (_, _, text) in cases.items():
        assert _exit_code(ros_procs, procs[name]) == 1, (name, ros_procs.output(procs[name]))
        out, err = ros_procs.output(procs[name])
        lines = [line for line in (out + err).splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("[FATAL]") and text in lines[0], (name, lines)
