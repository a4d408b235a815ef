#!/usr/bin/env python3
"""Benchmark: `track-twin run` (the ROS graph) against the in-process prediction, as JSON.

    .venv/bin/python tools/bench_run.py [--config config/paper.yaml] [--repeat 3]

For each repeat (interleaved, so that all three see the same machine load):

* ``predict``: the command ``track-twin predict --config ... --quiet`` — wall time of the process;
* ``engine``: a fresh process running ``build_prediction(cfg).run()`` (what ``track-twin
  predict`` computes, without the command line) — wall time and the loop alone;
* ``run``: ``track-twin run --config ... --json`` into a temporary bag — wall time of the whole
  command and its own split (validation, start-up until the graph is connected, loop, shutdown,
  report).

Target: run wall ≤ 2 × predict wall + 5 s, on the medians.  Prints one JSON object on
stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable

PREDICT = """
import sys, time, json
t0 = time.perf_counter()
from track_twin.scenario.config import load_config
from track_twin.scenario.prediction import build_prediction
setup = build_prediction(load_config(sys.argv[1]))
t1 = time.perf_counter()
r = setup.run()
t2 = time.perf_counter()
print(json.dumps({"loop_s": t2 - t1, "load_cycles": r.load_cycles, "passages": r.passages,
                  "max_settlement_m": r.max_settlement_m, "stop_reason": r.stop_reason}))
"""


def _predict_cli(config: str) -> dict:
    t0 = time.perf_counter()
    subprocess.run([str(Path(PY).with_name("track-twin")), "predict", "--config", config, "--quiet"],
                   capture_output=True, text=True, check=True, cwd=ROOT)
    return {"wall_s": time.perf_counter() - t0}


def _engine(config: str) -> dict:
    t0 = time.perf_counter()
    out = subprocess.run([PY, "-c", PREDICT, config], capture_output=True, text=True, check=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, **json.loads(out.stdout)}


def _run(config: str, tmp: Path, k: int) -> dict:
    bag = tmp / f"bench_{k}"
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    t0 = time.perf_counter()
    out = subprocess.run([str(Path(PY).with_name("track-twin")), "run", "--config", config, "--bag", str(bag), "--json"],
                         capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"track-twin run failed ({out.returncode}):\n{out.stderr}")
    s = json.loads(out.stdout)
    return {"wall_s": wall, **{k: v for k, v in s["timings_s"].items()}, "load_cycles": s["load_cycles"],
            "passages": s["passages"], "max_settlement_m": s["max_settlement_m"], "stop_reason": s["stop_reason"]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "config" / "paper.yaml"))
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    predict, engine, run = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(a.repeat):
            predict.append(_predict_cli(a.config))
            engine.append(_engine(a.config))
            run.append(_run(a.config, Path(tmp), k))
    med = lambda rows, key: statistics.median(r[key] for r in rows)  # noqa: E731
    p_wall, r_wall = med(predict, "wall_s"), med(run, "wall_s")
    split = ("validate_s", "startup_s", "loop_s", "shutdown_s", "report_s")
    out = {
        "config": a.config,
        "cpus": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
        "predict": {"wall_s": p_wall, "runs": predict},
        "engine": {"wall_s": med(engine, "wall_s"), "loop_s": med(engine, "loop_s"), "runs": engine},
        "run": {"wall_s": r_wall, **{k: med(run, k) for k in split}, "runs": run},
        "same_result": all(abs(r["max_settlement_m"] - e["max_settlement_m"]) <= 1e-9 * e["max_settlement_m"]
                           and r["load_cycles"] == e["load_cycles"] for r, e in zip(run, engine)),
        "target_s": 2 * p_wall + 5.0,
        "ratio_run_over_predict": r_wall / p_wall,
        "within_target": r_wall <= 2 * p_wall + 5.0,
        "loop_ratio_run_over_engine": med(run, "loop_s") / med(engine, "loop_s"),
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
