"""``track-twin passage --model 3d`` and ``track-twin sweep --model 3d [--compare-2d]``: per-rail
output, survey rails, the 2D/3D comparison files, one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from track_twin.cli import main
from track_twin.core.passage import kernel_available
from track_twin.field.survey import Survey, write_survey_csv

SHORT = "track:\n  length_m: 42.0\npassage:\n  start_x_m: 10.0\n  end_x_m: 32.0\n  monitor_x_m: [20.0]\n"


def _run(capsys, *argv):
    try:
        rc = main(list(argv))
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture()
def cfg(tmp_path):
    p = tmp_path / "short.yaml"
    p.write_text(SHORT)
    return str(p)


def test_passage_3d_generated_rails_differ(capsys, cfg, tmp_path):
    rc, out, err = _run(capsys, "passage", "--model", "3d", "--vehicle", "half-bogie", "--preset", "ice3",
                        "--generated", "--config", cfg, "--json", "--plot", str(tmp_path / "p.png"))
    assert rc == 0, err
    d = json.loads(out)
    assert d["model"] == "3d" and d["contacts"] == 4 and d["backend"] == ("numpy-3d+kernel" if kernel_available() else "numpy-3d")
    assert d["left"]["max_contact_force_n"] != d["right"]["max_contact_force_n"]
    assert d["max_abs_sleeper_roll_rad"] > 0
    assert len(d["per_sleeper"]["roll_max_rad"]) == 71
    assert "independent draw" in d["scenario"]["irregularity"]
    assert (tmp_path / "p.png").stat().st_size > 1000


def test_passage_3d_same_rails_table(capsys, cfg):
    rc, out, err = _run(capsys, "passage", "--model", "3d", "--vehicle", "half-bogie", "--preset", "ice3",
                        "--generated", "--same-rails", "--config", cfg)
    assert rc == 0, err
    left = [ln for ln in out.splitlines() if "left  rail" in ln][0]
    right = [ln for ln in out.splitlines() if "right rail" in ln][0]
    assert left.split(":", 1)[1] == right.split(":", 1)[1]
    assert "max |roll| 0.0000 mrad" in out


def test_passage_3d_survey_rails(capsys, cfg, tmp_path):
    x = np.arange(0.0, 42.01, 0.25)
    left = 1e-3 * np.sin(2 * np.pi * x / 11.0)
    right = 1e-3 * np.sin(2 * np.pi * x / 7.0)
    path = tmp_path / "s.csv"
    write_survey_csv(path, Survey(x, left, right, line_id="L", track_id="1"))
    rc, out, err = _run(capsys, "passage", "--model", "3d", "--vehicle", "quarter-bogie",
                        "--irregularity", str(path), "--config", cfg, "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert "survey left and right rails" in d["scenario"]["irregularity"]
    assert d["left"]["dynamic_amplification"] != pytest.approx(d["right"]["dynamic_amplification"], rel=1e-3)


@pytest.mark.parametrize("argv, msg", [
    (["passage", "--model", "3d", "--preset", "ice3"], "a vehicle preset applies to the 2D models"),
    (["passage", "--model", "3d", "--vehicle", "moving-force"], "no DOF to extrude"),
    (["passage", "--model", "3d", "--vehicle", "tram"], "unknown 3D vehicle"),
    (["passage", "--same-rails"], "--model 3d only"),
    (["passage", "--model", "3d", "--vehicle", "half-bogie", "--backend", "c"], "numpy loop only"),
    (["sweep", "--compare-2d"], "--model 3d only"),
])
def test_errors_are_one_line(capsys, argv, msg):
    rc, out, err = _run(capsys, *argv)
    assert rc == 1
    assert msg in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_sweep_compare_2d_small(capsys, cfg, tmp_path):
    rc, out, err = _run(capsys, "sweep", "--model", "3d", "--compare-2d", "--vehicle", "half-bogie",
                        "--preset", "ice3", "--speeds-kmh", "200", "360", "--realisations", "1",
                        "--config", cfg, "--out", str(tmp_path / "cmp"), "--json", "--quiet")
    assert rc == 0, err
    d = json.loads(out)
    assert d["speeds_kmh"] == [200.0, 360.0] and len(d["envelope_2d"]) == 2
    assert all(v > 1.0 for v in d["envelope_3d"] + d["envelope_2d"])
    assert d["max_relative_envelope_difference"] == pytest.approx(
        max(abs(a / b - 1) for a, b in zip(d["envelope_3d"], d["envelope_2d"])))
    saved = json.loads((tmp_path / "cmp" / "compare_2d_3d.json").read_text())
    assert saved["envelope_3d"] == d["envelope_3d"]
    assert (tmp_path / "cmp" / "compare_2d_3d.png").stat().st_size > 1000


def test_sweep_3d_same_rails_extruded_equals_2d(capsys, cfg):
    """Same level on both rails and an extruded vehicle: the 3D and 2D envelopes coincide
    (the 2D model is exact there) -- the comparison's own control."""
    rc, out, err = _run(capsys, "sweep", "--model", "3d", "--compare-2d", "--same-rails",
                        "--vehicle", "half-bogie", "--preset", "ice3", "--speeds-kmh", "300",
                        "--realisations", "1", "--config", cfg, "--json", "--quiet")
    assert rc == 0, err
    d = json.loads(out)
    assert d["envelope_3d"][0] == pytest.approx(d["envelope_2d"][0], rel=1e-7)
