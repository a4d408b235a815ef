"""``track-twin bag info|recover``: the bag tools a ROS 2 user knows from ``ros2 bag``.

``bag info`` prints what ``ros2 bag info`` prints — files, size, storage id, ROS distro,
duration, start and end, message count, and per topic its type, count, serialization format
— plus each topic's offered QoS; ``--json`` gives the same as one object.  ``bag recover``
copies every intact chunk of a truncated or damaged bag into a new bag and says what it kept.
``track-twin info BAG`` (the run's key results) stays as it is.
"""

from __future__ import annotations

import argparse
import datetime as dt
from pathlib import Path
from typing import Any

from ...bag import BagReader
from ...bag.qos import parse_profiles
from ..api import add_json, emit
from .info import add_skip_damaged, damage_fields, damage_lines

HELP = "bag tools: `bag info BAG` (as ros2 bag info, with QoS), `bag recover BAG [OUT]`"
DESCRIPTION = (
    "Bag tools. `bag info BAG`: files, size, storage, ROS distro, duration, start/end, message "
    "count and per-topic type, count, serialization format and offered QoS (as ros2 bag info). "
    "`bag recover BAG [OUT]`: copy every intact chunk of a truncated or damaged bag into a new bag."
)
LABEL = 19  # column of the values, as ros2 bag info aligns them


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bag_command", metavar="COMMAND", parser_class=type(parser))
    info = sub.add_parser("info", help="what a bag holds, as ros2 bag info prints it (with QoS)")
    info.add_argument("bag", metavar="BAG", help="bag directory (metadata.yaml + .mcap) or .mcap file")
    add_skip_damaged(info)
    add_json(info)
    rec = sub.add_parser("recover", help="copy every intact chunk of a truncated or damaged bag into a new bag")
    rec.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    rec.add_argument("output", nargs="?", metavar="OUT", help="new bag directory (default: BAG_recovered)")
    add_json(rec)


def human_size(n: int) -> str:
    """Bytes as ros2 bag info prints them (KiB, MiB, GiB with one decimal)."""
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} B"


def _stamp(ns: int) -> str:
    t = dt.datetime.fromtimestamp(ns / 1e9, tz=dt.timezone.utc)
    return f"{t.strftime('%b %e %Y %H:%M:%S')}.{(ns // 1_000_000) % 1000:03d} ({ns / 1e9:.9f})"


def qos_text(profiles: list[dict[str, Any]]) -> str:
    """Offered QoS profiles on one line: ``reliable, transient_local, keep_last 1`` (per publisher)."""
    if not profiles:
        return "-"
    parts = []
    for p in profiles:
        hist = str(p.get("history", "?"))
        depth = p.get("depth")
        hist += f" {depth}" if hist == "keep_last" and depth else ""
        parts.append(f"{p.get('reliability', '?')}, {p.get('durability', '?')}, {hist}")
    unique = list(dict.fromkeys(parts))
    return "; ".join(unique) + (f" ({len(profiles)} publishers)" if len(profiles) > 1 else "")


def bag_info(path: str, skip_damaged: bool = False) -> dict[str, Any]:
    """The ``bag info`` result as a mapping (what ``--json`` prints)."""
    with BagReader(path, skip_damaged=skip_damaged) as r:
        meta = r.bag_metadata() or {}
        files = [r.mcap_path]
        size = sum(f.stat().st_size for f in files)
        meta_file = r.path / "metadata.yaml" if r.path.is_dir() else None
        if meta_file is not None and meta_file.is_file():
            size += meta_file.stat().st_size
        topics = []
        for t in sorted(r.topics.values(), key=lambda t: t.name):
            try:
                profiles = parse_profiles(t.offered_qos_profiles)
            except Exception:  # noqa: BLE001 - a foreign writer's unreadable QoS text
                profiles = []
            topics.append({
                "name": t.name, "type": t.type, "count": t.message_count, "serialization_format": "cdr",
                "offered_qos_profiles": profiles, "type_description_hash": t.type_hash,
            })
        return {
            "bag": str(path),
            "files": [str(f) for f in files],
            "size_bytes": size,
            "storage_identifier": meta.get("storage_identifier", "mcap"),
            "ros_distro": meta.get("ros_distro", ""),
            "metadata_version": meta.get("version"),
            "profile": r.profile,
            "duration_s": r.duration_ns / 1e9,
            "start_ns": r.start_ns,
            "end_ns": r.end_ns,
            "message_count": r.message_count,
            "topics": topics,
            "custom_data": meta.get("custom_data") or {},
            **damage_fields(r),
            "_lines": damage_lines(r, "Damaged:".ljust(LABEL)),
        }


def _info(args: argparse.Namespace) -> int:
    result = bag_info(args.bag, args.skip_damaged)
    damage = result.pop("_lines")

    def row(label: str, value: Any) -> str:
        return f"{(label + ':') if label else '':<{LABEL}}{value}"

    lines = [
        row("Files", ", ".join(Path(f).name for f in result["files"])),
        row("Bag size", human_size(result["size_bytes"])),
        row("Storage id", result["storage_identifier"]),
        row("ROS Distro", result["ros_distro"] or "-"),
        row("Duration", f"{result['duration_s']:.9f}s"),
        row("Start", _stamp(result["start_ns"]) if result["message_count"] else "-"),
        row("End", _stamp(result["end_ns"]) if result["message_count"] else "-"),
        row("Messages", result["message_count"]),
    ]
    lines += damage
    first = True
    for t in result["topics"]:
        head = "Topic information" if first else ""
        first = False
        lines.append(row(head, f"Topic: {t['name']} | Type: {t['type']} | Count: {t['count']} | "
                               f"Serialization Format: {t['serialization_format']}"))
        lines.append(" " * LABEL + f"  QoS: {qos_text(t['offered_qos_profiles'])}")
    if not result["topics"]:
        lines.append(row("Topic information", ""))
    emit(args, result, lines)
    return 0


def _recover(args: argparse.Namespace) -> int:
    from ...bag.recover import recover_bag, report_lines

    report = recover_bag(args.bag, args.output)
    result = {
        "source": str(report.source), "output": str(report.output), "message_count": report.message_count,
        "topic_counts": report.topic_counts, "complete": report.complete, "stopped_at": report.stopped_at,
        "kept_chunks": report.kept_chunks, "lost_messages": report.lost_messages, "orphaned": report.orphaned,
        "start_ns": report.start_ns, "end_ns": report.end_ns,
        "damaged": [{"offset": d.offset, "length": d.length, "reason": d.reason, "lost": d.lost,
                     "start_ns": d.start_ns, "end_ns": d.end_ns} for d in report.damaged],
    }
    emit(args, result, report_lines(report))
    return 0


def run(args: argparse.Namespace) -> int:
    if args.bag_command == "info":
        return _info(args)
    if args.bag_command == "recover":
        return _recover(args)
    import sys

    sys.stderr.write("track-twin bag: error: a command is required: info or recover\n")
    return 1


__all__ = ["HELP", "add_arguments", "bag_info", "human_size", "qos_text", "run"]
