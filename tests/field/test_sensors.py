"""Sensor table and sensor CSV: SI conversion, passages split on gaps, and every refusal."""

from __future__ import annotations

import datetime as dt
import io
import subprocess
import sys

import numpy as np
import pytest

from track_twin.core.errors import InputError
from track_twin.field.sensors import (
    Sensor,
    SensorPassage,
    SensorRecord,
    SensorTable,
    read_sensor_csv,
    read_sensor_table,
    write_sensor_csv,
    write_sensor_table,
)

TABLE = """sensor_id,chainage_m,quantity,unit
D01,98030.0,sleeper_displacement,mm
Q01,98030.0,rail_seat_load,kN
A01,98045.6,acceleration,g
"""


def _csv(rows: str, t0: str = "2026-03-02T08:00:00") -> str:
    return f"# format: track_twin-sensors/1\n# t0: {t0}\n" + rows


@pytest.fixture
def table(tmp_path):
    p = tmp_path / "table.csv"
    p.write_text(TABLE)
    return read_sensor_table(p)


def test_table_reads_and_round_trips(table, tmp_path):
    assert table.ids == ["D01", "Q01", "A01"]
    assert table["Q01"].si_unit == "N" and table["Q01"].to_si == 1e3
    assert table["A01"].to_si == pytest.approx(9.80665)
    buf = io.StringIO()
    write_sensor_table(buf, table)
    (tmp_path / "t2.csv").write_text(buf.getvalue())
    again = read_sensor_table(tmp_path / "t2.csv")
    assert again.ids == table.ids and np.array_equal(again.chainage_m, table.chainage_m)


@pytest.mark.parametrize("row, message", [
    ("D01,98030,sleeper_speed,mm", "quantity 'sleeper_speed'"),
    ("D01,98030,rail_seat_load,mm", "unit 'mm' is not one of N, kN"),
    ("D01,x,rail_seat_load,kN", "chainage 'x' is not a number"),
    ("D 1,98030,rail_seat_load,kN", "sensor id"),
])
def test_table_refuses_bad_rows(tmp_path, row, message):
    p = tmp_path / "t.csv"
    p.write_text("sensor_id,chainage_m,quantity,unit\n" + row + "\n")
    with pytest.raises(InputError, match=message) as e:
        read_sensor_table(p)
    assert ":2:" in str(e.value)


def test_duplicate_ids_and_off_track(table, tmp_path):
    p = tmp_path / "t.csv"
    p.write_text(TABLE + "D01,98031,sleeper_displacement,m\n")
    with pytest.raises(InputError, match="D01 appears twice"):
        read_sensor_table(p)
    table.check_on_track(98000.0, 98090.0)
    with pytest.raises(InputError, match=r"sensor A01 at chainage 98045.600 m is off the track"):
        table.check_on_track(98000.0, 98040.0)


def test_csv_two_passages_in_si(table, tmp_path):
    rate = 2000.0
    t1 = 12.0 + np.arange(5) / rate
    t2 = 30.0 + np.arange(4) / rate
    rows = "time_s,A01,D01,Q01\n"  # columns in another order than the table
    for t in np.concatenate([t1, t2]):
        rows += f"{t:.6f},0.5,0.25,40\n"
    p = tmp_path / "s.csv"
    p.write_text(_csv(rows))
    rec = read_sensor_csv(p, table)
    assert [x.n_samples for x in rec.passages] == [5, 4]
    a, b = rec.passages
    assert a.sample_rate_hz == pytest.approx(rate, rel=1e-9)
    assert a.start == dt.datetime(2026, 3, 2, 8, 0, 12, tzinfo=dt.timezone.utc)
    assert (b.start - a.start).total_seconds() == pytest.approx(18.0)
    # table order D01, Q01, A01, SI: mm -> m, kN -> N, g -> m/s^2
    np.testing.assert_allclose(a.samples[:, 0], [0.25e-3, 40e3, 0.5 * 9.80665])
    buf = io.StringIO()
    write_sensor_csv(buf, rec)
    (tmp_path / "s2.csv").write_text(buf.getvalue())
    again = read_sensor_csv(tmp_path / "s2.csv", table)
    for x, y in zip(rec.passages, again.passages):
        assert x.start == y.start and x.sample_rate_hz == pytest.approx(y.sample_rate_hz, rel=1e-6)
        np.testing.assert_allclose(x.samples, y.samples, rtol=1e-6)


def _rows(times, value="0.1,1,0.2"):
    return "time_s,D01,Q01,A01\n" + "".join(f"{t:.6f},{value}\n" for t in times)


@pytest.mark.parametrize("times, value, message", [
    ([0, 0.0005, 0.0004, 0.0009], "0.1,1,0.2", r":6: time runs backwards"),
    ([0, 0.0005, 0.0005, 0.001], "0.1,1,0.2", r":6: time repeats"),
    ([0, 0.01, 0.02, 0.03], "0.1,1,0.2", r"sample rate 100.0 Hz .* outside 1000-10000 Hz"),
    ([0, 0.00005, 0.0001], "0.1,1,0.2", r"sample rate 20000.0 Hz"),
    ([0, 0.0005, 0.00105, 0.0015], "0.1,1,0.2", r":6: irregular sampling"),
    ([0, 0.0005, 0.001], "0.1,nan,0.2", r":4: sensor Q01 sample is missing"),
    ([0, 0.0005, 0.001], "0.1,,0.2", r"sensor Q01 sample is missing"),
    ([0, 0.0005, 0.001, 5.0], "0.1,1,0.2", r":7: a passage of one sample"),
])
def test_csv_refusals(table, tmp_path, times, value, message):
    p = tmp_path / "s.csv"
    p.write_text(_csv(_rows(times, value)))
    with pytest.raises(InputError, match=message):
        read_sensor_csv(p, table)


def test_missing_samples_kept_when_allowed(table, tmp_path):
    p = tmp_path / "s.csv"
    p.write_text(_csv(_rows([0, 0.0005, 0.001], "0.1,nan,0.2")))
    rec = read_sensor_csv(p, table, allow_missing=True)
    assert np.isnan(rec.passages[0].samples[1]).all()


@pytest.mark.parametrize("text, message", [
    ("time_s,D01,Q01,A01\n0,1,1,1\n", "not a sensor CSV"),
    ("# format: track_twin-sensors/1\ntime_s,D01,Q01,A01\n0,1,1,1\n0.001,1,1,1\n", "no '# t0"),
    (_csv("time_s,D01,Q01,X9\n"), "column 'X9' is not a sensor"),
    (_csv("time_s,D01,Q01\n"), "no column for sensor A01"),
    (_csv("time_s,D01,Q01,A01\n0,1,1\n"), ":4: expected 4 values, got 3"),
    (_csv("time_s,D01,Q01,A01\n0,1,x,1\n"), ":4: not a number"),
    (_csv("time_s,D01,Q01,A01\n0,1,1,1\n", t0="yesterday"), "t0 'yesterday' is not an ISO 8601"),
])
def test_csv_refuses_bad_files(table, tmp_path, text, message):
    p = tmp_path / "s.csv"
    p.write_text(text)
    with pytest.raises(InputError, match=message):
        read_sensor_csv(p, table)


def test_passage_and_record_checks(table):
    t = dt.datetime(2026, 1, 1, tzinfo=dt.timezone.utc)
    with pytest.raises(InputError, match="outside 1000-10000 Hz"):
        SensorPassage(0, t, 500.0, np.zeros((3, 10)))
    a = SensorPassage(0, t, 1000.0, np.zeros((3, 10)))
    b = SensorPassage(1, t + dt.timedelta(seconds=0.005), 1000.0, np.zeros((3, 10)))
    with pytest.raises(InputError, match="time runs backwards"):
        SensorRecord(table, (a, b))
    with pytest.raises(InputError, match="holds 2 sensors, the table 3"):
        SensorRecord(table, (SensorPassage(0, t, 1000.0, np.zeros((2, 10))),))


FIELD_PURITY = r"""
import importlib.abc, sys
BLOCKED = {"rclpy", "mcap", "matplotlib", "track_twin_msgs", "rosidl_runtime_py"}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"blocked: {name}")
        return None
sys.meta_path.insert(0, Block())
import track_twin.field.sensors, track_twin.field.traffic, track_twin.scenario.field_simulation, track_twin.field.compare, track_twin.field.sensor_model
from track_twin.scenario.field_simulation import simulate_run, SimulationSettings
simulate_run(SimulationSettings(days=3, trains_per_day=1, increments=1))
print("ok")
"""


def test_field_modules_import_without_ros_mcap_matplotlib():
    proc = subprocess.run([sys.executable, "-c", FIELD_PURITY], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
