"""The survey importer on made-up exports in several layouts, and its refusals of bad input."""

from __future__ import annotations

import datetime as dt
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from track_twin.core.errors import ConfigError, InputError
from track_twin.field.survey import read_survey_csv
from track_twin.field.survey_import import import_survey, parse_format
from track_twin.scenario.survey_format import load_format

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "config" / "survey_format.example.yaml"


def _truth(n=401, step=0.25, start=98_000.0):
    c = start + step * np.arange(n)
    left = 1.5e-3 * np.sin(2 * np.pi * c / 11.0)
    right = 1.0e-3 * np.cos(2 * np.pi * c / 7.0)
    return c, left, right


def _write_example_layout(path: Path, c, left, right, *, nan_at=(), missing_rows=()):
    """The example format's layout: GBK, Chinese header, km + m columns, descending, mm."""
    rows = ["轨检车 2026-03-02 上行线 高低", "公里 米 左高低 右高低 速度"]
    for i in range(c.size - 1, -1, -1):
        if i in missing_rows:
            continue
        km = int(c[i] // 1000)
        m = c[i] - 1000 * km
        lv = "-9999" if i in nan_at else f"{left[i] * 1e3:.4f}"
        rows.append(f"{km} {m:.2f} {lv} {right[i] * 1e3:.4f} 160")
    path.write_bytes(("\r\n".join(rows) + "\r\n").encode("gbk"))


def test_example_layout_gbk_km_m_descending_mm_with_nan_and_missing_rows(tmp_path):
    c, left, right = _truth()
    f = tmp_path / "run.txt"
    _write_example_layout(f, c, left, right, nan_at={17}, missing_rows={200, 201})
    s, rep = import_survey(f, load_format(EXAMPLE))
    assert rep.sorted_descending
    assert s.n == c.size  # the two missing rows come back as NaN samples, on the step
    np.testing.assert_allclose(s.chainage_m, c, atol=1e-9)
    ok = np.isfinite(s.left_m)
    assert np.flatnonzero(~ok).tolist() == [17, 200, 201]
    np.testing.assert_allclose(s.left_m[ok], left[ok], atol=5e-8)  # mm -> m, 4 decimals of mm
    assert np.isnan(s.right_m[[200, 201]]).all()
    assert (s.line_id, s.track_id, s.date, s.step_m) == ("LAV-MAD-SEV", "1", dt.date(2026, 3, 2), 0.25)
    (gap,) = rep.filled_gaps
    assert gap["n_inserted"] == 2 and gap["jump_m"] == pytest.approx(0.75)
    # the line numbers are those of the file: data starts at line 3, descending
    assert (gap["line_before"], gap["line_after"]) == (3 + (c.size - 1 - 199) - 2, 3 + (c.size - 1 - 202))


def test_comma_metres_column_by_index_levels_down_in_m(tmp_path):
    c, left, right = _truth(n=50)
    f = tmp_path / "a.csv"
    f.write_text("chainage;L;R\n" + "".join(f"{x:.3f};{-a:.7f};{-b:.7f}\n".replace(".", ",") for x, a, b in zip(c, left, right)))
    fmt = parse_format({"delimiter": ";", "header_rows": 1, "chainage": {"m": 0},
                        "levels": {"left": 1, "right": 2}, "level_unit": "m", "level_sign": "down"})
    s, rep = import_survey(f, fmt, metadata={"line_id": "X", "date": "2025-01-31"})
    assert not rep.sorted_descending
    np.testing.assert_allclose(s.left_m, left, atol=6e-8)  # decimal commas read, sign flipped
    np.testing.assert_allclose(s.right_m, right, atol=6e-8)
    assert (s.line_id, s.date, s.source) == ("X", dt.date(2025, 1, 31), "a.csv")


def test_km_only_one_rail_latin1_german_header_and_empty_cells(tmp_path):
    c, left, _ = _truth(n=60)
    f = tmp_path / "höhe.txt"
    body = "Streckenkilometer\tHöhe links (mm)\n" + "".join(
        f"{x / 1000:.6f}\t{'' if i == 5 else f'{a * 1e3:.3f}'}\n" for i, (x, a) in enumerate(zip(c, left)))
    f.write_bytes(body.encode("latin-1"))
    fmt = parse_format({"encoding": "latin-1", "delimiter": "\t", "header_rows": 1, "names_row": 1,
                        "chainage": {"km": "Streckenkilometer"}, "levels": {"left": "Höhe links (mm)"},
                        "level_unit": "mm"})
    s, _ = import_survey(f, fmt)
    assert s.rails == ("left",) and s.right_m is None
    assert math.isnan(s.left_m[5]) and np.isfinite(np.delete(s.left_m, 5)).all()
    np.testing.assert_allclose(s.chainage_m, c, atol=1e-6)


def test_written_csv_reads_back(tmp_path):
    c, left, right = _truth(n=80)
    f = tmp_path / "run.txt"
    _write_example_layout(f, c, left, right, nan_at={3})
    s, _ = import_survey(f, load_format(EXAMPLE))
    from track_twin.field.survey import write_survey_csv

    write_survey_csv(tmp_path / "s.csv", s)
    r = read_survey_csv(tmp_path / "s.csv")
    np.testing.assert_allclose(r.left_m, s.left_m, atol=1e-7, equal_nan=True)


@pytest.mark.parametrize("edit, match", [
    (lambda rows: rows.insert(10, rows[9]), r":11: chainage 98002.250 m repeats line 10"),
    (lambda rows: rows.__delitem__(slice(30, 60)), r":31: chainage jumps 7.75 m from 98007.250 m \(line 30\).* more than max_gap_m = 1 m"),
    (lambda rows: rows.__setitem__(20, "98005.000;0.5;0.0"), r":21: left level 0.5 m is beyond ±0.1 m \(1 such row"),
    (lambda rows: rows.__setitem__(5, rows[5].replace(";", ";x", 1)), r":6: left level \(column 1\) 'x.*' is not a number"),
    (lambda rows: rows.__setitem__(40, rows[0]), r":41: chainage 98000.000 m turns back from 98009.750 m \(line 40\)"),
])
def test_bad_rows_are_errors_naming_the_line(tmp_path, edit, match):
    c, left, right = _truth(n=100)
    rows = [f"{x:.3f};{a:.6f};{b:.6f}" for x, a, b in zip(c, left, right)]
    edit(rows)
    f = tmp_path / "bad.csv"
    f.write_text("\n".join(rows) + "\n")
    fmt = parse_format({"delimiter": ";", "chainage": {"m": 0}, "levels": {"left": 1, "right": 2}})
    with pytest.raises(InputError, match=match):
        import_survey(f, fmt)


@pytest.mark.parametrize("data, match", [
    ({"chainage": {"m": 0}, "levels": {"left": 1}, "colour": "red"}, "unknown key.*colour"),
    ({"chainage": {"m": 0}, "levels": {"left": 1}, "level_unit": "cm"}, "`level_unit` must be mm or m"),
    ({"chainage": {"m": 0}, "levels": {"left": 1}, "encoding": "klingon"}, "not a Python codec"),
    ({"chainage": {"mile": 0}, "levels": {"left": 1}}, "`chainage` has unknown key.*mile"),
    ({"chainage": {"m": "x"}, "levels": {"left": 1}}, "named, so `names_row`"),
    ({"levels": {"left": 1}}, "`chainage` is required"),
    ({"chainage": {"m": 0}, "levels": {"left": -1}}, "index >= 0"),
    ({"chainage": {"m": 0}, "levels": {"left": 1}, "delimiter": ";;"}, "one character or `whitespace`"),
])
def test_bad_format_is_a_config_error(data, match):
    with pytest.raises(ConfigError, match=match):
        parse_format(data)


def test_named_column_missing_from_the_header(tmp_path):
    f = tmp_path / "x.csv"
    f.write_text("km,left\n1,0.001\n1.001,0.002\n")
    fmt = parse_format({"header_rows": 1, "names_row": 1, "chainage": {"km": "km"}, "levels": {"left": "left", "right": "rechts"}})
    with pytest.raises(InputError, match=r"x.csv:1: column 'rechts' \(right level\) is not in the header"):
        import_survey(f, fmt)


def test_wrong_encoding_is_named(tmp_path):
    c, left, right = _truth(n=20)
    f = tmp_path / "run.txt"
    _write_example_layout(f, c, left, right)
    fmt = parse_format({"encoding": "utf-8", "delimiter": "whitespace", "header_rows": 2,
                        "chainage": {"km": 0, "m": 1}, "levels": {"left": 2}})
    with pytest.raises(InputError, match="not utf-8 text"):
        import_survey(f, fmt)


def _cli(*argv, cwd):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "track_twin", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=60)


def test_cli_import_and_one_line_errors(tmp_path):
    c, left, right = _truth()
    _write_example_layout(tmp_path / "run.txt", c, left, right, nan_at={9})
    ok = _cli("survey", "import", "run.txt", "--format", str(EXAMPLE), "--out", "s.csv", "--date", "2026-03-03", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert "wrote s.csv: 401 samples, km 98.0000-98.1000 at 0.25 m" in ok.stdout
    assert "sorted ascending" in ok.stdout and "left rail: 1 missing sample" in ok.stdout
    assert read_survey_csv(tmp_path / "s.csv").date == dt.date(2026, 3, 3)

    (tmp_path / "bad.yaml").write_text(EXAMPLE.read_text(encoding="utf-8").replace("right: 右高低", "right: 右轨"), encoding="utf-8")
    (tmp_path / "unit.yaml").write_text("chainage: {m: 0}\nlevels: {left: 1}\nlevel_unit: inch\n")
    (tmp_path / "key.yaml").write_text("chainage: {m: 0}\nlevels: {left: 1}\nsensors: [a]\n")
    for fmt, needle in (("bad.yaml", "column '右轨' (right level) is not in the header"),
                        ("unit.yaml", "`level_unit` must be mm or m, got 'inch'"),
                        ("key.yaml", "unknown key(s) sensors")):
        r = _cli("survey", "import", "run.txt", "--format", fmt, "--out", "x.csv", cwd=tmp_path)
        assert r.returncode == 1, (fmt, r.stdout, r.stderr)
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
        assert r.stderr.startswith("track-twin survey: error: ") and needle in r.stderr, r.stderr
    assert not (tmp_path / "x.csv").exists()
