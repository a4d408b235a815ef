"""``track-twin replay BAG --ros --live``: a Foxglove client (the independent one of
``fgclient.py``) sees the measured topics, the predictions and the residuals while the graph
plays them, and decodes a residual array from the advertised schema.  Bounded: 60 s."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fgclient import FoxgloveClient
from track_twin.bag.measured import read_measured_bag, write_measured_bag
from track_twin.field.traffic import TrainEvents

pytestmark = pytest.mark.ros
pytest.importorskip("foxglove")

ROOT = Path(__file__).resolve().parents[2]
RUN = ROOT / "bags" / "field_synthetic"
YEAR_S = 365 * 86400.0


def _thin_run(path: Path) -> Path:
    """The committed run with every 50th train (4 surveys, 4 passages kept)."""
    run = read_measured_bag(RUN)
    ev = run.events.events
    keep = set(range(0, len(ev), 50))
    for p in run.sensors.passages:
        keep.add(min(range(len(ev)), key=lambda i: abs(ev[i].time.timestamp() - p.start.timestamp())))
    write_measured_bag(path, surveys=run.surveys, sensors=run.sensors,
                       events=TrainEvents(tuple(ev[i] for i in sorted(keep)), run.events.detector_chainage_m))
    return path


def test_replay_graph_served_live(ros_procs, tmp_path, ports):
    ws_port, _ = ports
    bag = _thin_run(tmp_path / "run")
    out = tmp_path / "out"
    proc = ros_procs.start("-m", "track_twin", "replay", str(bag), "--ros", "--live", "--port", str(ws_port),
                           "--http-port", "-1", "--rate", repr(YEAR_S / 12.0), "--no-figures", "--json",
                           "--out", str(out), name="replay")
    ros_procs.wait_for(proc, "playing the measured run", 45)
    topics = ["/replay/residuals", "/field/train_events", "/replay/sensors"]
    with FoxgloveClient(f"ws://127.0.0.1:{ws_port}") as c:
        c.wait_channels([*topics, "/field/survey", "/replay/survey"], 10)
        c.subscribe(topics)
        c.wait_until(lambda: c.received("/replay/residuals") and c.received("/field/train_events"), 20)
        arr = c.decode("/replay/residuals", c.received("/replay/residuals")[0][1])
        assert arr.status and arr.status[0].name.startswith("comparison: ")
        assert {kv.key for kv in arr.status[0].values} & {"rms_error", "d1_correlation"}
    proc.wait(timeout=30)
    stdout, stderr = ros_procs.output(proc)
    assert proc.returncode == 0, stderr[-3000:]
    assert json.loads(stdout)["graph"]["residuals_match"] is True
