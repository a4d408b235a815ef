"""Bench of `track-twin line predict`: 2 workers against 1 on one line of >= 20 sections (same
run), cost per km of line on one core, and the arithmetic for a 1 000 km line on N workers.
Prints JSON.  Usage: python tools/bench_line.py [--sections 20] [--workers-list 8 64 512]"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from track_twin.core.irregularity import IrregularityConfig, generate  # noqa: E402
from track_twin.scenario.executors import PoolExecutor, SerialExecutor  # noqa: E402
from track_twin.scenario.line import sections_from_profile  # noqa: E402
from track_twin.scenario.line_run import run_line  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sections", type=int, default=20)
    ap.add_argument("--section-m", type=float, default=60.0)
    ap.add_argument("--overlap-m", type=float, default=20.0)
    ap.add_argument("--workers-list", type=int, nargs="+", default=[8, 64, 512])
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        length = a.sections * a.section_m + 2 * (a.overlap_m + 10.0) + 1.0
        irr = IrregularityConfig.for_scenario({"seed": 1}, length_m=length, line_speed_kmh=300)
        p = generate(irr).profile
        np.savetxt(d / "p.csv", np.c_[p.x_m, p.level_m], delimiter=",", header="x_m,level_m", comments="")
        line = sections_from_profile(str(d / "p.csv"), {}, section_m=a.section_m, overlap_m=a.overlap_m)
        n = len(line.sections)
        t = time.perf_counter()
        run_line(line, d / "one", SerialExecutor())
        t1 = time.perf_counter() - t
        t = time.perf_counter()
        with PoolExecutor(2) as ex:
            run_line(line, d / "two", ex)
        t2 = time.perf_counter() - t
    km = (line.to_m - line.from_m) / 1000.0
    per_km = t1 / km
    out = {
        "sections": n, "line_km": km, "config": "default prediction (n_max 1e6, delta 5e4), section "
        f"{a.section_m:g} m kept, overlap {a.overlap_m:g} m",
        "wall_1_worker_s": t1, "wall_2_workers_s": t2, "speedup_2_over_1": t1 / t2,
        "s_per_section_1_core": t1 / n, "core_s_per_km": per_km,
        "line_1000km": {"sections": int(np.ceil(1e6 / a.section_m)), "core_hours": per_km * 1000 / 3600,
                        "hours_on_N_workers": {str(w): per_km * 1000 / 3600 / w for w in a.workers_list},
                        "assumes": "perfect scaling over sections (independent), no scheduling overhead"},
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
