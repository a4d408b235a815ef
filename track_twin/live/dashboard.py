"""The web dashboard: the JSON state its page draws, and the HTTP server of the page.

The page (``web/index.html``: HTML + JavaScript, no build step, nothing fetched from elsewhere)
is served by the live bridge's process and connects to the bridge's Foxglove WebSocket server.
It subscribes to one channel, :data:`DASHBOARD_TOPIC`, JSON-encoded: one message per update
holding exactly what the page draws.  Why JSON and not the ``cdr`` twin topics: the page then
needs no CDR decoder and no copy of the message definitions (a second implementation to keep in
step with ``msg_defs/``); the bridge builds this state only while a client is subscribed to it,
from three small latched topics, so it costs nothing otherwise.  Foxglove shows the channel too
(Raw Messages panel).

Units as everywhere: SI in the JSON (m, cycles); the page prints mm.
"""

from __future__ import annotations

import math
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

import numpy as np

__all__ = ["DASHBOARD_SCHEMA", "DASHBOARD_TOPIC", "DashboardServer", "DashboardState", "page_html"]

#: The JSON channel the dashboard page subscribes to.
DASHBOARD_TOPIC = "/live/dashboard"
#: JSON schema of its messages (advertised with the channel).
DASHBOARD_SCHEMA: dict[str, Any] = {
    "title": "track_twin.live.Dashboard",
    "type": "object",
    "properties": {
        "iteration": {"type": "integer", "description": "settlement-loop iteration of the geometry"},
        "load_cycles": {"type": "number", "description": "load cycles N [cycles]"},
        "x_m": {"type": "array", "items": {"type": "number"}, "description": "profile abscissae [m]"},
        "level_m": {"type": "array", "items": {"type": "number"}, "description": "rail-top level [m], up"},
        "sleeper_x_m": {"type": "array", "items": {"type": "number"}},
        "settlement_m": {"type": "array", "items": {"type": "number"}, "description": "[m], down"},
        "settlement_max_m": {"type": "number"},
        "settlement_mean_m": {"type": "number"},
        "quality": {"type": ["object", "null"]},
        "history": {"type": "array", "description": "[load_cycles, d1_max_m] per evaluated geometry"},
        "stop": {"type": "boolean"},
        "stop_reason": {"type": "string"},
    },
}
#: Most profile points sent per update (a measured profile may be long; the page is ~1000 px wide).
MAX_POINTS = 2000


def _finite_or_none(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _decimated(x: np.ndarray, *ys: np.ndarray) -> list[list[float]]:
    step = max(1, int(math.ceil(x.size / MAX_POINTS)))
    idx = np.arange(0, x.size, step)
    if idx.size and idx[-1] != x.size - 1:
        idx = np.append(idx, x.size - 1)
    return [np.round(a[idx], 9).tolist() for a in (x, *ys)]


class DashboardState:
    """The dashboard's state, updated from the twin's messages (rclpy message objects)."""

    def __init__(self) -> None:
        self._geometry: dict[str, Any] | None = None
        self._settlement: dict[str, Any] | None = None
        self._quality: dict[str, Any] | None = None
        self._history: dict[int, tuple[float, float]] = {}
        self.updates = 0

    def on_geometry(self, msg: Any) -> None:
        x = np.asarray(msg.x_m, dtype=float)
        z = np.asarray(msg.level_m, dtype=float)
        xs, zs = _decimated(x, z)
        self._geometry = {
            "iteration": int(msg.iteration), "load_cycles": float(msg.load_cycles), "x_m": xs, "level_m": zs,
            "sleeper_x_m": np.asarray(msg.sleeper_x_m, dtype=float).tolist(),
            "settlement_m": np.asarray(msg.settlement_m, dtype=float).tolist(),
        }
        self.updates += 1

    def on_settlement(self, msg: Any) -> None:
        self._settlement = {
            "iteration": int(msg.iteration), "load_cycles": float(msg.load_cycles),
            "settlement_max_m": float(msg.settlement_max_m), "settlement_mean_m": float(msg.settlement_mean_m),
            "stop": bool(msg.stop), "stop_reason": str(msg.stop_reason),
        }
        self.updates += 1

    def on_quality(self, msg: Any) -> None:
        self._quality = {
            "iteration": int(msg.iteration), "load_cycles": float(msg.load_cycles),
            "quality_class": str(msg.quality_class), "verdict": int(msg.verdict), "message": str(msg.message),
            "d1_max_m": float(msg.d1_max_m), "d1_max_x_m": float(msg.d1_max_x_m), "sd_max_m": float(msg.sd_max_m),
            "segment_start_m": [float(v) for v in msg.segment_start_m],
            "segment_sd_m": [float(v) for v in msg.segment_sd_m],
            "segment_verdict": [int(v) for v in bytes(msg.segment_verdict)] if isinstance(msg.segment_verdict, (bytes, bytearray))
            else [int(v) for v in msg.segment_verdict],
            "alert_limit_m": float(msg.alert_limit_m), "intervention_limit_m": float(msg.intervention_limit_m),
            "immediate_action_limit_m": float(msg.immediate_action_limit_m),
            "sd_alert_limit_m": float(msg.sd_alert_limit_m),
            "d1_trend_m_per_cycle": _finite_or_none(msg.d1_trend_m_per_cycle),
            "cycles_to_alert_limit": _finite_or_none(msg.cycles_to_alert_limit),
            "cycles_to_intervention_limit": _finite_or_none(msg.cycles_to_intervention_limit),
            "date_alert_limit": str(msg.date_alert_limit), "date_intervention_limit": str(msg.date_intervention_limit),
            "speed_row": str(msg.speed_row),
        }
        self._history[int(msg.iteration)] = (float(msg.load_cycles), float(msg.d1_max_m))
        self.updates += 1

    @property
    def ready(self) -> bool:
        """Whether there is anything to draw (a geometry)."""
        return self._geometry is not None

    def snapshot(self) -> dict[str, Any]:
        """The JSON-able state the page draws (see :data:`DASHBOARD_SCHEMA`)."""
        g = self._geometry or {"iteration": 0, "load_cycles": 0.0, "x_m": [], "level_m": [], "sleeper_x_m": [],
                               "settlement_m": []}
        s = self._settlement or {}
        settlement = np.asarray(g["settlement_m"], dtype=float)
        out = dict(g)
        # the newest of geometry and settlement says where the loop is
        if s and s["iteration"] >= g["iteration"]:
            out["iteration"], out["load_cycles"] = s["iteration"], s["load_cycles"]
        out["settlement_max_m"] = s.get("settlement_max_m", float(settlement.max()) if settlement.size else 0.0)
        out["settlement_mean_m"] = s.get("settlement_mean_m", float(settlement.mean()) if settlement.size else 0.0)
        out["stop"] = bool(s.get("stop", False))
        out["stop_reason"] = s.get("stop_reason", "")
        out["geometry_iteration"] = g["iteration"]
        out["quality"] = self._quality
        out["history"] = [list(self._history[k]) for k in sorted(self._history)]
        return out


def page_html(ws_port: int) -> bytes:
    """The dashboard page, pointed at the bridge's WebSocket port."""
    text = resources.files(__package__).joinpath("web/index.html").read_text(encoding="utf-8")
    return text.replace("__WS_PORT__", str(int(ws_port))).encode("utf-8")


class DashboardServer:
    """The page over HTTP on ``host:port`` (``port`` 0: any free port), in a daemon thread."""

    def __init__(self, host: str, port: int, ws_port: int):
        page = page_html(ws_port)

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 - http.server API
                if self.path.split("?", 1)[0] not in ("/", "/index.html"):
                    self.send_error(404, "the dashboard is at /")
                    return
                self.send_response(200)
                self.send_header("Content-Type", "text/html; charset=utf-8")
                self.send_header("Content-Length", str(len(page)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(page)

            def log_message(self, *args: Any) -> None:  # quiet: the node logs what matters
                return

        self._httpd = ThreadingHTTPServer((host, port), Handler)
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="dashboard-http", daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        return int(self._httpd.server_address[1])

    def stop(self) -> None:
        self._httpd.shutdown()
        self._httpd.server_close()
