"""Bench of `track-twin line predict`: 2 workers against 1 on one line of >= 20 sections (same
run), cost per km of line on one core, and the arithmetic for a 1 000 km line on N workers.

Both runs go through `run_line` as the command does: 1 worker in this process (the command's
default), 2 workers on the local process pool (its start and the workers' imports included).
The machine's load average is read before and after each timed run: a ratio measured while
other work holds the cores says little of what 2 cores give, and the JSON says so.
Prints JSON.  Usage:
  python tools/bench_line.py [--sections 20] [--repeat 1] [--delta-cycles 5e4] [--workers-list 8 64 512]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from track_twin.core.irregularity import IrregularityConfig, generate  # noqa: E402
from track_twin.scenario.executors import PoolExecutor, SerialExecutor  # noqa: E402
from track_twin.scenario.line import DEFAULT_OVERLAP_M, DEFAULT_TAIL_M, run_section, sections_from_profile  # noqa: E402
from track_twin.scenario.line_run import run_line  # noqa: E402


def timed_section(spec):
    """run_section, with the CPU time the section took in its process (s)."""
    t = time.process_time()
    r = run_section(spec)
    r["cpu_s"] = time.process_time() - t
    return r

#: the model's default margins before and after the wheel run, m
MARGINS_M = 10.0


def _timed(line, out: Path, executor) -> tuple[float, list[float]]:
    load0 = os.getloadavg()[0]
    t = time.perf_counter()
    with executor as ex:
        run = run_line(line, out, ex, task=timed_section)
    wall = time.perf_counter() - t
    if run.failed or len(run.computed) != len(line.sections):
        raise SystemExit(f"bench: the run failed: {run.failed}")
    return wall, [load0, os.getloadavg()[0]], float(sum(float(r["cpu_s"]) for r in run.results.values()))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sections", type=int, default=20, help="sections of the line (default 20)")
    ap.add_argument("--section-m", type=float, default=100.0,
                    help="length each section keeps, m (default 100)")
    ap.add_argument("--overlap-m", type=float, default=DEFAULT_OVERLAP_M,
                    help=f"lead-in run before each kept part, m (default {DEFAULT_OVERLAP_M:g})")
    ap.add_argument("--tail-m", type=float, default=DEFAULT_TAIL_M,
                    help=f"run after each kept part, m (default {DEFAULT_TAIL_M:g})")
    ap.add_argument("--delta-cycles", type=float, default=None,
                    help="prediction.delta_cycles (default: the config's, 5e4: 20 blocks to n_max 1e6)")
    ap.add_argument("--repeat", type=int, default=1, help="pairs of runs (1 worker, 2 workers), alternated")
    ap.add_argument("--workers-list", type=int, nargs="+", default=[8, 64, 512],
                    help="cluster sizes for the 1 000 km arithmetic (default 8 64 512)")
    a = ap.parse_args()
    if a.sections < 20:
        raise SystemExit("bench: the speed-up is measured on a line of >= 20 sections")
    cfg = {} if a.delta_cycles is None else {"prediction": {"delta_cycles": a.delta_cycles}}
    ncpu = os.cpu_count() or 1
    pairs = []
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        length = a.sections * a.section_m + a.overlap_m + a.tail_m + 2 * MARGINS_M
        irr = IrregularityConfig.for_scenario({"seed": 1}, length_m=length, line_speed_kmh=300)
        p = generate(irr).profile
        np.savetxt(d / "p.csv", np.c_[p.x_m, p.level_m], delimiter=",", header="x_m,level_m", comments="")
        line = sections_from_profile(str(d / "p.csv"), cfg, section_m=a.section_m, overlap_m=a.overlap_m,
                                     tail_m=a.tail_m)
        n = len(line.sections)
        for k in range(a.repeat):
            t1, l1, c1 = _timed(line, d / f"one{k}", SerialExecutor())
            t2, l2, c2 = _timed(line, d / f"two{k}", PoolExecutor(2))
            pairs.append({"wall_1_worker_s": t1, "wall_2_workers_s": t2, "speedup_2_over_1": t1 / t2,
                          "load_1min_before_after_1_worker": l1, "load_1min_before_after_2_workers": l2,
                          # CPU the sections themselves took: equal in both runs when a worker
                          # does no more work than this process does (no re-imports, no copies)
                          "cpu_s_sections_1_worker": c1, "cpu_s_sections_2_workers": c2,
                          "cpu_wall_1_worker": c1 / t1, "cpu_wall_2_workers": c2 / t2})
    t1 = min(p_["wall_1_worker_s"] for p_ in pairs)
    best = max(p_["speedup_2_over_1"] for p_ in pairs)
    km = (line.to_m - line.from_m) / 1000.0
    per_km = t1 / km
    per_km_cpu = min(p_["cpu_s_sections_1_worker"] for p_ in pairs) / km
    # what else held the cores: the 1-min load average at the end of a run, less the run's own
    # workers (a run of a minute or more has brought the average up to them)
    busy = max(max(p_["load_1min_before_after_1_worker"][1] - 1, p_["load_1min_before_after_2_workers"][1] - 2, 0.0)
               for p_ in pairs)
    out = {
        "sections": n, "line_km": km, "cores": ncpu,
        "config": f"default prediction (n_max 1e6, delta_cycles {a.delta_cycles or 5e4:g}), "
                  f"{a.section_m:g} m kept per section, lead-in {a.overlap_m:g} m, tail {a.tail_m:g} m",
        "runs": pairs,
        "speedup_2_over_1_best": best,
        "load_judgeable": busy < 0.5,
        "other_load": busy,
        "load_note": "the 1-min load average beyond the bench's own workers was up to "
                     f"{busy:.2f}: " + ("the machine was idle enough to judge the ratio" if busy < 0.5 else
                                        "other work held the cores, so the ratio does not measure what 2 "
                                        "cores give"),
        # what 2 free cores would give: the sections' CPU time split evenly over 2 workers
        "speedup_if_cores_free_est": min(p_["cpu_s_sections_1_worker"] for p_ in pairs)
        / (0.5 * min(p_["cpu_s_sections_2_workers"] for p_ in pairs)),
        "s_per_section_1_core": t1 / n, "cpu_s_per_section": min(p_["cpu_s_sections_1_worker"] for p_ in pairs) / n,
        "core_s_per_km": per_km,
        # the same from the sections' CPU time: what one free core would take (the wall time
        # above is stretched by whatever else ran)
        "core_s_per_km_cpu": per_km_cpu,
        "line_1000km": {"sections": int(np.ceil(1e6 / a.section_m)), "core_hours": per_km_cpu * 1000 / 3600,
                        "hours_on_N_workers": {str(w): per_km_cpu * 1000 / 3600 / w for w in a.workers_list},
                        "assumes": "the sections' CPU time on one core (core_s_per_km_cpu), perfect scaling "
                                   "over sections (independent), no scheduling overhead"},
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
