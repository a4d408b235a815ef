#!/usr/bin/env python3
"""What the live bridge costs a run: `track-twin run` with and without `--live` + a client.

    python tools/bench_live.py [--repeat 3] [--n-max 5e5]

Runs the same short scenario (the paper's case up to ``--n-max`` cycles, 50 000 per increment)
alternately without the bridge and with ``--live`` and a Foxglove WebSocket client subscribed
to every channel the bridge advertises (receiving everything, as Foxglove would), ``--repeat``
times each, in this one invocation so that both see the same machine load.  Prints JSON: the
wall times of each run (the command's own ``timings_s.command_s`` and the loop's ``loop_s``),
their medians, the ratios live / plain, and the messages the client received.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Client(threading.Thread):
    """Connects as soon as the bridge listens, subscribes to every advertised channel."""

    def __init__(self, port: int):
        super().__init__(daemon=True)
        self.port, self.messages, self.subscribed, self.stop = port, 0, 0, threading.Event()
        self.error: str | None = None

    def run(self) -> None:
        from websockets.exceptions import ConnectionClosed
        from websockets.sync.client import connect

        end = time.monotonic() + 60
        while not self.stop.is_set():
            try:
                with connect(f"ws://127.0.0.1:{self.port}", subprotocols=["foxglove.sdk.v1"], max_size=None,
                             open_timeout=2) as ws:
                    sub_id = 0
                    while not self.stop.is_set():
                        try:
                            frame = ws.recv(timeout=0.2)
                        except TimeoutError:
                            continue
                        if isinstance(frame, str):
                            m = json.loads(frame)
                            if m.get("op") == "advertise":
                                subs = []
                                for ch in m["channels"]:
                                    sub_id += 1
                                    subs.append({"id": sub_id, "channelId": ch["id"]})
                                ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                                self.subscribed += len(subs)
                        else:
                            self.messages += 1
                    return
            except (OSError, ConnectionClosed):
                if self.subscribed or time.monotonic() > end:
                    return  # the run has ended (or never served)
                time.sleep(0.05)
            except Exception as exc:  # noqa: BLE001 - reported in the JSON
                self.error = repr(exc)
                return


def _run(config: Path, work: Path, tag: str, live: bool) -> dict:
    bag = work / tag
    cmd = [sys.executable, "-m", "track_twin", "run", "--config", str(config), "--bag", str(bag), "--json"]
    client = None
    if live:
        port = _free_port()
        cmd += ["--live", "--port", str(port), "--http-port", "0"]
        client = _Client(port)
        client.start()
    env = dict(os.environ)
    env.pop("ROS_DOMAIN_ID", None)  # each run its own domain (from its pid)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    t0 = time.monotonic()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=work, timeout=600)
    wall = time.monotonic() - t0
    if client is not None:
        client.stop.set()
        client.join(timeout=5)
    if out.returncode != 0:
        raise SystemExit(f"bench_live: `{' '.join(cmd)}` failed:\n{out.stderr[-2000:]}")
    t = json.loads(out.stdout)["timings_s"]
    row = {"wall_s": round(wall, 3), "command_s": round(t["command_s"], 3), "loop_s": round(t["loop_s"], 3)}
    if client is not None:
        row.update(client_messages=client.messages, client_subscriptions=client.subscribed, client_error=client.error)
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n-max", type=float, default=5e5, help="cycles of the short scenario (default 5e5: 10 increments)")
    a = ap.parse_args()
    if a.repeat < 1 or a.n_max <= 0:
        raise SystemExit("bench_live: --repeat must be >= 1 and --n-max > 0")
    import yaml

    with tempfile.TemporaryDirectory(prefix="bench_live_") as tmp:
        work = Path(tmp)
        config = work / "short.yaml"
        config.write_text(yaml.safe_dump({"prediction": {"n_max": float(a.n_max)}}))
        plain, live = [], []
        for i in range(a.repeat):  # alternate, so both see the same drift of the machine's load
            plain.append(_run(config, work, f"plain{i}", live=False))
            live.append(_run(config, work, f"live{i}", live=True))

    def med(rows, key):
        return statistics.median(r[key] for r in rows)

    result = {
        "case": f"track-twin run, paper case to N = {a.n_max:,.0f} (50,000 cycles per increment)",
        "repeat": a.repeat, "plain": plain, "live_with_client": live,
        "median_command_s": {"plain": med(plain, "command_s"), "live": med(live, "command_s")},
        "median_loop_s": {"plain": med(plain, "loop_s"), "live": med(live, "loop_s")},
    }
    result["ratio_command"] = round(result["median_command_s"]["live"] / result["median_command_s"]["plain"], 3)
    result["ratio_loop"] = round(result["median_loop_s"]["live"] / result["median_loop_s"]["plain"], 3)
    result["within_10_percent"] = result["ratio_command"] <= 1.10
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
