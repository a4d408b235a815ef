"""Figures of a settlement prediction (the seed paper's Figs. 20–22), matplotlib Agg.

Figures are built on :class:`matplotlib.figure.Figure` with the Agg canvas — no pyplot state, no
display needed.  Axes show millimetres and metres for reading; the data stay SI.  Each function
returns the figure; :func:`save` writes it.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from ..core.errors import InputError
from ..core.settlement_loop import PredictionResult
from .figures import new_figure

__all__ = [
    "carry_over_figure",
    "contact_force_figure",
    "profile_evolution_figure",
    "settlement_at_points_figure",
    "settlement_vs_cycles_figure",
]


def _figure(size=(8.0, 4.5)) -> tuple[Figure, object]:
    fig = new_figure(size)
    return fig, fig.add_subplot(1, 1, 1)


def _pick(result: PredictionResult, iterations: Sequence[int] | None, count: int):
    n = len(result.records)
    if iterations is None:
        iterations = sorted({int(round(i)) for i in np.linspace(0, n - 1, min(count, n))})
    for i in iterations:
        if not -n <= i < n:
            raise InputError(f"iteration {i} out of range (the result has {n} records)")
    return [result.records[i] for i in iterations]


def profile_evolution_figure(
    result: PredictionResult,
    iterations: Sequence[int] | None = None,
    grid_x_m=None,
    count: int = 6,
) -> Figure:
    """Rail level along the section at chosen iterations (paper Fig. 20).

    Parameters
    ----------
    result
        A prediction run with ``keep_levels=True``.
    iterations
        Record indices to draw; default ``count`` evenly spread from first to last.
    grid_x_m
        Positions of the level grid, m; default ``result.grid_x_m`` or the grid index.
    count
        Number of profiles drawn by default.
    """
    records = _pick(result, iterations, count)
    if any(r.level_m is None for r in records):
        raise InputError("the result has no levels (run the prediction with keep_levels=True)")
    x = grid_x_m if grid_x_m is not None else result.grid_x_m
    fig, ax = _figure()
    for r in records:
        xx = np.arange(r.level_m.size) if x is None else np.asarray(x)
        ax.plot(xx, 1e3 * r.level_m, lw=1.0, label=f"N = {r.load_cycles:,.0f}")
    ax.set_xlabel("position x (m)" if x is not None else "grid index")
    ax.set_ylabel("rail level (mm, up)")
    ax.set_title("Profile evolution")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def _nearest(result: PredictionResult, x_m: float) -> int:
    if result.sleeper_x_m is None:
        raise InputError("the result has no sleeper positions (pass sleeper_x_m to run_prediction)")
    return int(np.argmin(np.abs(result.sleeper_x_m - x_m)))


def settlement_at_points_figure(
    results: PredictionResult | Mapping[str, PredictionResult],
    points_x_m: Sequence[float],
) -> Figure:
    """Settlement against N at chosen positions, one line style per run (paper Fig. 21).

    Parameters
    ----------
    results
        One run or ``{label: run}`` (e.g. one per speed).
    points_x_m
        Positions (m); each is drawn at the nearest sleeper.
    """
    runs = results if isinstance(results, Mapping) else {"": results}
    fig, ax = _figure()
    styles = ["-", "--", ":", "-."]
    for k, (label, res) in enumerate(runs.items()):
        n = res.cycles_history
        tau = res.tau_history_m
        for j, xp in enumerate(points_x_m):
            s = _nearest(res, float(xp))
            name = f"x = {res.sleeper_x_m[s]:.1f} m" + (f", {label}" if label else "")
            ax.plot(n, 1e3 * tau[:, s], styles[k % len(styles)], color=f"C{j}", marker=".",
                    label=name)
    ax.set_xlabel("load cycles N (axle passages)")
    ax.set_ylabel("settlement (mm)")
    ax.set_title("Settlement at chosen points")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def settlement_vs_cycles_figure(
    results: PredictionResult | Mapping[str, PredictionResult],
    y_max_m: float | None = None,
) -> Figure:
    """Largest (solid) and mean (dashed) settlement against N, per run.

    Parameters
    ----------
    results
        One run or ``{label: run}``.
    y_max_m
        Draw the stop level y_max (m) as a horizontal line; default the first run's config.
    """
    runs = results if isinstance(results, Mapping) else {"": results}
    fig, ax = _figure()
    for k, (label, res) in enumerate(runs.items()):
        n = res.cycles_history
        mx = [r.max_settlement_m for r in res.records]
        mean = [r.mean_settlement_m for r in res.records]
        tag = f" {label}" if label else ""
        ax.plot(n, 1e3 * np.asarray(mx), "-", color=f"C{k}", marker=".", label=f"max{tag}")
        ax.plot(n, 1e3 * np.asarray(mean), "--", color=f"C{k}", label=f"mean{tag}")
    if y_max_m is None and runs:
        y_max_m = next(iter(runs.values())).config.get("y_max")
    if y_max_m is not None:
        ax.axhline(1e3 * y_max_m, color="k", lw=0.8, ls=":", label="y_max")
    ax.set_xlabel("load cycles N (axle passages)")
    ax.set_ylabel("settlement (mm)")
    ax.set_title("Largest and mean settlement")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def contact_force_figure(
    histories: Mapping[str, tuple[Sequence[float], Sequence[float]]],
) -> Figure:
    """Contact force along the section, e.g. at the first and last iteration (paper Fig. 22).

    Parameters
    ----------
    histories
        ``{label: (x_m, force_n)}`` — wheel position (m) and contact force (N, positive in
        compression) of each passage, arrays of equal length.
    """
    fig, ax = _figure()
    for label, (x, f) in histories.items():
        x = np.asarray(x, dtype=float)
        f = np.asarray(f, dtype=float)
        if x.shape != f.shape or x.ndim != 1:
            raise InputError(f"history `{label}`: x_m and force_n must be 1-D of equal length")
        ax.plot(x, 1e-3 * f, lw=0.9, label=label)
    ax.set_xlabel("wheel position x (m)")
    ax.set_ylabel("contact force (kN)")
    ax.set_title("Wheel–rail contact force")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def carry_over_figure(runs: Mapping[str, PredictionResult]) -> Figure:
    """Largest settlement (mm) and largest contact force (kN) against N, one line per run
    (``track-twin predict --carry-over all``: one run per carry-over model)."""
    if not runs:
        raise InputError("carry_over_figure needs at least one run")
    fig = new_figure((8.0, 6.5))
    ax_s, ax_f = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    for label, res in runs.items():
        n = np.array([r.load_cycles for r in res.records])
        ax_s.plot(n, [r.max_settlement_m * 1e3 for r in res.records], marker=".", label=label)
        forces = [r.max_contact_force_n for r in res.records]
        keep = [i for i, f in enumerate(forces) if f is not None and f[0] is not None]
        if keep:
            ax_f.plot(n[keep], [max(v for v in forces[i] if v is not None) / 1e3 for i in keep],
                      marker=".", label=label)
    ax_s.set_ylabel("largest settlement (mm)")
    ax_f.set_ylabel("largest contact force (kN)")
    ax_f.set_xlabel("load cycles N (axle passages)")
    for ax in (ax_s, ax_f):
        ax.grid(True, alpha=0.3)
        ax.legend()
    return fig
