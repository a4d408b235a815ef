"""Figures of a replay (:mod:`track_twin.scenario.replay`): measured and predicted sensor
signals of a passage, measured and predicted profile at a survey, error per survey."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.en13848 import band_filter
from .figures import new_figure, save

__all__ = ["replay_figures"]

_SCALE = {"sleeper_displacement": (1e3, "mm"), "rail_displacement": (1e3, "mm"), "acceleration": (1.0, "m/s²"),
          "rail_seat_load": (1e-3, "kN")}


def _passage_figure(result, run, k: int, path: Path) -> Path:
    p = run.sensors.passages[k]
    cmp, pred = result.passages[k], result.passage_predictions[k]
    table = run.sensors.table
    n = len(table.sensors)
    fig = new_figure((8.0, 1.6 * n + 0.8))
    t = np.arange(p.n_samples) / p.sample_rate_hz
    lag = cmp.lag_samples
    tp = (np.arange(pred.shape[1]) + lag) / p.sample_rate_hz
    for j, s in enumerate(table.sensors):
        ax = fig.add_subplot(n, 1, j + 1)
        f, unit = _SCALE[s.quantity]
        ax.plot(t, f * p.samples[j], lw=0.6, color="0.55", label="measured")
        ax.plot(tp, f * pred[j], lw=0.9, color="C3", label="predicted")
        r = cmp.sensors[j]
        ax.set_ylabel(f"{s.sensor_id} ({unit})")
        ax.set_title(f"{s.sensor_id} at {s.chainage_m:.1f} m: RMS error {f * r.rms_error:.4g} {unit}, "
                     f"peak error {f * r.peak_error:+.4g} {unit}", fontsize=8, loc="left")
        if j == 0:
            ax.legend(fontsize=7, loc="upper right")
    ax.set_xlabel("time after the passage's first sample (s)")
    fig.suptitle(f"passage {p.index}, {p.start.isoformat(timespec='seconds')} (positive down)", fontsize=9)
    return save(fig, path)


def _survey_figure(result, k: int, band_m, path: Path) -> Path:
    chain, meas, pred = result.survey_levels[k]
    c = result.surveys[k]
    fig = new_figure((8.0, 4.5))
    ax = fig.add_subplot(2, 1, 1)
    ax.plot(chain, 1e3 * meas, lw=0.7, color="0.5", label="measured (registered)")
    ax.plot(chain, 1e3 * pred, lw=1.0, color="C0", label="predicted")
    ax.set_ylabel("level (mm, up)")
    ax.legend(fontsize=7)
    ax.set_title(f"survey {c.date}: D1 max measured {1e3 * c.d1_max_measured_m:.2f} mm, predicted "
                 f"{1e3 * c.d1_max_predicted_m:.2f} mm, D1 correlation {c.d1_correlation:.3f}", fontsize=8, loc="left")
    ax2 = fig.add_subplot(2, 1, 2, sharex=ax)
    step = float(chain[1] - chain[0])
    ok = np.isfinite(meas)
    m = np.interp(chain, chain[ok], meas[ok])
    ax2.plot(chain, 1e3 * band_filter(m, step, band_m), lw=0.7, color="0.5", label="measured")
    ax2.plot(chain, 1e3 * band_filter(pred, step, band_m), lw=1.0, color="C0", label="predicted")
    ax2.set_ylabel(f"D1 band {band_m[0]:g}-{band_m[1]:g} m (mm)")
    ax2.set_xlabel("chainage (m)")
    return save(fig, path)


def _error_figure(result, path: Path) -> Path:
    fig = new_figure((8.0, 4.0))
    ax = fig.add_subplot(1, 2, 1)
    dates = [s.date for s in result.surveys]
    x = np.arange(len(dates))
    sd = np.array([100 * max(abs(e) for e in s.sd_relative_error) for s in result.surveys])
    d1 = np.array([100 * (s.d1_max_predicted_m - s.d1_max_measured_m) / s.d1_max_measured_m for s in result.surveys])
    ax.plot(x, sd, "o-", label="|SD of D1 error|, worst segment")
    ax.plot(x, d1, "s--", label="D1 max error")
    ax.axhline(0, color="0.7", lw=0.6)
    ax.set_xticks(x, dates, rotation=30, fontsize=7)
    ax.set_ylabel("predicted - measured (%)")
    ax.set_title("geometry at each survey", fontsize=9)
    ax.legend(fontsize=7)
    ax2 = fig.add_subplot(1, 2, 2)
    for j in range(len(result.passages[0].sensors) if result.passages else 0):
        sid = result.passages[0].sensors[j].sensor_id
        rms = [p.sensors[j].rms_error for p in result.passages]
        ax2.semilogy(range(len(rms)), rms, "o-", label=sid)
    ax2.set_xlabel("recorded passage")
    ax2.set_ylabel("RMS error (SI unit of the sensor)")
    ax2.set_title("sensor residual per passage", fontsize=9)
    if result.passages:
        ax2.legend(fontsize=7)
    return save(fig, path)


def replay_figures(result, run, out_dir, band_m=(3.0, 25.0)) -> list[str]:
    """Write the replay's figures into ``out_dir``; returns their paths (those it could draw:
    a replay stopped before its first passage or survey has fewer)."""
    d = Path(out_dir)
    out = []
    if result.passages:
        out.append(str(_passage_figure(result, run, 0, d / "passage_signals.png")))
    if result.surveys:
        out.append(str(_survey_figure(result, len(result.surveys) - 1, band_m, d / "survey_profile.png")))
        out.append(str(_error_figure(result, d / "error_per_survey.png")))
    return out
