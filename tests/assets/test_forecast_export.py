"""Export of a forecast.json (track-twin forecast): the forecast rows of segments.csv give back
the forecast's numbers, the probability of IL by a user's date, the action, and the same values
in the GeoJSON and the IFC file."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from track_twin.assets.schema import load_schema, parse_csv, validate
from track_twin.cli import main

ROOT = Path(__file__).resolve().parents[2]
FORECAST = Path(__file__).resolve().parent / "data" / "forecast_field_synthetic.json"
ALIGN = [[9.98, 53.55], [9.9812, 53.5505], [9.9830, 53.5511]]


def _config(tmp_path: Path) -> str:
    body = {"line_id": "4080", "track_id": "1", "km_at_x0": 98.0, "direction": "up",
            "alignment_start_km": 97.95, "alignment": ALIGN}
    p = tmp_path / "export.yaml"
    p.write_text(json.dumps({"section": body}))
    return str(p)


def _export(tmp_path, *extra, result=FORECAST, out="out"):
    return main(["export", str(result), "--config", _config(tmp_path), "--out", str(tmp_path / out), *extra])


def _rows(tmp_path, out="out"):
    return parse_csv((tmp_path / out / "segments.csv").read_text(encoding="utf-8"), load_schema("segment_row"))


def test_forecast_rows_give_back_the_forecasts_numbers(tmp_path):
    fc = json.loads(FORECAST.read_text())
    assert _export(tmp_path) == 0
    rows = _rows(tmp_path)
    assert len(rows) == len(fc["segments"]) == 1
    for r, s in zip(rows, fc["segments"]):
        assert r["source"] == "forecast" and r["date"] == fc["section"]["last_survey"]
        assert r["load_cycles"] == round(fc["section"]["cycles_at_last_survey"])
        assert (r["km_from"], r["km_to"]) == (s["start_chainage_m"] / 1e3, s["end_chainage_m"] / 1e3)
        assert r["covered_km_to"] == pytest.approx(98.09, abs=1e-9)
        assert r["sd_d1_mm"] == pytest.approx(1e3 * s["sd_m"]["median"][0], abs=0.5e-4)
        assert r["sd_d2_mm"] is None  # the forecast models the D1 band only
        assert r["d1_max_mm"] == pytest.approx(1e3 * s["d1_max_now_m"]["median"], abs=0.5e-4)
        for lim in ("al", "il"):
            for key, p in (("p05", "p5"), ("median", "p50"), ("p95", "p95")):
                assert r[f"cycles_to_{lim}_{p}"] == round(s["reach"][lim]["cycles"][key])
                assert r[f"date_to_{lim}_{p}"] == s["reach"][lim]["date"][key]
        # by default the forecast's own date, where the export's count over the draws must give
        # back the forecast's probability (computed there from the closed form, not the list)
        assert r["by_date"] == fc["by_date"] == "2030-01-01"
        assert r["p_il_by"] == pytest.approx(s["p_reach_il_by_date"], abs=0.5e-3)
        assert r["quality_class"] == "ok" and r["action"] == "none"  # IL's 5 % date 2032 is after 2030
    # one segment: its limit dates are the section's
    assert rows[0]["date_to_il_p50"] == fc["reach"]["d1_max_il"]["date"]["median"]


def test_probability_by_a_users_date_and_the_action(tmp_path):
    fc = json.loads(FORECAST.read_text())
    ps = {}
    for by in ("2031-01-01", "2033-01-01", "2034-06-01", "2040-01-01"):
        assert _export(tmp_path, "--by-date", by, out=by) == 0
        (r,) = _rows(tmp_path, out=by)
        assert r["by_date"] == by
        ps[by] = r["p_il_by"]
        # below AL: monitor once the forecast's 5 % date to IL is on or before the date asked
        assert r["action"] == ("monitor" if r["date_to_il_p5"] <= by else "none")
    assert list(ps.values()) == sorted(ps.values()) and ps["2040-01-01"] == 1.0  # every draw reaches IL by then
    # the median date to IL lies where the probability crosses one half
    med = fc["segments"][0]["reach"]["il"]["date"]["median"]
    assert ps["2034-06-01"] < 0.5 if med > "2034-06-01" else ps["2034-06-01"] >= 0.5


def test_alert_segment_plans_tamping_by_the_5_percent_date_to_il(tmp_path):
    fc = json.loads(FORECAST.read_text())
    alert = copy.deepcopy(fc)
    alert["segments"][0]["d1_max_now_m"]["median"] = 0.0065  # above AL (6 mm), below IL
    p = tmp_path / "fc" / "forecast.json"
    p.parent.mkdir()
    p.write_text(json.dumps(alert))
    assert _export(tmp_path, result=p.parent) == 0
    (r,) = _rows(tmp_path)
    il5 = fc["segments"][0]["reach"]["il"]["date"]["p05"]
    assert r["quality_class"] == "alert" and r["action"] == f"plan tamping by {il5}"
    maint = (tmp_path / "out" / "maintenance.csv").read_text().splitlines()
    assert maint[1].startswith(f"4080,1,98.000000,98.090000,{il5},plan tamping,\"alert: D1 max 6.50 mm at km 98.056")


def test_geojson_and_ifc_carry_the_forecast(tmp_path):
    fc = json.loads(FORECAST.read_text())
    assert _export(tmp_path, "--by-date", "2033-01-01") == 0
    (row,) = _rows(tmp_path)
    doc = json.loads((tmp_path / "out" / "segments.geojson").read_text())
    validate(doc, load_schema("segments_geojson"))
    (feat,) = [f for f in doc["features"] if f["properties"]["kind"] == "segment"]
    assert {k: v for k, v in feat["properties"].items() if k != "kind"} == row
    ifcopenshell = pytest.importorskip("ifcopenshell")
    import ifcopenshell.util.element as el

    f = ifcopenshell.open(str(tmp_path / "out" / "section.ifc"))
    (course,) = f.by_type("IfcCourse")
    ps = el.get_psets(course)
    mine = {k: v for k, v in ps["TrackTwin_SegmentCondition"].items() if k != "id"}
    assert mine == {k: v for k, v in row.items() if v is not None}
    assert ps["Pset_Condition"]["AssessmentDate"] == "2027-01-05"
    assert ps["Pset_Condition"]["NextAssessmentDate"] == row["date_to_al_p5"]  # below AL: the next limit is AL
    proj = el.get_psets(f.by_type("IfcProject")[0])["TrackTwin_Forecast"]
    for lim in ("al", "il", "ial"):
        r = fc["reach"][f"d1_max_{lim}"]
        assert proj[f"date_to_{lim}_p50"] == r["date"]["median"]
        assert proj[f"cycles_to_{lim}_p95"] == round(r["cycles"]["p95"])
    assert proj["by_date"] == "2033-01-01" and proj["last_survey"] == "2027-01-05"
    assert proj["converged"] is True and proj["n_draws"] == fc["n_draws"]


@pytest.mark.parametrize("case, words", [
    ("early", "not after the forecast's last survey"),
    ("old", "re-run track-twin forecast"),
])
def test_bad_forecast_input_one_line(tmp_path, capsys, case, words):
    extra, result = (), FORECAST
    if case == "early":
        extra = ("--by-date", "2026-06-01")
    else:
        fc = json.loads(FORECAST.read_text())
        for s in fc["segments"]:
            s.pop("reach")
        result = tmp_path / "old.json"
        result.write_text(json.dumps(fc))
    assert _export(tmp_path, *extra, result=result) == 1
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
