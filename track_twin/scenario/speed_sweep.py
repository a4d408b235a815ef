"""Speed sweep of a scenario: one config, speeds × irregularity seeds (``track-twin sweep``).

The core sweep (:func:`track_twin.core.sweep.run_sweep`) takes a callable; this module builds
it from a config with :func:`track_twin.scenario.assemble.build_scenario`.  Realisation *j* uses the
irregularity seed ``irregularity.seed + j``.  The profile of a seed is the same at every
speed: it is generated and scaled once, for the line speed ``line_speed_kmh`` (default: the
highest speed of the sweep), so that the envelope shows the same track run faster — not a
different, rescaled track per speed.  Figures: :func:`daf_figure` (the paper's Fig. 15) and
:func:`force_history_figure` (Fig. 14).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from ..core.errors import ConfigError
from ..core.sweep import DEFAULT_SPEEDS_KMH, ProgressFn, SweepResult, run_sweep
from .assemble import build_scenario
from .figures import new_figure

__all__ = ["DEFAULT_SPEEDS_KMH", "scenario_sweep", "daf_figure", "force_history_figure", "sweep_figure"]



def scenario_sweep(
    config: Mapping[str, Any] | None = None,
    *,
    speeds_kmh: Sequence[float] = DEFAULT_SPEEDS_KMH,
    realisations: int = 3,
    vehicle: str | None = None,
    preset: str | None = None,
    dt_s: float | None = None,
    elements_per_bay: int | None = None,
    line_speed_kmh: float | None = None,
    progress: ProgressFn | None = None,
) -> tuple[SweepResult, dict[str, Any]]:
    """Sweep the scenario of ``config`` over speeds and irregularity realisations.

    Parameters
    ----------
    config : mapping
        Loaded YAML config (sections optional); the ``irregularity`` section sets the PSD,
        scaling and the first seed.
    speeds_kmh : sequence of float
        Speeds, km/h.
    realisations : int
        Number of irregularity realisations (seeds ``seed``, ``seed + 1``, ...), >= 1.
    vehicle, preset, dt_s, elements_per_bay
        As for :func:`track_twin.scenario.assemble.build_scenario`.
    line_speed_kmh : float, optional
        Line speed that selects the EN 13848-5 limit the profile is scaled to (km/h); default:
        the config's ``irregularity.line_speed_kmh``, else the highest sweep speed.

    Returns
    -------
    (SweepResult, dict)
        The result and a description (vehicle, track, irregularity, notes).
    """
    config = dict(config or {})
    if isinstance(realisations, bool) or int(realisations) != realisations or realisations < 1:
        raise ConfigError(f"`realisations` must be an integer >= 1, got {realisations!r}")
    speeds = [float(v) for v in speeds_kmh]
    bad = [v for v in speeds if not v > 0]
    if bad:
        raise ConfigError(f"`speeds_kmh` must be > 0 km/h, got {bad[0]:g}")
    if not speeds:
        raise ConfigError("`speeds_kmh` needs at least one speed")
    irr = dict(config.get("irregularity") or {})
    first = int(irr.get("seed", 0) or 0)
    seeds = [first + j for j in range(int(realisations))]
    scenarios: dict[int, Any] = {}

    def scenario_for(seed: int):
        if seed not in scenarios:
            cfg = dict(config, irregularity=dict(irr, seed=seed))
            scenarios[seed] = build_scenario(
                cfg, vehicle=vehicle, preset=preset, speed_kmh=max(speeds), dt_s=dt_s,
                elements_per_bay=elements_per_bay, line_speed_kmh=line_speed_kmh,
            )
        return scenarios[seed]

    def passage(speed_kmh: float, seed: int):
        sc = scenario_for(seed)
        sc = dataclasses.replace(sc, passage=sc.passage.replace(speed_m_s=speed_kmh / 3.6))
        return sc.run()

    base = scenario_for(seeds[0])  # fails early on a bad config
    result = run_sweep(passage, speeds, seeds, progress=progress)
    desc = base.describe()
    desc.pop("speed_kmh", None)
    desc["irregularity"] = desc["irregularity"].replace(f"seed {seeds[0]}", f"seeds {seeds[0]}..{seeds[-1]}")
    desc["irregularity_line_speed_kmh"] = base.line_speed_kmh
    return result, desc


# -- figures ------------------------------------------------------------------------------------


def _axes(fig: Figure, n: int = 1):
    return [fig.add_subplot(n, 1, i + 1) for i in range(n)]


def _draw_daf(ax, result: SweepResult) -> None:
    v = result.speeds_kmh
    for j, seed in enumerate(result.seeds):
        ax.plot(v, result.dynamic_amplification[:, j], "o", ms=3, color="0.6",
                label="realisations" if j == 0 else None)
    ax.plot(v, result.daf_envelope, "-o", color="C3", label="envelope (max)")
    ax.plot(v, result.daf_mean, "--", color="C0", label="mean")
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel("dynamic amplification  max F / P0")
    ax.set_title(f"{result.vehicle}: contact-force amplification vs speed ({len(result.seeds)} realisations)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def _draw_forces(ax, result: SweepResult, speeds_kmh: Sequence[float] | None) -> None:
    chosen = list(range(len(result.speeds_kmh))) if speeds_kmh is None else [
        int(np.argmin(np.abs(result.speeds_kmh - s))) for s in speeds_kmh
    ]
    for i in chosen:
        h = result.histories[i]
        ax.plot(h["x_m"], h["force_n"] / 1e3, lw=0.7, label=f"{result.speeds_kmh[i]:g} km/h")
    ax.axhline(result.static_wheel_load_n[0] / 1e3, color="k", lw=0.6, ls=":", label="static load")
    ax.set_xlabel("position of the leading wheel (m)")
    ax.set_ylabel("contact force (kN)")
    ax.set_title(f"contact force, realisation seed {result.seeds[0]}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=2)


def daf_figure(result: SweepResult) -> Figure:
    """Dynamic amplification vs speed: realisations, envelope and mean (paper Fig. 15)."""
    fig = new_figure()
    _draw_daf(_axes(fig)[0], result)
    return fig


def force_history_figure(result: SweepResult, speeds_kmh: Sequence[float] | None = None) -> Figure:
    """Contact force vs position of the first realisation at some speeds (paper Fig. 14)."""
    fig = new_figure()
    _draw_forces(_axes(fig)[0], result, speeds_kmh)
    return fig


def sweep_figure(result: SweepResult, speeds_kmh: Sequence[float] | None = None) -> Figure:
    """Both panels in one figure: Fig. 15 above, Fig. 14 below."""
    fig = new_figure((8.0, 8.0))
    a, b = _axes(fig, 2)
    _draw_daf(a, result)
    _draw_forces(b, result, speeds_kmh)
    return fig
