"""Survey quality on the line's chainage: shared 200 m segments, D1 and D2 SD per segment."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from track_twin.core.en13848 import QualityConfig, band_gain
from track_twin.core.errors import InputError
from track_twin.core.irregularity import synthesize_profile
from track_twin.field.survey import Survey, write_survey_csv
from track_twin.field.survey_quality import default_origin_m, survey_quality

ROOT = Path(__file__).resolve().parents[2]


def _sines(start, length, a10=2e-3, b50=3e-3, step=0.25):
    c = start + step * np.arange(int(round(length / step)) + 1)
    return Survey(c, a10 * np.sin(2 * np.pi * c / 10.0) + b50 * np.sin(2 * np.pi * c / 50.0 + 0.3), None, step_m=step)


def test_sd_of_d1_and_d2_per_segment_against_the_closed_form():
    # a 10 m wave (D1 only) and a 50 m wave (D2 only): over whole periods the SD of a sine is
    # amplitude/sqrt(2); the filter gains at these wavelengths (band_gain) scale it
    s = _sines(97_930.0, 1_400.0)
    q = survey_quality(s, rails=("left",))
    rep = q.reports["left"]
    assert q.origin_m == 97_800.0
    starts = [seg.start_m for seg in rep.segments]
    assert starts == [97_800.0 + 200.0 * k for k in range(8)]
    g1 = band_gain([10.0, 50.0], 0.25, (3.0, 25.0))
    g2 = band_gain([10.0, 50.0], 0.25, (25.0, 70.0))
    d1_expected = math.hypot(2e-3 * g1[0], 3e-3 * g1[1]) / math.sqrt(2)
    d2_expected = math.hypot(2e-3 * g2[0], 3e-3 * g2[1]) / math.sqrt(2)
    # interior segments (more than 3 x 70 m from the ends, where the reflection padding acts)
    interior = [(a, b) for a, b in zip(rep.segments, rep.segments_d2) if a.complete and
                a.start_m > s.start_m + 200 and a.end_m < s.end_m - 200]
    assert len(interior) >= 3
    for a, b in interior:
        assert a.sd_m == pytest.approx(d1_expected, rel=2e-3)
        assert b.sd_m == pytest.approx(d2_expected, rel=2e-3)
    assert not rep.segments[0].complete and not rep.segments[-1].complete


def test_two_surveys_of_one_section_share_their_segments():
    truth = synthesize_profile("german_low", 2_300.0, 0.05, 3, (1.0, 120.0), x0_m=97_850.0)
    rng = np.random.default_rng(1)

    def survey(start, length):
        c = start + 0.25 * np.arange(int(length / 0.25) + 1)
        lv = np.interp(c, truth.x_m, truth.level_m) * 3
        return Survey(c, lv + rng.normal(0, 2e-4, c.size), lv + rng.normal(0, 2e-4, c.size))

    a = survey_quality(survey(98_013.0, 1_950.0))
    b = survey_quality(survey(97_951.5, 2_080.0))
    sa = {s.start_m: s for s in a.reports["mean"].segments if s.complete}
    sb = {s.start_m: s for s in b.reports["mean"].segments if s.complete}
    common = sorted(set(sa) & set(sb))
    assert common == [98_200.0 + 200.0 * k for k in range(8)]
    for k in common:  # same track, independent noise: SDs agree to a few per cent
        assert sa[k].sd_m == pytest.approx(sb[k].sd_m, rel=0.03)


def test_explicit_origin_and_bad_rail():
    s = _sines(98_000.0, 600.0)
    q = survey_quality(s, QualityConfig(), rails=("left", "mean"), origin_m=98_100.0)
    assert [seg.start_m for seg in q.reports["mean"].segments] == [97_900.0, 98_100.0, 98_300.0, 98_500.0]
    assert default_origin_m(s) == 98_000.0
    with pytest.raises(InputError, match="no right rail"):
        survey_quality(s, rails=("right",))


def test_cli_analyze_survey_csv(tmp_path):
    write_survey_csv(tmp_path / "s.csv", _sines(98_013.0, 990.0))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = lambda *a: subprocess.run([sys.executable, "-m", "track_twin", "irregularity", "analyze", *a],
                                    cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    r = run("s.csv", "--speed-kmh", "300")
    assert r.returncode == 0, r.stderr
    assert "segments of 200 m from km 98.000" in r.stdout
    assert "   98.200- 98.400" in r.stdout and "D2 SD (mm)" in r.stdout
    r = run("s.csv", "--speed-kmh", "300", "--segment-origin-km", "98.1", "--rail", "left", "--json")
    out = json.loads(r.stdout)
    assert out["segment_origin_m"] == 98_100.0
    rows = out["rails"]["left"]["segments_table"]
    assert rows[1]["start_m"] == 98_100.0 and rows[1]["complete"] and rows[1]["d2_sd_m"] > 0
    (tmp_path / "p.csv").write_text("x_m,level_m\n" + "".join(f"{0.1 * i},{1e-3 * math.sin(i / 20)}\n" for i in range(900)))
    r = run("p.csv", "--speed-kmh", "300", "--rail", "left")
    assert r.returncode == 1 and "apply to a survey CSV" in r.stderr
