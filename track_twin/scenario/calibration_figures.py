"""Figures of a calibration and its forecast: the posterior of α and β over the seed paper's
Table-1 sets, the factor on α along the track, and the fan chart of SD per segment and of D1 max
with the surveys as points and the linear-trend baseline beside it.

Every plotted number is one of the JSON's (``posterior.json``, ``forecast.json``): the builders
take those documents, not the samples, except the posterior's cloud of draws (the same seeded
draws the summary's quantiles come from).  May import matplotlib (Agg canvas only).
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..core.settlement import GUERIN_SETS
from .figures import new_figure, save

__all__ = ["posterior_figure", "factor_figure", "fan_figure", "calibration_figures", "forecast_figures"]


def posterior_figure(summary: Mapping[str, Any], alpha_mm_draws=None, beta_draws=None):
    """α (mm form) against β: the posterior's draws (when given), its median and 90 % interval
    of each, and the Table-1 sets (:data:`track_twin.core.settlement.GUERIN_SETS`) as labelled
    points.  Artists carry labels: ``median``, ``interval alpha``, ``interval beta``, ``table 1``."""
    fig = new_figure((7.0, 4.8))
    ax = fig.add_subplot(1, 1, 1)
    if alpha_mm_draws is not None and beta_draws is not None:
        n = min(len(alpha_mm_draws), 2000)
        ax.scatter(np.asarray(alpha_mm_draws)[:n], np.asarray(beta_draws)[:n], s=2, color="C0", alpha=0.25,
                   label="posterior draws", rasterized=True)
    a, b = summary["alpha_mm"], summary["beta"]
    ax.plot([a["median"]], [b["median"]], "o", color="C3", ms=6, label="median")
    ax.plot([a["p05"], a["p95"]], [b["median"], b["median"]], "-", color="C3", lw=1.5, label="interval alpha")
    ax.plot([a["median"], a["median"]], [b["p05"], b["p95"]], "-", color="C3", lw=1.5, label="interval beta")
    ta = [c.alpha_mm for c in GUERIN_SETS.values()]
    tb = [c.beta for c in GUERIN_SETS.values()]
    ax.plot(ta, tb, "s", color="0.3", ms=5, label="table 1")
    for name, x, y in zip(GUERIN_SETS, ta, tb):
        ax.annotate(name, (x, y), textcoords="offset points", xytext=(4, 3), fontsize=7, color="0.3")
    ax.set_xscale("log")
    ax.set_xlabel("α (mm^(1-β)/cycle, the config's settlement.alpha)")
    ax.set_ylabel("β")
    ax.set_title(f"posterior of Guérin's law: α {a['median']:.3g} ({a['p05']:.3g}-{a['p95']:.3g}), "
                 f"β {b['median']:.2f} ({b['p05']:.2f}-{b['p95']:.2f}), 90 %; the seed paper's Table-1 sets",
                 fontsize=8, loc="left")
    ax.legend(fontsize=7, loc="best")
    return fig


def factor_figure(summary: Mapping[str, Any]):
    """The factor on α per sleeper along the chainage: median (label ``median``) and its 90 %
    band, 1 (the law as calibrated), the largest factor marked (``largest``)."""
    f = summary["factor"]
    x = np.asarray(f["sleeper_chainage_m"], dtype=float)
    fig = new_figure((8.0, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    ax.fill_between(x, f["p05"], f["p95"], color="C0", alpha=0.25, lw=0, label="90 %")
    ax.plot(x, f["median"], color="C0", lw=1.0, label="median")
    ax.axhline(1.0, color="0.5", lw=0.7, ls="--")
    big = summary["largest_factor"]
    ax.plot([big["chainage_m"]], [big["median"]], "v", color="C3", ms=7, label="largest")
    ax.set_xlabel("chainage (m)")
    ax.set_ylabel("factor on α")
    ax.set_title(f"factor on α per sleeper ({f['cell_sleepers']} sleeper(s) a factor); largest {big['median']:.2f} "
                 f"(90 %: {big['p05']:.2f}-{big['p95']:.2f}) at {big['chainage_m']:.1f} m", fontsize=8, loc="left")
    ax.legend(fontsize=7, loc="upper right")
    return fig


def _dates(iso) -> list[dt.date]:
    return [dt.date.fromisoformat(d) for d in iso]


def fan_figure(fc: Mapping[str, Any]):
    """Fan chart: per segment SD of D1 against date (median ``median``, 90 % band, the surveys'
    SD as points ``surveys``, the linear trend ``baseline`` and its interval ``baseline p05`` /
    ``baseline p95``, the SD alert limit); last panel D1 max over the section (median, band,
    surveys' D1 max as points, AL and IL)."""
    segs, base = fc["segments"], fc["baseline"]["segments"]
    n = len(segs) + 1
    fig = new_figure((8.0, 2.6 * n + 0.6))
    t = _dates(fc["horizon"]["dates"])
    ts = _dates(fc["section"]["surveys"])
    lim = fc["limits"]
    for j, (s, b) in enumerate(zip(segs, base)):
        ax = fig.add_subplot(n, 1, j + 1)
        sd = s["sd_m"]
        ax.fill_between(t, 1e3 * np.asarray(sd["p05"]), 1e3 * np.asarray(sd["p95"]), color="C0", alpha=0.25, lw=0,
                        label="twin 90 %")
        ax.plot(t, 1e3 * np.asarray(sd["median"]), color="C0", lw=1.2, label="median")
        ax.plot(ts, 1e3 * np.asarray(b["survey_sd_m"]), "o", color="k", ms=4, label="surveys")
        bm = b["sd_m"]
        ax.plot(t, 1e3 * np.asarray(bm["median"]), color="C1", lw=1.0, ls="--", label="baseline")
        if np.all(np.isfinite(np.asarray(bm["p05"], dtype=float))):
            ax.plot(t, 1e3 * np.asarray(bm["p05"]), color="C1", lw=0.6, ls=":", label="baseline p05")
            ax.plot(t, 1e3 * np.asarray(bm["p95"]), color="C1", lw=0.6, ls=":", label="baseline p95")
        ax.axhline(1e3 * lim["sd_alert_m"], color="C3", lw=0.7, ls="-.", label="SD alert")
        ax.set_ylabel("SD of D1 (mm)")
        ax.set_title(f"segment {s['start_chainage_m']:.0f}-{s['end_chainage_m']:.0f} m"
                     + ("" if s["complete"] else " (part of it surveyed)")
                     + f": P(D1 max >= IL by {fc['by_date']}) = {s['p_reach_il_by_date']:.2f}", fontsize=8, loc="left")
        ax.legend(fontsize=6, loc="upper left", ncol=3)
    ax = fig.add_subplot(n, 1, n)
    dm = fc["d1_max_m"]
    ax.fill_between(t, 1e3 * np.asarray(dm["p05"]), 1e3 * np.asarray(dm["p95"]), color="C2", alpha=0.25, lw=0,
                    label="twin 90 %")
    ax.plot(t, 1e3 * np.asarray(dm["median"]), color="C2", lw=1.2, label="median")
    if "survey_d1_max_m" in fc:
        ax.plot(ts, 1e3 * np.asarray(fc["survey_d1_max_m"]), "o", color="k", ms=4, label="surveys")
    ax.axhline(1e3 * lim["al_m"], color="C1", lw=0.7, ls="-.", label="AL")
    ax.axhline(1e3 * lim["il_m"], color="C3", lw=0.7, ls="-.", label="IL")
    ax.set_ylabel("D1 max (mm)")
    ax.set_xlabel("date")
    il = fc["reach"]["d1_max_il"]["date"]
    ax.set_title(f"D1 max over the section; IL reached {il['median'] or 'beyond the horizon'} "
                 f"(5 %: {il['p05'] or 'beyond'}, 95 %: {il['p95'] or 'beyond'})", fontsize=8, loc="left")
    ax.legend(fontsize=6, loc="upper left", ncol=3)
    fig.suptitle("forecast: the twin's bands (posterior draws) and the linear trend of SD through the surveys",
                 fontsize=9)
    return fig


def calibration_figures(summary: Mapping[str, Any], posterior, out_dir: str | Path) -> list[Path]:
    """Write ``posterior.png`` and ``factor.png`` into ``out_dir``; return their paths."""
    out = Path(out_dir)
    return [save(posterior_figure(summary, posterior.alpha_mm, posterior.beta), out / "posterior.png"),
            save(factor_figure(summary), out / "factor.png")]


def forecast_figures(fc: Mapping[str, Any], out_dir: str | Path) -> list[Path]:
    """Write ``fan.png`` into ``out_dir``; return its path in a list."""
    return [save(fan_figure(fc), Path(out_dir) / "fan.png")]
