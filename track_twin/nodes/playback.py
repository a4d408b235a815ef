"""What the player plays, how and when, without ROS: topic selection, QoS choice and overrides,
the schedule of a window of a bag, the progress line.

The :mod:`player <track_twin.nodes.player>` node feeds these from the bag it reads and
publishes what they say; they are plain Python (``rclpy`` is imported only to build a
``QoSProfile`` from a :class:`QosChoice`), so the tests hold them without a graph.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, replace
from typing import Any, Collection, Iterable, Iterator, Mapping, Sequence

from ..bag.qos import parse_profiles
from ..core.errors import InputError

__all__ = [
    "Due",
    "QosChoice",
    "Schedule",
    "Slot",
    "apply_override",
    "choose_qos",
    "load_qos_overrides",
    "make_schedule",
    "progress_text",
    "select_topics",
]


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
    """A publisher's QoS (``rclpy``-free) and where it came from.

    Policies are rosbag2's lower-case names; durations in ns, ``None`` = rmw's default."""

    reliability: str  # "reliable" | "best_effort" | "system_default"
    durability: str  # "volatile" | "transient_local" | "system_default"
    depth: int
    source: str  # "bag" | "topic table" | "default" | "overrides file"
    note: str = ""  # why the bag's offer was not used, when it was not
    history: str = "keep_last"  # "keep_last" | "keep_all" | "system_default"
    deadline_ns: int | None = None
    lifespan_ns: int | None = None
    liveliness: str | None = None  # "automatic" | "manual_by_topic" | "system_default"
    liveliness_lease_duration_ns: int | None = None
    avoid_ros_namespace_conventions: bool = False

    def profile(self):
        """The ``rclpy.qos.QoSProfile``."""
        from rclpy.duration import Duration
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

        kw: dict[str, Any] = {
            "history": HistoryPolicy[self.history.upper()],
            "depth": self.depth,
            "reliability": ReliabilityPolicy[self.reliability.upper()],
            "durability": DurabilityPolicy[self.durability.upper()],
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }
        for name in ("deadline", "lifespan", "liveliness_lease_duration"):
            ns = getattr(self, f"{name}_ns")
            if ns is not None:
                kw[name] = Duration(nanoseconds=ns)
        if self.liveliness is not None:
            kw["liveliness"] = LivelinessPolicy[self.liveliness.upper()]
        return QoSProfile(**kw)


#: What an overrides file may say, per key: the accepted names (ints are rmw's enum values).
_POLICIES = {
    "history": {"system_default": 0, "keep_last": 1, "keep_all": 2},
    "reliability": {"system_default": 0, "reliable": 1, "best_effort": 2},
    "durability": {"system_default": 0, "transient_local": 1, "volatile": 2},
    "liveliness": {"system_default": 0, "automatic": 1, "manual_by_topic": 3},
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")
_OVERRIDE_KEYS = (*_POLICIES, "depth", *_DURATIONS, "avoid_ros_namespace_conventions")


def _policy_name(where: str, key: str, value: Any) -> str:
    names = _POLICIES[key]
    if isinstance(value, bool):
        value = None
    if isinstance(value, int):
        for n, v in names.items():
            if v == value:
                return n
    if isinstance(value, str) and value.strip().lower() in names:
        return value.strip().lower()
    raise InputError(f"{where}: `{key}` must be one of {', '.join(names)}, got {str(value)[:40]!r}")


def _duration_ns(where: str, key: str, value: Any) -> int | None:
    if not isinstance(value, Mapping) or set(value) - {"sec", "nsec"} or not all(
        isinstance(value.get(k, 0), int) and not isinstance(value.get(k, 0), bool) and value.get(k, 0) >= 0
        for k in ("sec", "nsec")
    ):
        raise InputError(f"{where}: `{key}` must be a map {{sec, nsec}} of integers >= 0, got {str(value)[:60]!r}")
    ns = int(value.get("sec", 0)) * 1_000_000_000 + int(value.get("nsec", 0))
    return None if ns == 0 else min(ns, 2**63 - 1)  # 0 s 0 ns: rmw's default, as rosbag2 reads it


def load_qos_overrides(path: str) -> dict[str, dict[str, Any]]:
    """Per-topic QoS overrides from a YAML file in ``ros2 bag play``'s format.

    The file maps topic names to QoS maps; each map may hold any of ``history``, ``depth``,
    ``reliability``, ``durability``, ``liveliness`` (rosbag2's lower-case names, or rmw's
    integer values as older rosbag2 wrote them), ``deadline``, ``lifespan``,
    ``liveliness_lease_duration`` (``{sec, nsec}``; 0/0 = rmw's default) and
    ``avoid_ros_namespace_conventions``.  Returns ``{topic: {key: value}}`` with policies as
    names and durations as ns (``*_ns`` keys).  Raises :class:`InputError` naming the file,
    topic and key of anything else.
    """
    from ..scenario.config import load_yaml_file

    data = load_yaml_file(path, "QoS overrides file", error=InputError)
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise InputError(f"QoS overrides file {path} must map topic names to QoS maps")
    out: dict[str, dict[str, Any]] = {}
    for topic, qos in data.items():
        where = f"{path}: topic {str(topic)[:80]}"
        if not isinstance(topic, str) or not topic:
            raise InputError(f"{path}: keys must be topic names, got {str(topic)[:40]!r}")
        if not isinstance(qos, Mapping):
            raise InputError(f"{where} must map to a QoS map (history, depth, reliability, ...)")
        unknown = [str(k) for k in qos if k not in _OVERRIDE_KEYS]
        if unknown:
            raise InputError(f"{where}: unknown QoS key `{unknown[0][:40]}` (known: {', '.join(_OVERRIDE_KEYS)})")
        o: dict[str, Any] = {}
        for key, value in qos.items():
            if key in _POLICIES:
                o[key] = _policy_name(where, key, value)
            elif key == "depth":
                if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 1_000_000:
                    raise InputError(f"{where}: `depth` must be an integer in [0, 1000000], got {str(value)[:40]!r}")
                o["depth"] = int(value)
            elif key in _DURATIONS:
                o[f"{key}_ns"] = _duration_ns(where, key, value)
            else:
                if not isinstance(value, bool):
                    raise InputError(f"{where}: `{key}` must be true or false, got {str(value)[:40]!r}")
                o[key] = value
        name = topic if topic.startswith("/") else "/" + topic
        out[name] = o
    return out


def apply_override(choice: QosChoice, override: Mapping[str, Any]) -> QosChoice:
    """``choice`` with the keys of one topic's override (from :func:`load_qos_overrides`)."""
    changes = {k: v for k, v in override.items() if k in QosChoice.__dataclass_fields__}
    new = replace(choice, **changes, source="overrides file", note="")
    if new.history == "keep_last" and new.depth <= 0:
        new = replace(new, depth=1)  # keep_last needs depth >= 1 (a depth 0 would be refused by rmw)
    return new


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

    def iter(self, loop: bool = False, *, start: int = 0, pass_index: int = 0) -> Iterator[Due]:
        """Every publication in order: one pass, or passes without end with ``loop``; from slot
        ``start`` of pass ``pass_index`` (a seek), the due times as if played from the start."""
        k, first = pass_index, start
        while True:
            base = k * self.pass_ns
            for s in self.slots[first:]:
                yield Due(k, s, base + s.offset_ns)
            k, first = k + 1, 0
            if not loop or not self.slots:
                return

    def position_at(self, log_time_ns: int) -> int:
        """Index of the first slot at or after ``log_time_ns`` (``len(self)`` if none)."""
        return bisect.bisect_left([s.log_time_ns for s in self.slots], log_time_ns)

    def play_ns_at(self, log_time_ns: int, pass_index: int = 0) -> int:
        """Wall offset after the start of playback [ns] at which log time ``log_time_ns`` of
        pass ``pass_index`` is reached (0 offset within a pass at rate 0)."""
        base = pass_index * self.pass_ns
        if self.rate == 0:
            return base
        return base + int(round(max(log_time_ns - self.window_start_ns, 0) / self.rate))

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


def progress_text(state: str, played_log_ns: int, span_ns: int, played: int, total: int, rate: float, pass_index: int = 0) -> str:
    """The player's progress line: state, log time played of the window, messages, rate."""
    pct = 100.0 * played_log_ns / span_ns if span_ns > 0 else (100.0 if played >= total else 0.0)
    pace = "max" if rate == 0 else f"{rate:g}x"
    loop = f", pass {pass_index + 1}" if pass_index else ""
    return (f"[{state:<8}] {played_log_ns / 1e9:9.3f} / {span_ns / 1e9:.3f} s ({min(pct, 100.0):5.1f} %)"
            f"  {played}/{total} messages  rate {pace}{loop}")
