"""``track-twin irregularity generate|analyze``: outputs, JSON, plot and the bad-input contract."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from track_twin.cli import main
from track_twin.core.profile import read_profile_csv


def _run(capsys, *argv):
    try:
        code = main(["irregularity", *argv])
    except SystemExit as exc:  # argparse errors (a flag out of its range): one line, exit 1
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_generate_writes_the_profile_and_scales_it(tmp_path, capsys):
    f = tmp_path / "g.csv"
    code, out, err = _run(capsys, "generate", "--psd", "german_low", "--length-m", "400",
                          "--dx-m", "0.1", "--seed", "3", "--scale-to", "il", "--speed-kmh", "300",
                          "--out", str(f))
    assert code == 0 and err == ""
    prof, _ = read_profile_csv(f)
    assert prof.n == 4001 and prof.x_m[-1] == pytest.approx(400.0)
    assert "IL at 300 km/h, row 230 < V <= 300 km/h" in out and "-> 8.00 mm" in out
    # the analysis of the written file finds the IL to 1e-9 (CSV keeps full precision)
    code, out, _ = _run(capsys, "analyze", str(f), "--speed-kmh", "300", "--json")
    res = json.loads(out)
    assert code == 0
    assert abs(res["quality"]["d1_max_m"] / 8e-3 - 1) < 1e-9
    assert res["quality"]["quality_class"] == "intervention"
    assert res["quality"]["limits"]["il_m"] == pytest.approx(8e-3)


def test_same_seed_same_file_and_value_in_mm(tmp_path, capsys):
    args = ["generate", "--psd", "fra6", "--length-m", "90", "--dx-m", "0.1", "--seed", "1",
            "--band-m", "3", "25", "--scale-to", "5.5"]
    _run(capsys, *args, "--out", str(tmp_path / "a.csv"))
    code, out, _ = _run(capsys, *args, "--out", str(tmp_path / "b.csv"), "--json")
    assert code == 0 and json.loads(out)["scaling"]["target_m"] == pytest.approx(5.5e-3)
    assert (tmp_path / "a.csv").read_text() == (tmp_path / "b.csv").read_text()


def test_speed_above_the_table_names_the_row(tmp_path, capsys):
    f = tmp_path / "g.csv"
    code, out, _ = _run(capsys, "generate", "--psd", "sncf_good", "--length-m", "200", "--dx-m",
                        "0.25", "--seed", "0", "--scale-to", "al", "--speed-kmh", "340",
                        "--out", str(f))
    assert code == 0
    assert "note: 340 km/h is above the limit table's last row; used the 230 < V <= 300 km/h row" in out
    code, out, _ = _run(capsys, "analyze", str(f), "--speed-kmh", "340")
    assert code == 0 and "note: 340 km/h is above" in out
    verdict = [ln for ln in out.splitlines() if ln.startswith("verdict: ")]
    assert len(verdict) == 1 and verdict[0].startswith("verdict: ALERT: D1 max 6.00 mm")


def test_analyze_measured_profile_with_short_gap_and_plot(tmp_path, capsys):
    x = np.arange(0, 300.01, 0.25)  # 25 whole periods: the ends sit on zero crossings
    z = 2.5e-3 * np.sin(2 * np.pi * x / 12.0)
    lines = ["x_m,level_m"] + [f"{a!r},{'nan' if 400 <= i <= 401 else repr(float(b))}"
                               for i, (a, b) in enumerate(zip(x.tolist(), z))]
    f = tmp_path / "m.csv"
    f.write_text("\n".join(lines) + "\n")
    png = tmp_path / "m.png"
    code, out, err = _run(capsys, "analyze", str(f), "--speed-kmh", "160", "--plot", str(png))
    assert code == 0, err
    assert "interpolated 2 missing sample(s) at x = 100-100.25 m, gap 0.75 m" in out
    # 120 < V <= 160 km/h: AL 8 mm, SD alert 1.9 mm > 2.5/√2 = 1.77 mm
    assert "verdict: OK: D1 max 2.50 mm" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


@pytest.mark.parametrize(
    "argv, words",
    [
        (["generate", "--psd", "nope", "--length-m", "90", "--out", "{tmp}/x.csv"], "must be one of"),
        (["generate", "--length-m", "90", "--scale-to", "il", "--out", "{tmp}/x.csv"], "line_speed_kmh"),
        (["generate", "--length-m", "90", "--scale-to", "lots", "--out", "{tmp}/x.csv"], "--scale-to must be"),
        (["generate", "--length-m", "10", "--out", "{tmp}/x.csv"], "shorter than the longest wavelength"),
        (["analyze", "{tmp}/text.csv", "--speed-kmh", "300"], "line 3: level 'oops' is not a number"),
        (["analyze", "{tmp}/unsorted.csv", "--speed-kmh", "300"], "line 3: position 0.1 m is smaller"),
        (["analyze", "{tmp}/long_gap.csv", "--speed-kmh", "300"], "refusing to interpolate"),
        (["analyze", "{tmp}/missing.csv", "--speed-kmh", "300"], "cannot read profile"),
        (["analyze", "{tmp}/text.csv", "--speed-kmh", "-5"], "must be in (0, 900] km/h, got -5"),
    ],
)
def test_bad_input_exits_1_with_one_line(tmp_path, capsys, argv, words):
    (tmp_path / "text.csv").write_text("0,0\n0.1,0\noops,0\n".replace("oops,0", "0.2,oops"))
    (tmp_path / "unsorted.csv").write_text("0,0\n0.2,0\n0.1,0\n")
    (tmp_path / "long_gap.csv").write_text("".join(
        f"{0.1 * k:.1f},{'nan' if 10 <= k < 40 else 0}\n" for k in range(100)))
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, out, err = _run(capsys, *argv)
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and err.startswith("track-twin irregularity") and ": error: " in err
    if words:
        assert words in err


def test_bad_arguments_exit_1_in_a_subprocess(tmp_path):
    # the installed parser: unknown option and a missing --out each end in one line, exit 1
    for argv in (["generate", "--bogus"], ["generate", "--length-m", "90"]):
        r = subprocess.run([sys.executable, "-m", "track_twin", "irregularity", *argv],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 1 and r.stderr.count("\n") == 1 and "error:" in r.stderr
        assert "Traceback" not in r.stderr
