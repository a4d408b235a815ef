"""The survey type and the project's survey CSV: round trip, windows, profiles, bad input."""

from __future__ import annotations

import datetime as dt
import io
import math

import numpy as np
import pytest

from track_twin.core.errors import InputError
from track_twin.field.survey import Survey, read_survey_csv, write_survey_csv


def _survey(n=41, step=0.25, start=98_000.0):
    c = start + step * np.arange(n)
    left = 1e-3 * np.sin(c / 7.0)
    right = 1e-3 * np.cos(c / 5.0)
    left[5] = np.nan
    return Survey(c, left, right, date=dt.date(2026, 3, 2), line_id="L1", track_id="2", source="car A")


def test_round_trip_keeps_values_to_the_printed_precision(tmp_path):
    s = _survey()
    write_survey_csv(tmp_path / "s.csv", s)
    r = read_survey_csv(tmp_path / "s.csv")
    assert (r.line_id, r.track_id, r.date, r.source, r.step_m) == ("L1", "2", dt.date(2026, 3, 2), "car A", 0.25)
    np.testing.assert_allclose(r.chainage_m, s.chainage_m, atol=5e-5)
    np.testing.assert_allclose(r.left_m, s.left_m, atol=5e-8, equal_nan=True)
    np.testing.assert_allclose(r.right_m, s.right_m, atol=5e-8)
    assert math.isnan(r.left_m[5])


def test_mean_level_keeps_a_one_rail_gap_missing():
    s = _survey()
    mean = s.level("mean")
    assert math.isnan(mean[5])
    assert mean[6] == pytest.approx(0.5 * (s.left_m[6] + s.right_m[6]))


def test_window_and_profile_origin():
    s = _survey()
    w = s.window(98_002.0, 98_008.0)
    assert w.start_m == pytest.approx(98_002.0) and w.end_m == pytest.approx(98_008.0)
    prof, gaps = w.to_profile("right", origin_m=98_000.0)
    assert prof.x_m[0] == pytest.approx(2.0)
    assert gaps.n_interpolated == 0
    with pytest.raises(InputError, match="not inside the survey"):
        s.window(97_990.0, 98_005.0)


def test_one_rail_survey_writes_one_level_column():
    s = Survey([0.0, 1.0, 2.0], right_m=[0.0, 1e-3, 0.0])
    buf = io.StringIO()
    write_survey_csv(buf, s)
    assert "chainage_m,right_m\n" in buf.getvalue()
    with pytest.raises(InputError, match="no left rail"):
        s.level("left")


@pytest.mark.parametrize(
    "body, message",
    [
        ("chainage_m,left_m\n0,0\n1,0\n", "not a survey CSV"),
        ("# format: track_twin-survey/1\nchainage_m,height\n0,0\n1,0\n", "survey header"),
        ("# format: track_twin-survey/1\nchainage_m,left_m\n0,0\n0,0\n", "repeated"),
        ("# format: track_twin-survey/1\nchainage_m,left_m\n0,0\n1,x\n", ":4: not a number"),
        ("# format: track_twin-survey/1\n# date: 2026-13-01\nchainage_m,left_m\n0,0\n1,0\n", "not an ISO date"),
    ],
)
def test_bad_survey_csv_is_named(tmp_path, body, message):
    p = tmp_path / "bad.csv"
    p.write_text(body)
    with pytest.raises(InputError, match=message):
        read_survey_csv(p)


def test_non_utf8_survey_is_refused(tmp_path):
    p = tmp_path / "gbk.csv"
    p.write_bytes("# format: track_twin-survey/1\n# source: 里程\nchainage_m,left_m\n0,0\n1,0\n".encode("gbk"))
    with pytest.raises(InputError, match="not UTF-8"):
        read_survey_csv(p)
