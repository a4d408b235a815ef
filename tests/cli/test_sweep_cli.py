"""``track-twin sweep``: table, JSON, output directory, progress, one-line errors (exit 1)."""

from __future__ import annotations

import json

import pytest

from track_twin.cli import main

SMALL = ["sweep", "--speeds-kmh", "240", "320", "--realisations", "2"]


def _run(capsys, *argv):
    try:
        rc = main(list(argv))
    except SystemExit as exc:  # argparse errors: one line, exit 1 (track_twin.cli._Parser)
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def json_run():
    import io
    from contextlib import redirect_stderr, redirect_stdout

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = main([*SMALL, "--json"])
    return rc, out.getvalue(), err.getvalue()


def test_json(json_run):
    rc, out, err = json_run
    assert rc == 0
    data = json.loads(out)
    assert data["speeds_kmh"] == [240.0, 320.0] and data["seeds"] == [0, 1]
    assert data["vehicle"] == "quarter-bogie" and data["irregularity_line_speed_kmh"] == 320.0
    assert len(data["daf_envelope"]) == 2 and data["daf_envelope"][1] > data["daf_envelope"][0] > 1.0
    row = data["per_speed"][1]
    assert row["dynamic_amplification"]["envelope"] == max(row["dynamic_amplification"]["values"])
    assert set(row) >= {"min_contact_force_n", "max_sleeper_deflection_m", "contact_loss_s"}
    assert "force_histories" not in data  # only in --out DIR/sweep.json
    assert data["wall_time_s"] > 0
    # the progress line went to stderr, ending at 4/4
    assert err.strip().splitlines()[-1].startswith("sweep: 4/4 (100 %)")


def test_table_out_dir_and_plot(capsys, tmp_path):
    plot = tmp_path / "sweep.png"
    rc, out, err = _run(capsys, *SMALL, "--out", str(tmp_path / "o"), "--plot", str(plot), "--quiet")
    assert rc == 0 and err == ""
    lines = out.splitlines()
    assert lines[0].startswith("sweep: quarter-bogie, 2 speeds x 2 realisations")
    rows = [ln.split() for ln in lines if ln.strip()[:3] in ("240", "320")]
    assert len(rows) == 2 and all(len(r) == 6 for r in rows)
    for name in ("sweep.json", "fig15_daf.png", "fig14_forces.png"):
        assert (tmp_path / "o" / name).stat().st_size > 1000
    assert plot.read_bytes()[:4] == b"\x89PNG"
    full = json.loads((tmp_path / "o" / "sweep.json").read_text())
    h = full["force_histories"][0]
    assert h["speed_kmh"] == 240.0 and len(h["x_m"]) == len(h["force_n"]) > 1000


@pytest.mark.parametrize("argv, words", [
    (["--speeds-kmh", "0"], "must be in (0, 900] km/h, got 0"),
    (["--speeds-kmh", "-200"], "must be in (0, 900] km/h, got -200"),
    (["--vehicle", "tram"], "unknown vehicle `tram`"),
    (["--realisations", "0"], "--realisations"),
    (["--dt", "0.01"], "dt"),
    (["--speeds-kmh", "abc"], "must be a number in (0, 900] km/h, got 'abc'"),
])
def test_bad_input_one_line(capsys, argv, words):
    rc, out, err = _run(capsys, "sweep", *argv, "--quiet")
    assert rc == 1 and out == ""
    assert len(err.strip().splitlines()) == 1 and words in err, err
