"""Player node: replays a rosbag2 MCAP bag onto the ROS graph, as ``ros2 bag play`` does.

Plays a bag directory or a bare ``.mcap`` written by the recorder (or any rosbag2-compatible
MCAP whose ``ros2msg`` schemas name installed message types), so that a recorded or measured
run feeds the twin's nodes: measured ``train/passage`` contact forces to ``track_response``, a
measured ``track/geometry`` to ``irregularity_monitor``.

* **Bytes as recorded.** Each topic gets a publisher of the class imported from its schema name
  (``pkg/msg/Type``; a type that is not installed is refused naming it), and the recorded CDR
  bytes are published as they are (``Publisher.publish(bytes)``), never decoded.
* **QoS as offered.** A publisher uses the reliability and durability the bag's channel
  metadata (``offered_qos_profiles``) says the recording's publishers offered, so a latched
  topic (``track/geometry``, ``track/settlement``, ``track/quality``) stays reliable +
  transient-local, and a late joiner gets the last message.  The depth comes from the offer
  when it says keep-last N (a discovered publisher's offer says "unknown, 0"), else from the
  topic table (:mod:`.topics`; 1 for the latched topics), else 1 when transient-local and 10
  when volatile.  Without an offer, or when the recording's publishers disagreed, the topic
  table's QoS is used, then reliable / volatile / depth 10 (:func:`choose_qos`).
* **Schedule.** :func:`make_schedule` is the pure part: which messages, at which wall time
  after the start of playback, for given ``rate``, ``start_offset_s``, ``duration_s`` and
  topics; :meth:`Schedule.iter` repeats it for ``loop``.  The window is
  ``[bag start + start_offset_s, + duration_s)`` of log time (the bag's first message is its
  start, over all topics); message *i* is due ``(log_time_i - window start) / rate`` after
  playback starts, so the wait before the first message is kept too, as ``ros2 bag play``
  keeps it.  A loop's next pass starts right after the last message of the previous one.
  ``rate = 0`` plays as fast as possible, back to back: a subscription whose depth is smaller
  than a burst keeps only the newest of it (the twin's latched-topic subscriptions have depth 1),
  so feed the twin's nodes at a rate > 0.
* **Timing.** One timer on the steady clock (unaffected by ``use_sim_time``), re-armed for the
  next due message each time it fires.  Messages go out late, never early: measured against
  log time / rate, 0.4 ms median and under 1 ms at worst on an idle machine, under 4 ms with
  both cores of a 2-core machine busy (``tests/nodes/test_player.py`` allows 40 ms).
* **/clock.** With ``clock``, a ``rosgraph_msgs/Clock`` on ``/clock`` (QoS of the topic table)
  carries the bag's log time: one just before each message (its log time) and, between
  messages, ``clock_hz`` ticks a second of the interpolated log time (never past the next
  message's).  Non-decreasing within a pass; a loop goes back to the window's start.  A
  recorded ``/clock`` is not played then (two clocks would fight).
* **Remapping.** Publishers are created with the recorded (absolute) names, so rclpy's own
  remapping applies: ``--ros-args -r /track/geometry:=/measured/geometry`` plays that topic under
  the new name (checked by the tests).  Write the rule with the absolute name: a relative rule
  (``track/geometry:=...``) matches only when the player runs in the root namespace, and
  ``-r __ns:=/ns`` moves the node but none of the played topics (nor ``/clock``,
  ``/diagnostics``); ``-r __node:=name`` renames the player (and its status).
* **Start and end.** With ``wait_subscribers`` = N > 0, playback starts once every played topic
  has N matched subscriptions (or after ``wait_timeout_s``, with a warning), so nothing is lost
  on a volatile topic; with 0, messages published before discovery matched a subscriber are
  lost to it, as with ``ros2 bag play``.  Log lines at the start (topics, message count, log
  time span, rate) and at the end ("played N messages on K topics in T s", T = playback time).
  Without ``loop``, the node then waits until every matched subscription has acknowledged the
  reliable messages (``Publisher.wait_for_all_acked``, at most ``wait_timeout_s``; Fast DDS
  acknowledges at the writer's next heartbeat: within 0.1 s with the shipped profile of
  :mod:`track_twin.ros_env`, up to 3 s with Fast DDS's defaults), stays
  ``linger_s`` longer (latched state reaches late joiners only while the player runs), and shuts
  down with exit code 0.  Ctrl-C / SIGTERM stop it with 0.
* **Diagnostics.** ``<node>: playback`` on ``/diagnostics`` every second (OK; values state =
  waiting / playing / finished, played, total, pass, rate, bag).
* Bad input (no bag, truncated or damaged ``.mcap``, unknown topic, uninstalled type, no message
  in the window, a bad parameter) is one ``[FATAL]`` line naming it and exit code 1.

The selected messages are read into memory at start (the twin's bags are a few MB).

Run: ``python -m track_twin.nodes.player --ros-args -p bag:=bags/sample_prediction
-p topics:=[/track/geometry,/train/passage] -p rate:=2.0 -r /track/geometry:=/measured/geometry``
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Collection, Iterable, Iterator, Mapping, Sequence

from rclpy.node import Node

from ..bag import BagReader, message_class
from ..bag.qos import parse_profiles
from ..core.errors import ConfigError, InputError
from ..core.params import Config, param
from .common import node_main, publisher_qos, time_msg
from .diagnostics import DiagnosticsPublisher, Level

__all__ = [
    "Due",
    "Player",
    "PlayerConfig",
    "QosChoice",
    "Schedule",
    "Slot",
    "choose_qos",
    "main",
    "make_schedule",
    "select_topics",
]

CLOCK_TOPIC = "/clock"
#: Longest a timer callback keeps publishing [ns], so that the executor still serves signals,
#: parameter services and diagnostics during a burst (rate 0, or a late timer).
BUDGET_NS = 10_000_000


@dataclass(frozen=True)
class PlayerConfig(Config):
    """Player parameters (ROS parameters of the same names, no prefix); all read-only.

    ``topics`` and ``exclude_topics`` (string arrays) are declared beside these.
    """

    SECTION = "player"
    bag: str = param("", unit="-", doc="bag directory or .mcap file to play (required)")
    rate: float = param(1.0, unit="-", doc="speed factor on the recorded log times; 0 = as fast as possible", ge=0.0, le=1000.0)
    start_offset_s: float = param(0.0, unit="s", doc="start this far (log time) after the bag's first message", ge=0.0)
    duration_s: float | None = param(None, unit="s", doc="play this much log time from the offset (default: to the end)", gt=0.0)
    loop: bool = param(False, unit="-", doc="play the window again and again (until Ctrl-C)")
    clock: bool = param(False, unit="-", doc="publish /clock with the bag's log time during playback")
    clock_hz: float = param(40.0, unit="Hz", doc="/clock ticks per second between messages, with clock", gt=0.0, le=1000.0)
    wait_subscribers: int = param(0, unit="-", doc="start once every played topic has this many matched subscriptions", ge=0, le=1000)
    wait_timeout_s: float = param(10.0, unit="s", doc="longest wait for wait_subscribers, and for acknowledgements", gt=0.0, le=3600.0)
    linger_s: float = param(0.0, unit="s", doc="stay this long after the end (latched state for late joiners)", ge=0.0, le=86400.0)

    def validate(self) -> None:
        if not self.bag:
            raise ConfigError(f"`{self._where()}bag` must name a bag directory or .mcap file to play, got ''")


# -- the pure part: topics, QoS, schedule ----------------------------------------------------------
def select_topics(
    bag_topics: Collection[str], topics: Iterable[str] = (), exclude: Iterable[str] = (), *, skip: Iterable[str] = ()
) -> list[str]:
    """The topics to play, in the bag's order: ``topics`` (all when empty) minus ``exclude``.

    Names are the bag's; a missing leading ``/`` is added when that names a bag topic.  A
    requested or excluded name that is not in the bag raises :class:`InputError` listing the
    bag's topics.  ``skip`` names are dropped silently (the recorded ``/clock`` under ``clock``).
    """
    known = list(bag_topics)

    def resolve(name: str) -> str:
        if name in known:
            return name
        if not name.startswith("/") and "/" + name in known:
            return "/" + name
        raise InputError(f"topic {name} is not in the bag (its topics: {', '.join(known) or 'none'})")

    wanted = {resolve(t) for t in topics}
    dropped = {resolve(t) for t in exclude} | set(skip)
    return [t for t in known if (not wanted or t in wanted) and t not in dropped]


@dataclass(frozen=True)
class QosChoice:
    """A publisher's QoS (``rclpy``-free) and where it came from."""

    reliability: str  # "reliable" | "best_effort"
    durability: str  # "volatile" | "transient_local"
    depth: int
    source: str  # "bag" | "topic table" | "default"
    note: str = ""  # why the bag's offer was not used, when it was not

    def profile(self):
        """The ``rclpy.qos.QoSProfile``."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        return QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self.depth,
            reliability=ReliabilityPolicy.RELIABLE if self.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if self.durability == "transient_local" else DurabilityPolicy.VOLATILE,
        )


def _table_spec(topic: str):
    from .topics import spec

    try:
        return spec(topic)
    except KeyError:
        return None


def choose_qos(topic: str, offered_qos_profiles: str) -> QosChoice:
    """The QoS to replay ``topic`` with, from its ``offered_qos_profiles`` YAML (see the module)."""
    table = _table_spec(topic)

    def fallback(note: str) -> QosChoice:
        if table is not None:
            return QosChoice(table.reliability, table.durability, table.depth, "topic table", note)
        return QosChoice("reliable", "volatile", 10, "default", note)

    try:
        profiles = [p for p in parse_profiles(offered_qos_profiles) if isinstance(p, Mapping)]
    except Exception:  # noqa: BLE001 - any YAML error: the offer is unusable, say so
        return fallback("offered_qos_profiles is not valid YAML")
    if not profiles:
        return fallback("" if not offered_qos_profiles.strip() else "no usable offered_qos_profiles")
    reliability = {str(p.get("reliability", "")).lower() for p in profiles}
    durability = {str(p.get("durability", "")).lower() for p in profiles}
    if len(reliability) != 1 or len(durability) != 1:
        return fallback("the recorded publishers offered different QoS")
    (rel,), (dur,) = reliability, durability
    if rel not in ("reliable", "best_effort") or dur not in ("volatile", "transient_local"):
        return fallback(f"the offered QoS ({rel}, {dur}) is not a replayable policy")
    depths = [p.get("depth") for p in profiles if str(p.get("history", "")).lower() == "keep_last"]
    if depths and len(depths) == len(profiles) and all(isinstance(d, int) and d > 0 for d in depths):
        depth = max(depths)
    elif table is not None:
        depth = table.depth
    else:
        depth = 1 if dur == "transient_local" else 10
    return QosChoice(rel, dur, int(depth), "bag")


@dataclass(frozen=True)
class Slot:
    """One message of a pass: its index in the messages given to :func:`make_schedule`."""

    index: int
    topic: str
    log_time_ns: int
    offset_ns: int  # wall time after the start of its pass [ns]


@dataclass(frozen=True)
class Due:
    """One publication: pass number (0, 1, ... with loop), the slot, wall time after start [ns]."""

    pass_index: int
    slot: Slot
    due_ns: int


@dataclass(frozen=True)
class Schedule:
    """Which messages, when: one pass of ``slots`` in log-time order, repeated with loop."""

    slots: tuple[Slot, ...]
    window_start_ns: int  # log time [ns since the epoch] at wall offset 0 of a pass
    window_end_ns: int | None  # exclusive; None = the end of the bag
    rate: float  # 0 = as fast as possible

    @property
    def pass_ns(self) -> int:
        """Wall duration of one pass [ns]: up to its last message (0 with rate 0)."""
        return self.slots[-1].offset_ns if self.slots else 0

    @property
    def span_ns(self) -> int:
        """Log time from the window's start to the last message [ns]."""
        return self.slots[-1].log_time_ns - self.window_start_ns if self.slots else 0

    @property
    def topics(self) -> list[str]:
        """Topics with at least one message, in order of first appearance."""
        return list(dict.fromkeys(s.topic for s in self.slots))

    def __len__(self) -> int:
        return len(self.slots)

    def iter(self, loop: bool = False) -> Iterator[Due]:
        """Every publication in order: one pass, or passes without end with ``loop``."""
        k = 0
        while True:
            base = k * self.pass_ns
            for s in self.slots:
                yield Due(k, s, base + s.offset_ns)
            k += 1
            if not loop or not self.slots:
                return

    def clock_ns(self, due: Due, now_ns: int) -> int:
        """The log time /clock shows at wall offset ``now_ns`` while ``due`` is the next
        message: interpolated at ``rate``, within [window start, the message's log time]."""
        if self.rate == 0:
            return due.slot.log_time_ns
        elapsed = now_ns - due.pass_index * self.pass_ns
        t = self.window_start_ns + int(round(max(elapsed, 0) * self.rate))
        return min(max(t, self.window_start_ns), due.slot.log_time_ns)


def make_schedule(
    messages: Sequence[tuple[str, int]],
    *,
    bag_start_ns: int | None = None,
    topics: Collection[str] | None = None,
    rate: float = 1.0,
    start_offset_s: float = 0.0,
    duration_s: float | None = None,
) -> Schedule:
    """The playback schedule of ``messages`` (``(topic, log_time_ns)`` pairs, log-time order).

    Parameters
    ----------
    messages
        The bag's messages (or any subset), ``log_time_ns`` in ns since the Unix epoch.
    bag_start_ns
        Log time that ``start_offset_s`` counts from (default: the first of ``messages``).
    topics
        Topics to play (default: all).
    rate
        Speed factor (> 0) on log time: message *i* is due ``(t_i - t_w) / rate`` after the start
        of its pass, ``t_w`` = window start; 0 = every message due at once (as fast as possible).
    start_offset_s, duration_s
        The window ``[bag_start + start_offset_s, + duration_s)`` of log time [s]
        (``duration_s`` None = to the end).

    Raises :class:`InputError` when no message falls in the window on the chosen topics.
    """
    if not (rate >= 0 and math.isfinite(rate)):
        raise InputError(f"rate must be >= 0 (0 = as fast as possible), got {rate!r}")
    if not (start_offset_s >= 0 and math.isfinite(start_offset_s)):
        raise InputError(f"start_offset_s must be >= 0, got {start_offset_s!r}")
    if duration_s is not None and not (duration_s > 0):
        raise InputError(f"duration_s must be > 0, got {duration_s!r}")
    if bag_start_ns is None:
        bag_start_ns = min((t for _, t in messages), default=0)
    ws = bag_start_ns + int(round(start_offset_s * 1e9))
    we = None if duration_s is None else ws + int(round(duration_s * 1e9))
    wanted = None if topics is None else set(topics)
    slots = []
    last = None
    for i, (topic, t) in enumerate(messages):
        if last is not None and t < last:
            raise InputError(f"messages are not in log-time order (message {i} on {topic})")
        last = t
        if (wanted is not None and topic not in wanted) or t < ws or (we is not None and t >= we):
            continue
        offset = 0 if rate == 0 else int(round((t - ws) / rate))
        slots.append(Slot(i, topic, t, offset))
    if not slots:
        names = ", ".join(sorted(wanted)) if wanted is not None else "any topic"
        end = "the end" if duration_s is None else f"{start_offset_s + duration_s:g} s"
        raise InputError(f"no messages on {names} between {start_offset_s:g} s and {end} of the bag")
    return Schedule(tuple(slots), ws, we, float(rate))


# -- the node -------------------------------------------------------------------------------------
class Player(Node):
    """Replays a bag (see the module docstring)."""

    def __init__(self, node_name: str = "player", **kwargs: Any):
        super().__init__(node_name, **kwargs)
        from rclpy.clock import Clock, ClockType

        from .params import ConfigParameters

        fields = [s.name for s in PlayerConfig.param_table()]
        self._params = ConfigParameters(self, PlayerConfig, prefix="", read_only=fields)
        cfg = self.config = self._params.config
        topics = self._string_array("topics", "topics to play, as named in the bag (default: all)")
        exclude = self._string_array("exclude_topics", "topics not to play")

        with BagReader(cfg.bag) as reader:
            names = select_topics(reader.topics, topics, exclude, skip=(CLOCK_TOPIC,) if cfg.clock else ())
            if not names:
                raise InputError(f"{cfg.bag}: no topic left to play (bag topics: {', '.join(reader.topics)})")
            classes = {}
            for name in names:
                if not reader.topics[name].type:
                    raise InputError(f"{cfg.bag}: topic {name} has no schema, so its type is unknown")
                classes[name] = message_class(reader.topics[name].type)
            window_start = reader.start_ns + int(round(cfg.start_offset_s * 1e9))
            window_end = None if cfg.duration_s is None else window_start + int(round(cfg.duration_s * 1e9))
            recorded = list(reader.messages(names, start_ns=window_start, end_ns=window_end))
            self._schedule = make_schedule(
                [(m.topic, m.log_time_ns) for m in recorded], bag_start_ns=reader.start_ns, topics=names,
                rate=cfg.rate, start_offset_s=cfg.start_offset_s, duration_s=cfg.duration_s,
            )
            qos = {name: choose_qos(name, reader.topics[name].offered_qos_profiles) for name in self._schedule.topics}
            bag_span_s = reader.duration_ns / 1e9
        self._data = [bytes(m.data) for m in recorded]

        self._pubs = {}
        for name, choice in qos.items():
            if choice.note:
                self.get_logger().warning(f"{name}: {choice.note}; publishing with the {choice.source}'s QoS")
            self._pubs[name] = self.create_publisher(classes[name], name, choice.profile())
        self._reliable = {name for name, c in qos.items() if c.reliability == "reliable"}
        self._clock_pub = None
        if cfg.clock:
            from rosgraph_msgs.msg import Clock as ClockMsg

            self._ClockMsg = ClockMsg
            self._clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, publisher_qos(CLOCK_TOPIC))
        self._diag = DiagnosticsPublisher(self)  # its publisher's acks are awaited at the end too

        self.state = "waiting"
        self.played = 0
        self._pass = 0
        self._last_clock_ns: int | None = None
        self._next_tick_ns = 0
        self._queue = self._schedule.iter(cfg.loop)
        self._next: Due | None = next(self._queue)
        self._t0_ns = 0
        self._wait_end = time.monotonic() + cfg.wait_timeout_s
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = self.create_timer(0.01, self._on_timer, clock=steady)
        self._diag_timer = self.create_timer(1.0, self._report, clock=steady)

        s = self._schedule
        span = s.span_ns / 1e9
        pace = "as fast as possible" if cfg.rate == 0 else f"at rate {cfg.rate:g} (~{span / cfg.rate:.3f} s)"
        self.get_logger().info(
            f"playing {cfg.bag}: {len(s)} messages on {len(s.topics)} topics ({', '.join(s.topics)}), "
            f"{span:.3f} s of log time from {cfg.start_offset_s:g} s of {bag_span_s:.3f} s, {pace}"
            + ("; looping" if cfg.loop else "") + ("; publishing /clock" if cfg.clock else "")
        )
        if cfg.wait_subscribers:
            self.get_logger().info(f"waiting for {cfg.wait_subscribers} subscription(s) on each played topic")
        self._report()

    def _string_array(self, name: str, doc: str) -> list[str]:
        from rcl_interfaces.msg import ParameterDescriptor
        from rclpy.exceptions import InvalidParameterTypeException
        from rclpy.parameter import Parameter

        desc = ParameterDescriptor(name=name, type=Parameter.Type.STRING_ARRAY.value, description=doc, read_only=True)
        try:
            value = self.declare_parameter(name, Parameter.Type.STRING_ARRAY, desc).value
        except InvalidParameterTypeException:
            override = getattr(self, "_parameter_overrides", {}).get(name)
            got = "" if override is None else f", got {override.value!r}"
            raise ConfigError(f"parameter `{name}` must be a list of topic names like [/a,/b]{got}") from None
        return list(value or [])

    # -- playback ---------------------------------------------------------------------------
    def _on_timer(self) -> None:
        try:
            self._step()
        except Exception:
            if self.context.ok():
                raise
            # SIGINT/SIGTERM shut the context down while this callback was publishing: that
            # is the end of playback, not an error (rclpy.spin returns next)

    def _step(self) -> None:
        if self.state == "waiting":
            if not self._subscribers_ready():
                return
            self.state = "playing"
            self._t0_ns = time.monotonic_ns()
        if self.state == "playing":
            self._play()
        elif self.state == "lingering" and time.monotonic() >= self._linger_end:
            self._stop()

    def _subscribers_ready(self) -> bool:
        need = self.config.wait_subscribers
        short = [n for n, p in self._pubs.items() if p.get_subscription_count() < need]
        if not short:
            return True
        if time.monotonic() < self._wait_end:
            return False
        self.get_logger().warning(
            f"fewer than {need} subscription(s) after {self.config.wait_timeout_s:g} s on {', '.join(short)}; playing anyway"
        )
        return True

    def _play(self) -> None:
        cfg, s = self.config, self._schedule
        now = time.monotonic_ns() - self._t0_ns
        budget_end = now + BUDGET_NS
        busy = False
        while self._next is not None and self._next.due_ns <= now and self.context.ok():
            if now > budget_end:
                busy = True
                break
            due = self._next
            if due.pass_index != self._pass:
                self._pass, self._last_clock_ns = due.pass_index, None
            if self._clock_pub is not None:
                self._publish_clock(due.slot.log_time_ns)
            self._pubs[due.slot.topic].publish(self._data[due.slot.index])
            self.played += 1
            self._next = next(self._queue, None)
            now = time.monotonic_ns() - self._t0_ns
        if not self.context.ok():
            return
        if self._next is None:
            self._finish(now)
            return
        wake = self._next.due_ns
        if self._clock_pub is not None and cfg.rate > 0:
            if now >= self._next_tick_ns:
                self._publish_clock(s.clock_ns(self._next, now))
                self._next_tick_ns = now + int(1e9 / cfg.clock_hz)
            wake = min(wake, self._next_tick_ns)
        self._arm(0 if busy else max(wake - (time.monotonic_ns() - self._t0_ns), 0))

    def _arm(self, delay_ns: int) -> None:
        self._timer.timer_period_ns = max(int(delay_ns), 1)
        self._timer.reset()

    def _publish_clock(self, log_time_ns: int) -> None:
        if self._last_clock_ns is not None and log_time_ns < self._last_clock_ns:
            log_time_ns = self._last_clock_ns
        self._last_clock_ns = log_time_ns
        self._clock_pub.publish(self._ClockMsg(clock=time_msg(log_time_ns)))

    def _wait_acked(self, pubs: Iterable[Any], timeout_s: float) -> bool:
        from rclpy.duration import Duration

        end = time.monotonic() + timeout_s
        ok = True
        for p in pubs:
            left = max(end - time.monotonic(), 0.0)
            ok = p.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
        return ok

    def _finish(self, now_ns: int) -> None:
        cfg = self.config
        self.state = "finished"
        self._timer.cancel()
        self._report()
        if not self._wait_acked([*(self._pubs[n] for n in self._reliable), self._diag.publisher], cfg.wait_timeout_s):
            self.get_logger().warning(f"not every reliable message was acknowledged within {cfg.wait_timeout_s:g} s")
        self.get_logger().info(f"played {self.played} messages on {len(self._pubs)} topics in {now_ns / 1e9:.3f} s")
        if cfg.linger_s > 0:
            self.state = "lingering"
            self._linger_end = time.monotonic() + cfg.linger_s
            self._timer.timer_period_ns = int(0.05 * 1e9)
            self._timer.reset()
            return
        self._stop()

    def _stop(self) -> None:
        self.state = "finished"
        self._timer.cancel()
        self.context.try_shutdown()  # ends rclpy.spin(); node_main exits with 0

    def _report(self) -> None:
        if not self.context.ok():
            return
        values = {
            "state": "finished" if self.state == "lingering" else self.state,
            "played": self.played, "total": len(self._schedule), "pass": self._pass,
            "rate": self.config.rate, "bag": self.config.bag,
        }
        self._diag.report("playback", Level.OK, f"{values['state']}: {self.played} messages played", values)

    def destroy_node(self) -> None:
        if getattr(self, "state", "finished") in ("waiting", "playing"):
            # after SIGINT/SIGTERM the context is gone, and with it the logger's /rosout
            sys.stderr.write(f"[INFO] [{self.get_name()}]: stopped after {self.played} messages\n")
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return node_main(Player, "player", args)


if __name__ == "__main__":
    sys.exit(main())
