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


def test_sample_physics_recomputed_offline():
    """The sample's increments recomputed here, in one process, from config/sample.yaml: the
    prediction engine (``build_prediction(...).run()``) against what the ROS graph recorded —
    N and ΔN of every increment, settlement per sleeper of every geometry, the Guérin d per
    sleeper of every response.  Both run the same core code on the same inputs, so they agree
    to round-off (measured: equal to the last bit); 1e-12 relative leaves room for a different
    summation order and nothing else — a change of the physics (law, passage, profile,
    ΔN choice) moves these numbers by far more and fails this test."""
    import numpy as np

    from track_twin.nodes.run_report import read_run
    from track_twin.scenario.config import load_config
    from track_twin.scenario.prediction import build_prediction

    config = Path(__file__).resolve().parents[2] / "config" / "sample.yaml"
    offline = build_prediction(load_config(config)).run()
    bag = read_run(SAMPLE)
    assert [r.index for r in offline.records] == sorted(bag.geometry) == [0, 1, 2, 3]
    for rec in offline.records:
        geo = bag.geometry[rec.index]
        assert float(geo.load_cycles) == pytest.approx(rec.load_cycles, rel=1e-12, abs=0.0)
        nxt = bag.settlement.get(rec.index + 1)
        assert (0.0 if nxt is None else float(nxt.delta_cycles)) == pytest.approx(rec.delta_cycles, rel=1e-12)
        tau = np.asarray(geo.settlement_m, dtype=float)
        np.testing.assert_allclose(tau, rec.tau_m, rtol=1e-12, atol=1e-12 * max(float(np.max(rec.tau_m)), 1e-30))
        responses = bag.responses.get(rec.index, {})
        assert len(responses) == len(offline.records[0].deflection_m)
        for comp, msg in responses.items():
            d = np.asarray(msg.sleeper_deflection_max_m, dtype=float)
            np.testing.assert_allclose(d, rec.deflection_m[comp], rtol=1e-12)
    assert offline.records[-1].max_settlement_m > 5e-4  # the sample settles (0.76 mm): not a trivial run
