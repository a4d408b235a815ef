"""The prediction on the paper's case: convergence in ΔN, the speed trend, the CLI.

Each full prediction of the paper's case (1/4 bogie, 360 km/h, 90 m, 20 increments) takes about
2 s, so the runs are shared between the tests of this module.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from track_twin.cli import main
from track_twin.core.track import Track
from track_twin.scenario.prediction import build_prediction

# y_max out of reach, so every run stops at N_max = 1e6 and the settlements are comparable
# at the same N (with the default y_max = 5 mm the paper's case stops right at the boundary).
FAR = 0.1


def predict(**prediction):
    prediction.setdefault("y_max", FAR)
    return build_prediction({"prediction": prediction}).run()


@pytest.fixture(scope="module")
def runs():
    return {
        "50k": predict(),
        "25k": predict(delta_cycles=25_000.0),
        "adaptive": predict(adaptive=True, max_increment=2.5e-4),
        "explicit50k": predict(scheme="explicit"),
        "200kmh": build_prediction({"prediction": {"y_max": FAR}}, speed_kmh=200.0).run(),
    }


@pytest.mark.slow
def test_halving_delta_n_changes_max_settlement_less_than_2_percent(runs):
    """Issue 5: halving ΔN changes the final max settlement by < 2 % (measured 0.45 %).

    The default scheme extrapolates d to the middle of each block (second order in ΔN); the
    paper's explicit loop (d of the block's first passage, first order) changes by 4.2 % on
    this case — the settlement feeds back strongly into the loads — which is why it is not the
    default.  The explicit run is checked to be the worse one, so the comparison can fail.
    """
    a, b = runs["50k"].max_settlement_m, runs["25k"].max_settlement_m
    assert runs["50k"].load_cycles == runs["25k"].load_cycles == 1.0e6
    assert abs(b / a - 1) < 0.02
    assert abs(runs["explicit50k"].max_settlement_m / b - 1) > abs(a / b - 1)


@pytest.mark.slow
def test_adaptive_within_1_percent_with_fewer_passages(runs):
    """Adaptive ΔN (largest increment <= 0.25 mm) within 1 % of the ΔN/2 run (measured
    0.34 %), with fewer passages than that run (26 vs 41)."""
    ref, ad = runs["25k"], runs["adaptive"]
    assert abs(ad.max_settlement_m / ref.max_settlement_m - 1) < 0.01
    assert ad.passages < ref.passages


@pytest.mark.slow
def test_settlement_never_decreases_and_360_settles_more_than_200(runs):
    for res in runs.values():
        tau = np.array([r.tau_m for r in res.records])
        assert np.all(np.diff(tau, axis=0) >= 0)
    fast, slow = runs["50k"], runs["200kmh"]
    assert fast.max_settlement_m > 1.3 * slow.max_settlement_m  # measured 5.36 vs 2.9 mm
    assert fast.mean_settlement_m > slow.mean_settlement_m


def test_settlement_carried_to_the_rail_line():
    """A uniform settlement moves the rail down by the same amount (relative 1e-12); a long
    wave is followed to within 1 % of its amplitude (the rail bridges only short waves)."""
    track = Track()
    x = np.linspace(0.0, 90.0, 901)
    w = track.settled_rail_deflection(np.full(track.sleeper_x_m.size, 2e-3), x)
    np.testing.assert_allclose(w, 2e-3, rtol=1e-12)
    tau = 1e-3 * (1 + np.sin(2 * np.pi * track.sleeper_x_m / 30.0))
    w = track.settled_rail_deflection(tau, x)
    assert np.max(np.abs(w - np.interp(x, track.sleeper_x_m, tau))) < 1e-5


def test_predict_cli_json(tmp_path, capsys):
    cfg = tmp_path / "short.yaml"
    cfg.write_text("prediction:\n  n_max: 1e5\n  traffic_rate: 20000\n  start_date: '2027-01-01'\n"
                   "passage:\n  end_x_m: 40.0\n")
    rc = main(["predict", "--config", str(cfg), "--json", "--quiet", "--out", str(tmp_path / "out")])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("load_cycles", "iterations", "max_settlement_m", "stop_reason", "cycles_to_intervention"):
        assert key in out
    assert out["load_cycles"] == 1e5 and out["stop_reason"] == "N_max reached"
    assert out["iterations"] == 2
    assert 0 < out["max_settlement_m"] < 5e-3
    for name in ("prediction.json", "settlement.csv", "profile_evolution.png", "contact_force.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0


@pytest.mark.parametrize(
    "body, words",
    [
        ("settlement:\n  law: nonsense\n", "settlement.law"),
        ("prediction:\n  delta_cycles: 0\n", "prediction.delta_cycles"),
        ("prediction:\n  y_max: -1e-3\n", "prediction.y_max"),
        ("prediction:\n  traffic:\n    - {speed_kmh: 300, share: 0.5}\n    - {speed_kmh: 200, share: 0.4}\n",
         "share"),
        ("prediction:\n  colour: red\n", "prediction.colour"),
    ],
)
def test_predict_bad_input_one_line_exit_1(tmp_path, body, words):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(body)
    proc = subprocess.run(
        [sys.executable, "-m", "track_twin", "predict", "--config", str(cfg)],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], proc.stderr
