"""Prediction figures render (Agg) from a small run and reject what they cannot draw."""

from __future__ import annotations

import numpy as np
import pytest

from track_twin.core.errors import InputError
from track_twin.core.settlement_loop import PredictionConfig, run_prediction
from track_twin.scenario.figures import save
from track_twin.scenario.prediction_figures import (
    contact_force_figure,
    profile_evolution_figure,
    settlement_at_points_figure,
    settlement_vs_cycles_figure,
)

XS = np.arange(20) * 0.6
XG = np.arange(0.0, XS[-1] + 1e-9, 0.3)


def _run(d0, keep_levels=True):
    def respond(i, level):
        return {"sleeper_deflection_max_m": d0 - 0.2 * np.interp(XS, XG, level)}

    return run_prediction(
        PredictionConfig(n_max=2e5), respond, lambda t: -np.interp(XG, XS, t),
        1e-4 * np.sin(XG), sleeper_x_m=XS, grid_x_m=XG, keep_levels=keep_levels,
    )


def test_figures_render(tmp_path):
    slow, fast = _run(0.9e-3), _run(1.2e-3)
    figs = {
        "profile": profile_evolution_figure(fast),
        "points": settlement_at_points_figure({"200 km/h": slow, "360 km/h": fast}, [3.0, 6.0]),
        "max_mean": settlement_vs_cycles_figure({"200 km/h": slow, "360 km/h": fast}),
        "force": contact_force_figure({
            "first": (XS, 8e4 + 1e3 * np.sin(XS)), "last": (XS, 8e4 + 3e3 * np.sin(XS)),
        }),
    }
    for name, fig in figs.items():
        p = save(fig, tmp_path / f"{name}.png")
        assert p.stat().st_size > 5000, name  # a blank 960x540 PNG is ~3 kB
    lines = figs["profile"].axes[0].get_lines()
    assert len(lines) == len(fast.records)  # 5 records <= 6 default profiles
    np.testing.assert_allclose(lines[-1].get_ydata(), 1e3 * fast.records[-1].level_m)


def test_figures_reject_missing_data():
    with pytest.raises(InputError, match="keep_levels"):
        profile_evolution_figure(_run(1e-3, keep_levels=False))
    with pytest.raises(InputError, match="equal length"):
        contact_force_figure({"bad": (XS, XS[:-1])})
