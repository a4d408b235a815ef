"""``track-twin receptance``: resonances named and checked against closed forms computed here,
JSON/table/plot outputs, and the bad-input contract (exit 1, one line on stderr)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from track_twin.cli import main
from track_twin.core.track import Track, TrackConfig, receptance

# 60E1 (EN 13674-1), the paper's Table 3
E, G, RHO, A, I, KAPPA = 210e9, 210e9 / 2.6, 7850.0, 76.70e-4, 3038e-8, 0.34


def _run(capsys, *argv):
    try:
        code = main(["receptance", *argv])
    except SystemExit as exc:  # argparse errors (a flag out of its range): one line, exit 1
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def _ss_timoshenko_bay(span=0.6):
    """Simply supported Timoshenko beam, first mode (Timoshenko's frequency equation)."""
    k = math.pi / span
    c = np.roots(
        [
            RHO**2 * I / (KAPPA * G),
            -(RHO * A + (RHO * I + E * I * RHO / (KAPPA * G)) * k * k),
            E * I * k**4,
        ]
    )
    return math.sqrt(min(c.real)) / (2 * math.pi)


def _cut_on():
    """Two-layer smeared track (rail / pad / sleeper / ballast+subgrade), per metre."""
    a = 0.6
    kp, kb = 1e8 / a, 1 / (1 / 1e8 + 1 / 8e7) / a
    K = np.array([[kp, -kp], [-kp, kp + kb]])
    M = np.diag([RHO * A, 160.0 / a])
    return np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / (2 * math.pi)


@pytest.fixture(scope="module")
def bay_json():
    """One run with --bay on a reduced grid (50-1500 Hz, 120 points: 2.9 % spacing; the
    extrema are refined to 0.1 %)."""
    import io
    from contextlib import redirect_stderr, redirect_stdout

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(
            [
                "receptance",
                "--at-m",
                "45.3",
                "--bay",
                "--fmin",
                "50",
                "--fmax",
                "1500",
                "--points",
                "120",
                "--json",
            ]
        )
    assert code == 0 and err.getvalue() == ""
    return json.loads(out.getvalue())


def test_resonances_named_and_in_range(bay_json):
    """Table 3 track, kappa 0.34: pinned-pinned peak mid-bay in the 1030-1060 Hz derived for a Timoshenko rail on 0.60 m bays and
    within 2 % of the simply supported Timoshenko bay (1032.8 Hz, the verb's reference equal to
    the one recomputed here to 1e-9); the above-sleeper anti-resonance within 3 % of the peak;
    full-track and rail-on-pads peaks within 3 % of the two-layer cut-ons (75.2, 295.5 Hz).
    Measured: 1043.5, 1055.8, 75.2 and 288.4 Hz (docs/track.md)."""
    res, ref = bay_json["resonances"], bay_json["references"]
    f_pp = _ss_timoshenko_bay()
    assert ref["pinned_pinned_timoshenko_hz"] == pytest.approx(f_pp, rel=1e-9)
    assert ref["pinned_pinned_euler_bernoulli_hz"] == pytest.approx(
        (math.pi / 0.6) ** 2 * math.sqrt(E * I / (RHO * A)) / (2 * math.pi), rel=1e-12
    )
    assert 1030.0 <= res["pinned_pinned_hz"] <= 1060.0
    assert res["pinned_pinned_hz"] == pytest.approx(f_pp, rel=0.02)
    assert res["pinned_pinned_antiresonance_hz"] == pytest.approx(res["pinned_pinned_hz"], rel=0.03)
    full, pads = _cut_on()
    assert ref["full_track_cut_on_hz"] == pytest.approx(full, rel=1e-9)
    assert ref["rail_on_pads_cut_on_hz"] == pytest.approx(pads, rel=1e-9)
    assert res["full_track_hz"] == pytest.approx(full, rel=0.03)
    assert res["rail_on_pads_hz"] == pytest.approx(pads, rel=0.03)


def test_points_and_arrays(bay_json):
    """--at-m 45.3 is mid-bay; --bay adds the sleeper nearest to it (45.6 m); the magnitudes
    equal the core's receptance (1e-12); the static receptance (the f -> 0 limit) equals the
    static deflection per newton under a mid-bay load (1e-9)."""
    pts = bay_json["points"]
    assert [(p["x_m"], p["where"]) for p in pts] == [(45.3, "mid-bay"), (45.6, "above sleeper")]
    f = np.array(bay_json["freq_hz"])
    assert f.size == 120 and f[0] == pytest.approx(50.0) and f[-1] == pytest.approx(1500.0)
    core = receptance(Track(TrackConfig()), 45.6, f[::20])
    got = np.array(pts[1]["magnitude_m_per_n"])[::20]
    assert np.max(np.abs(got / core.magnitude - 1)) < 1e-12
    # static receptance mid-bay = the static deflection per newton (12.557 mm/MN, see the static verb)
    assert pts[0]["static_receptance_m_per_n"] == pytest.approx(1.2557425082e-8, rel=1e-9)


def test_table_output(capsys):
    """Without --bay only the given point is computed; the table names each resonance with its
    reference and says how to get the anti-resonance."""
    code, out, err = _run(capsys, "--at-m", "45.3", "--fmin", "50", "--fmax", "1500", "--points", "100")
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[1].startswith("x = 45.3 m (mid-bay): static 12.557 mm/MN; peaks ~ ")
    pp = next(ln for ln in lines if ln.startswith("pinned-pinned, mid-bay peak")).split()
    # refined to 0.02 % whatever the coarse grid: 1043.5 Hz with 100, 120 or 400 points
    assert abs(float(pp[3]) - 1043.5) <= 0.5 and pp[5:7] == ["1032.8", "Hz"]
    dip = next(ln for ln in lines if ln.startswith("pinned-pinned, above sleeper"))
    assert dip.split()[4] == "-"
    assert lines[-1].startswith("(add --bay")


def test_plot_written(tmp_path, capsys):
    png = tmp_path / "rec.png"
    code, out, _ = _run(
        capsys,
        "--at-m",
        "45.0",
        "--bay",
        "--fmin",
        "50",
        "--fmax",
        "1500",
        "--points",
        "60",
        "--plot",
        str(png),
    )
    assert code == 0 and f"wrote {png}" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if "matplotlib.pyplot" in sys.modules:
        assert sys.modules["matplotlib.pyplot"].get_fignums() == []


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--at-m", "91"], "position 91 m is off the rail"),
        (["--at-m", "45", "--fmin", "3000", "--fmax", "10"], "need 0 < --fmin < --fmax"),
        (["--at-m", "45", "--fmin", "0"], "argument --fmin: must be in (0, 100000] Hz, got 0"),
        (["--at-m", "45", "--points", "2"], "argument --points: must be in [3, 20000], got 2"),
        (["--at-m", "45", "--points", "1e8"], "argument --points: must be in [3, 20000], got 1e8"),
    ],
)
def test_bad_input_one_line(capsys, argv, words):
    code, out, err = _run(capsys, *argv)
    assert code == 1 and out == "" and err.count("\n") == 1 and words in err


def test_missing_position_one_line(capsys):
    """argparse errors follow the same contract (exit 1, one line)."""
    with pytest.raises(SystemExit) as info:
        main(["receptance", "--fmin", "10"])
    err = capsys.readouterr().err
    assert info.value.code == 1 and err.count("\n") == 1
    assert "the following arguments are required: --at-m" in err


def test_bad_input_exit_1_in_a_subprocess():
    """The real entry point: an inverted frequency band ends in exit 1 and one stderr line."""
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "track_twin",
            "receptance",
            "--at-m",
            "45",
            "--fmin",
            "2000",
            "--fmax",
            "100",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 1 and r.stdout == ""
    assert (
        r.stderr
        == "track-twin receptance: error: need 0 < --fmin < --fmax (Hz), got --fmin 2000 --fmax 100\n"
    )
