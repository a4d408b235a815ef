"""The web dashboard: its JSON state, its page, and the page live in a real headless Chromium.

The browser test loads the page the bridge serves during a run and asserts on the DOM after
the loop's updates arrived over the WebSocket (values the page can only know from there), then
saves a screenshot (``DASHBOARD_SCREENSHOT=docs/img/dashboard.png`` to refresh the README's).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from cdp import Browser, chromium_path
from fgclient import free_port
from track_twin.live.dashboard import MAX_POINTS, DashboardState, page_html


def _quality(iteration: int, n: float, d1: float, trend: float = math.nan, cycles_il: float = math.nan):
    return SimpleNamespace(
        iteration=iteration, load_cycles=n, quality_class="alert", verdict=1, message="m", d1_max_m=d1,
        d1_max_x_m=11.5, sd_max_m=2.9e-3, segment_start_m=[0.0], segment_sd_m=[2.9e-3], segment_verdict=b"\x01",
        alert_limit_m=6e-3, intervention_limit_m=8e-3, immediate_action_limit_m=16e-3, sd_alert_limit_m=1.25e-3,
        d1_trend_m_per_cycle=trend, cycles_to_alert_limit=0.0, cycles_to_intervention_limit=cycles_il,
        date_alert_limit="2030-01-01", date_intervention_limit="", speed_row="230 < V <= 300 km/h")


def test_dashboard_state_snapshot():
    s = DashboardState()
    assert not s.ready
    x = np.linspace(0.0, 90.0, 9001)  # longer than MAX_POINTS: decimated, both ends kept
    s.on_geometry(SimpleNamespace(iteration=2, load_cycles=1e5, x_m=x, level_m=np.sin(x), sleeper_x_m=[0.0, 0.6],
                                  settlement_m=[1e-4, 3e-4]))
    s.on_quality(_quality(1, 5e4, 7.9e-3))
    s.on_quality(_quality(2, 1e5, 7.8e-3, trend=2e-9, cycles_il=1.1e6))
    s.on_quality(_quality(2, 1e5, 7.8e-3, trend=2e-9, cycles_il=1.1e6))  # same geometry again: one point
    s.on_settlement(SimpleNamespace(iteration=3, load_cycles=1.5e5, settlement_max_m=8e-4, settlement_mean_m=2e-4,
                                    stop=True, stop_reason="n_max"))
    snap = json.loads(json.dumps(s.snapshot(), allow_nan=False))
    assert s.ready and snap["iteration"] == 3 and snap["geometry_iteration"] == 2 and snap["load_cycles"] == 1.5e5
    assert len(snap["x_m"]) <= MAX_POINTS + 1 and snap["x_m"][0] == 0.0 and snap["x_m"][-1] == 90.0
    assert snap["level_m"][-1] == pytest.approx(math.sin(90.0))
    assert snap["history"] == [[5e4, 7.9e-3], [1e5, 7.8e-3]]
    assert snap["quality"]["segment_verdict"] == [1] and snap["quality"]["cycles_to_intervention_limit"] == 1.1e6
    assert snap["settlement_max_m"] == 8e-4 and snap["stop"] and snap["stop_reason"] == "n_max"
    # NaN (no trend yet) is null in the JSON, not an invalid token
    s.on_quality(_quality(3, 1.5e5, 7.7e-3))
    assert json.loads(json.dumps(s.snapshot(), allow_nan=False))["quality"]["cycles_to_intervention_limit"] is None


def test_page_is_self_contained():
    html = page_html(18765).decode()
    assert '":18765"' in html and "__WS_PORT__" not in html
    assert "foxglove.sdk.v1" in html and "/live/dashboard" in html
    # nothing fetched from elsewhere: no external scripts, styles, fonts or images
    for bad in ("<script src", "<link", "https://", "@import", "url("):
        assert bad not in html, bad


LIVE_RUN = {"prediction": {"n_max": 5.0e5, "traffic_rate": 50000.0, "start_date": "2030-01-01"}}


@pytest.mark.ros
@pytest.mark.skipif(chromium_path() is None, reason="chromium is not installed (make test installs it with apt-get as root)")
def test_dashboard_in_headless_chromium_shows_the_live_section(ros_procs, tmp_path, ports):
    ws_port, http_port = ports
    cfg = tmp_path / "live.yaml"
    cfg.write_text(yaml.safe_dump(LIVE_RUN))
    (tmp_path / "chrome").mkdir()
    browser = Browser(tmp_path / "chrome", free_port())  # started first: it takes a second or two
    try:
        run = ros_procs.start("-m", "track_twin", "run", "--config", str(cfg), "--bag", str(tmp_path / "bag"),
                              "--live", "--port", str(ws_port), "--http-port", str(http_port), "--json", name="run")
        log = tmp_path / "bag_report" / "logs" / "live_bridge.log"
        end = time.monotonic() + 60  # bound: the bridge is up within the graph's start-up
        while not (log.is_file() and "dashboard on http://127.0.0.1:" in log.read_text()):
            assert time.monotonic() < end and run.poll() is None, ros_procs.output(run)
            time.sleep(0.05)
        browser.navigate(f"http://127.0.0.1:{http_port}/")

        def text(id_: str) -> str:
            return browser.evaluate(f"(document.getElementById({id_!r}) || {{}}).textContent || ''")

        # follow the page to the loop's end; the picture (for the README) mid-run, while live
        shot = tmp_path / "dashboard.png"
        seen_iterations, seen_status = [], set()
        end = time.monotonic() + 90  # bound: the 10-increment run takes a few seconds
        while "loop finished" not in text("updated"):
            assert time.monotonic() < end, (text("status"), text("iteration"), text("updated"), ros_procs.output(run))
            it, status = text("iteration"), text("status")
            seen_status.add(status)
            if it.isdigit() and (not seen_iterations or seen_iterations[-1] != int(it)):
                seen_iterations.append(int(it))
                if int(it) >= 4 and status == "live" and not shot.exists():
                    browser.screenshot(shot)
            time.sleep(0.05)
        if not shot.exists():  # the page joined late (a loaded machine): the final state, still live
            browser.screenshot(shot)
        # it was connected, and it redrew as the loop advanced (not one state loaded once)
        assert "live" in seen_status and len(seen_iterations) >= 2 and seen_iterations == sorted(seen_iterations)
        # the last quality assessment follows the settlement that says the loop finished: give it
        # (bounded) time to reach the page before reading the drawing
        end = time.monotonic() + 20
        while browser.evaluate("document.querySelectorAll('#forecast-chart circle').length") < 11:
            assert time.monotonic() < end, "the page never drew the 11th D1 point"
            time.sleep(0.1)
        dom = browser.evaluate("""(() => ({
            segments: [...document.querySelectorAll('#profile-chart rect[data-class]')].map(r => r.dataset.class),
            level_points: (document.querySelector('#level-line').getAttribute('d').match(/[ML]/g) || []).length,
            settlement_points: (document.querySelector('#settlement-line').getAttribute('d').match(/[ML]/g) || []).length,
            history_dots: document.querySelectorAll('#forecast-chart circle').length,
            updates: +document.getElementById('updates').textContent }))()""")
        assert run.wait(timeout=60) == 0, ros_procs.output(run)
        summary = json.loads(ros_procs.output(run)[0])
        assert text("iteration") == str(summary["iterations"]) == "10"
        assert text("cycles") == f"{summary['load_cycles']:,.0f}"
        assert text("settlement-max") == f"{summary['max_settlement_m'] * 1e3:.3f} mm"
        assert text("settlement-mean") == f"{summary['mean_settlement_m'] * 1e3:.3f} mm"
        assert text("quality-class") == summary["quality_class"]
        assert text("d1-max") == f"{summary['final_d1_max_m'] * 1e3:.3f} mm"
        assert "n_max" in text("updated")
        assert dom["segments"] == [summary["quality_class"]]  # one 200 m segment on a 90 m section
        assert dom["level_points"] == 901 and dom["settlement_points"] == 151  # the profile (0.1 m); every sleeper (0.6 m)
        assert dom["history_dots"] == 11 and dom["updates"] >= 2  # a D1 point per geometry, N = 0 included
    finally:
        browser.close()
    png = shot.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    target = os.environ.get("DASHBOARD_SCREENSHOT")
    if target:
        shutil.copyfile(shot, Path(target))
