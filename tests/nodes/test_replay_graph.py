"""``track-twin replay BAG --ros`` end to end, as separate processes in an isolated graph: the
recorded bag holds the measured topics and the predictions side by side, the residuals the
comparison node computed live are the engine's, and Ctrl-C keeps what was recorded.

The measured run is the committed synthetic one with its traffic thinned (every 25th train and
the train of each recorded passage: 4 surveys, 4 passages, ~1 500 trains), so that the graph
plays it in a few seconds and the recorder keeps every message.  Bounded: 60 s per test.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from track_twin.bag.measured import read_measured_bag, write_measured_bag
from track_twin.field.traffic import TrainEvents

ROOT = Path(__file__).resolve().parents[2]
RUN = ROOT / "bags" / "field_synthetic"
YEAR_S = 365 * 86400.0


@pytest.fixture(scope="module")
def thin_run(tmp_path_factory):
    run = read_measured_bag(RUN)
    events = run.events.events
    ts = [e.time.timestamp() for e in events]
    keep = set(range(0, len(events), 25))
    for p in run.sensors.passages:  # the train of each passage (the nearest one)
        keep.add(min(range(len(events)), key=lambda i: abs(ts[i] - p.start.timestamp())))
    thin = TrainEvents(tuple(events[i] for i in sorted(keep)), run.events.detector_chainage_m)
    bag = tmp_path_factory.mktemp("thin") / "run"
    counts = write_measured_bag(bag, surveys=run.surveys, sensors=run.sensors, events=thin)
    return bag, counts


def _cli(ros_procs, *args, name):
    return subprocess.Popen([sys.executable, "-m", "track_twin", "replay", *args], env=ros_procs.env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, cwd=ros_procs.tmp_path, start_new_session=True)


def _topics(bag):
    from track_twin.bag.reader import BagReader

    with BagReader(bag) as r:
        return {n: t.message_count for n, t in r.topics.items()}


@pytest.mark.ros
def test_replay_through_the_graph(ros_procs, thin_run, tmp_path):
    bag, counts = thin_run
    out = tmp_path / "out"
    # the year in ~5 s of playback: ~300 messages/s
    proc = _cli(ros_procs, str(bag), "--ros", "--rate", repr(YEAR_S / 5.0), "--no-figures", "--json",
                "--out", str(out), name="replay")
    try:
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, stderr[-3000:]
    rep = json.loads(stdout)
    got = _topics(out / "bag")
    # measured topics and predictions side by side in the graph's bag, every measured message in
    for topic, n in counts.items():
        assert got[topic] == n, (topic, got.get(topic), n)
    assert got["/replay/sensors"] == 4 and got["/replay/survey"] == 4 and got["/replay/geometry"] == len(rep["blocks"])
    # the residuals the comparison node computed live: one per passage and per survey, equal to
    # the engine's (relative 1e-12: the same arrays through the same functions; the tolerance
    # only spares the text form of the key/values)
    assert got["/replay/residuals"] == 8
    assert rep["graph"]["residuals_match"] is True and rep["graph"]["code"] == 0
    assert not rep["graph"]["notes"], rep["graph"]["notes"]
    from track_twin.bag.reader import BagReader

    with BagReader(out / "bag") as r:
        names = [st.name for m in r.messages(["/replay/residuals"]) for st in m.decode().status]
        engine = {float(kv.value) for m in BagReader(out / "predictions").messages(["/replay/comparison"])
                  for st in m.decode().status for kv in st.values if kv.key == "rms_error"}
        graph = {float(kv.value) for m in r.messages(["/replay/residuals"]) for st in m.decode().status
                 for kv in st.values if kv.key == "rms_error"}
    assert sum(n.startswith("comparison: passage") for n in names) == 4 * 5  # 4 passages x 5 sensors
    assert graph == engine and len(graph) == 20


@pytest.mark.ros
def test_replay_graph_ctrl_c_keeps_the_recording(ros_procs, thin_run, tmp_path):
    bag, counts = thin_run
    out = tmp_path / "out"
    proc = _cli(ros_procs, str(bag), "--ros", "--rate", repr(YEAR_S / 30.0), "--no-figures",
                "--out", str(out), name="replay")
    try:
        t0 = time.monotonic()
        for line in proc.stderr:
            if "playing the measured run" in line:
                break
            assert time.monotonic() - t0 < 40, "the graph did not start playing"
        time.sleep(3.0)  # ~10 % of the year played
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err[-3000:]
    assert (out / "bag" / "metadata.yaml").is_file()  # closed cleanly by the recorder
    got = _topics(out / "bag")
    assert 0 < got["/field/train_events"] < counts["/field/train_events"]
    assert got["/field/survey"] >= 1  # the first survey is at the run's start
    rep = json.loads((out / "replay.json").read_text())
    assert rep["complete"] is False and rep["graph"]["code"] == 130


@pytest.mark.parametrize("args,says", [(("--rate", "1000"), "--rate and --live need --ros"),
                                       (("--live",), "--rate and --live need --ros"),
                                       (("--ros", "--rate", "0"), "--rate must be > 0")])
def test_replay_ros_flags_refused_in_one_line(tmp_path, args, says):
    out = subprocess.run([sys.executable, "-m", "track_twin", "replay", str(RUN), *args, "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=60, cwd=tmp_path, stdin=subprocess.DEVNULL)
    assert out.returncode == 1 and says in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert not (tmp_path / "o").exists()
