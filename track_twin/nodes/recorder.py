"""Recorder node: every twin topic (and any other asked for) into a rosbag2 MCAP bag directory.

Raw subscriptions hand over the CDR bytes as they came off the wire; ``log_time`` is the
receive time and ``publish_time`` the send time the middleware reports.  A topic is subscribed
once a publisher of it is seen, with the QoS its publishers offer (reliable / transient-local
only when all of them are), so that latched state recorded late still arrives and nothing is
incompatible; its type comes from the graph, so topics the twin does not know are recorded too.
Chunks are written at least every ``flush_period_s``, so a ``kill -9`` loses at most that much
(recover with ``python -m track_twin.bag.recover BAG``).  SIGINT, SIGTERM and shutdown close
the bag cleanly (summary + ``metadata.yaml``).

Which topics: the twin's own (:mod:`.topics`), those in ``topics``, those whose name matches the
``regex`` (Python ``re.search``), or every topic with ``all_topics``; then those matching
``exclude`` are left out (all of them, the twin's included).

Run: ``recorder -o bags/run1 /extra --exclude '^/vehicle/'`` or, with parameters only,
``python -m track_twin.nodes.recorder --ros-args -p bag:=bags/run1 -p topics:=[/extra]``
(``recorder --help`` lists both; it records nothing).
"""

from __future__ import annotations

import functools
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag import BagError, BagWriter, message_class
from ..bag.qos import from_rclpy
from ..core.errors import ConfigError
from ..core.params import Config, param
from .common import node_main
from .diagnostics import DiagnosticsPublisher, Level
from .topics import TOPICS

__all__ = ["Recorder", "RecorderConfig", "adapted_qos", "main"]


@dataclass(frozen=True)
class RecorderConfig(Config):
    """Recorder parameters (ROS parameters of the same names, no prefix)."""

    SECTION = "recorder"
    bag: str = param("", unit="-", doc="bag directory to create; '' = bags/rosbag2_<date>-<time>")
    all_topics: bool = param(False, unit="-", doc="record every topic seen, not only the twin's and `topics`")
    chunk_size: int = param(1 << 20, unit="B", doc="uncompressed chunk size that triggers a write", ge=1024, le=1 << 30)
    flush_period_s: float = param(
        1.0, unit="s", doc="write the chunk in progress at least this often (what a kill -9 can lose)", gt=0.0, le=3600.0
    )
    compression: str = param("zstd", unit="-", doc="chunk compression", choices=("zstd", "lz4", "none"))
    discovery_period_s: float = param(0.1, unit="s", doc="how often the graph is searched for new topics", gt=0.0, le=60.0)
    regex: str = param("", unit="-", doc="also record every topic whose name matches this regular expression (re.search)")
    exclude: str = param("", unit="-", doc="do not record topics whose name matches this regular expression (re.search)")

    def validate(self) -> None:
        for name in ("regex", "exclude"):
            text = getattr(self, name)
            try:
                re.compile(text)
            except re.error as exc:
                raise ConfigError(f"`{self._where()}{name}` is not a valid regular expression ({exc}): {text[:60]!r}") from None


def adapted_qos(publisher_qos: list[Any], depth: int = 100) -> QoSProfile:
    """Subscription QoS compatible with every publisher (rosbag2's adaptation rule)."""
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in publisher_qos)
    latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in publisher_qos)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def default_bag_dir() -> Path:
    return Path("bags") / time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


class Recorder(Node):
    """Records the twin's topics (and ``topics``, or everything with ``all_topics``)."""

    def __init__(self, node_name: str = "recorder", **kwargs: Any):
        super().__init__(node_name, **kwargs)
        from .params import ConfigParameters

        self._params = ConfigParameters(
            self, RecorderConfig, prefix="",
            read_only=("bag", "all_topics", "chunk_size", "compression", "regex", "exclude"),
        )
        cfg = self._params.config
        extra = self.declare_parameter("topics", Parameter.Type.STRING_ARRAY).value or []
        self._wanted = {self.resolve_topic_name(t.name) for t in TOPICS}
        self._wanted |= {self.resolve_topic_name(t) for t in extra}
        self._all = cfg.all_topics
        self._regex = re.compile(cfg.regex) if cfg.regex else None
        self._exclude = re.compile(cfg.exclude) if cfg.exclude else None
        self._writer = BagWriter(cfg.bag or default_bag_dir(), chunk_size=cfg.chunk_size, compression=cfg.compression)
        self._subs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._diag = DiagnosticsPublisher(self)
        self._discover()
        self._discovery_timer = self.create_timer(cfg.discovery_period_s, self._discover)
        self._flush_timer = self.create_timer(cfg.flush_period_s, self._flush)
        self.get_logger().info(f"recording to {self._writer.bag_dir}")

    @property
    def writer(self) -> BagWriter:
        return self._writer

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self._subs or name in self._skipped:
                continue
            if not self.wanted(name):
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # subscribers only: wait for a publisher and its QoS
            if len(types) != 1:
                self._skip(name, f"has {len(types)} types ({', '.join(types)})")
                continue
            type_name = types[0]
            try:
                cls = message_class(type_name)
                offered = [p.qos_profile for p in publishers]
                self._writer.add_topic(name, type_name, [from_rclpy(q) for q in offered])
            except BagError as exc:
                self._skip(name, str(exc))
                continue
            self._subs[name] = self.create_subscription(
                cls, name, functools.partial(self._on_message, name), adapted_qos(offered), raw=True
            )
            self.get_logger().info(f"recording {name} ({type_name})")

    def wanted(self, name: str) -> bool:
        """Whether topic ``name`` is to be recorded (see the module docstring)."""
        if self._exclude is not None and self._exclude.search(name):
            return False
        return self._all or name in self._wanted or (self._regex is not None and self._regex.search(name) is not None)

    def _skip(self, name: str, reason: str) -> None:
        self._skipped.add(name)
        self.get_logger().warning(f"not recording {name}: {reason}")

    def _on_message(self, topic: str, data: bytes, info: dict[str, int]) -> None:
        received = info.get("received_timestamp") or time.time_ns()
        sent = info.get("source_timestamp") or received
        self._writer.write(topic, data, log_time_ns=received, publish_time_ns=sent)

    def _flush(self) -> None:
        if self._writer.closed:
            return
        self._writer.flush()
        self._diag.report(
            "bag",
            Level.OK,
            f"recording to {self._writer.bag_dir}",
            {"messages": self._writer.message_count, "topics": len(self._subs), "bag": str(self._writer.bag_dir)},
        )

    def close(self) -> None:
        """Stop recording and close the bag (summary + metadata.yaml); idempotent."""
        for sub in self._subs.values():
            self.destroy_subscription(sub)
        self._subs.clear()
        if not self._writer.closed:
            self._writer.close()
            line = f"closed {self._writer.bag_dir}: {self._writer.message_count} messages"
            if self.context.ok():
                self.get_logger().info(line)
            else:  # after SIGINT/SIGTERM the context is gone, and with it /rosout
                sys.stderr.write(f"[INFO] [{self.get_name()}]: {line}\n")

    def destroy_node(self) -> None:
        if hasattr(self, "_writer"):
            self.close()
        super().destroy_node()


def _flags(parser) -> None:
    parser.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record besides the twin's (parameter topics)")
    parser.add_argument("-o", "--output", metavar="BAG", help="bag directory to create (parameter bag)")
    parser.add_argument("-a", "--all", action="store_true", default=None, help="record every topic (parameter all_topics)")
    parser.add_argument("-e", "--regex", metavar="REGEX", help="also record topics matching REGEX")
    parser.add_argument("-x", "--exclude", "--exclude-regex", dest="exclude", metavar="REGEX",
                        help="do not record topics matching REGEX")
    parser.add_argument("--compression", choices=("zstd", "lz4", "none"), help="chunk compression")
    parser.add_argument("-h", "--help", action="store_true", help="show this help and the parameters, then exit")


def _flag_params(ns) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if ns.topics:
        out["topics"] = list(ns.topics)
    for attr, name in (("output", "bag"), ("all", "all_topics"), ("regex", "regex"), ("exclude", "exclude"),
                       ("compression", "compression")):
        if getattr(ns, attr) is not None:
            out[name] = getattr(ns, attr)
    return out


def usage() -> str:
    """The parameter part of ``recorder --help``."""
    from .cli_args import node_usage

    return node_usage("recorder", __doc__, [("", RecorderConfig)], [
        ("topics", "string array", "topics to record besides the twin's"),
    ])


def main(args: list[str] | None = None) -> int:
    from .cli_args import run_with_flags

    return run_with_flags(
        "recorder", "Record the twin's topics (and others asked for) into a rosbag2 MCAP bag.",
        _flags, _flag_params, usage, lambda argv: node_main(Recorder, "recorder", argv), args,
    )


if __name__ == "__main__":
    sys.exit(main())
