"""A measured profile longer than the track model: a window of chainage, track length and wheel
run set together, an optional band-pass, and the refusals that replace silent truncation."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from track_twin.core.en13848 import band_gain
from track_twin.core.errors import ConfigError, InputError
from track_twin.field.survey import Survey, write_survey_csv
from track_twin.scenario.assemble import build_scenario
from track_twin.scenario.config import load_config
from track_twin.scenario.prediction import build_prediction

ROOT = Path(__file__).resolve().parents[2]
SHORT = {"passage": {"start_x_m": 10.0, "end_x_m": 30.0}, "track": {"length_m": 40.2}}


@pytest.fixture()
def survey_csv(tmp_path):
    # 2 km on km 98: a 10 m wave (D1) and a 60 m wave (outside 3-25 m), 0.25 m step
    c = 98_000.0 + 0.25 * np.arange(8001)
    lv = 1e-3 * np.sin(2 * np.pi * c / 10.0) + 2e-3 * np.sin(2 * np.pi * c / 60.0)
    path = tmp_path / "s.csv"
    write_survey_csv(path, Survey(c, lv, 0.5 * lv, line_id="L", step_m=0.25))
    return path


def test_window_sets_track_length_and_wheel_run_together(survey_csv):
    sc = build_scenario({}, irregularity_csv=str(survey_csv), from_km=98.3, to_km=98.4, rail="left")
    assert sc.track.config.length_m == pytest.approx(120.0)  # 10 m lead + 100 m + 10 m tail
    assert (sc.passage.start_x_m, sc.passage.end_x_m) == (10.0, 110.0)
    assert sc.section.origin_m == 98_290.0
    x = 10.0  # chainage 98 300 m
    want = 1e-3 * math.sin(2 * math.pi * 98_300 / 10) + 2e-3 * math.sin(2 * math.pi * 98_300 / 60)
    assert sc.profile.at(x) == pytest.approx(want, abs=1e-7)
    assert sc.profile.x_m[0] == 0.0 and sc.profile.x_m[-1] <= 120.0
    assert "track model 120 m, wheels run x = 10-110 m" in " ".join(sc.notes)
    assert "unfiltered" in sc.profile_source and sc.describe()["measured_section"]["from_m"] == 98_300.0


def test_band_pass_of_the_input_profile(survey_csv):
    sc = build_scenario({}, irregularity_csv=str(survey_csv), from_km=98.5, to_km=98.6, band_m=(3.0, 25.0))
    c = sc.profile.x_m + sc.section.origin_m
    g10, g60 = band_gain([10.0, 60.0], 0.25, (3.0, 25.0))
    mean = 0.75  # mean of left (1) and right (0.5)
    want = mean * (1e-3 * g10 * np.sin(2 * np.pi * c / 10.0) + 2e-3 * g60 * np.sin(2 * np.pi * c / 60.0))
    # far (> 500 m) from the survey's ends the zero-phase filter is the gain alone (phase 0)
    np.testing.assert_allclose(sc.profile.level_m, want, atol=2e-6)
    assert g60 < 0.02 and "band-passed to 3-25 m" in sc.profile_source


def test_refusals_instead_of_silent_truncation(survey_csv, tmp_path):
    with pytest.raises(InputError, match=r"covers km 98.000-100.000 .* beyond the 90 m track model: .*`measured.from_km`/`measured.to_km`"):
        build_scenario({}, irregularity_csv=str(survey_csv))
    with pytest.raises(InputError, match=r"window km 97.900-98.100 is not inside"):
        build_scenario({}, irregularity_csv=str(survey_csv), from_km=97.9, to_km=98.1)
    with pytest.raises(ConfigError, match="go together"):
        build_scenario({}, irregularity_csv=str(survey_csv), from_km=98.1)
    with pytest.raises(ConfigError, match="apply to a measured profile"):
        build_scenario({}, from_km=98.1, to_km=98.2)
    # an x_m,level_m profile longer than the model is refused the same way (it used to run
    # over its first 90 m)
    p = tmp_path / "long.csv"
    p.write_text("x_m,level_m\n" + "".join(f"{0.1 * i:.1f},{1e-3 * math.sin(i / 30)}\n" for i in range(3001)))
    with pytest.raises(InputError, match="beyond the 90 m track model"):
        build_scenario({}, irregularity_csv=str(p))
    sc = build_scenario({}, irregularity_csv=str(p), from_km=0.1, to_km=0.15)
    assert sc.track.config.length_m == pytest.approx(70.2) and sc.section.origin_m == pytest.approx(90.0)


def test_a_profile_that_fits_the_model_runs_as_before(tmp_path):
    p = tmp_path / "p.csv"
    p.write_text("x_m,level_m\n" + "".join(f"{0.1 * i:.1f},{1e-3 * math.sin(i / 30)}\n" for i in range(901)))
    sc = build_scenario({}, irregularity_csv=str(p))
    assert sc.track.config.length_m == 90.0 and (sc.passage.start_x_m, sc.passage.end_x_m) == (10.0, 80.0)
    assert sc.profile.n == 901 and sc.section.from_m is None


def test_passage_and_prediction_on_a_window_from_config_keys(survey_csv, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(f"measured:\n  file: {survey_csv}\n  rail: right\n  from_km: 98.2\n  to_km: 98.22\n"
                   "prediction:\n  n_max: 1.0e+5\n")
    config = load_config(cfg)
    sc = build_scenario(config, vehicle="paper-quarter-bogie")
    res = sc.run()
    assert res.success
    assert res.wheel_x_m.min() == pytest.approx(10.0) and res.wheel_x_m.max() == pytest.approx(30.0, abs=0.01)
    setup = build_prediction(config)
    assert setup.grid_x_m[-1] <= setup.base.track.config.length_m
    out = setup.run()
    assert out.iterations == 2 and out.max_settlement_m > 0


def test_cli_passage_says_what_it_did(survey_csv, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "track_twin", "passage", "--irregularity", str(survey_csv),
                        "--from-km", "98.2", "--to-km", "98.22", "--band-m", "3", "25", "--json"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["input_band_m"] == [3.0, 25.0]
    sec = out["scenario"]["measured_section"]
    assert sec["track_length_m"] == pytest.approx(40.2) and sec["wheel_run_x_m"] == [10.0, 30.0]
    assert "band-passed to 3-25 m" in out["scenario"]["irregularity"]
    r = subprocess.run([sys.executable, "-m", "track_twin", "passage", "--irregularity", str(survey_csv)],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    # the library names the config keys; the CLI adds the options that set them
    assert r.returncode == 1 and r.stderr.count("\n") == 1
    assert "`measured.from_km` (--from-km)/`measured.to_km` (--to-km)" in r.stderr, r.stderr


def test_a_gap_elsewhere_on_the_line_does_not_refuse_the_window(tmp_path):
    c = 98_000.0 + 0.25 * np.arange(8001)
    lv = 1e-3 * np.sin(2 * np.pi * c / 10.0)
    lv[400:403] = np.nan  # km 98.100: a 1 m gap, far from the window
    write_survey_csv(tmp_path / "g.csv", Survey(c, lv, None))
    sc = build_scenario({}, irregularity_csv=str(tmp_path / "g.csv"), from_km=99.0, to_km=99.05)
    assert np.isfinite(sc.profile.level_m).all()
    with pytest.raises(InputError, match=r"gap of 1 m .* longer than max_gap_m = 0 m"):
        build_scenario({}, irregularity_csv=str(tmp_path / "g.csv"), from_km=98.1, to_km=98.15)
