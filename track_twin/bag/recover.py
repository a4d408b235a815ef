"""Recover a bag: copy every intact chunk of a killed writer's or damaged file into a new bag.

Two kinds of damage are handled, and both may come together:

* **A killed writer** (``kill -9``, disk full) leaves the header and the chunks it had
  finished, but no summary, footer or ``metadata.yaml``.
* **A damaged chunk** (bit rot, a bad copy) fails its CRC or its structure check
  (:mod:`track_twin.bag.integrity`).

:func:`recover_bag` uses the summary's chunk index when the file has an intact one (its footer
and summary CRC check out), else it walks the records from the start.  Every chunk is checked;
an intact chunk is kept wherever it is, a damaged one is skipped and reported with what its
message index records say it held (count per topic, log-time range).  When a damaged record's
own length is unusable, the walk resynchronises on the next record that parses as a chunk with
a matching, non-zero CRC, so nothing intact after the damage is lost.  The messages are written
into a new bag directory with the same topics, QoS metadata and type hashes — a regular closed
bag with summary, ``rosbag2`` record and ``metadata.yaml``.  The source is never modified.

Command line (prints what was kept and skipped; exit 1 with a one-line reason on bad input)::

    python -m track_twin.bag.recover BAG_DIR_OR_MCAP [OUTPUT_DIR]
"""

from __future__ import annotations

import io
import mmap
import struct
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Message, MessageIndex, Schema

from .errors import BagError
from .integrity import ChunkDamage, ChunkDamagedError, chunk_records, parse_chunk
from .reader import MCAP_MAGIC, resolve_mcap
from .writer import BagWriter

__all__ = ["RecoveryReport", "recover_bag"]

_PREFIX = 9
_FOOTER_LEN = 1 + 8 + 20


@dataclass(frozen=True)
class RecoveryReport:
    """What :func:`recover_bag` kept and what it skipped."""

    source: Path
    output: Path
    message_count: int
    topic_counts: dict[str, int]
    complete: bool  # True when the source had its footer
    stopped_at: str  # why the walk ended before a footer ("" when complete)
    kept_chunks: int = 0
    damaged: tuple[ChunkDamage, ...] = ()
    lost_messages: int | None = 0  # messages in the damaged chunks (None: not all known)
    orphaned: int = 0  # intact messages whose channel or schema definition was lost
    used_index: bool = False  # the summary's chunk index located the chunks
    start_ns: int | None = None  # log-time range of what was kept
    end_ns: int | None = None
    channel_topics: dict[int, str] = field(default_factory=dict)


@dataclass
class _Walk:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    damaged: list[ChunkDamage] = field(default_factory=list)
    kept_chunks: int = 0
    complete: bool = False
    stopped_at: str = ""
    used_index: bool = False

    def keep(self, records) -> None:
        self.kept_chunks += 1
        for r in records:
            if isinstance(r, Message):
                self.messages.append(r)
            elif isinstance(r, Schema):
                self.schemas.setdefault(r.id, r)
            elif isinstance(r, Channel):
                self.channels.setdefault(r.id, r)


def _index_times(data, pos: int, size: int, limit: int | None = None) -> tuple[int, dict[int, list[int]]]:
    """Message index records from ``pos`` on (as written after a chunk; at most ``limit`` of
    them): the offset after the last one read, and the log times per channel."""
    times: dict[int, list[int]] = {}
    while pos + _PREFIX <= size and (limit is None or limit > 0):
        if limit is not None:
            limit -= 1
        opcode, length = struct.unpack_from("<BQ", data, pos)
        if opcode != Opcode.MESSAGE_INDEX or pos + _PREFIX + length > size:
            break
        try:
            idx = MessageIndex.read(ReadDataStream(io.BytesIO(bytes(data[pos + _PREFIX : pos + _PREFIX + length]))))
        except Exception:  # noqa: BLE001 - a damaged index: stop counting here
            break
        times.setdefault(idx.channel_id, []).extend(t for t, _ in idx.records)
        pos += _PREFIX + length
    return pos, times


def _damage(offset: int, length: int, reason: str, times: dict[int, list[int]], header_times=None) -> ChunkDamage:
    flat = [t for ts in times.values() for t in ts]
    if flat:
        start, end = min(flat), max(flat)
    elif header_times is not None:
        start, end = header_times
    else:
        start = end = None
    by_channel = {cid: len(ts) for cid, ts in times.items() if ts}
    return ChunkDamage(
        offset=offset, length=length, reason=reason, start_ns=start, end_ns=end,
        lost=sum(by_channel.values()) if by_channel else None, lost_by_channel=by_channel,
    )


def _try_chunk(data, pos: int, size: int):
    """The records of a chunk record starting at ``pos``, or None (cheap checks first)."""
    if pos + _PREFIX + 36 > size:
        return None
    opcode, length = struct.unpack_from("<BQ", data, pos)
    if opcode != Opcode.CHUNK or pos + _PREFIX + length > size or length < 36:
        return None
    (clen,) = struct.unpack_from("<I", data, pos + _PREFIX + 28)
    if clen > 8 or _PREFIX + 32 + clen + 8 > _PREFIX + length:
        return None
    (crc,) = struct.unpack_from("<I", data, pos + _PREFIX + 24)
    if crc == 0:
        return None  # without a CRC a match could be chance: not a resynchronisation point
    try:
        _, raw = parse_chunk(bytes(data[pos : pos + _PREFIX + length]))
        return pos + _PREFIX + length, chunk_records(raw)
    except ChunkDamagedError:
        return None


def _resync(data, start: int, size: int):
    """The next offset >= ``start`` where an intact, CRC-checked chunk record begins."""
    q = data.find(b"\x06", start)
    while q != -1:
        got = _try_chunk(data, q, size)
        if got is not None:
            return q, got
        q = data.find(b"\x06", q + 1)
    return None


def _walk_indexed(data, size: int, walk: _Walk) -> bool:
    """Use the summary's chunk index when footer and summary check out; False if unusable."""
    if size < 2 * len(MCAP_MAGIC) + _FOOTER_LEN or bytes(data[size - 8 :]) != MCAP_MAGIC:
        return False
    footer_at = size - 8 - _FOOTER_LEN
    if data[footer_at] != Opcode.FOOTER:
        return False
    summary_start, _, crc = struct.unpack_from("<QQI", data, footer_at + _PREFIX)
    if summary_start == 0 or summary_start >= footer_at:
        return False
    if crc != 0 and zlib.crc32(data[summary_start : footer_at + _PREFIX + 16]) != crc:
        return False
    from mcap.reader import make_reader

    try:
        summary = make_reader(io.BytesIO(bytes(data))).get_summary()
    except Exception:  # noqa: BLE001 - an unparsable summary: walk the records instead
        return False
    if summary is None or not summary.chunk_indexes:
        return False
    walk.used_index = walk.complete = True
    walk.schemas.update(summary.schemas)
    walk.channels.update(summary.channels)
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        end = ci.chunk_start_offset + ci.chunk_length
        try:
            if end > size:
                raise ChunkDamagedError("chunk lies outside the file")
            _, raw = parse_chunk(bytes(data[ci.chunk_start_offset : end]), ci)
            records = chunk_records(raw)
        except ChunkDamagedError as exc:
            times: dict[int, list[int]] = {}
            for cid, off in ci.message_index_offsets.items():
                _, t = _index_times(data, off, size, limit=1)
                for k, v in t.items():
                    times.setdefault(k, []).extend(v)
            walk.damaged.append(_damage(ci.chunk_start_offset, ci.chunk_length, str(exc), times,
                                        (ci.message_start_time, ci.message_end_time)))
            continue
        walk.keep(records)
    return True


def _walk_records(data, size: int, walk: _Walk) -> None:
    """Walk the records from the header on, keeping intact chunks, skipping damaged ones."""
    pos = len(MCAP_MAGIC)
    if pos + _PREFIX > size or data[pos] != Opcode.HEADER:
        raise BagError("the file does not start with an MCAP header")
    known = {int(o) for o in Opcode}
    while pos < size:
        if size - pos == len(MCAP_MAGIC) and bytes(data[pos:]) == MCAP_MAGIC:
            break
        if pos + _PREFIX > size:
            walk.stopped_at = f"the file ends inside a record at byte {pos}"
            break
        opcode, length = struct.unpack_from("<BQ", data, pos)
        end = pos + _PREFIX + length
        if opcode not in known or end > size:
            found = _resync(data, pos + 1, size)
            if found is None:
                what = "is cut (the file ends inside it)" if opcode in known else "is unreadable"
                walk.stopped_at = f"the record at byte {pos} {what}; nothing intact follows it"
                if opcode == Opcode.CHUNK and opcode in known:
                    walk.stopped_at = f"the chunk at byte {pos} is cut: the writer did not finish it"
                break
            q, (q_end, records) = found
            walk.damaged.append(_damage(pos, q - pos, "unreadable bytes (record structure lost)", {}))
            walk.keep(records)
            pos = q_end
            continue
        if opcode == Opcode.CHUNK:
            try:
                _, raw = parse_chunk(bytes(data[pos:end]))
                walk.keep(chunk_records(raw))
            except ChunkDamagedError as exc:
                _, times = _index_times(data, end, size)
                head = struct.unpack_from("<QQ", data, pos + _PREFIX) if length >= 16 else None
                walk.damaged.append(_damage(pos, end - pos, str(exc), times, head))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            try:
                stream = ReadDataStream(io.BytesIO(bytes(data[pos + _PREFIX : end])))
                rec = Schema.read(stream) if opcode == Opcode.SCHEMA else Channel.read(stream)
                (walk.schemas if opcode == Opcode.SCHEMA else walk.channels).setdefault(rec.id, rec)
            except Exception:  # noqa: BLE001 - a damaged definition outside a chunk: skip it
                pass
        elif opcode == Opcode.FOOTER:
            walk.complete = True
            break
        pos = end
    else:
        walk.stopped_at = walk.stopped_at or "the file ends without a footer"
    if not walk.complete and not walk.stopped_at:
        walk.stopped_at = "the file ends without a footer"


def recover_bag(source: str | Path, output: str | Path | None = None, *, compression: str = "zstd") -> RecoveryReport:
    """Copy the intact chunks of a bag into the new bag directory ``output``.

    ``source`` is a bag directory or an ``.mcap`` file; ``output`` defaults to
    ``<source bag dir>_recovered``.  Raises :class:`~track_twin.bag.errors.BagError` when the
    source is missing or not MCAP; a source without any intact chunk gives an empty bag.
    """
    src = Path(source)
    mcap_path = resolve_mcap(src)
    bag_dir = src if src.is_dir() else mcap_path.parent
    out = Path(output) if output is not None else bag_dir.with_name(bag_dir.name + "_recovered")
    try:
        fh = open(mcap_path, "rb")  # noqa: SIM115 - closed below
    except OSError as exc:
        raise BagError(f"cannot open {mcap_path}: {exc.strerror}") from None
    walk = _Walk()
    with fh:
        if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"{mcap_path} is not an MCAP file")
        size = fh.seek(0, 2)
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            try:
                if not _walk_indexed(data, size, walk):
                    walk = _Walk()
                    _walk_records(data, size, walk)
            except BagError as exc:
                raise BagError(f"{mcap_path}: {exc}") from None
    counts: dict[str, int] = {}
    orphaned = 0
    kept_times = []
    with BagWriter(out, compression=compression) as writer:
        for ch in sorted(walk.channels.values(), key=lambda c: c.id):
            schema = walk.schemas.get(ch.schema_id)
            if schema is None or schema.encoding != "ros2msg":
                continue
            writer.add_topic(
                ch.topic,
                schema.name,
                ch.metadata.get("offered_qos_profiles", ""),
                definition=schema.data.decode("utf-8"),
                type_description_hash=ch.metadata.get("topic_type_hash", ""),
            )
            counts.setdefault(ch.topic, 0)
        for m in sorted(walk.messages, key=lambda m: m.log_time):
            ch = walk.channels.get(m.channel_id)
            if ch is None or ch.topic not in counts:
                orphaned += 1
                continue
            writer.write(ch.topic, m.data, m.log_time, m.publish_time)
            counts[ch.topic] += 1
            kept_times.append(m.log_time)
    lost = None if any(d.lost is None for d in walk.damaged) else sum(d.lost or 0 for d in walk.damaged)
    return RecoveryReport(
        source=mcap_path,
        output=out,
        message_count=sum(counts.values()),
        topic_counts=counts,
        complete=walk.complete,
        stopped_at="" if walk.complete else walk.stopped_at,
        kept_chunks=walk.kept_chunks,
        damaged=tuple(walk.damaged),
        lost_messages=lost,
        orphaned=orphaned,
        used_index=walk.used_index,
        start_ns=min(kept_times) if kept_times else None,
        end_ns=max(kept_times) if kept_times else None,
        channel_topics={cid: ch.topic for cid, ch in walk.channels.items()},
    )


def report_lines(report: RecoveryReport) -> list[str]:
    """What :func:`recover_bag` did, as the command line prints it."""
    from .timefmt import iso_ns

    state = "the source was complete" if report.complete else f"the source was truncated: {report.stopped_at}"
    lines = [
        f"recovered {report.message_count} messages on {len(report.topic_counts)} topics "
        f"into {report.output} ({state})",
        f"  kept {report.kept_chunks} intact chunk{'s' if report.kept_chunks != 1 else ''}"
        + (" (located by the summary's chunk index)" if report.used_index else "")
        + (f", log time {iso_ns(report.start_ns)} .. {iso_ns(report.end_ns)}" if report.start_ns is not None else ""),
    ]
    if report.damaged:
        lost = "an unknown number of" if report.lost_messages is None else str(report.lost_messages)
        lines.append(f"  skipped {len(report.damaged)} damaged part{'s' if len(report.damaged) != 1 else ''} "
                     f"({lost} messages lost):")
        lines += [f"    {d.describe(report.channel_topics)}" for d in report.damaged]
    if report.orphaned:
        lines.append(f"  dropped {report.orphaned} intact messages whose channel definition was in a lost part")
    return lines


def main(argv: list[str] | None = None) -> int:
    """``python -m track_twin.bag.recover SOURCE [OUTPUT]``."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m track_twin.bag.recover",
        description="Copy every intact chunk of a truncated or damaged bag into a new, closed bag, and say what was kept and what was skipped.",
    )
    parser.add_argument("source", help="bag directory or .mcap file")
    parser.add_argument("output", nargs="?", help="new bag directory (default: SOURCE_recovered)")
    args = parser.parse_args(argv)
    try:
        report = recover_bag(args.source, args.output)
    except BagError as exc:
        sys.stderr.write(f"recover: error: {exc}\n")
        return 1
    sys.stdout.write("\n".join(report_lines(report)) + "\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
