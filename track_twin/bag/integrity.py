"""Chunk integrity of MCAP files: every chunk read is checked against its CRC before use.

An MCAP chunk record stores the CRC-32 of its *uncompressed* records (``uncompressed_crc``;
0 means "not computed", which the spec allows) and its uncompressed size.  A flipped bit in a
zstd or lz4 chunk either makes the decompressor fail or yields other bytes; in an uncompressed
chunk it silently changes a message.  Only the CRC catches all three, so no reader here trusts
a chunk whose CRC does not match.

What a damaged chunk held is known from outside it: its chunk index (summary) gives the log
time range ``message_start_time .. message_end_time`` and its message index records, written
right after the chunk, list one ``(log_time, offset)`` pair per message and channel.  Both are
separate records, so they usually survive damage to the chunk itself.

:func:`parse_chunk` checks and decodes one chunk record from its bytes (bounded: no length
read from the damaged record can make it read or allocate more than the record's own size,
:data:`MAX_CHUNK_BYTES` for the decompressed data);
:func:`scan_indexed_chunks` checks every chunk of a file that has a summary.
"""

from __future__ import annotations

import io
import struct
import zlib
from dataclasses import dataclass, field
from typing import IO, Any, Iterable

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, Message, MessageIndex, Schema

__all__ = [
    "ChunkDamage",
    "ChunkDamagedError",
    "MAX_CHUNK_BYTES",
    "chunk_records",
    "damage_summary",
    "parse_chunk",
    "read_message_indexes",
    "scan_indexed_chunks",
]

#: Largest decompressed chunk accepted [bytes]; a damaged size field cannot make a reader
#: allocate more (the twin's chunks are 1 MiB; rosbag2's default is 768 KiB).
MAX_CHUNK_BYTES = 1 << 30
_RECORD_PREFIX = 9  # opcode (1 byte) + record length (uint64)
_CHUNK_FIXED = 8 + 8 + 8 + 4 + 4  # start, end, uncompressed size, crc, compression length


class ChunkDamagedError(ValueError):
    """One chunk record cannot be trusted (the message says why)."""


@dataclass(frozen=True)
class ChunkDamage:
    """A chunk that failed its check, and what it held as far as the indexes tell."""

    offset: int  # byte offset of the chunk record in the file
    length: int  # bytes of the record (prefix included), or of the unreadable region
    reason: str
    start_ns: int | None  # log time of its first message [ns since the epoch], if known
    end_ns: int | None  # log time of its last message, if known
    lost: int | None  # messages it held (None: unknown)
    lost_by_channel: dict[int, int] = field(default_factory=dict)

    def describe(self, topics: dict[int, str] | None = None) -> str:
        """One human-readable line: where, why, how many messages, which log-time range."""
        from .timefmt import iso_ns

        count = "an unknown number of messages" if self.lost is None else f"{self.lost} messages"
        span = ""
        if self.start_ns is not None and self.end_ns is not None:
            span = f", log time {iso_ns(self.start_ns)} .. {iso_ns(self.end_ns)}"
        per = ""
        if topics and self.lost_by_channel:
            per = " (" + ", ".join(
                f"{topics.get(cid, f'channel {cid}')}: {n}" for cid, n in sorted(self.lost_by_channel.items())
            ) + ")"
        return f"chunk at byte {self.offset}: {self.reason}; {count} lost{per}{span}"


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    if compression == "":
        return data
    raise ChunkDamagedError(f"unknown compression {compression!r}")


def parse_chunk(record: bytes, index: ChunkIndex | None = None) -> tuple[Chunk, bytes]:
    """Check one chunk record (``record`` = opcode + length + body) and decompress it.

    Returns the chunk and its uncompressed records.  Raises :class:`ChunkDamagedError` when the
    record is malformed, disagrees with its chunk ``index``, fails to decompress, has another
    size than it declares, or its CRC does not match (a CRC of 0 is not checked, per the spec).
    """
    if len(record) < _RECORD_PREFIX + _CHUNK_FIXED + 8:
        raise ChunkDamagedError("record too short for a chunk")
    opcode, length = struct.unpack_from("<BQ", record, 0)
    if opcode != Opcode.CHUNK:
        raise ChunkDamagedError(f"no chunk record here (opcode 0x{opcode:02x})")
    if length != len(record) - _RECORD_PREFIX:
        raise ChunkDamagedError(f"record length {length} does not match its {len(record) - _RECORD_PREFIX} bytes")
    start, end, usize, crc, clen = struct.unpack_from("<QQQII", record, _RECORD_PREFIX)
    pos = _RECORD_PREFIX + _CHUNK_FIXED
    if pos + clen + 8 > len(record):
        raise ChunkDamagedError("compression name runs past the record")
    try:
        compression = record[pos : pos + clen].decode("ascii")
    except UnicodeDecodeError:
        raise ChunkDamagedError("compression name is not text") from None
    pos += clen
    (dlen,) = struct.unpack_from("<Q", record, pos)
    pos += 8
    if pos + dlen != len(record):
        raise ChunkDamagedError(f"data length {dlen} does not match the record")
    if index is not None:
        if (start, end) != (index.message_start_time, index.message_end_time):
            raise ChunkDamagedError("log-time range differs from the chunk index")
        if usize != index.uncompressed_size or compression != index.compression:
            raise ChunkDamagedError("size or compression differs from the chunk index")
    if usize > MAX_CHUNK_BYTES:
        raise ChunkDamagedError(f"declares {usize} uncompressed bytes (limit {MAX_CHUNK_BYTES})")
    data = bytes(record[pos:])
    try:
        raw = _decompress(compression, data, usize)
    except ChunkDamagedError:
        raise
    except Exception as exc:  # noqa: BLE001 - zstd/lz4 raise their own error types
        raise ChunkDamagedError(f"{compression} data does not decompress ({type(exc).__name__})") from None
    if len(raw) != usize:
        raise ChunkDamagedError(f"decompresses to {len(raw)} bytes, declares {usize}")
    if crc != 0 and zlib.crc32(raw) != crc:
        raise ChunkDamagedError(f"CRC mismatch (stored 0x{crc:08x}, computed 0x{zlib.crc32(raw):08x})")
    chunk = Chunk(
        compression=compression, data=data, message_start_time=start, message_end_time=end,
        uncompressed_crc=crc, uncompressed_size=usize,
    )
    return chunk, raw


def chunk_records(raw: bytes) -> list[Schema | Channel | Message]:
    """The schema, channel and message records of a chunk's checked, uncompressed bytes."""
    out: list[Any] = []
    pos, n = 0, len(raw)
    while pos < n:
        if pos + _RECORD_PREFIX > n:
            raise ChunkDamagedError("a record inside the chunk is cut")
        opcode, length = struct.unpack_from("<BQ", raw, pos)
        body_start = pos + _RECORD_PREFIX
        if body_start + length > n:
            raise ChunkDamagedError("a record inside the chunk runs past its end")
        stream = ReadDataStream(io.BytesIO(raw[body_start : body_start + length]))
        try:
            if opcode == Opcode.MESSAGE:
                out.append(Message.read(stream, length))
            elif opcode == Opcode.CHANNEL:
                out.append(Channel.read(stream))
            elif opcode == Opcode.SCHEMA:
                out.append(Schema.read(stream))
        except Exception:  # noqa: BLE001 - only reachable with an unchecked (CRC 0) chunk
            raise ChunkDamagedError("a record inside the chunk is malformed") from None
        pos = body_start + length
    return out


def read_message_indexes(fh: IO[bytes], offsets: Iterable[int], limit_end: int) -> dict[int, list[int]] | None:
    """Log times per channel from the message index records at ``offsets`` (None if unreadable).

    Each record must lie before ``limit_end`` (the end of the file or of the index area).
    """
    out: dict[int, list[int]] = {}
    for off in offsets:
        try:
            fh.seek(off)
            head = fh.read(_RECORD_PREFIX)
            if len(head) != _RECORD_PREFIX:
                return None
            opcode, length = struct.unpack("<BQ", head)
            if opcode != Opcode.MESSAGE_INDEX or off + _RECORD_PREFIX + length > limit_end or length < 6:
                return None
            body = fh.read(length)
            (records_len,) = struct.unpack_from("<I", body, 2)
            if records_len % 16 or 6 + records_len > length:
                return None
            idx = MessageIndex.read(ReadDataStream(io.BytesIO(body)))
        except (OSError, struct.error, ValueError):
            return None
        out.setdefault(idx.channel_id, []).extend(t for t, _ in idx.records)
    return out


def _damage_from_index(fh: IO[bytes], ci: ChunkIndex, reason: str, file_size: int) -> ChunkDamage:
    times = read_message_indexes(fh, ci.message_index_offsets.values(), file_size)
    by_channel = None if times is None else {cid: len(ts) for cid, ts in times.items() if ts}
    return ChunkDamage(
        offset=ci.chunk_start_offset, length=ci.chunk_length, reason=reason,
        start_ns=ci.message_start_time, end_ns=ci.message_end_time,
        lost=None if by_channel is None else sum(by_channel.values()),
        lost_by_channel=by_channel or {},
    )


@dataclass
class ChunkScan:
    """The outcome of :func:`scan_indexed_chunks`."""

    intact: list[ChunkIndex]
    damaged: list[ChunkDamage]
    readable_by_channel: dict[int, int]  # messages in intact chunks, per channel id


def scan_indexed_chunks(fh: IO[bytes], chunk_indexes: Iterable[ChunkIndex], file_size: int) -> ChunkScan:
    """Check every chunk named by the summary's chunk indexes (read, decompress, CRC, parse)."""
    scan = ChunkScan([], [], {})
    for ci in sorted(chunk_indexes, key=lambda c: c.chunk_start_offset):
        if ci.chunk_start_offset + ci.chunk_length > file_size or ci.chunk_length < _RECORD_PREFIX:
            scan.damaged.append(_damage_from_index(fh, ci, "chunk lies outside the file", file_size))
            continue
        fh.seek(ci.chunk_start_offset)
        record = fh.read(ci.chunk_length)
        try:
            _, raw = parse_chunk(record, ci)
            records = chunk_records(raw)
        except ChunkDamagedError as exc:
            scan.damaged.append(_damage_from_index(fh, ci, str(exc), file_size))
            continue
        scan.intact.append(ci)
        for r in records:
            if isinstance(r, Message):
                scan.readable_by_channel[r.channel_id] = scan.readable_by_channel.get(r.channel_id, 0) + 1
    return scan


def damage_summary(damaged: list[ChunkDamage], lost_total: int | None) -> str:
    """One line for a list of damaged chunks: how many, messages lost, log-time range."""
    from .timefmt import iso_ns

    starts = [d.start_ns for d in damaged if d.start_ns is not None]
    ends = [d.end_ns for d in damaged if d.end_ns is not None]
    lost = "an unknown number of messages" if lost_total is None else f"{lost_total} messages"
    span = f" between {iso_ns(min(starts))} and {iso_ns(max(ends))} (log time)" if starts and ends else ""
    n = len(damaged)
    return f"{n} damaged chunk{'s' if n != 1 else ''} ({damaged[0].reason if n == 1 else 'CRC or structure check failed'}): {lost} lost{span}"
