"""Export of a replay's report (track-twin replay of the committed field run): a measured and a
predicted row per survey date that give back the replay's own comparison, with the bag and
survey in the provenance."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from track_twin.assets.schema import load_schema, parse_csv
from track_twin.cli import main

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / "bags" / "field_synthetic"
SECTION = ROOT / "config" / "field_synthetic_section.yaml"  # the README's example


def _config(tmp_path: Path, line="LGV-SYNTH") -> str:
    p = tmp_path / "export.yaml"
    p.write_text(json.dumps({"section": {"line_id": line, "track_id": "1", "km_at_x0": 98.0, "direction": "up"}}))
    return str(p)


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    """One replay of the committed run (a few seconds), exported once."""
    tmp = tmp_path_factory.mktemp("replay")
    assert main(["replay", str(BAG), "--no-figures", "--out", str(tmp / "rr")]) == 0
    assert main(["export", str(tmp / "rr"), "--config", str(SECTION), "--out", str(tmp / "out")]) == 0
    assert (tmp / "out" / "segments.geojson").is_file()  # its alignment covers the section
    rows = parse_csv((tmp / "out" / "segments.csv").read_text(encoding="utf-8"), load_schema("segment_row"))
    exc = parse_csv((tmp / "out" / "exceptions.csv").read_text(encoding="utf-8"), load_schema("exception_row"))
    return tmp, json.loads((tmp / "rr" / "replay.json").read_text()), rows, exc


def test_a_measured_and_a_predicted_row_per_survey_give_back_the_replay(replayed):
    _, report, rows, _ = replayed
    surveys = report["surveys"]
    assert [r["date"] for r in rows if r["source"] == "measured"] == [s["date"] for s in surveys]
    assert [r["date"] for r in rows if r["source"] == "predicted"] == [s["date"] for s in surveys]
    for k, s in enumerate(surveys, start=1):
        (m,) = [r for r in rows if r["source"] == "measured" and r["date"] == s["date"]]
        (p,) = [r for r in rows if r["source"] == "predicted" and r["date"] == s["date"]]
        # one 200 m segment of the line (km 98.0-98.2); the replay's window is what is covered
        assert (m["km_from"], m["km_to"]) == (98.0, 98.2) and s["segment_start_m"] == [98000.0]
        # to the last sample of the replay's comparison grid (0.25 m, the survey's step) in its window
        assert s["window_m"][1] - 0.25 < 1e3 * m["covered_km_to"] <= s["window_m"][1] + 0.5e-3
        assert m["sd_d1_mm"] == pytest.approx(1e3 * s["sd_measured_m"][0], abs=0.5e-4)
        assert p["sd_d1_mm"] == pytest.approx(1e3 * s["sd_predicted_m"][0], abs=0.5e-4)
        assert m["d1_max_mm"] == pytest.approx(1e3 * s["d1_max_measured_m"], abs=0.5e-4)
        assert p["d1_max_mm"] == pytest.approx(1e3 * s["d1_max_predicted_m"], abs=0.5e-4)
        assert m["source_id"] == f"field_synthetic:survey {k}" and p["source_id"] == f"field_synthetic:replay at survey {k}"
        assert m["load_cycles"] == p["load_cycles"]
    cycles = [r["load_cycles"] for r in rows if r["source"] == "measured"]
    assert cycles[0] == 0 and cycles[-1] == report["cycles"] and cycles == sorted(cycles)
    # the replay's traffic between the surveys: the blocks' cycles before the first block after each
    assert cycles[1] == min(b["cycles_before"] for b in report["blocks"] if b["start"][:10] >= surveys[1]["date"])


def test_exceptions_and_ifc_of_the_replay(replayed):
    tmp, report, rows, exc = replayed
    # the default config's 8 mm irregularity is an isolated defect in every prediction; the
    # synthetic track's measured D1 stays below AL (2.5 mm)
    assert exc and all(e["source"] == "predicted" for e in exc)
    assert {e["date"] for e in exc} == {s["date"] for s in report["surveys"]}
    assert max(r["d1_max_mm"] for r in rows if r["source"] == "measured") < 6.0
    ifcopenshell = pytest.importorskip("ifcopenshell")
    import ifcopenshell.util.element as el

    f = ifcopenshell.open(str(tmp / "out" / "section.ifc"))
    (course,) = f.by_type("IfcCourse")
    cond = el.get_psets(course)["Pset_Condition"]
    # the condition is the latest survey's, not the prediction's
    assert cond["AssessmentType"] == "measured" and cond["AssessmentDate"] == report["surveys"][-1]["date"]
    assert cond["AssessmentCondition"] == "HIGH"
    prov = el.get_psets(f.by_type("IfcProject")[0])["TrackTwin_Provenance"]
    assert prov["source_id"] == "field_synthetic" and prov["config_hash"] == rows[0]["config_hash"]


def test_replay_of_another_line_or_unfinished_is_refused(replayed, tmp_path, capsys):
    tmp, report, _, _ = replayed
    assert main(["export", str(tmp / "rr"), "--config", _config(tmp_path, line="4080"), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "survey 1 is of line LGV-SYNTH" in err and err.count("\n") == 1
    broken = tmp_path / "rr2"
    broken.mkdir()
    (broken / "bag").symlink_to(tmp / "rr" / "bag")
    (broken / "replay.json").write_text(json.dumps({**report, "complete": False}))
    assert main(["export", str(broken), "--config", _config(tmp_path), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "did not complete" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists() or not list((tmp_path / "o").iterdir())
