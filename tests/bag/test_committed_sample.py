"""The sample run committed under bags/ stays readable by readers nobody here wrote."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

SAMPLE = Path(__file__).resolve().parents[2] / "bags" / "sample_prediction"
TOPICS = {"/track/geometry", "/train/passage", "/track/response", "/track/settlement",
          "/track/quality", "/vehicle/state", "/diagnostics"}


def test_sample_bag_decodes_with_rosbags_and_has_the_run():
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    if not SAMPLE.exists():
        pytest.fail(f"{SAMPLE} is missing: record it with the command in config/sample.yaml")
    last_settlement = None
    with AnyReader([SAMPLE], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        assert {c.topic for c in reader.connections} == TOPICS
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/track/settlement":
                last_settlement = msg
    assert last_settlement is not None and last_settlement.load_cycles == 150_000
    report = json.loads((SAMPLE.parent / "sample_prediction_report" / "prediction.json").read_text())
    assert report["load_cycles"] == 150_000
    assert abs(max(last_settlement.settlement_m) - report["max_settlement_m"]) <= 1e-12


def test_info_on_the_sample(capsys):
    from track_twin.cli import main

    assert main(["info", str(SAMPLE), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {t["name"] for t in out["topics"]} == TOPICS
    assert out["key_results"]["settlement"]["load_cycles"] == 150_000


def test_sample_stamps_follow_their_geometry():
    """The sample was recorded with the current stamping: what is derived from a geometry
    (passage, response, quality) carries its stamp (docs/ros.md, Time and stamps)."""
    from track_twin.bag import BagReader

    def ns(m):
        return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec

    with BagReader(SAMPLE) as r:
        geo = {g.iteration: ns(g) for g in (m.decode() for m in r.messages("/track/geometry"))}
        derived = [m.decode() for t in ("/train/passage", "/track/response", "/track/quality") for m in r.messages(t)]
    assert sorted(geo) == [0, 1, 2, 3] and len(derived) == 12
    assert all(ns(m) == geo[m.iteration] for m in derived)
