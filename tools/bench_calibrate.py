#!/usr/bin/env python3
"""Benchmark of ``track-twin calibrate`` and ``track-twin forecast`` on the committed synthetic
run (bags/field_synthetic: a 90 m section, 4 surveys over a year, 1 168 000 load cycles); prints
JSON.

Targets: calibration <= 60 s, forecast <= 5 s wall on the project's 2-core machine (both through
the CLI, reading the bag and writing the outputs; ``ratio_to_target`` < 1 passes).
Run from the repository root: ``python tools/bench_calibrate.py``.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGETS_S = {"calibrate": 60.0, "forecast": 5.0}


def main() -> int:
    from track_twin.cli import main as cli

    bag = ROOT / "bags" / "field_synthetic"
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        steps = {"calibrate": ["calibrate", str(bag), "--out", f"{tmp}/cal", "--json"],
                 "forecast": ["forecast", f"{tmp}/cal", "--out", f"{tmp}/fc", "--json"]}
        for name, args in steps.items():
            buf = io.StringIO()
            t0 = time.perf_counter()
            with contextlib.redirect_stdout(buf):
                rc = cli(args)
            wall = time.perf_counter() - t0
            if rc != 0:
                print(json.dumps({"error": f"{name} exited {rc}"}))
                return 1
            res = json.loads(buf.getvalue())
            out[name] = {"wall_s": wall, "target_s": TARGETS_S[name], "ratio_to_target": wall / TARGETS_S[name]}
            if name == "calibrate":
                out[name].update({"surveys": len(res["surveys"]), "cycles": res["cycles"][-1],
                                  "n_params": res["diagnostic"]["n_params"], "converged": res["converged"],
                                  "alpha_median": res["alpha"]["median"], "beta_median": res["beta"]["median"]})
            else:
                out[name].update({"n_draws": res["n_draws"], "horizon_points": len(res["horizon"]["cycles"])})
    print(json.dumps(out, indent=2))
    return 0 if all(v["ratio_to_target"] < 1 for v in out.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
