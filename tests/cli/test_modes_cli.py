"""``track-twin modes``: table and JSON output, config files, one-line errors with exit code 1."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from track_twin.cli import main


def _run(capsys, *argv):
    rc = main(["modes", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_paper_quarter_bogie_json(capsys):
    rc, out, err = _run(capsys, "--vehicle", "paper-quarter-bogie", "--json")
    assert rc == 0 and err == ""
    data = json.loads(out)
    assert data["model"] == "quarter-bogie" and data["preset"] == "paper-quarter-bogie"
    assert data["hertz_coefficient_source"] == "preset"
    f = [m["frequency_hz"] for m in data["modes"]]
    # the paper's 3.82 Hz and 220.9 Hz (tolerance: the last quoted figure)
    assert f[0] == pytest.approx(3.82, abs=0.05) and f[1] == pytest.approx(220.9, abs=1.0)
    assert data["frequencies_hz"] == f
    assert data["modes"][1]["dominant_dof"] == "wheel_1"
    assert set(data["modes"][0]["shape"]) == {"sprung_bounce", "wheel_1"}


def test_table_output(capsys):
    rc, out, _ = _run(capsys, "--vehicle", "half-vehicle")
    assert rc == 0
    lines = out.splitlines()
    assert lines[0].startswith("vehicle half-vehicle (model half-vehicle, preset ice3): 10 DOFs")
    assert "C_H = 9.377e+10 N/m^1.5 (formula)" in out
    rows = [ln.split() for ln in lines if ln[:4].strip().isdigit()]
    assert len(rows) == 10
    assert rows[0][3] == "body_bounce" and rows[1][3] == "body_pitch"
    assert 0.78 < float(rows[0][1]) < 0.83  # 0.804 Hz, see docs/vehicles.md


def test_fixed_support_and_preset_option(capsys):
    rc, out, _ = _run(capsys, "--vehicle", "quarter-bogie", "--preset", "paper-quarter-bogie", "--support", "fixed", "--json")
    assert rc == 0
    data = json.loads(out)
    assert data["support"] == "fixed" and data["hertz_coefficient_n_per_m1_5"] is None
    assert len(data["modes"]) == 1 and data["modes"][0]["frequency_hz"] == pytest.approx(3.825, abs=0.001)


def test_config_file_sections(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("vehicle:\n  model: moving-mass\n  static_wheel_load_n: 100000.0\ncontact:\n  hertz_coefficient_n_per_m1_5: 1.0e+11\n")
    rc, out, _ = _run(capsys, "--config", str(cfg), "--json")
    assert rc == 0
    data = json.loads(out)
    assert data["model"] == "moving-mass" and data["static_wheel_loads_n"] == [100000.0]
    assert data["hertz_coefficient_n_per_m1_5"] == 1.0e11 and data["hertz_coefficient_source"] == "given"


def test_moving_force_has_no_modes(capsys):
    rc, out, _ = _run(capsys, "--vehicle", "moving-force")
    assert rc == 0 and "no modes" in out


def test_custom_preset_file(tmp_path, capsys):
    p = tmp_path / "mine.yaml"
    p.write_text(
        "name: mine\nwheel_radius_m: 0.45\nquarter_bogie:\n  wheel_mass_kg: 1000.0\n  sprung_mass_kg: 4000.0\n"
        "  primary_stiffness_n_per_m: 1000000.0\n  primary_damping_ns_per_m: 0.0\n"
    )
    rc, out, _ = _run(capsys, "--vehicle", "quarter-bogie", "--preset", str(p), "--support", "fixed", "--json")
    assert rc == 0
    # sqrt(k1/m_s)/2pi = sqrt(1e6/4000)/2pi
    assert json.loads(out)["modes"][0]["frequency_hz"] == pytest.approx(250**0.5 / (2 * 3.141592653589793), rel=1e-12)


@pytest.mark.parametrize(
    "argv, yaml_text, needle",
    [
        (["--vehicle", "tgv"], None, "unknown vehicle `tgv` (choices: moving-force"),
        (["--vehicle", "half-bogie", "--preset", "ice9"], None, "`vehicle.preset` must be one of"),
        (["--vehicle", "train", "--preset", "paper-quarter-bogie"], None, "cannot build the train model"),
        ([], "vehicle:\n  model: half-bogie\n  primary_stiffness_n_per_m: -1.0\n", "must be > 0 N/m"),
        ([], "vehicle:\n  wheel_mass: 900.0\n", "unknown config key `vehicle.wheel_mass`"),
        ([], "contact:\n  poisson_ratio: 0.7\n", "`contact.poisson_ratio` must be < 0.5"),
    ],
)
def test_bad_input_exits_1_with_one_line(tmp_path, capsys, argv, yaml_text, needle):
    if yaml_text is not None:
        cfg = tmp_path / "bad.yaml"
        cfg.write_text(yaml_text)
        argv = [*argv, "--config", str(cfg)]
    rc, out, err = _run(capsys, *argv)
    assert rc == 1 and out == ""
    assert err.count("\n") == 1 and err.startswith("track-twin modes: error: ")
    assert needle in err


def test_real_process_exits_1_without_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "track_twin", "modes", "--vehicle", "tgv"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
