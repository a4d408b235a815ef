"""Benchmarks of the twin's hot paths, printed as JSON (``make bench`` / ``track-twin bench``).

Every figure is measured in the same run as its baseline, so the ratios hold on a shared,
noisy machine even when the absolute times drift:

* ``moving_force`` — the moving-force reference case: the paper's track (90 m, 4 elements per bay),
  a 100 kN moving force at 360 km/h, dt = 1e-4 s, from x = 10 m to 80 m (7 000 steps);
* ``coupled`` — the coupled reference case: the same with the ``paper-quarter-bogie`` and the
  German-low profile (3–25 m) scaled to the intervention limit;
* ``train`` — the ICE3 8-car train (32 wheels) over the 90 m section at 300 km/h (track
  lengthened so the whole train is on it from start to end);
* ``voids`` — the coupled case run through the ``voids`` carry-over's entry point: over a
  void-free track (it must run as fast as the plain passage: ``ratio_void_free``, same run)
  and with one sleeper mid-span (45 m) settled 1 mm, hanging over a 0.9 mm void: the kernel
  with opening supports against the plain passage (``ratio_one_void``) and against the numpy
  reference loop (``speedup_c_over_numpy_voids``);
* ``passage_3d`` — one car at 360 km/h over the 90 m section (from 10 to 80 m) on the two-rail
  track (:mod:`track_twin.core.passage3d`, the 3D ICE3 car ``ice3-3d``), independent left/right German-low profiles, against
  the 2D coupled passage of the same car (the ICE3 half-vehicle, C kernel when built) over the
  mean of the rails, alternated in the same run: ``ratio_3d_over_2d`` (cold: set-up, static
  start and run-in included, as for one ``track-twin passage``), to be <= 20;
* ``prediction`` — the paper's full prediction (1/4 bogie, 360 km/h, 20 increments of 50 000);
* ``prediction_sweep`` — 9 speeds (200–360 km/h) × 3 irregularity realisations of that
  prediction, in as many processes as there are cores (at most 2);
* each with the numpy reference loop as the baseline where that is affordable, the wall time
  of the solve cold (set-up and run-in included, process start-up excluded) and warm (the
  factors and run-in of the same track reused, as within a prediction), steps per second, and
  the peak memory traced during the case (``tracemalloc``: Python and numpy allocations).
"""

from __future__ import annotations

import time
import tracemalloc
from typing import Any, Callable

import numpy as np

from ..core.passage import kernel_available
from .prediction import build_prediction
from .assemble import build_scenario

__all__ = ["run_benchmarks"]


def _measure(fn: Callable[[], Any], repeat: int = 1) -> tuple[float, float, Any]:
    """Best wall time of ``repeat`` calls (s), peak traced memory of the first (MiB), result."""
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    best = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    for _ in range(repeat - 1):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, peak, out


def _passage_case(build: Callable[[], Any], backend: str, repeat: int) -> dict[str, Any]:
    """A passage timed cold (a new track: factorisation, static start and run-in included, as
    for a single ``track-twin passage``) and warm (the same track again: the factors and the
    run-in reused, as for every passage of a prediction after the first); best of ``repeat``."""
    tracemalloc.start()
    scenario = build()
    res = scenario.run(backend=backend)
    peak = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    cold = [res.wall_time_s]
    for _ in range(repeat - 1):
        scenario = build()
        cold.append(scenario.run(backend=backend).wall_time_s)
    warm = [scenario.run(backend=backend).wall_time_s for _ in range(repeat)]
    return {
        "backend": res.backend,
        "wall_time_s": min(cold),
        "warm_wall_time_s": min(warm),
        "steps": res.steps,
        "steps_per_s": res.steps / min(cold),
        "peak_memory_mib": peak,
        "max_contact_force_n": float(np.max(res.contact_force_n)),
        "max_sleeper_deflection_m": float(np.max(res.sleeper_deflection_max_m)),
    }


def _voids_case(build: Callable[[], Any], repeat: int) -> dict[str, Any]:
    """The ``voids`` carry-over's passages, warm (factors and run-in cached), alternated so that
    machine drift hits all alike: the plain passage and the same through the voids entry point
    with all voids zero (today's code path: ``ratio_void_free`` ~ 1); one sleeper mid-span
    hanging over a void, in the kernel (``c-voids``) against the plain passage
    (``ratio_one_void``: the cost of the voids) and against the numpy reference loop
    (``speedup_c_over_numpy_voids``, measured once per repeat: it is the slow one)."""
    from ..core.carry_over import void_rest_state

    scenario = build()
    scenario.run()  # warm the caches
    ns = scenario.track.sleeper_x_m.size
    zeros = np.zeros(ns)
    tau = zeros.copy()
    mid = 0.5 * (scenario.passage.start_x_m + scenario.passage.end_x_m)  # 45 m in the full case
    tau[int(np.argmin(np.abs(scenario.track.sleeper_x_m - mid)))] = 1.0e-3
    void = void_rest_state(scenario.track, tau).void_m
    c = kernel_available()
    plain, void_free, one_c, one_np = [], [], [], []
    for _ in range(repeat):
        plain.append(scenario.run().wall_time_s)
        void_free.append(scenario.run(void_m=zeros).wall_time_s)
        if c:
            rc = scenario.run(void_m=void, backend="c")
            one_c.append(rc.wall_time_s)
    n_np = max(1, min(repeat, 3))
    for _ in range(n_np):
        rn = scenario.run(void_m=void, backend="numpy")
        one_np.append(rn.wall_time_s)
    one = rc if c else rn
    out = {
        "plain_wall_time_s": min(plain),
        "void_free_wall_time_s": min(void_free),
        "ratio_void_free": min(void_free) / min(plain),
        "one_void_backend": one.backend,
        "one_void_wall_time_s": one.wall_time_s if not c else min(one_c),
        "one_void_numpy_wall_time_s": min(one_np),
        "ratio_one_void": (min(one_c) if c else min(one_np)) / min(plain),
        "one_void_open_steps": int(np.max(one.support_open_steps)),
        "steps": one.steps,
        "max_void_m": float(np.max(void)),
    }
    if c:
        out["speedup_c_over_numpy_voids"] = min(one_np) / min(one_c)
        out["max_force_rel_diff"] = abs(float(np.max(rc.contact_force_n)) / float(np.max(rn.contact_force_n)) - 1)
    return out


def run_benchmarks(quick: bool = False, repeat: int = 7) -> dict[str, Any]:
    """Run the benchmark cases; ``quick`` shortens every case (for the test suite)."""
    span = {"start_x_m": 10.0, "end_x_m": 14.0 if quick else 80.0}
    out: dict[str, Any] = {"kernel_built": kernel_available(), "quick": quick}
    cases = {
        "moving_force": lambda: build_scenario(
            {"passage": span, "vehicle": {"model": "moving-force", "static_wheel_load_n": 1.0e5}},
            speed_kmh=360.0, smooth=True,
        ),
        "coupled": lambda: build_scenario({"passage": span}, vehicle="paper-quarter-bogie",
                                          speed_kmh=360.0),
    }
    for name, build in cases.items():
        entry = {"case": build().describe()}
        if kernel_available():
            entry["c"] = _passage_case(build, "c", repeat)
        entry["numpy"] = _passage_case(build, "numpy", 1)
        if "c" in entry:
            entry["speedup_c_over_numpy"] = entry["numpy"]["wall_time_s"] / entry["c"]["wall_time_s"]
            entry["max_force_rel_diff"] = abs(
                entry["c"]["max_contact_force_n"] / entry["numpy"]["max_contact_force_n"] - 1
            )
        out[name] = entry
    out["voids"] = _voids_case(cases["coupled"], repeat)
    train_len = 193.3  # ICE3 first to last axle (m)
    section = 20.0 if quick else 90.0
    length = round((10 + 2 * train_len + section + 10) / 0.6) * 0.6
    def train():
        return build_scenario(
            {"track": {"length_m": length},
             "passage": {"start_x_m": 10.0, "end_x_m": 10.0 + 2 * train_len + section}},
            vehicle="train", preset="ice3", speed_kmh=300.0, smooth=True,
        )

    scen = train()
    out["train"] = {"case": scen.describe(), "c" if kernel_available() else "numpy":
                    _passage_case(train, "auto", 1), "wheels": len(scen.vehicle.wheel_dofs),
                    "track_length_m": length}
    # one car is 19.9 m long: the quick case runs it 2 m
    span_3d = {"start_x_m": 10.0, "end_x_m": 32.0 if quick else 80.0}
    out["passage_3d"] = passage_3d_case(span_3d, repeat=max(1, min(repeat, 3)))
    pred_cfg = {"prediction": {"n_max": 1.0e5 if quick else 1.0e6}}
    if quick:
        pred_cfg["passage"] = span
    setup = build_prediction(pred_cfg)
    wall, peak, res = _measure(setup.run, 1)
    out["prediction"] = {
        "wall_time_s": wall,
        "iterations": res.iterations,
        "passages": res.passages,
        "peak_memory_mib": peak,
        "max_settlement_m": res.max_settlement_m,
        "load_cycles": res.load_cycles,
    }
    out["survey_import_register"] = survey_import_register_case()
    if not quick:
        import os

        from .prediction import run_predictions

        speeds = [200.0, 220.0, 240.0, 260.0, 280.0, 300.0, 320.0, 340.0, 360.0]
        jobs = min(2, os.cpu_count() or 1)
        t0 = time.perf_counter()
        runs = run_predictions({}, speeds, [0, 1, 2], jobs=jobs)
        out["prediction_sweep"] = {
            "speeds_kmh": speeds,
            "realisations": 3,
            "predictions": len(runs),
            "jobs": jobs,
            "wall_time_s": time.perf_counter() - t0,
            "passages": int(sum(r.passages for _, _, r in runs)),
        }
    return out


def passage_3d_case(span: dict, repeat: int = 3) -> dict[str, Any]:
    """The 3D passage of one car against the 2D coupled passage of the same car, cold, best of
    ``repeat`` each, alternated (see the module docstring)."""
    from .assemble3d import build_scenario_3d

    def build():
        return build_scenario_3d({"passage": span}, speed_kmh=360.0)

    t3, t2 = [], []
    for _ in range(repeat):
        sc = build()
        r3 = sc.run()
        t3.append(r3.wall_time_s)
        sc2 = build().scenario_2d
        r2 = sc2.run()
        t2.append(r2.wall_time_s)
    return {
        "vehicle_3d": sc.vehicle.name,
        "vehicle_2d": sc2.vehicle.name,
        "contacts": int(sc.vehicle.n_contacts),
        "steps": r3.steps,
        "backend_3d": r3.backend,
        "backend_2d": r2.backend,
        "wall_time_3d_s": min(t3),
        "wall_time_2d_s": min(t2),
        "ratio_3d_over_2d": min(t3) / min(t2),
        "steps_per_s_3d": r3.steps / min(t3),
        "dynamic_amplification_3d": r3.dynamic_amplification,
        "dynamic_amplification_2d": r2.dynamic_amplification,
    }


#: The format of the exports written by :func:`survey_import_register_case` (GBK, Chinese
#: header, km and metre columns, descending chainage, mm: the layout of
#: ``config/survey_format.example.yaml``).
_SURVEY_FORMAT = """encoding: gbk
delimiter: whitespace
header_rows: 2
names_row: 2
chainage: {km: 公里, m: 米}
levels: {left: 左高低, right: 右高低}
level_unit: mm
level_sign: up
missing: ["-9999"]
"""


def survey_import_register_case(length_m: float = 2000.0, step_m: float = 0.25,
                                offset_m: float = 4.6) -> dict[str, Any]:
    """Import two 2 km survey exports and register them, as three ``track-twin`` commands.

    The exports are made-up inspection-car files of one synthetic track (German-low PSD,
    1-120 m, 0.3 mm noise per rail), the second with its chainage ``offset_m`` short.  The
    wall time counts everything a user waits for: three process start-ups, two imports of
    8 001 rows and one registration.  Target: <= 2 s.  The CPU time of the three processes is
    reported beside it: on a shared machine the wall time also counts the waits for a core.
    """
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from ..core.irregularity import synthesize_profile

    truth = synthesize_profile("german_low", length_m + 200.0, 0.05, 11, (1.0, 120.0), x0_m=97_900.0)
    rng = np.random.default_rng(11)
    c = 98_000.0 + step_m * np.arange(int(round(length_m / step_m)) + 1)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "format.yaml").write_text(_SURVEY_FORMAT, encoding="utf-8")
        for name, off in (("a", 0.0), ("b", offset_m)):
            lv = np.interp(c + off, truth.x_m, truth.level_m) * 1e3
            rows = ["轨检车 高低", "公里 米 左高低 右高低"]
            for x, zl, zr in zip(c[::-1], (lv + rng.normal(0, 0.3, c.size))[::-1], (lv + rng.normal(0, 0.3, c.size))[::-1]):
                km = int(x // 1000)
                rows.append(f"{km} {x - 1000 * km:.2f} {zl:.3f} {zr:.3f}")
            (d / f"{name}.txt").write_bytes(("\n".join(rows) + "\n").encode("gbk"))
        cmds = [[sys.executable, "-m", "track_twin", "survey", "import", f"{n}.txt", "--format", "format.yaml",
                 "--out", f"{n}.csv"] for n in ("a", "b")]
        cmds.append([sys.executable, "-m", "track_twin", "survey", "register", "a.csv", "b.csv", "--json"])
        import resource

        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        times = []
        for cmd in cmds:
            t1 = time.perf_counter()
            r = subprocess.run(cmd, cwd=d, capture_output=True, text=True)
            times.append(time.perf_counter() - t1)
            if r.returncode != 0:
                raise RuntimeError(f"{' '.join(cmd[2:])} failed: {r.stderr.strip()}")
        wall = time.perf_counter() - t0
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        import json

        reg = json.loads(r.stdout)
    return {
        "wall_time_s": wall,
        "target_s": 2.0,
        "ratio_to_target": wall / 2.0,
        # CPU time of the three processes (user + system): what the wall time would be on an
        # idle machine, less the waits for the disk
        "cpu_time_s": (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime),
        "import_s": times[:2],
        "register_s": times[2],
        "samples_per_survey": int(c.size),
        "offset_imposed_m": offset_m,
        "offset_found_m": reg["offset_m"],
        "correlation": reg["correlation"],
    }
