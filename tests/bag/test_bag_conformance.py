"""metadata.yaml and the embedded ``rosbag2`` record as rosbag2 Jazzy (metadata version 9) reads them.

rosbag2 reads ``metadata.yaml`` with yaml-cpp and, for version >= 9, decodes
``topic_metadata.offered_qos_profiles`` as ``std::vector<Rosbag2QoS>`` — a YAML *sequence* of
maps; a string there fails.  These tests look at the YAML **node kinds** (sequence, mapping,
scalar — what yaml-cpp's ``IsSequence()`` / ``IsMap()`` / ``IsScalar()`` / ``IsNull()`` see),
composed by ruamel.yaml, a parser the writer does not use, and never through the writer's own
reader.  A bag written by rosbags' version-9 writer (an independent implementation) gives the
reference shape.
"""

from __future__ import annotations

import re
from io import StringIO
from pathlib import Path

import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "bags" / "sample_prediction"
QOS_KEYS = ["history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
            "liveliness_lease_duration", "avoid_ros_namespace_conventions"]
POLICIES = {
    "history": {"keep_last", "keep_all", "system_default", "unknown"},
    "reliability": {"reliable", "best_effort", "system_default", "unknown", "best_available"},
    "durability": {"volatile", "transient_local", "system_default", "unknown", "best_available"},
    "liveliness": {"automatic", "manual_by_topic", "system_default", "unknown", "best_available"},
}
INT = re.compile(r"^[0-9]+$")  # what yaml-cpp's as<int>/as<uint64_t> accepts from a plain scalar


def _compose(text: str):
    from ruamel.yaml import YAML

    return YAML(typ="safe", pure=True).compose(StringIO(text))


def _kind(node) -> str:
    from ruamel.yaml.nodes import MappingNode, ScalarNode, SequenceNode

    if isinstance(node, MappingNode):
        return "map"
    if isinstance(node, SequenceNode):
        return "seq"
    if isinstance(node, ScalarNode):
        # yaml-cpp IsNull(): the plain scalars ~, null, Null, NULL and the empty plain scalar
        if node.style is None and node.value in ("~", "null", "Null", "NULL", ""):
            return "null"
        return "scalar"
    raise AssertionError(type(node))


def _get(node, key):
    assert _kind(node) == "map", f"expected a map for `{key}`"
    for k, v in node.value:
        if k.value == key:
            return v
    raise AssertionError(f"no key `{key}`")


def _keys(node) -> list[str]:
    return [k.value for k, _ in node.value]


def _check_info(info, expect_topics: int | None = None) -> None:
    """The version-9 mapping (without the root key), as composed nodes."""
    assert _get(info, "version").value == "9"
    assert _get(info, "storage_identifier").value == "mcap"
    topics = _get(info, "topics_with_message_count")
    assert _kind(topics) == "seq" and (expect_topics is None or len(topics.value) == expect_topics)
    for item in topics.value:
        tm = _get(item, "topic_metadata")
        assert {"name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"} <= set(_keys(tm))
        qos = _get(tm, "offered_qos_profiles")
        assert _kind(qos) == "seq", f"{_get(tm, 'name').value}: offered_qos_profiles is a {_kind(qos)}, not a sequence"
        assert qos.value, "at least the recording publisher's offer"
        for prof in qos.value:
            assert _kind(prof) == "map" and _keys(prof) == QOS_KEYS
            assert INT.match(_get(prof, "depth").value)
            for key, allowed in POLICIES.items():
                node = _get(prof, key)
                assert _kind(node) == "scalar" and node.value in allowed, (key, node.value)
            for key in ("deadline", "lifespan", "liveliness_lease_duration"):
                d = _get(prof, key)
                assert _kind(d) == "map" and _keys(d) == ["sec", "nsec"]
                assert all(INT.match(_get(d, k).value) for k in ("sec", "nsec"))
            assert _get(prof, "avoid_ros_namespace_conventions").value in ("false", "true")
        assert INT.match(_get(item, "message_count").value)
    files = _get(info, "relative_file_paths")
    assert _kind(files) == "seq" and all(_kind(f) == "scalar" for f in files.value)
    assert _kind(_get(info, "files")) == "seq"
    custom = _get(info, "custom_data")
    assert _kind(custom) in ("null", "map")  # unordered_map<string, string>; ~ when empty
    if _kind(custom) == "map":
        assert all(_kind(v) == "scalar" for _, v in custom.value)
    assert _get(info, "ros_distro").value == "jazzy"


def _embedded(path: Path) -> str:
    with open(path, "rb") as f:
        (record,) = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
    return record.metadata["serialized_metadata"]


def test_written_bag_metadata_is_version_9_with_qos_sequences(sample_bag, samples):
    root = _compose((sample_bag / "metadata.yaml").read_text())
    assert _keys(root) == ["rosbag2_bagfile_information"]
    _check_info(_get(root, "rosbag2_bagfile_information"), expect_topics=len(samples))
    assert _kind(_get(_get(root, "rosbag2_bagfile_information"), "custom_data")) == "null"
    _check_info(_compose(_embedded(sample_bag / "run1_0.mcap")), expect_topics=len(samples))


def test_channel_metadata_qos_stays_a_yaml_string(sample_bag):
    """The per-channel MCAP metadata is a string map: offered_qos_profiles is YAML *text* of a sequence."""
    with open(sample_bag / "run1_0.mcap", "rb") as f:
        channels = make_reader(f).get_summary().channels.values()
    for ch in channels:
        text = ch.metadata["offered_qos_profiles"]
        assert isinstance(text, str)
        node = _compose(text)
        assert _kind(node) == "seq" and all(_keys(p) == QOS_KEYS for p in node.value)


def test_committed_sample_has_qos_sequences():
    if not SAMPLE.exists():
        pytest.fail(f"{SAMPLE} is missing: record it with the command in config/sample.yaml")
    root = _compose((SAMPLE / "metadata.yaml").read_text())
    _check_info(_get(root, "rosbag2_bagfile_information"), expect_topics=7)
    _check_info(_compose(_embedded(SAMPLE / "sample_prediction_0.mcap")), expect_topics=7)


def test_same_shape_as_rosbags_version_9_writer(tmp_path):
    """rosbags' own rosbag2 writer (version 9, MCAP) and ours: same keys, same node kinds."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.metadata import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.typesys import Stores, get_typestore

    from track_twin.bag import BagWriter, serialize
    from track_twin.bag.qos import profile

    inf = QosTime(sec=9223372036, nsec=854775807)
    qos = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, inf, inf,
              QosLiveliness.AUTOMATIC, inf, False)
    store = get_typestore(Stores.ROS2_JAZZY)
    ref = tmp_path / "ref"
    with Writer(ref, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store, offered_qos_profiles=[qos])
        msg = store.types["std_msgs/msg/String"](data="hi")
        w.write(conn, 1000, store.serialize_cdr(msg, "std_msgs/msg/String"))
    from std_msgs.msg import String

    ours = tmp_path / "ours"
    with BagWriter(ours) as w:
        w.add_topic("/chatter", "std_msgs/msg/String", [profile(depth=1, durability="transient_local")])
        w.write("/chatter", serialize(String(data="hi")), 1000)

    def shape(node):
        kind = _kind(node)
        if kind == "map":
            return {k.value: shape(v) for k, v in node.value}
        if kind == "seq":
            return [shape(v) for v in node.value]
        return kind

    a = shape(_compose((ref / "metadata.yaml").read_text()))["rosbag2_bagfile_information"]
    b = shape(_compose((ours / "metadata.yaml").read_text()))["rosbag2_bagfile_information"]
    assert set(a) == set(b)
    assert a == b, (a, b)
    ta = _compose((ref / "metadata.yaml").read_text())
    tb = _compose((ours / "metadata.yaml").read_text())
    qa = _get(_get(_get(_get(ta, "rosbag2_bagfile_information"), "topics_with_message_count").value[0], "topic_metadata"), "offered_qos_profiles")
    qb = _get(_get(_get(_get(tb, "rosbag2_bagfile_information"), "topics_with_message_count").value[0], "topic_metadata"), "offered_qos_profiles")
    values = lambda q: [(k.value, getattr(v, "value", None) if _kind(v) == "scalar" else shape(v)) for k, v in q.value[0].value]  # noqa: E731
    assert sorted(values(qa)) == sorted(values(qb))  # same policies, same words (key order is free in YAML)


def test_old_string_form_is_still_read(sample_bag, capsys):
    """Bags written before: offered_qos_profiles as a YAML string in metadata.yaml."""
    import yaml

    from track_twin.bag import BagReader
    from track_twin.bag.metadata import read_metadata
    from track_twin.bag.qos import parse_profiles, profiles_yaml
    from track_twin.cli import main

    meta = sample_bag / "metadata.yaml"
    data = yaml.safe_load(meta.read_text())
    new = [t["topic_metadata"]["offered_qos_profiles"] for t in data["rosbag2_bagfile_information"]["topics_with_message_count"]]
    for t in data["rosbag2_bagfile_information"]["topics_with_message_count"]:
        t["topic_metadata"]["offered_qos_profiles"] = profiles_yaml(t["topic_metadata"]["offered_qos_profiles"])
    data["rosbag2_bagfile_information"]["custom_data"] = {}
    meta.write_text(yaml.safe_dump(data, sort_keys=False))
    assert _kind(_get(_get(_get(_get(_compose(meta.read_text()), "rosbag2_bagfile_information"),
                                "topics_with_message_count").value[0], "topic_metadata"), "offered_qos_profiles")) == "scalar"
    old = [t["topic_metadata"]["offered_qos_profiles"] for t in read_metadata(sample_bag)["topics_with_message_count"]]
    assert [parse_profiles(o) for o in old] == [parse_profiles(n) for n in new] and all(isinstance(o, str) for o in old)
    with BagReader(sample_bag) as r:
        assert r.message_count == 16
    assert main(["bag", "info", str(sample_bag)]) == 0
    assert "QoS: reliable, transient_local, keep_last 1" in capsys.readouterr().out
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([sample_bag], default_typestore=get_typestore(Stores.EMPTY)) as ar:
        assert len(list(ar.messages())) == 16


def test_committed_field_run_has_qos_sequences():
    field = ROOT / "bags" / "field_synthetic"
    root = _compose((field / "metadata.yaml").read_text())
    _check_info(_get(root, "rosbag2_bagfile_information"), expect_topics=3)
    _check_info(_compose(_embedded(field / "field_synthetic_0.mcap")), expect_topics=3)
