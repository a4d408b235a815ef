"""Read rosbag2 MCAP bags: topics, types, counts, time range, raw and decoded messages.

Accepts a bag directory (``metadata.yaml`` + ``.mcap``) or a bare ``.mcap`` file.  Counts and
the time range come from the MCAP summary's statistics; a file without a summary (its writer
was killed) raises :class:`~track_twin.bag.errors.TruncatedBagError`, which names the recovery
command.  Decoding uses rclpy's ``deserialize_message`` with the class imported from the type
name, so it needs the message packages installed (the embedded schemas are for other readers).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

import yaml
from mcap.reader import make_reader
from mcap.stream_reader import MAGIC_SIZE

from .errors import BagError, TruncatedBagError
from .metadata import METADATA_FILE, read_metadata
from .types import message_class

__all__ = ["BagMessage", "BagReader", "TopicInfo", "deserialize", "resolve_mcap"]

MCAP_MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    type: str  # pkg/msg/Type
    message_count: int
    offered_qos_profiles: str  # YAML text
    type_hash: str  # RIHS01_... or ""


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: CDR bytes and times [ns since the Unix epoch]."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes

    def decode(self) -> Any:
        """The rclpy message (see :func:`deserialize`)."""
        return deserialize(self.data, self.type)


def deserialize(data: bytes, type_name: str) -> Any:
    """Decode CDR ``data`` of ``type_name`` with rclpy's ``deserialize_message``."""
    from rclpy.serialization import deserialize_message

    cls = message_class(type_name)
    try:
        return deserialize_message(data, cls)
    except Exception as exc:  # rclpy raises a bare RuntimeError/ValueError on bad bytes
        raise BagError(f"cannot decode a `{type_name}` message: {exc}") from None


def resolve_mcap(path: str | Path) -> Path:
    """The ``.mcap`` file of a bag directory (or ``path`` itself if it is a file)."""
    p = Path(path)
    if p.is_file():
        return p
    if not p.exists():
        raise BagError(f"no bag at {p}")
    if not p.is_dir():
        raise BagError(f"{p} is neither a bag directory nor an MCAP file")
    if (p / METADATA_FILE).is_file():
        info = read_metadata(p)
        files = info.get("relative_file_paths") or []
        if len(files) != 1:
            raise BagError(f"{p}: only one-file bags are supported, metadata lists {len(files)} files")
        candidate = p / str(files[0])
        if not candidate.is_file():
            raise BagError(f"{p}: metadata.yaml names {files[0]}, which is missing")
        return candidate
    found = sorted(p.glob("*.mcap"))
    if len(found) != 1:
        what = "no .mcap file" if not found else f"{len(found)} .mcap files and no metadata.yaml"
        raise BagError(f"{p} is not a bag directory ({what})")
    return found[0]


class BagReader:
    """Random-access reader of one rosbag2 MCAP bag (directory or ``.mcap`` file)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.mcap_path = resolve_mcap(path)
        try:
            self._file = open(self.mcap_path, "rb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise BagError(f"cannot open {self.mcap_path}: {exc.strerror}") from None
        try:
            self._load()
        except BaseException:
            self._file.close()
            raise

    def _load(self) -> None:
        head = self._file.read(MAGIC_SIZE)
        if head != MCAP_MAGIC:
            raise BagError(f"{self.mcap_path} is not an MCAP file")
        size = self._file.seek(0, 2)
        self._file.seek(0)
        if size < 2 * MAGIC_SIZE + 8 or self._tail_magic() != MCAP_MAGIC:
            raise TruncatedBagError(str(self.mcap_path), "no footer")
        self._reader = make_reader(self._file)
        try:
            self.header = self._reader.get_header()
            summary = self._reader.get_summary()
        except Exception as exc:  # a damaged file fails anywhere in mcap's record parsing
            raise TruncatedBagError(str(self.mcap_path), f"summary unreadable: {exc}") from None
        if summary is None or summary.statistics is None:
            raise TruncatedBagError(str(self.mcap_path), "no summary statistics")
        self._summary = summary
        stats = summary.statistics
        counts = stats.channel_message_counts
        topics: dict[str, TopicInfo] = {}
        for cid, ch in sorted(summary.channels.items()):
            schema = summary.schemas.get(ch.schema_id)
            type_name = schema.name if schema is not None else ""
            prev = topics.get(ch.topic)
            n = counts.get(cid, 0) + (prev.message_count if prev else 0)
            topics[ch.topic] = TopicInfo(
                name=ch.topic,
                type=type_name,
                message_count=n,
                offered_qos_profiles=ch.metadata.get("offered_qos_profiles", ""),
                type_hash=ch.metadata.get("topic_type_hash", ""),
            )
        self.topics: dict[str, TopicInfo] = topics
        self.message_count: int = stats.message_count
        self.start_ns: int = stats.message_start_time if stats.message_count else 0
        self.end_ns: int = stats.message_end_time if stats.message_count else 0
        self.chunk_count: int = stats.chunk_count

    def _tail_magic(self) -> bytes:
        self._file.seek(-MAGIC_SIZE, 2)
        tail = self._file.read(MAGIC_SIZE)
        self._file.seek(0)
        return tail

    # -- properties -----------------------------------------------------------------------
    @property
    def profile(self) -> str:
        return self.header.profile

    @property
    def duration_ns(self) -> int:
        return self.end_ns - self.start_ns

    def bag_metadata(self) -> dict[str, Any] | None:
        """The ``serialized_metadata`` of the ``rosbag2`` record (or ``metadata.yaml``)."""
        try:
            for record in self._reader.iter_metadata():
                if record.name == "rosbag2" and "serialized_metadata" in record.metadata:
                    data = yaml.safe_load(record.metadata["serialized_metadata"])
                    return data if isinstance(data, dict) else None
        except Exception as exc:  # same as above: damaged index or record
            raise BagError(f"{self.mcap_path}: metadata unreadable: {exc}") from None
        if self.path.is_dir() and (self.path / METADATA_FILE).is_file():
            return read_metadata(self.path)
        return None

    # -- messages -------------------------------------------------------------------------
    def messages(
        self,
        topics: Iterable[str] | str | None = None,
        *,
        start_ns: int | None = None,
        end_ns: int | None = None,
        reverse: bool = False,
    ) -> Iterator[BagMessage]:
        """Messages in log-time order (newest first with ``reverse``), optionally filtered.

        ``start_ns`` is inclusive, ``end_ns`` exclusive [ns since the Unix epoch].
        """
        if isinstance(topics, str):
            topics = [topics]
        topics = None if topics is None else list(topics)
        if topics is not None:
            unknown = [t for t in topics if t not in self.topics]
            if unknown:
                raise BagError(f"topic {unknown[0]} is not in the bag (topics: {', '.join(self.topics)})")
        try:
            for schema, channel, msg in self._reader.iter_messages(
                topics=topics, starting_at=start_ns, ending_before=end_ns, log_time_order=True, reverse=reverse
            ):
                yield BagMessage(
                    topic=channel.topic,
                    type=schema.name if schema is not None else "",
                    log_time_ns=msg.log_time,
                    publish_time_ns=msg.publish_time,
                    sequence=msg.sequence,
                    data=msg.data,
                )
        except BagError:
            raise
        except Exception as exc:  # damaged chunk
            raise BagError(f"{self.mcap_path}: damaged data: {exc}") from None

    def decoded(self, topics: Iterable[str] | str | None = None, **kw: Any) -> Iterator[tuple[BagMessage, Any]]:
        """``(message, rclpy message)`` pairs; see :meth:`messages` for the filters."""
        for m in self.messages(topics, **kw):
            yield m, m.decode()

    def last(self, topic: str) -> BagMessage | None:
        """The newest message on ``topic`` (``None`` when the topic is absent or empty)."""
        if topic not in self.topics or self.topics[topic].message_count == 0:
            return None
        return next(iter(self.messages(topic, reverse=True)), None)

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
