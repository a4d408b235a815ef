"""rosbag2 bag metadata (version 9): the ``metadata.yaml`` beside the ``.mcap`` file.

The same mapping, under the root key ``rosbag2_bagfile_information``, is written to
``metadata.yaml`` and (without the root key) as the ``serialized_metadata`` of the ``rosbag2``
metadata record inside the MCAP file, as rosbag2's MCAP storage plugin does.

Version 9 (rosbag2 in Jazzy) conventions kept here:

* ``topic_metadata.offered_qos_profiles`` is a YAML **sequence** of QoS maps (rosbag2 Jazzy
  parses it as ``std::vector<Rosbag2QoS>`` for version >= 9 and fails on a string); the
  channel metadata ``offered_qos_profiles`` inside the MCAP stays the YAML *text* of the same
  sequence, as the MCAP storage plugin writes it.  Bags written before, with the text form in
  ``metadata.yaml``, are still read (:func:`track_twin.bag.qos.parse_profiles` takes both).
* ``custom_data`` is a map of strings to strings (rosbag2's ``unordered_map<string, string>``),
  written as ``~`` (null) when empty, as rosbag2 writes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import BagError
from .qos import dump_yaml, parse_profiles, profile_sequence

__all__ = ["METADATA_FILE", "METADATA_VERSION", "TopicRecord", "bag_metadata", "read_metadata", "write_metadata"]

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
ROOT_KEY = "rosbag2_bagfile_information"


@dataclass
class TopicRecord:
    """What a bag knows about one topic."""

    name: str
    type: str  # pkg/msg/Type
    offered_qos_profiles: str = ""  # YAML text, see track_twin.bag.qos
    type_description_hash: str = ""  # RIHS01_...
    serialization_format: str = "cdr"
    message_count: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


def bag_metadata(
    *,
    file_name: str,
    topics: list[TopicRecord],
    start_ns: int,
    end_ns: int,
    message_count: int,
    ros_distro: str = "jazzy",
    custom_data: dict[str, str] | None = None,
) -> dict[str, Any]:
    """The version-9 metadata mapping (without the root key) of a one-file MCAP bag."""
    duration = max(int(end_ns) - int(start_ns), 0) if message_count else 0
    start = int(start_ns) if message_count else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": int(message_count),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": profile_sequence(t.offered_qos_profiles),
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": int(t.message_count),
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": int(message_count),
            }
        ],
        # rosbag2: map<string, string>, null when empty
        "custom_data": {str(k): str(v) for k, v in custom_data.items()} if custom_data else None,
        "ros_distro": ros_distro,
    }


def serialized(info: dict[str, Any]) -> str:
    """YAML text of the mapping (no aliases), as stored in the ``rosbag2`` record."""
    return dump_yaml(info)


def write_metadata(bag_dir: str | Path, info: dict[str, Any]) -> Path:
    """Write ``metadata.yaml`` (root key ``rosbag2_bagfile_information``) into ``bag_dir``."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(dump_yaml({ROOT_KEY: info}), encoding="utf-8")
    tmp.replace(path)
    return path


def read_metadata(bag_dir: str | Path) -> dict[str, Any]:
    """The metadata mapping (without the root key) of a bag directory."""
    path = Path(bag_dir) / METADATA_FILE
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise BagError(f"cannot read {path}: {exc.strerror}") from None
    except yaml.YAMLError:
        raise BagError(f"{path} is not valid YAML") from None
    if not isinstance(data, dict) or not isinstance(data.get(ROOT_KEY), dict):
        raise BagError(f"{path} has no `{ROOT_KEY}` mapping")
    return data[ROOT_KEY]
