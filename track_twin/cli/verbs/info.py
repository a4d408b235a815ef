"""``track-twin info BAG``: what a recorded run holds and its key results."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ...bag import BagReader
from ...bag.timefmt import iso_ns
from ..api import add_json, emit

HELP = "show a bag's topics, types, counts, time range and the run's key results"
DESCRIPTION = (
    "Show a rosbag2 MCAP bag (directory or .mcap file): topics, types, message counts, time "
    "range, and the run's key results (the last track/settlement and track/quality messages)."
)

SETTLEMENT = "track_twin_msgs/msg/SettlementState"
QUALITY = "track_twin_msgs/msg/TrackQuality"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="BAG", help="bag directory (metadata.yaml + .mcap) or .mcap file")
    add_skip_damaged(parser)
    add_json(parser)


def add_skip_damaged(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--skip-damaged", action="store_true",
        help="report chunks that fail their CRC check and show the rest (default: error, exit 1)",
    )


def damage_fields(reader: BagReader) -> dict[str, Any]:
    """``lost_messages`` and ``damaged_chunks`` (offset, reason, lost, log-time range) of a bag."""
    return {
        "lost_messages": reader.lost_count,
        "damaged_chunks": [
            {
                "offset": d.offset, "reason": d.reason, "lost": d.lost, "start_ns": d.start_ns, "end_ns": d.end_ns,
                "lost_by_topic": {reader.channel_topics.get(c, str(c)): n for c, n in d.lost_by_channel.items()},
            }
            for d in reader.damaged
        ],
    }


def damage_lines(reader: BagReader, label: str) -> list[str]:
    """Text lines on what the damaged chunks held (none for an intact bag)."""
    if not reader.damaged:
        return []
    n = len(reader.damaged)
    starts = [d.start_ns for d in reader.damaged if d.start_ns is not None]
    ends = [d.end_ns for d in reader.damaged if d.end_ns is not None]
    span = f", log time {_iso(min(starts))} .. {_iso(max(ends))}" if starts and ends else ""
    lines = [f"{label}1 chunk" if n == 1 else f"{label}{n} chunks"]
    lines[0] += f", {reader.lost_count} messages lost{span} (skipped)"
    pad = " " * len(label)
    lines += [f"{pad}  {d.describe(reader.channel_topics)}" for d in reader.damaged]
    return lines


def _iso(ns: int) -> str:
    return iso_ns(ns)


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _last_of_type(reader: BagReader, type_name: str) -> Any | None:
    topics = [t.name for t in reader.topics.values() if t.type == type_name and t.message_count]
    newest = None
    for name in topics:
        m = reader.last(name)
        if m is not None and (newest is None or m.log_time_ns > newest.log_time_ns):
            newest = m
    return None if newest is None else newest.decode()


def key_results(reader: BagReader) -> dict[str, Any]:
    """The last settlement state and track quality of the run (absent keys when not recorded)."""
    out: dict[str, Any] = {}
    s = _last_of_type(reader, SETTLEMENT)
    if s is not None:
        out["settlement"] = {
            "iteration": int(s.iteration),
            "load_cycles": float(s.load_cycles),
            "settlement_max_m": float(s.settlement_max_m),
            "settlement_mean_m": float(s.settlement_mean_m),
            "stopped": bool(s.stop),
            "stop_reason": s.stop_reason,
        }
    q = _last_of_type(reader, QUALITY)
    if q is not None:
        out["quality"] = {
            "iteration": int(q.iteration),
            "load_cycles": float(q.load_cycles),
            "d1_max_m": float(q.d1_max_m),
            "quality_class": q.quality_class,
            "verdict": int(q.verdict),
            "cycles_to_alert_limit": _finite(q.cycles_to_alert_limit),
            "cycles_to_intervention_limit": _finite(q.cycles_to_intervention_limit),
            "date_intervention_limit": q.date_intervention_limit or None,
        }
    return out


_VERDICTS = {0: "OK", 1: "alert limit exceeded", 2: "intervention limit exceeded", 3: "immediate action limit exceeded"}


def run(args: argparse.Namespace) -> int:
    with BagReader(args.bag, skip_damaged=args.skip_damaged) as reader:
        topics = [
            {"name": t.name, "type": t.type, "count": t.message_count}
            for t in sorted(reader.topics.values(), key=lambda t: t.name)
        ]
        result: dict[str, Any] = {
            "bag": str(args.bag),
            "file": str(reader.mcap_path),
            "profile": reader.profile,
            "message_count": reader.message_count,
            "start_ns": reader.start_ns,
            "end_ns": reader.end_ns,
            "duration_s": reader.duration_ns / 1e9,
            "topics": topics,
            "key_results": key_results(reader),
            **damage_fields(reader),
        }
    lines = [
        f"Bag:        {result['file']} (profile {result['profile'] or '-'})",
        f"Messages:   {result['message_count']}",
    ]
    if reader.message_count:
        lines.append(f"Time range: {_iso(reader.start_ns)} .. {_iso(reader.end_ns)} ({result['duration_s']:.3f} s)")
    width = max([len(t["name"]) for t in topics] + [5])
    lines.append(f"Topics:     {len(topics)}")
    for t in topics:
        lines.append(f"  {t['name']:<{width}}  {t['count']:>7}  {t['type']}")
    lines += damage_lines(reader, "Damaged:    ")
    kr = result["key_results"]
    if "settlement" in kr:
        s = kr["settlement"]
        stop = f", stopped: {s['stop_reason'] or 'yes'}" if s["stopped"] else ""
        lines.append(
            f"Settlement: N = {s['load_cycles']:.6g} cycles (iteration {s['iteration']}), "
            f"max {s['settlement_max_m'] * 1e3:.3f} mm, mean {s['settlement_mean_m'] * 1e3:.3f} mm{stop}"
        )
    if "quality" in kr:
        q = kr["quality"]
        il = q["cycles_to_intervention_limit"]
        il_text = "not reached" if il is None else f"{il:.6g} cycles" + (f" ({q['date_intervention_limit']})" if q["date_intervention_limit"] else "")
        lines.append(
            f"Quality:    D1 max {q['d1_max_m'] * 1e3:.3f} mm, class {q['quality_class'] or '-'}, "
            f"{_VERDICTS.get(q['verdict'], str(q['verdict']))}; intervention limit: {il_text}"
        )
    emit(args, result, lines)
    return 0


__all__ = ["HELP", "add_arguments", "add_skip_damaged", "damage_fields", "damage_lines", "key_results", "run"]
