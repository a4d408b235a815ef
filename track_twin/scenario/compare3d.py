"""3D speed sweep and the 2D-against-3D comparison (``track-twin sweep --model 3d
[--compare-2d]``): the envelope of the contact-force dynamic amplification against speed.

Realisation *j* uses the irregularity seed ``seed + j`` for the left rail (and
``seed + j + RIGHT_SEED_OFFSET`` for the right one, unless ``same_rails``); as in the 2D sweep
(:mod:`.speed_sweep`) the profiles of a seed are the same at every speed, scaled once for the
line speed (default: the highest sweep speed).  The 2D model runs on the same config over the
mean of the two rails (what the 2D model, one rail side of the symmetric motion, sees of them)
with its own vehicle (:func:`.assemble3d.vehicle_2d_of`: the ICE3 half-vehicle for ``ice3-3d``,
the same model for an extruded one).  DAF = max contact force / static wheel load over the
vehicle's wheels (3D: over both rails; per rail too).
"""

from __future__ import annotations

import time
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..core.errors import ConfigError
from .assemble3d import build_scenario_3d
from .figures import new_figure

__all__ = ["sweep_3d", "comparison_figure"]


def sweep_3d(
    config: Mapping[str, Any] | None = None,
    *,
    speeds_kmh: Sequence[float],
    realisations: int = 1,
    vehicle: str | None = None,
    preset: str | None = None,
    dt_s: float | None = None,
    elements_per_bay: int | None = None,
    line_speed_kmh: float | None = None,
    same_rails: bool = False,
    compare_2d: bool = False,
    progress: Callable[[int, int, str], None] | None = None,
) -> dict[str, Any]:
    """The 3D sweep (and the 2D one on the same irregularity with ``compare_2d``).

    Returns
    -------
    dict
        ``speeds_kmh``, ``seeds``; ``daf_3d`` (speeds × realisations), ``daf_3d_left`` /
        ``daf_3d_right``, their envelopes (max over realisations) ``envelope_3d`` ... and with
        ``compare_2d`` ``daf_2d`` and ``envelope_2d``; ``failures``; wall times; the scenario.
    """
    if realisations < 1:
        raise ConfigError(f"the number of realisations must be >= 1, got {realisations}")
    speeds = [float(v) for v in speeds_kmh]
    if not speeds or any(not (np.isfinite(v) and v > 0) for v in speeds):
        raise ConfigError("the sweep speeds must be > 0 km/h")
    config = dict(config or {})
    seed0 = int((config.get("irregularity") or {}).get("seed", 0))
    seeds = [seed0 + j for j in range(realisations)]
    line = line_speed_kmh or (config.get("irregularity") or {}).get("line_speed_kmh") or max(speeds)
    shape = (len(speeds), realisations)
    daf3, left, right, daf2 = (np.full(shape, np.nan) for _ in range(4))
    failures: list[str] = []
    wall3 = wall2 = 0.0
    t0 = time.perf_counter()
    total, done = len(speeds) * realisations, 0
    desc: dict[str, Any] = {}
    for j, seed in enumerate(seeds):
        for i, v in enumerate(speeds):
            sc = build_scenario_3d(config, vehicle=vehicle, preset=preset, speed_kmh=v, dt_s=dt_s,
                                   elements_per_bay=elements_per_bay, same_rails=same_rails,
                                   line_speed_kmh=line, seed=seed)
            if not desc:
                desc = sc.describe()
                desc["vehicle_2d"] = sc.scenario_2d.vehicle.name if compare_2d else None
                desc["irregularity_line_speed_kmh"] = float(line)
            r3 = sc.run()
            wall3 += r3.wall_time_s
            if r3.success:
                daf3[i, j] = r3.dynamic_amplification
                left[i, j], right[i, j] = r3.rail_amplification(0), r3.rail_amplification(1)
            else:
                failures.append(f"3D, {v:g} km/h, seed {seed}: {r3.message}")
            if compare_2d:
                r2 = sc.scenario_2d.run()
                wall2 += r2.wall_time_s
                if r2.success:
                    daf2[i, j] = r2.dynamic_amplification
                else:
                    failures.append(f"2D, {v:g} km/h, seed {seed}: {r2.message}")
            done += 1
            if progress is not None:
                progress(done, total, f"{v:g} km/h, seed {seed}")

    def env(a):
        return np.array([np.nanmax(row) if np.any(np.isfinite(row)) else np.nan for row in a])

    out: dict[str, Any] = {
        "scenario": desc,
        "speeds_kmh": np.array(speeds),
        "seeds": seeds,
        "same_rails": same_rails,
        "daf_3d": daf3, "daf_3d_left": left, "daf_3d_right": right,
        "envelope_3d": env(daf3), "envelope_3d_left": env(left), "envelope_3d_right": env(right),
        "wall_time_3d_s": wall3,
        "failures": failures,
    }
    if compare_2d:
        e2, e3 = env(daf2), out["envelope_3d"]
        out.update(daf_2d=daf2, envelope_2d=e2, wall_time_2d_s=wall2,
                   envelope_ratio_3d_over_2d=e3 / e2,
                   # the paper's reading of its Fig. 18: "similar in amplitude" -- here the largest
                   # relative difference of the two envelopes over the speeds
                   max_relative_envelope_difference=float(np.nanmax(np.abs(e3 / e2 - 1))))
    out["elapsed_s"] = time.perf_counter() - t0
    return out


def comparison_figure(result: Mapping[str, Any]):
    """DAF envelope against speed: 3D (both rails, and per rail) and, when computed, 2D."""
    fig = new_figure((8.0, 4.8))
    ax = fig.subplots()
    v = np.asarray(result["speeds_kmh"])
    ax.plot(v, result["envelope_3d"], "o-", color="k", label="3D, envelope over both rails")
    ax.plot(v, result["envelope_3d_left"], "^--", color="tab:blue", lw=0.8, ms=4, label="3D, left rail")
    ax.plot(v, result["envelope_3d_right"], "v--", color="tab:red", lw=0.8, ms=4, label="3D, right rail")
    if "envelope_2d" in result:
        ax.plot(v, result["envelope_2d"], "s-", color="tab:green",
                label=f"2D ({result['scenario'].get('vehicle_2d')}), mean of the rails")
    sc = result["scenario"]
    ax.set(xlabel="speed (km/h)", ylabel="dynamic amplification (max F / static)",
           title=f"{sc.get('vehicle')}: contact-force amplification envelope, "
           f"{len(result['seeds'])} realisation(s)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig
