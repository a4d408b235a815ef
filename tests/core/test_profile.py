"""Profile dataclass and CSV I/O: validation, round trip, measured-profile gaps and bad rows."""

from __future__ import annotations

import numpy as np
import pytest

from track_twin.core.errors import InputError
from track_twin.core.profile import Profile, fill_gaps, read_profile_csv, write_profile_csv


def _write(tmp_path, text, name="p.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _one_line(exc) -> str:
    msg = str(exc.value)
    assert "\n" not in msg and msg
    return msg


# -- the dataclass ----------------------------------------------------------------------------
def test_profile_holds_float_arrays_and_interpolates_linearly():
    p = Profile([0, 1, 2, 4], [0.0, 1.0, 0.0, -2.0])
    assert p.x_m.dtype == float and p.level_m.dtype == float
    assert p.n == 4 and p.length_m == 4.0 and not p.is_uniform
    assert p.at(0.5) == pytest.approx(0.5)
    assert p.at(3.0) == pytest.approx(-1.0)
    np.testing.assert_allclose(p.at([0.0, 1.5, 4.0]), [0.0, 0.5, -2.0])
    with pytest.raises(ValueError):
        p.x_m[0] = 5.0  # frozen arrays too, not only the attributes


def test_at_refuses_to_extrapolate():
    p = Profile([0.0, 1.0], [0.0, 1.0])
    with pytest.raises(InputError) as exc:
        p.at(1.5)
    assert "outside the profile" in _one_line(exc)


@pytest.mark.parametrize(
    "x, z, words",
    [
        ([0, 2, 1], [0, 0, 0], "index 2 (1 m) is not increasing"),
        ([0, 1, 1], [0, 0, 0], "index 2 (1 m) is duplicated"),
        ([0, 1, 2], [0, np.nan, 0], "index 1"),
        ([0, np.inf], [0, 0], "not finite"),
        ([0], [0], "at least 2"),
        ([0, 1], [0, 1, 2], "same length"),
    ],
)
def test_profile_rejects_bad_data(x, z, words):
    with pytest.raises(InputError) as exc:
        Profile(x, z)
    assert words in _one_line(exc)


def test_resampled_is_uniform_and_exact_on_linear_data():
    p = Profile([0.0, 0.3, 1.0, 2.0], [0.0, 0.3, 1.0, 2.0])
    r = p.resampled(0.25)
    assert r.is_uniform and r.n == 9
    np.testing.assert_allclose(r.level_m, r.x_m, atol=1e-15)


# -- CSV round trip ---------------------------------------------------------------------------
@pytest.mark.parametrize("header", [True, False])
def test_csv_round_trip_is_exact(tmp_path, header):
    rng = np.random.default_rng(3)
    p = Profile(np.arange(50) * 0.1, rng.normal(0, 1e-3, 50))
    f = tmp_path / "sub" / "p.csv"
    write_profile_csv(f, p, header=header)
    assert f.read_text().startswith("x_m,level_m\n") == header
    q, gaps = read_profile_csv(f)
    assert not gaps.gaps
    np.testing.assert_array_equal(q.x_m, p.x_m)
    np.testing.assert_array_equal(q.level_m, p.level_m)


def test_comments_and_blank_lines_are_ignored(tmp_path):
    f = _write(tmp_path, "# measured by car 7\nx_m,level_m\n\n0,0.001\n0.5,0.002\n# end\n")
    q, _ = read_profile_csv(f)
    np.testing.assert_array_equal(q.level_m, [0.001, 0.002])


# -- gaps -------------------------------------------------------------------------------------
def test_short_gap_is_interpolated_and_reported(tmp_path):
    # x = 0..2 m at 0.25 m; levels 2x mm, samples at 1.0 and 1.25 m missing (gap 0.75 m)
    rows = []
    for k in range(9):
        x = 0.25 * k
        rows.append(f"{x},{'nan' if k == 4 else ('' if k == 5 else 2e-3 * x)}")
    f = _write(tmp_path, "x_m,level_m\n" + "\n".join(rows) + "\n")
    q, rep = read_profile_csv(f, max_gap_m=1.0)
    np.testing.assert_allclose(q.level_m, 2e-3 * q.x_m, rtol=0, atol=1e-15)
    assert len(rep.gaps) == 1 and rep.n_interpolated == 2
    g = rep.gaps[0]
    assert (g.start_m, g.end_m, g.length_m, g.action) == (1.0, 1.25, 0.75, "interpolated")
    assert (g.first_line, g.last_line) == (6, 7)  # header is line 1
    assert "interpolated 2 missing sample(s)" in rep.lines()[0]


def test_long_gap_is_refused_with_its_extent(tmp_path):
    rows = [f"{0.5 * k},{'nan' if 4 <= k <= 8 else 0.001}" for k in range(20)]
    f = _write(tmp_path, "\n".join(rows) + "\n")
    with pytest.raises(InputError) as exc:
        read_profile_csv(f, max_gap_m=1.0)
    msg = _one_line(exc)
    assert "gap of 3 m" in msg and "x = 2-4 m" in msg and "lines 5-9" in msg
    assert "max_gap_m = 1 m" in msg
    # the same file passes with a larger limit
    q, rep = read_profile_csv(f, max_gap_m=3.0)
    assert rep.n_interpolated == 5 and q.n == 20


def test_gaps_at_the_ends_are_trimmed_and_reported():
    x = np.arange(10) * 0.5
    z = np.where((x < 1.0) | (x > 3.6), np.nan, 0.001)
    q, rep = fill_gaps(x, z, max_gap_m=0.1)
    assert q.x_m[0] == 1.0 and q.x_m[-1] == 3.5
    assert [g.action for g in rep.gaps] == ["trimmed", "trimmed"]
    assert rep.n_trimmed == 4 and rep.gaps[0].length_m == 1.0 and rep.gaps[1].length_m == 1.0


# -- bad rows ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text, words",
    [
        ("x_m,level_m\n0,0\n0.5,abc\n1,0\n", "line 3: level 'abc' is not a number"),
        ("0,0\nfoo,0\n", "line 2: position 'foo' is not a number"),
        ("0,0\n1,0\n0.5,0\n", "line 3: position 0.5 m is smaller than the previous one (1 m, line 2)"),
        ("0,0\n1,0\n1,0.1\n", "line 3: position 1 m duplicates the previous one"),
        ("0,0\n1,0,5\n", "line 2: expected 2 columns"),
        ("0,0\n,0\n", "line 2: position is missing"),
        ("0,0\n1,inf\n", "line 2: level 'inf' is not finite"),
        ("x_m,level_m\n0,0\n", "needs at least 2 samples"),
    ],
)
def test_bad_rows_are_errors_naming_the_line(tmp_path, text, words):
    f = _write(tmp_path, text)
    with pytest.raises(InputError) as exc:
        read_profile_csv(f)
    msg = _one_line(exc)
    assert words in msg and str(f) in msg


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError) as exc:
        read_profile_csv(tmp_path / "nope.csv")
    assert "cannot read profile" in _one_line(exc)


def test_missing_rows_are_a_gap_refused_beyond_max_gap(tmp_path):
    import pytest as _pytest

    from track_twin.core.errors import InputError as _InputError
    from track_twin.core.profile import read_profile_csv as _read

    rows = [(round(0.1 * k, 1), 0.001 * ((k % 5) - 2)) for k in range(901)]
    f = tmp_path / "p.csv"
    f.write_text("".join(f"{x},{z}\n" for x, z in rows if not 40.0 < x < 45.0))
    with _pytest.raises(_InputError, match=r"gap of 5.1 m with no rows at x = 40-45.1 m|gap of 5 m with no rows at x = 40-45 m"):
        _read(f, max_gap_m=1.0)
    f.write_text("".join(f"{x},{z}\n" for x, z in rows if not 40.0 < x < 40.5))
    prof, report = _read(f, max_gap_m=1.0)
    (gap,) = report.gaps
    assert gap.action == "rows missing" and gap.start_m == 40.0 and gap.end_m == 40.5 and gap.n_samples == 4
    assert "rows missing between x = 40 and 40.5 m" in report.lines()[0]


def test_levels_in_mm_warn(tmp_path):
    import warnings as _w

    import pytest as _pytest

    from track_twin.core.limits import PlausibilityWarning
    from track_twin.core.profile import read_profile_csv as _read

    f = tmp_path / "p.csv"
    f.write_text("".join(f"{0.1 * k:.1f},{(k % 5) - 2}\n" for k in range(100)))
    with _pytest.warns(PlausibilityWarning, match=r"levels up to 2 m \(above 0.1 m\): were they written in mm"):
        _read(f)
    f.write_text("".join(f"{0.1 * k:.1f},{0.001 * ((k % 5) - 2)}\n" for k in range(100)))
    with _w.catch_warnings():
        _w.simplefilter("error", PlausibilityWarning)
        _read(f)
