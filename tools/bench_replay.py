#!/usr/bin/env python3
"""Benchmark of ``track-twin replay``: a year of measured traffic (the committed synthetic run:
100 S103 trains a day, 290-310 km/h, 36 500 trains, 1 168 000 load cycles, 4 surveys, 4 recorded
passages) replayed against the truth, the output bag written; prints JSON.

Target: <= 60 s wall on the project's 2-core machine (``ratio_to_target`` < 1 passes).
Run from the repository root: ``python tools/bench_replay.py``.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_S = 60.0


def main() -> int:
    import yaml

    from track_twin.bag.measured import read_measured_bag
    from track_twin.bag.replay_record import ReplayRecorder
    from track_twin.scenario.replay import REQUIRED_TOPICS, model_from_truth, replay

    bag = ROOT / "bags" / "field_synthetic"
    t0 = time.perf_counter()
    truth = yaml.safe_load((bag / "truth.yaml").read_text())
    model = model_from_truth(truth)
    t_model = time.perf_counter()
    run = read_measured_bag(bag, require=REQUIRED_TOPICS)
    t_read = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        with ReplayRecorder(bag, Path(d) / "bag") as rec:
            result = replay(run, model, on_record=rec.record)
            rec.finish()
        t_replay = time.perf_counter()
        messages = sum(rec.counts.values())
    wall = t_replay - t0
    print(json.dumps({
        "case": "replay_year", "trains": len(run.events), "load_cycles": int(result.cycles),
        "surveys": len(result.surveys), "sensor_passages": len(result.passages), "blocks": len(result.blocks),
        "messages_written": messages, "wall_s": round(wall, 3), "model_s": round(t_model - t0, 3),
        "read_bag_s": round(t_read - t_model, 3), "replay_and_write_s": round(t_replay - t_read, 3),
        "target_s": TARGET_S, "ratio_to_target": round(wall / TARGET_S, 4),
    }, indent=2))
    return 0 if wall <= TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
