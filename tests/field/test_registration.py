"""Registration of two surveys: imposed offsets recovered, unrelated and disjoint surveys refused."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from track_twin.core.errors import InputError
from track_twin.core.irregularity import synthesize_profile
from track_twin.field.registration import register
from track_twin.field.survey import Survey, write_survey_csv

ROOT = Path(__file__).resolve().parents[2]
STEP = 0.25
NOISE_M = 0.3e-3  # measurement noise of an inspection car, m (about a tenth of the D1 SD)


def _truth(seed, start=97_950.0, length=2_100.0):
    # a broad band (1-120 m): the surveys carry more than D1, as measured ones do
    return synthesize_profile("german_low", length, 0.05, seed, (1.0, 120.0), x0_m=start)


def _survey(truth, offset_m, rng, start=98_000.0, length=2_000.0, nan_run=None):
    """A survey whose recorded chainage is the true one minus ``offset_m`` (so adding
    ``offset_m`` registers it), with noise on both rails."""
    c = start + STEP * np.arange(int(length / STEP) + 1)
    lv = np.interp(c + offset_m, truth.x_m, truth.level_m)
    left = lv + rng.normal(0, NOISE_M, c.size)
    right = lv + rng.normal(0, NOISE_M, c.size)
    if nan_run is not None:
        left[nan_run] = np.nan
    return Survey(c, left, right, step_m=STEP)


@pytest.mark.parametrize("offset_m, rail", [(3.37, "mean"), (-11.62, "left"), (0.1, "right"), (17.9, "mean")])
def test_recovers_an_imposed_offset_within_one_step(offset_m, rail):
    rng = np.random.default_rng(7)
    t = _truth(1)
    ref = _survey(t, 0.0, rng)
    other = _survey(t, offset_m, rng, nan_run=slice(3000, 3003))
    r = register(ref, other, rail=rail)
    # the requirement is one sampling step; the parabola does much better on noisy data
    assert abs(r.offset_m - offset_m) < STEP
    assert abs(r.offset_m - offset_m) < 0.1 * STEP
    assert r.correlation > 0.95 > r.correlation_unshifted or abs(offset_m) < 1.0
    # applying it lines the surveys up: registering again gives ~0
    again = register(ref, other.shifted(r.offset_m), rail=rail)
    assert abs(again.offset_m) < 0.05 * STEP


def test_refuses_two_unrelated_profiles():
    rng = np.random.default_rng(3)
    for seed in range(2, 8):
        ref = _survey(_truth(1), 0.0, rng)
        other = _survey(_truth(seed + 10), 0.0, rng)
        with pytest.raises(InputError, match="below the .* needed to trust it|edge of the search"):
            register(ref, other)


def test_refuses_short_unrelated_overlaps_the_data_driven_threshold_rises():
    # 150 m surveys: unrelated profiles can exceed the 0.5 floor; the N_eff term refuses them
    rng = np.random.default_rng(4)
    accepted = 0
    for seed in range(20):
        ref = _survey(_truth(1), 0.0, rng, length=150.0)
        other = _survey(_truth(seed + 40), 0.0, rng, length=150.0)
        try:
            register(ref, other, search_m=10.0)
            accepted += 1
        except InputError:
            pass
    assert accepted == 0


def test_refuses_surveys_that_do_not_overlap_enough():
    rng = np.random.default_rng(5)
    t = _truth(1, length=4_200.0)
    ref = _survey(t, 0.0, rng, length=1_000.0)
    with pytest.raises(InputError, match="do not overlap"):
        register(ref, _survey(t, 0.0, rng, start=99_500.0, length=1_000.0))
    with pytest.raises(InputError, match=r"overlap over 110.0 m only .* at least 100 m .*±20 m"):
        register(ref, _survey(t, 0.0, rng, start=98_890.0, length=1_000.0))


def test_refuses_a_peak_at_the_edge_of_the_search():
    rng = np.random.default_rng(6)
    t = _truth(1)
    with pytest.raises(InputError, match="edge of the search"):
        register(_survey(t, 0.0, rng), _survey(t, 10.4, rng), search_m=10.0)


def test_cli_register_json(tmp_path):
    rng = np.random.default_rng(8)
    t = _truth(2)
    write_survey_csv(tmp_path / "a.csv", _survey(t, 0.0, rng))
    write_survey_csv(tmp_path / "b.csv", _survey(t, -5.3, rng))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "track_twin", "survey", "register", "a.csv", "b.csv", "--json",
                        "--out", "b_shifted.csv"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert abs(out["offset_m"] + 5.3) < STEP
    assert out["correlation"] > 0.95 and out["correlation_unshifted"] < 0.5
    assert (tmp_path / "b_shifted.csv").exists()
    write_survey_csv(tmp_path / "c.csv", _survey(_truth(9), 0.0, rng))
    r = subprocess.run([sys.executable, "-m", "track_twin", "survey", "register", "a.csv", "c.csv"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "needed to trust it" in r.stderr
