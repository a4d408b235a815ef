"""Test helper process: publishes twin messages for the recorder tests.

    python tests/nodes/publisher.py COUNT [--subscribers TOPIC=N ...] [--period S] [--extra TOPIC]

Publishes one latched ``track/geometry`` first, then COUNT ``track/settlement`` +
``train/passage`` messages (and COUNT ``std_msgs/String`` on ``--extra``), each once the
recorder's subscriptions are matched; prints ``published <n>`` after each round and ``done``.
Exits after ``--linger`` seconds so latched state stays available for late joiners.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile

from track_twin.nodes.topics import qos_profile, spec


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("count", type=int)
    ap.add_argument("--period", type=float, default=0.0)
    ap.add_argument("--extra", default="")
    ap.add_argument("--linger", type=float, default=0.5)
    ap.add_argument("--timeout", type=float, default=15.0)
    ap.add_argument("--subscribers", action="append", default=[], metavar="TOPIC=N",
                    help="subscriptions TOPIC must have before publishing (default 1 on every topic)")
    a = ap.parse_args()
    rclpy.init()
    from std_msgs.msg import String
    from track_twin_msgs.msg import SettlementState, TrackGeometry, TrainPassage

    node = Node("test_publisher")
    pubs = {
        "geo": node.create_publisher(TrackGeometry, "track/geometry", qos_profile(spec("track/geometry"))),
        "set": node.create_publisher(SettlementState, "track/settlement", qos_profile(spec("track/settlement"))),
        "pas": node.create_publisher(TrainPassage, "train/passage", qos_profile(spec("train/passage"))),
    }
    if a.extra:
        pubs["extra"] = node.create_publisher(String, a.extra, QoSProfile(depth=10))
    geo = TrackGeometry(iteration=0, x_m=[0.0, 0.6], level_m=[0.0, -1e-3], sleeper_x_m=[0.0, 0.6], settlement_m=[0.0, 0.0])
    pubs["geo"].publish(geo)  # latched: the recorder gets it even though it subscribes later
    deadline = time.monotonic() + a.timeout
    live = [p for k, p in pubs.items() if k != "geo"]
    need = {t.lstrip("/"): int(n) for t, n in (x.split("=") for x in a.subscribers)}
    while any(p.get_subscription_count() < need.get(p.topic_name.lstrip("/"), 1) for p in live):
        if time.monotonic() > deadline:
            print("no subscriber", flush=True)
            return 2
        rclpy.spin_once(node, timeout_sec=0.05)
    for i in range(a.count):
        s = SettlementState(iteration=i + 1, load_cycles=1000.0 * (i + 1), delta_cycles=1000.0,
                            sleeper_x_m=[0.0, 0.6], settlement_m=[1e-4 * (i + 1), 2e-4 * (i + 1)],
                            settlement_max_m=2e-4 * (i + 1), settlement_mean_m=1.5e-4 * (i + 1))
        s.header.stamp = node.get_clock().now().to_msg()
        pubs["set"].publish(s)
        pubs["pas"].publish(TrainPassage(iteration=i + 1, vehicle="quarter-bogie", speed_m_s=100.0))
        if a.extra:
            pubs["extra"].publish(String(data=f"extra {i}"))
        print(f"published {i + 1}", flush=True)
        if a.period:
            time.sleep(a.period)
    print("done", flush=True)
    end = time.monotonic() + a.linger
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
