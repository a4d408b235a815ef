"""``track-twin modes --vehicle ice3-3d``: the 3D car's modes 0–40 Hz with descriptions, table and
JSON, one-line errors with exit code 1."""

from __future__ import annotations

import json
import re

import pytest

from track_twin.cli import main
from track_twin.scenario.presets import PRESET_DIR


def _run(capsys, *argv):
    rc = main(["modes", *argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_lists_the_modes_to_40_hz_with_descriptions(capsys):
    rc, out, err = _run(capsys, "--vehicle", "ice3-3d", "--json")
    assert rc == 0 and err == ""
    data = json.loads(out)
    assert data["vehicle"] == "ice3-3d" and data["car"] == 2 and len(data["dof_names"]) == 23
    f = [m["frequency_hz"] for m in data["modes"]]
    assert f == data["frequencies_hz"] and f == sorted(f) and max(f) <= 40.0
    assert len(f) == 15 and data["n_modes_total"] == 23  # the 8 wheelset modes are above 150 Hz
    first = [m["description"].split(" (")[0] for m in data["modes"][:5]]
    assert first == ["carbody lateral + roll", "carbody yaw", "carbody bounce", "carbody pitch", "carbody roll + lateral"]
    assert data["modes"][0]["roll_centre_height_m"] < 1.70 < data["modes"][4]["roll_centre_height_m"]
    assert data["modes"][2]["roll_centre_height_m"] is None  # bounce: no roll, no roll centre
    assert sum(data["modes"][2]["body_energy_share"].values()) == pytest.approx(1.0)
    assert sum(data["static_wheel_loads_n"]) == pytest.approx((47800 + 7000 + 7200) * 9.81)


def test_table_car_support_and_max_frequency(capsys):
    rc, out, _ = _run(capsys, "--vehicle", "ice3-3d", "--car", "4", "--support", "fixed", "--max-frequency", "5")
    assert rc == 0
    lines = out.splitlines()
    assert lines[0] == 'vehicle ice3-3d (preset ice3-3d, car 4 "4"): 23 DOFs, wheelsets fixed'
    assert "modes up to 5 Hz: 5 of 15" in out
    rows = [ln.split() for ln in lines if ln[:4].strip().isdigit()]
    assert [r[0] for r in rows] == ["1", "2", "3", "4", "5"]
    assert "carbody bounce" in out and "upper sway" in out


def test_preset_file(capsys, tmp_path):
    p = tmp_path / "mine.yaml"
    p.write_text((PRESET_DIR / "ice3-3d.yaml").read_text().replace("name: ice3-3d", "name: mine"))
    rc, out, _ = _run(capsys, "--vehicle", "ice3-3d", "--preset", str(p))
    assert rc == 0 and "preset mine" in out.splitlines()[0]


def _one_line_error(capsys, *argv):
    rc, out, err = _run(capsys, "--vehicle", "ice3-3d", *argv)
    lines = err.strip().splitlines()
    assert rc == 1 and out == "" and len(lines) == 1
    return lines[0]


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--car", "0"], "`car` must be in 1..8"),
        (["--preset", "ice3"], "`ice3` is a 2D vehicle preset"),
        (["--max-frequency", "-1"], "--max-frequency must be > 0 Hz"),
    ],
)
def test_errors_are_one_line(capsys, argv, match):
    assert re.search(match, _one_line_error(capsys, *argv))


def test_bad_preset_file_is_one_line(capsys, tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text((PRESET_DIR / "ice3-3d.yaml").read_text().replace(
        "lateral_stiffness_n_per_m: 1.6e+5", "lateral_stiffness_n_per_m: -1.6e+5"))
    line = _one_line_error(capsys, "--preset", str(p))
    assert "`secondary.lateral_stiffness_n_per_m` must be > 0 N/m" in line


def test_car_option_applies_to_the_2d_models_too(capsys):
    rc, out, _ = _run(capsys, "--vehicle", "half-vehicle", "--car", "4")
    assert rc == 0
    assert "static wheel load 67934.2 N" in out  # (41 200 + 7 000 + 7 200) kg x g / 8
