"""track-twin export: round trips, schemas, chainage both ways, bad input (one line, exit 1,
nothing half written)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from track_twin.assets.conditions import from_prediction, load_result
from track_twin.assets.geodesy import Alignment
from track_twin.assets.schema import load_schema, parse_csv, validate
from track_twin.assets.section import SectionConfig
from track_twin.assets.writers import write_segments_csv
from track_twin.cli import main
from track_twin.core.en13848 import evaluate
from track_twin.core.profile import Profile

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "bags" / "sample_prediction_report" / "prediction.json"
ALIGN = [[9.98, 53.55], [9.9812, 53.5505], [9.9830, 53.5511]]


def _config(tmp_path: Path, **section) -> str:
    body = {"line_id": "4080", "track_id": "1", "km_at_x0": 12.345, "direction": "up",
            "alignment_start_km": 12.3, "alignment": ALIGN, **section}
    p = tmp_path / "export.yaml"
    p.write_text(json.dumps({"section": body}))  # JSON is YAML
    return str(p)


def _export(tmp_path, *extra, result=SAMPLE, **section):
    return main(["export", str(result), "--config", _config(tmp_path, **section), "--out", str(tmp_path / "out"),
                 *extra])


def test_csv_round_trip_gives_back_the_results_numbers(tmp_path):
    assert _export(tmp_path) == 0
    rows = parse_csv((tmp_path / "out" / "segments.csv").read_text(encoding="utf-8"), load_schema("segment_row"))
    result = json.loads(SAMPLE.read_text())
    assert len(rows) == 2 * len(result["records"])  # the 90 m section spans km 12.345-12.435: two segments
    x = np.asarray(result["grid_x_m"])
    for rec in result["records"]:
        # the reference: the same level judged directly on the chainage, segments at multiples of 200 m
        rep = evaluate(Profile(12345.0 + x, np.asarray(rec["level_m"])), None, 360.0, segment_origin_m=0.0)
        mine = [r for r in rows if r["load_cycles"] == round(rec["load_cycles"])]
        assert [r["km_from"] for r in mine] == [12.2, 12.4]
        for r, s, s2 in zip(mine, rep.segments, rep.segments_d2):
            assert r["sd_d1_mm"] == pytest.approx(s.sd_m * 1e3, abs=0.5e-4)
            assert r["sd_d2_mm"] == pytest.approx(s2.sd_m * 1e3, abs=0.5e-4)
        worst = max(mine, key=lambda r: r["d1_max_mm"])
        assert worst["d1_max_mm"] == pytest.approx(rep.d1_max_m * 1e3, abs=0.5e-4)
        assert worst["d1_max_km"] == pytest.approx(rep.d1_max_x_m / 1e3, abs=0.5e-6)
        # the prediction's own D1 metric, what predict printed
        assert worst["d1_max_mm"] == pytest.approx(rec["metrics"]["d1_max_m"] * 1e3, abs=0.5e-4)
        assert all(r[c] is None for r in mine for c in ("cycles_to_il_p50", "date_to_al_p5", "p_il_by"))
    exc = parse_csv((tmp_path / "out" / "exceptions.csv").read_text(encoding="utf-8"), load_schema("exception_row"))
    assert exc and exc[0]["limit_class"] == "IL" and exc[0]["peak_mm"] == pytest.approx(8.0, abs=1e-4)
    assert all(e["km_start"] <= e["peak_km"] <= e["km_end"] for e in exc)
    maint = (tmp_path / "out" / "maintenance.csv").read_text().splitlines()
    assert maint[0] == "line_id,track_id,km_from,km_to,date,action,reason"  # the latest state needs no work
    assert len(maint) == 1
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]


def test_geojson_validates_and_lies_on_the_alignment(tmp_path):
    assert _export(tmp_path, "--to", "geojson") == 0
    assert not (tmp_path / "out" / "segments.csv").exists()
    doc = json.loads((tmp_path / "out" / "segments.geojson").read_text())
    validate(doc, load_schema("segments_geojson"))
    seg_schema = load_schema("segment_row")
    align = Alignment(tuple(map(tuple, ALIGN)), 12300.0)
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("segment") == 8 and kinds.count("exception") == 4
    for f in doc["features"]:
        props = {k: v for k, v in f["properties"].items() if k != "kind"}
        coords = f["geometry"]["coordinates"]
        if f["geometry"]["type"] == "LineString":
            validate(props, seg_schema)
            # the ends at the covered chainage, to the millimetre along the alignment
            a, b = align.point_at(props["covered_km_from"] * 1e3), align.point_at(props["covered_km_to"] * 1e3)
            assert np.allclose(coords[0], a, atol=1e-9) and np.allclose(coords[-1], b, atol=1e-9)
        else:
            coords = [coords]
        for lon, lat in coords:
            assert align.offset_m(lon, lat) < 0.01  # on a chord of the polyline (9 decimals ≈ 0.1 mm)


def test_chainage_both_ways_same_conditions_at_the_same_km(tmp_path):
    result = load_result(SAMPLE)
    up = SectionConfig(line_id="4080", track_id="1", km_at_x0=12.345, direction="up")
    down = SectionConfig(line_id="4080", track_id="1", km_at_x0=12.435, direction="down")
    flipped = dict(result)
    # the same track described from its other end: x' = 90 m - x, level'(x') = level(x)
    flipped["records"] = [{**r, "level_m": r["level_m"][::-1]} for r in result["records"]]
    a = from_prediction(result, up)
    b = from_prediction(flipped, down)
    write_segments_csv(a.rows, tmp_path / "up.csv")
    write_segments_csv(b.rows, tmp_path / "down.csv")
    assert (tmp_path / "up.csv").read_text() == (tmp_path / "down.csv").read_text()
    # and not by accident: the same levels read as chainage down are another track
    c = from_prediction(result, down)
    assert [r["d1_max_km"] for r in c.rows] != [r["d1_max_km"] for r in a.rows]


@pytest.mark.parametrize("case, words", [
    ("no_levels", "no quality data"),
    ("short_alignment", "shorter than the section"),
    ("epsg", "not supported"),
    ("unwritable", "cannot write"),
    ("out_under_a_file", "is a file"),
    ("replay", "replay report"),
])
def test_bad_input_one_line_exit_1_nothing_written(tmp_path, capsys, case, words):
    result, section = SAMPLE, {}
    if case == "no_levels":
        data = json.loads(SAMPLE.read_text())
        for r in data["records"]:
            r.pop("level_m")
        result = tmp_path / "nolevels.json"
        result.write_text(json.dumps(data))
    elif case == "short_alignment":
        section = {"alignment": ALIGN[:2]}  # ends near km 12.40, the section runs to 12.435
    elif case == "epsg":
        section = {"alignment_crs": "EPSG:25832"}
    elif case == "replay":
        result = tmp_path / "replay.json"
        result.write_text(json.dumps({"blocks": [], "surveys": [], "complete": True}))
    out_args = ()
    if case == "unwritable":
        (tmp_path / "out").mkdir()
        os.chmod(tmp_path / "out", 0o500)
        if os.access(tmp_path / "out", os.W_OK):
            # root writes into a mode-0500 directory: use one that nobody can write, /proc's
            out_args = ("--out", "/proc/track_twin_export")
    if case == "out_under_a_file":
        (tmp_path / "f").write_text("x")
        out_args = ("--out", str(tmp_path / "f" / "out"))
    try:
        code = _export(tmp_path, *out_args, result=result, **section)
    finally:
        if (tmp_path / "out").exists():
            os.chmod(tmp_path / "out", 0o700)
    err = capsys.readouterr().err
    assert code == 1 and words in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


def test_write_failure_midway_leaves_nothing(tmp_path, monkeypatch):
    from track_twin.assets import writers

    calls = []

    def fail_fsync(fd):
        calls.append(fd)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")

    monkeypatch.setattr(writers.os, "fsync", fail_fsync)
    with pytest.raises(Exception, match="No space left"):
        writers.write_files(tmp_path, {"a.csv": "1\n", "b.csv": "2\n", "c.csv": "3\n"})
    assert list(tmp_path.iterdir()) == []


def test_recommendation_and_merged_work_extents():
    from track_twin.assets.conditions import ExportData, maintenance_extents, recommend

    assert recommend("immediate_action") == recommend("intervention") == "intervene"
    assert recommend("alert") == "monitor" and recommend("alert", "2027-05-01") == "plan tamping by 2027-05-01"
    assert recommend("ok") == "none" and recommend("ok", "2027-05-01", "2027-06-01") == "monitor"

    def row(km, cycles, cls, action, date="2026-12-01"):
        return {"line_id": "L", "track_id": "1", "km_from": km, "km_to": km + 0.2, "covered_km_from": km,
                "covered_km_to": km + 0.2, "load_cycles": cycles, "quality_class": cls, "action": action,
                "date": date, "d1_max_mm": 7.0, "d1_max_km": km + 0.1, "sd_d1_mm": 1.2}
    rows = [row(10.0, 0, "intervention", "intervene"),  # superseded by the later assessment below
            row(10.0, 1e6, "ok", "none"),
            row(10.2, 1e6, "intervention", "intervene"), row(10.4, 1e6, "immediate_action", "intervene"),
            row(10.6, 1e6, "alert", "plan tamping by 2027-03-01"), row(10.8, 1e6, "alert", "plan tamping by 2027-02-01"),
            row(11.2, 1e6, "intervention", "intervene")]  # not adjacent: its own extent
    ext = maintenance_extents(ExportData(None, rows=rows))
    assert [(e["km_from"], round(e["km_to"], 6), e["action"], e["date"]) for e in ext] == [
        (10.2, 10.6, "intervene", "2026-12-01"), (10.6, 11.0, "plan tamping", "2027-02-01"),
        (11.2, 11.4, "intervene", "2026-12-01")]
    assert ext[0]["reason"].count(";") == 1


def test_plot_tool_draws_the_geojson(tmp_path):
    import subprocess
    import sys

    assert _export(tmp_path, "--to", "geojson") == 0
    png = tmp_path / "fig.png"
    p = subprocess.run([sys.executable, str(ROOT / "tools" / "plot_asset_export.py"),
                        str(tmp_path / "out" / "segments.geojson"), "--out", str(png)],
                       capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert "8 segment rows, 4 defects, 4 lanes" in p.stdout  # four iterations of two segments
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_levels_with_missing_samples_short_gaps_filled_long_refused():
    from track_twin.assets.conditions import LevelRecord, from_levels
    from track_twin.core.errors import InputError

    result = load_result(SAMPLE)
    ch = 12345.0 + np.asarray(result["grid_x_m"])
    level = np.asarray(result["records"][0]["level_m"])
    sec = SectionConfig(line_id="4080", track_id="1", km_at_x0=12.345)
    gap = level.copy()
    sel = (ch > 12380.0) & (ch < 12381.0)  # 1 m missing
    gap[sel] = np.nan
    filled = level.copy()
    filled[sel] = np.interp(ch[sel], ch[~sel], level[~sel])
    a = from_levels([LevelRecord("measured", "2026-01-05", 0.0, ch, gap, "bag:survey 1")], sec, speed_kmh=360.0)
    b = from_levels([LevelRecord("measured", "2026-01-05", 0.0, ch, filled, "bag:survey 1")], sec, speed_kmh=360.0)
    assert a.rows == b.rows and a.rows[0]["source_id"] == "bag:survey 1"
    gap[(ch > 12380.0) & (ch < 12386.0)] = np.nan  # 6 m missing
    with pytest.raises(InputError, match="m of missing level from chainage"):
        from_levels([LevelRecord("measured", "2026-01-05", 0.0, ch, gap, "bag:survey 1")], sec, speed_kmh=360.0)
