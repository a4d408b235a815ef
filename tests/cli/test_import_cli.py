"""``track-twin import``: CSVs -> a measured-run bag, and one-line refusals of bad input."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from track_twin.bag.measured import read_measured_bag, write_measured_bag
from track_twin.cli import main
from track_twin.scenario.field_simulation import SimulationSettings, simulate_run, write_run_csvs


@pytest.fixture(scope="module")
def csvs(tmp_path_factory):
    run = simulate_run(SimulationSettings(seed=2, days=3, trains_per_day=2, increments=1))
    d = tmp_path_factory.mktemp("csv")
    files = write_run_csvs(run, d)
    return run, files


def _args(files, out, **over):
    f = {**files, **over}
    return ["import", "--surveys", *[f[f"survey_{k}"] for k in range(1, 5)], "--events", f["train_events"],
            "--sensors", f["sensors"], "--sensor-table", f["sensor_table"], "--out", str(out)]


def test_import_gives_the_simulated_bag(csvs, tmp_path, capsys):
    run, files = csvs
    args = _args(files, tmp_path / "bag")
    # surveys given out of date order are put in order
    args[2:6] = [args[5], args[3], args[2], args[4]]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "4 surveys (2026-01-05, 2026-01-06, 2026-01-07, 2026-01-08)" in out and "6 trains, 192 load cycles" in out
    got = read_measured_bag(tmp_path / "bag", require=("/field/survey", "/field/sensors", "/field/train_events"))
    assert [s.date for s in got.surveys] == [s.date for s in run.surveys]
    for a, b in zip(got.surveys, run.surveys):
        assert np.array_equal(a.chainage_m, b.chainage_m) and np.array_equal(a.left_m, b.left_m, equal_nan=True)
    for a, b in zip(got.sensors.passages, run.sensors.passages):
        np.testing.assert_allclose(a.samples, b.samples, rtol=1e-6, atol=1e-12)
    assert [e.time for e in got.events] == [e.time for e in run.events]
    # the same data written directly from the simulation gives the same messages
    write_measured_bag(tmp_path / "direct", surveys=run.surveys, events=run.events, sensors=run.sensors)
    direct = read_measured_bag(tmp_path / "direct")
    assert [e.speed_m_s for e in direct.events] == pytest.approx([e.speed_m_s for e in got.events], abs=0.005 / 3.6)


def _fails(args, capsys, message):
    try:
        rc = main(args)
    except SystemExit as e:  # argparse's own refusals exit from the parser
        rc = e.code
    assert rc == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    return err[0]


def test_sensor_off_the_track(csvs, tmp_path, capsys):
    _, files = csvs
    table = tmp_path / "table.csv"
    text = open(files["sensor_table"]).read().replace("D01,98", "D01,99", 1)
    table.write_text(text)
    _fails(_args(files, tmp_path / "b", sensor_table=str(table)), capsys,
           "sensor D01 at chainage 99039.600 m is off the track (the surveyed section runs from")
    assert not (tmp_path / "b").exists()


def test_time_backwards_in_sensor_file(csvs, tmp_path, capsys):
    _, files = csvs
    lines = open(files["sensors"]).read().splitlines()
    lines[10], lines[11] = lines[11], lines[10]
    bad = tmp_path / "sensors.csv"
    bad.write_text("\n".join(lines) + "\n")
    _fails(_args(files, tmp_path / "b", sensors=str(bad)), capsys, "sensors.csv:12: time runs backwards")


def test_time_backwards_in_events(csvs, tmp_path, capsys):
    _, files = csvs
    lines = open(files["train_events"]).read().splitlines()
    lines[3], lines[4] = lines[4], lines[3]
    bad = tmp_path / "events.csv"
    bad.write_text("\n".join(lines) + "\n")
    _fails(_args(files, tmp_path / "b", train_events=str(bad)), capsys, "time runs backwards")


def test_other_refusals(csvs, tmp_path, capsys):
    _, files = csvs
    args = _args(files, tmp_path / "b")
    _fails(args[:-6] + ["--sensors", files["sensors"], "--out", str(tmp_path / "b")], capsys,
           "--sensors and --sensor-table go together")
    _fails(["import", "--events", files["train_events"], "--out", str(tmp_path / "b")], capsys,
           "the following arguments are required: --surveys")
    nodate = tmp_path / "s.csv"
    nodate.write_text(open(files["survey_1"]).read().replace("# date: 2026-01-05", "# date: "))
    _fails(_args(files, tmp_path / "b", survey_1=str(nodate)), capsys, "the survey has no date")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    _fails(_args(files, tmp_path / "full"), capsys, "already exists and is not empty")
    shutil.rmtree(tmp_path / "full")
