"""QoS profiles as rosbag2 (metadata version 9) serialises them.

A profile is a plain dict with the keys rosbag2 writes, policies as lower-case strings
(``keep_last``, ``reliable``, ``transient_local``, ...) and durations as ``{sec, nsec}``; the
``offered_qos_profiles`` of a topic is the YAML text of a list of such dicts.  ``rclpy`` QoS
objects are converted without importing rclpy here (duck typing on their attributes).
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping

import yaml

__all__ = ["INFINITE_NS", "profile", "from_rclpy", "profiles_yaml", "parse_profiles", "profile_sequence", "dump_yaml"]

#: rclpy's infinite duration (``Duration.Infinite``), as rosbag2 writes it: 9223372036 s 854775807 ns.
INFINITE_NS = 2**63 - 1

_KEYS = (
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
)


def _duration(ns: int) -> dict[str, int]:
    ns = int(ns)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def profile(
    *,
    history: str = "keep_last",
    depth: int = 10,
    reliability: str = "reliable",
    durability: str = "volatile",
    deadline_ns: int = INFINITE_NS,
    lifespan_ns: int = INFINITE_NS,
    liveliness: str = "automatic",
    liveliness_lease_duration_ns: int = INFINITE_NS,
    avoid_ros_namespace_conventions: bool = False,
) -> dict[str, Any]:
    """One QoS profile dict in rosbag2's version-9 form."""
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": _duration(deadline_ns),
        "lifespan": _duration(lifespan_ns),
        "liveliness": liveliness,
        "liveliness_lease_duration": _duration(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def _policy(value: Any) -> str:
    name = getattr(value, "name", None)
    return str(name).lower() if name is not None else str(value).lower()


def from_rclpy(qos: Any) -> dict[str, Any]:
    """A profile dict from an ``rclpy.qos.QoSProfile`` (e.g. a discovered publisher's)."""
    return profile(
        history=_policy(qos.history),
        depth=qos.depth,
        reliability=_policy(qos.reliability),
        durability=_policy(qos.durability),
        deadline_ns=qos.deadline.nanoseconds,
        lifespan_ns=qos.lifespan.nanoseconds,
        liveliness=_policy(qos.liveliness),
        liveliness_lease_duration_ns=qos.liveliness_lease_duration.nanoseconds,
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )


class _NoAliasDumper(yaml.SafeDumper):
    """SafeDumper that never writes ``&id001`` anchors for shared objects, and null as ``~``
    (as yaml-cpp, and so rosbag2, writes it)."""

    def ignore_aliases(self, data: Any) -> bool:  # noqa: D401 - PyYAML API
        return True


_NoAliasDumper.add_representer(type(None), lambda d, _: d.represent_scalar("tag:yaml.org,2002:null", "~"))


def dump_yaml(data: Any) -> str:
    """YAML text without aliases, keys in insertion order."""
    return yaml.dump(data, Dumper=_NoAliasDumper, sort_keys=False, default_flow_style=False)


def profiles_yaml(profiles: Iterable[Mapping[str, Any]]) -> str:
    """The ``offered_qos_profiles`` text of a topic: YAML of a list of profile dicts."""
    items = [{k: p[k] for k in _KEYS} for p in profiles]
    if not items:
        return ""
    return dump_yaml(items).rstrip("\n")


def profile_sequence(value: Any) -> list[dict[str, Any]]:
    """The version-9 ``offered_qos_profiles`` of ``metadata.yaml``: a list of profile maps with
    rosbag2's keys in its order, from a list or from the text form (unparsable text -> [])."""
    try:
        items = parse_profiles(value)
    except yaml.YAMLError:
        return []
    return [{k: p[k] for k in _KEYS if k in p} for p in items]


def parse_profiles(value: Any) -> list[dict[str, Any]]:
    """Profile dicts from an ``offered_qos_profiles`` value, in either of its forms.

    rosbag2 metadata version 9 stores a YAML sequence of profile maps (``value`` is then a
    list); the per-channel MCAP metadata, and ``metadata.yaml`` of bags written before the
    twin followed version 9, store the YAML *text* of that sequence.  ``""`` or ``None`` ->
    no profiles.
    """
    if value is None:
        return []
    if isinstance(value, str):
        if not value.strip():
            return []
        value = yaml.safe_load(value)
    return [dict(p) for p in value if isinstance(p, Mapping)] if isinstance(value, list) else []
