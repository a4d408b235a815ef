"""Recorder end to end: real processes in an isolated graph, bounded in time."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from track_twin.bag import BagReader, TruncatedBagError, recover_bag

pytestmark = pytest.mark.ros

PUBLISHER = str(Path(__file__).resolve().with_name("publisher.py"))
EXPECTED = {"/track/geometry": 1, "/track/settlement": 5, "/train/passage": 5, "/extra": 5}


def _recorder(procs, bag, *extra, name="recorder"):
    p = procs.start(
        "-m", "track_twin.nodes.recorder", "--ros-args",
        "-p", f"bag:={bag}", "-p", "topics:=[/extra]", "-p", "flush_period_s:=0.2", *extra,
        name=name,
    )
    procs.wait_for(p, "recording to", timeout=20)
    return p


def _publish(procs, count=5, *subscribers):
    waits = [a for s in subscribers for a in ("--subscribers", s)]
    pub = procs.start(PUBLISHER, str(count), "--extra", "/extra", "--linger", "0.5", *waits, name="publisher")
    assert pub.wait(timeout=30) == 0, procs.output(pub)
    return pub


def _counts(bag):
    with BagReader(bag) as r:
        return {t: i.message_count for t, i in r.topics.items() if t in EXPECTED}, r


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_records_and_closes_on_signal(ros_procs, tmp_path, sig):
    bag = tmp_path / "bag"
    rec = _recorder(ros_procs, bag)
    _publish(ros_procs)
    rec.send_signal(sig)
    assert rec.wait(timeout=10) == 0, ros_procs.output(rec)
    assert (bag / "metadata.yaml").is_file()
    counts, reader = _counts(bag)
    assert counts == EXPECTED
    with BagReader(bag) as r:
        settlements = [(m, m.decode()) for m in r.messages("/track/settlement")]
        assert [s.iteration for _, s in settlements] == [1, 2, 3, 4, 5]
        assert all(m.log_time_ns >= m.publish_time_ns > 0 for m, _ in settlements)
        geo = r.last("/track/geometry").decode()
        assert list(geo.level_m) == [0.0, -1e-3]
        qos = r.topics["/track/geometry"].offered_qos_profiles
        assert "durability: transient_local" in qos and "reliability: reliable" in qos
        assert r.topics["/track/geometry"].type_hash.startswith("RIHS01_")
        assert r.topics["/diagnostics"].message_count >= 1  # the recorder's own status
    # a reader nobody here wrote agrees
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as ar:
        got = [ar.deserialize(raw, c.msgtype).settlement_max_m for c, _, raw in ar.messages()
               if c.topic == "/track/settlement"]
    assert got == pytest.approx([2e-4 * (i + 1) for i in range(5)])


def test_kill_9_then_recover(ros_procs, tmp_path):
    bag = tmp_path / "bag"
    rec = _recorder(ros_procs, bag)
    _publish(ros_procs)
    # the publisher lingered 0.5 s after its last message: more than two flush periods (0.2 s)
    os.kill(rec.pid, signal.SIGKILL)
    rec.wait(timeout=5)
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(TruncatedBagError):
        BagReader(bag)
    info = subprocess.run([sys.executable, "-m", "track_twin", "info", str(bag)],
                          capture_output=True, text=True, timeout=60, env=ros_procs.env)
    assert info.returncode == 1 and info.stderr.count("\n") == 1, info.stderr
    report = recover_bag(bag, tmp_path / "recovered")
    assert not report.complete
    assert {t: n for t, n in report.topic_counts.items() if t in EXPECTED} == EXPECTED
    counts, _ = _counts(tmp_path / "recovered")
    assert counts == EXPECTED


@pytest.mark.parametrize(
    ("arg", "name"),
    [("chunk_size:=10", "chunk_size"), ("compression:=gzip", "compression"), ("exclude:='[unclosed'", "exclude")],
)
def test_bad_parameter_refuses_to_start(ros_procs, tmp_path, arg, name):
    bag = tmp_path / "bag"
    p = ros_procs.start("-m", "track_twin.nodes.recorder", "--ros-args", "-p", f"bag:={bag}", "-p", arg, name="bad")
    assert p.wait(timeout=20) != 0
    out, err = ros_procs.output(p)
    lines = [line for line in (out + err).splitlines() if line.strip()]
    assert len(lines) == 1 and name in lines[0] and "Traceback" not in err, lines
    assert not bag.exists()


def test_regex_and_exclude_select_topics(ros_procs, tmp_path):
    """The flags as ros2 bag record has them: ``--regex`` adds /extra (not named anywhere else),
    ``--exclude`` drops the twin's /track/* topics; /train/passage (a twin topic) stays."""
    bag = tmp_path / "bag"
    rec = ros_procs.start(
        "-m", "track_twin.nodes.recorder", "-o", str(bag), "--regex", "^/ext", "--exclude", "^/track/",
        "--ros-args", "-p", "flush_period_s:=0.2", name="recorder",
    )
    ros_procs.wait_for(rec, "recording to", timeout=20)
    everything = _recorder(ros_procs, tmp_path / "all", name="recorder_all")
    # both recorders on /extra and /train/passage before the first message: the filtered one
    # subscribes only once it has discovered the publisher's topics
    _publish(ros_procs, 5, "/extra=2", "/train/passage=2")
    for p in (rec, everything):
        p.send_signal(signal.SIGINT)
        assert p.wait(timeout=10) == 0, ros_procs.output(p)
    with BagReader(bag) as r:
        counts = {t: i.message_count for t, i in r.topics.items() if t != "/diagnostics"}
    assert counts == {"/train/passage": 5, "/extra": 5}
