"""``track-twin static``: JSON and table output, Zimmermann beside the model, several loads,
config files, the Fig. 10 plot, and the bad-input contract (exit 1, one line on stderr)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from track_twin.cli import main
from track_twin.core.track import Track, TrackConfig, static_response

P = 1.0e5
EI = 210e9 * 3038e-8  # 60E1


def _run(capsys, *argv):
    try:
        code = main(["static", *argv])
    except SystemExit as exc:  # argparse errors (a flag out of its range): one line, exit 1
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def _zimmermann_w0(cfg: TrackConfig, load=P):
    """P beta / 2k with k = k_d / a, written out here independently of the verb."""
    kd = 1 / (
        1 / cfg.pad_stiffness_n_per_m
        + 1 / cfg.ballast_stiffness_n_per_m
        + 1 / cfg.subgrade_stiffness_n_per_m
    )
    k = kd / cfg.sleeper_spacing_m
    beta = (k / (4 * EI)) ** 0.25
    return load * beta / (2 * k), beta, k


def test_issue_command_json(capsys):
    """The documented command: `static --load-kn 100 --at-m 45.3 --json` gives rail_deflection_m,
    sleeper_deflection_m and max_rail_seat_load_n (positive down), equal to the core's
    static_response (1e-12), with Zimmermann's closed form for the same track beside them
    (recomputed here: 1e-12)."""
    code, out, err = _run(capsys, "--load-kn", "100", "--at-m", "45.3", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    ref = static_response(Track(TrackConfig()), 45.3, P)
    assert data["rail_deflection_m"] == pytest.approx(ref.deflection_under_loads_m[0], rel=1e-12)
    assert data["sleeper_deflection_m"] == pytest.approx(ref.sleeper_deflection_m.max(), rel=1e-12)
    assert data["max_rail_seat_load_n"] == pytest.approx(ref.rail_seat_load_n.max(), rel=1e-12)
    assert (
        data["rail_deflection_m"] > 0
        and data["sleeper_deflection_m"] > 0
        and data["max_rail_seat_load_n"] > 0
    )
    assert 1.2e-3 < data["rail_deflection_m"] < 1.3e-3  # 1.2557 mm (docs/track.md)
    assert data["sum_rail_seat_loads_n"] == pytest.approx(P, rel=1e-9)
    w0, beta, k = _zimmermann_w0(TrackConfig())
    z = data["zimmermann"]
    assert z["beta_per_m"] == pytest.approx(beta, rel=1e-12)
    assert z["foundation_modulus_n_per_m2"] == pytest.approx(k, rel=1e-12)
    # 45.3 m is 0.3 m = half a bay from the sleepers: the closed form at the load is w0 there
    assert z["rail_deflection_m"] == pytest.approx(w0, rel=1e-12)
    assert z["bending_moment_under_loads_n_m"][0] == pytest.approx(P / (4 * beta), rel=1e-12)
    assert data["model_over_zimmermann"]["rail_deflection"] == pytest.approx(
        ref.deflection_under_loads_m[0] / w0, rel=1e-12
    )
    # per-sleeper and per-node lines for Fig. 10
    assert len(data["sleeper_deflection_line_m"]) == len(data["sleeper_x_m"]) == 151
    assert len(data["rail_deflection_line_m"]) == len(data["node_x_m"]) == 601


def test_table_output(capsys):
    """Human-readable table: model, Zimmermann and their ratio on one line per quantity."""
    code, out, _ = _run(capsys, "--at-m", "45.3")  # --load-kn defaults to 100
    assert code == 0
    lines = out.splitlines()
    assert lines[0].startswith(
        "track: 90 m, sleepers every 0.6 m, 4 Timoshenko elements/bay (60E1, kappa 0.34)"
    )
    assert "= 30.77 MN/m per sleeper" in lines[1]
    assert lines[2] == "loads: 100 kN at 45.3 m"
    row = next(ln for ln in lines if ln.startswith("rail deflection under load (mm)")).split()
    assert row[-3:] == ["1.2557", "1.1609", "1.082"]
    assert any(
        ln.startswith("sum of rail-seat loads (kN)") and ln.split()[-1] == "100.000" for ln in lines
    )


def test_several_loads_superpose(capsys):
    """Two 100 kN loads 2.5 m apart (a bogie): the per-node rail line is the sum of the two
    single-load lines (linear model, 1e-12), and the seat loads sum to 200 kN."""
    lines = []
    for argv in (["--at-m", "45.3"], ["--at-m", "47.8"], ["--at-m", "45.3", "--at-m", "47.8"]):
        code, out, _ = _run(
            capsys,
            "--load-kn",
            "100",
            *(["--load-kn", "100"] if len(argv) > 2 else []),
            *argv,
            "--json",
        )
        assert code == 0
        lines.append(json.loads(out))
    a, b, ab = (np.array(d["rail_deflection_line_m"]) for d in lines)
    assert np.max(np.abs(ab - a - b)) <= 1e-12 * np.max(ab)
    assert lines[2]["sum_rail_seat_loads_n"] == pytest.approx(2 * P, rel=1e-9)
    assert len(lines[2]["rail_deflection_under_loads_m"]) == 2


def test_config_file_and_option_override(tmp_path, capsys):
    """A YAML track section is used; --elements-per-bay wins over it.  A stiffer pad changes
    the answer the way the closed form says (support stiffness in series)."""
    cfg = tmp_path / "t.yaml"
    cfg.write_text("track:\n  pad_stiffness_n_per_m: 2.0e8\n  elements_per_bay: 2\n")
    code, out, _ = _run(capsys, "--at-m", "45.3", "--config", str(cfg), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["track"]["elements_per_bay"] == 2
    assert data["track"]["support_stiffness_n_per_m"] == pytest.approx(
        1 / (1 / 2e8 + 1 / 1e8 + 1 / 8e7), rel=1e-12
    )
    ref = static_response(Track(TrackConfig(pad_stiffness_n_per_m=2e8, elements_per_bay=2)), 45.3, P)
    assert data["rail_deflection_m"] == pytest.approx(ref.deflection_under_loads_m[0], rel=1e-12)
    code, out, _ = _run(
        capsys, "--at-m", "45.3", "--config", str(cfg), "--elements-per-bay", "8", "--json"
    )
    assert json.loads(out)["track"]["elements_per_bay"] == 8


def test_plot_is_written_without_pyplot_state(tmp_path, capsys):
    """--plot writes a PNG (Fig. 10: rail line, sleeper d, rail-seat loads) through
    matplotlib.figure.Figure: no pyplot figure is left open."""
    png = tmp_path / "fig10.png"
    code, out, _ = _run(capsys, "--at-m", "45.3", "--at-m", "47.8", "--plot", str(png))
    assert code == 0 and f"wrote {png}" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    if "matplotlib.pyplot" in sys.modules:
        assert sys.modules["matplotlib.pyplot"].get_fignums() == []


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--at-m", "95"], "position 95 m is off the rail (model spans 0 to 90 m)"),
        (["--at-m", "-1"], "argument --at-m: must be in [0, 100000] m, got -1"),
        (["--at-m", "45", "--load-kn", "100", "--load-kn", "50"], "give one --load-kn per --at-m"),
        (["--at-m", "45", "--load-kn", "-100"], "argument --load-kn: must be in (0, 10000] kN, got -100"),
        (["--at-m", "45", "--load-kn", "1e300"], "argument --load-kn: must be in (0, 10000] kN, got 1e300"),
        (["--at-m", "45", "--elements-per-bay", "0"], "argument --elements-per-bay: must be in [1, 64], got 0"),
    ],
)
def test_bad_input_one_line(capsys, argv, words):
    code, out, err = _run(capsys, *argv)
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and err.startswith("track-twin static: error: ") and words in err, err


@pytest.mark.parametrize(
    "yaml_text, words",
    [
        ("track:\n  pad_stiffness_n_per_m: -1.0e8\n", "`track.pad_stiffness_n_per_m` must be > 0"),
        ("track:\n  sleeper_spacing_m: 0.0\n", "`track.sleeper_spacing_m` must be > 0"),
        ("track:\n  pad_stifness_n_per_m: 1.0e8\n", "unknown config key `track.pad_stifness_n_per_m`"),
    ],
)
def test_bad_config_one_line(tmp_path, capsys, yaml_text, words):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(yaml_text)
    code, out, err = _run(capsys, "--at-m", "45", "--config", str(cfg))
    assert code == 1 and out == "" and err.count("\n") == 1 and words in err


def test_bad_input_exit_1_in_a_subprocess(tmp_path):
    """The real entry point (``python -m track_twin``): a load off the rail ends in exit code 1
    and one line on stderr naming it, nothing on stdout, no traceback (one process: ~1.5 s of
    imports; the other bad inputs run in-process above)."""
    r = subprocess.run(
        [sys.executable, "-m", "track_twin", "static", "--at-m", "120", "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 1 and r.stdout == ""
    assert (
        r.stderr == "track-twin static: error: position 120 m is off the rail (model spans 0 to 90 m)\n"
    )
