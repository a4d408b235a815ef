"""``track-twin watch``: the view's model, plain lines off a terminal, and curses in tmux.

The tmux test runs the view in a detached tmux session (its own server socket) against a live
run on the same isolated domain and reads the screen with ``capture-pane``.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time
import uuid
from types import SimpleNamespace

import pytest
import yaml

from track_twin.live.watch import WatchModel

LIVE_RUN = {"prediction": {"n_max": 5.0e5, "traffic_rate": 50000.0, "start_date": "2030-01-01"}}


def _status(name: str, level: int, message: str):
    return SimpleNamespace(name=name, level=bytes([level]), message=message, values=[])


def _settlement(it: int, stop: bool = False):
    return SimpleNamespace(iteration=it, load_cycles=5e4 * it, delta_cycles=5e4, settlement_max_m=2.5e-4 * it,
                           settlement_mean_m=5e-5 * it, stop=stop, stop_reason="n_max" if stop else "",
                           sleeper_x_m=[0.0, 450.0])


def _quality(it: int, verdicts: bytes):
    return SimpleNamespace(iteration=it, load_cycles=5e4 * it, quality_class="alert", d1_max_m=7.9e-3, d1_max_x_m=11.5,
                           alert_limit_m=6e-3, intervention_limit_m=8e-3, segment_start_m=[0.0, 200.0, 400.0],
                           segment_verdict=verdicts, cycles_to_intervention_limit=1.25e6,
                           date_intervention_limit="2098-06-30", cycles_to_alert_limit=0.0, date_alert_limit="2030-01-01")


def test_model_health_rates_bar_and_warnings():
    m = WatchModel(domain_id=8, rate_window_s=2.0)
    t0 = 100.0
    m.on_diagnostics(SimpleNamespace(status=[_status("train_passage: passage", 0, "ok")]), t0)
    m.on_diagnostics(SimpleNamespace(status=[_status("recorder: bag", 0, "recording")]), t0)
    m.on_diagnostics(SimpleNamespace(status=[_status("train_passage: passage", 1, "contact lost")]), t0 + 1)
    m.on_diagnostics(SimpleNamespace(status=[_status("train_passage: passage", 1, "contact lost, 2 ms")]), t0 + 1.5)
    for k in range(10):
        m.on_message("/vehicle/state", t0 + 0.5 + 0.15 * k)
    m.on_log(SimpleNamespace(level=30, name="recorder", msg="not recording /x: has 2 types"))
    m.on_log(SimpleNamespace(level=20, name="recorder", msg="info is not a warning"))
    # one warning per change of level, not per re-report
    assert list(m.warnings) == ["WARN train_passage: passage: contact lost",
                                "WARN [recorder] not recording /x: has 2 types"]
    assert m.rates(t0 + 2.0)["/vehicle/state"] == pytest.approx(10 / 2.0)
    assert m.rates(t0 + 10.0)["/vehicle/state"] == 0.0
    health = {n: (state, level) for n, state, level, _ in m.health(t0 + 2.0)}
    assert health == {"train_passage": ("WARN", 1), "recorder": ("OK", 0)}
    assert m.health(t0 + 4.0)[0][1].startswith("STALE")  # recorder silent for 4 s > 3 s
    m.on_settlement(_settlement(3))
    m.on_quality(_quality(3, b"\x00\x01\x02"))
    bar = m.segment_bar(70)
    cells = [(n, c) for _, n, c in bar.runs]
    # 58 cells for 450 m: 200, 200 and 50 m segments get 25.8, 25.8 and 6.4 cells
    assert cells == [(26, 0), (26, 1), (6, 2)]
    assert "alert" in bar.text and "interv" in bar.text
    text = "\n".join(li.text for li in m.lines(100, t0 + 2.0))
    assert "iteration 3   N = 150,000 cycles" in text and "max 0.750 mm" in text
    assert "to IL       N = 1,250,000 (2098-06-30)" in text
    assert not m.finished()
    assert m.plain_events()[-1].startswith("iteration 3: N = 150,000 cycles, settlement max 0.750 mm mean 0.150 mm, "
                                           "quality alert (D1 max 7.900 mm), IL N = 1,250,000 (2098-06-30)")
    # plain lines: one per iteration, once its quality is in (whatever the arrival order)
    m.on_settlement(_settlement(4))
    assert [e for e in m.plain_events() if e.startswith("iteration")] == []  # quality 4 still to come
    m.on_settlement(_settlement(5, stop=True))  # ... and it never came: 4 is printed without it
    assert m.plain_events() == ["iteration 4: N = 200,000 cycles, settlement max 1.000 mm mean 0.200 mm"]
    m.on_quality(_quality(5, b"\x01\x01\x01"))
    assert m.finished()
    events = m.plain_events()
    assert len(events) == 1 and events[0].startswith("iteration 5: N = 250,000") and events[0].endswith("stopped: n_max")
    assert m.plain_events() == []  # each event once


def _cli(*args, env=None, timeout=30):
    return subprocess.run([sys.executable, "-m", "track_twin", *args], capture_output=True, text=True, timeout=timeout,
                          env=env)


def test_watch_bad_input_is_one_line(ros_procs):
    out = _cli("watch", "--domain", "300", env=ros_procs.env)
    assert out.returncode == 1 and out.stderr == "track-twin watch: error: `--domain` must be 0-232, got 300\n"
    out = _cli("watch", "--refresh", "0", env=ros_procs.env)
    assert out.returncode == 1 and out.stderr.count("\n") == 1


@pytest.mark.ros
def test_watch_plain_lines_follow_a_run_to_its_end(ros_procs, tmp_path):
    cfg = tmp_path / "live.yaml"
    cfg.write_text(yaml.safe_dump({"prediction": {"n_max": 1.5e5}}))
    watcher = ros_procs.start("-m", "track_twin", "watch", "--duration", "90", name="watch")  # ROS_DOMAIN_ID of env
    ros_procs.wait_for(watcher, "track-twin watch: watching ROS_DOMAIN_ID=" + ros_procs.env["ROS_DOMAIN_ID"], 30, "out")
    run = ros_procs.start("-m", "track_twin", "run", "--config", str(cfg), "--bag", str(tmp_path / "bag"), name="run")
    assert run.wait(timeout=90) == 0, ros_procs.output(run)
    assert watcher.wait(timeout=30) == 0
    out = ros_procs.output(watcher)[0]
    its = [int(m) for m in re.findall(r"^iteration (\d+): N = ", out, re.M)]
    assert its == [1, 2, 3] and out.rstrip().endswith("the loop has finished"), out


@pytest.mark.ros
@pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")
def test_watch_in_tmux_shows_the_iteration_advancing(ros_procs, tmp_path):
    sock = f"tt_watch_{uuid.uuid4().hex[:8]}"
    tmux = ["tmux", "-L", sock]
    cfg = tmp_path / "live.yaml"
    cfg.write_text(yaml.safe_dump(LIVE_RUN))
    subprocess.run([*tmux, "new-session", "-d", "-s", "w", "-x", "110", "-y", "40", "-c", str(tmp_path),
                    sys.executable, "-m", "track_twin", "watch", "--refresh", "0.1"], env=ros_procs.env, check=True,
                   timeout=10)

    def screen() -> str:
        return subprocess.run([*tmux, "capture-pane", "-p", "-t", "w"], capture_output=True, text=True, timeout=10).stdout

    try:
        end = time.monotonic() + 20
        while "waiting for a twin" not in screen():
            assert time.monotonic() < end, screen()
            time.sleep(0.1)
        run = ros_procs.start("-m", "track_twin", "run", "--config", str(cfg), "--bag", str(tmp_path / "bag"), name="run")
        seen: list[int] = []
        last = ""
        end = time.monotonic() + 90  # bound: the 10-increment run takes a few seconds
        while run.poll() is None or not seen or seen[-1] != 10:
            assert time.monotonic() < end, (seen, last, ros_procs.output(run))
            last = screen()
            m = re.search(r"^iteration (\d+)   N = ([\d,]+) cycles", last, re.M)
            if m and (not seen or int(m.group(1)) != seen[-1]):
                seen.append(int(m.group(1)))
                assert m.group(2) == f"{50000 * seen[-1]:,}"
            time.sleep(0.05)
        assert run.wait(timeout=30) == 0
        assert len(seen) >= 3 and seen == sorted(seen) and seen[-1] == 10, seen  # advancing, to the end
        assert "finished (n_max)" in last and "segments: " in last and "settlement_accumulator" in last
        assert re.search(r"^  /train/passage +\d+\.\d", last, re.M)
        subprocess.run([*tmux, "send-keys", "-t", "w", "q"], check=True, timeout=10)
        end = time.monotonic() + 10
        while subprocess.run([*tmux, "has-session", "-t", "w"], capture_output=True, timeout=10).returncode == 0:
            assert time.monotonic() < end, "q did not quit"
            time.sleep(0.1)
    finally:
        subprocess.run([*tmux, "kill-server"], capture_output=True, timeout=10)
