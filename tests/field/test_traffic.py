"""Train events and their CSV: one axle = one load cycle, cycles between dates, refusals."""

from __future__ import annotations

import datetime as dt
import io

import numpy as np
import pytest

from track_twin.core.errors import InputError
from track_twin.field.traffic import TrainEvent, TrainEvents, read_train_events_csv, write_train_events_csv

UTC = dt.timezone.utc
HEAD = "# format: track_twin-train-events/1\ntime,train_type,speed_kmh,axle_positions_m,static_axle_loads_kn\n"


def _ev(t, n=4, v=300.0):
    return TrainEvent(t, "S103", v / 3.6, np.arange(n) * 2.5, np.full(n, 160e3))


def test_csv_round_trip_in_si(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text(HEAD + "2026-03-02T06:12:40.250+01:00,S103,297.4,0;2.5;17.375;19.875,160.1;160.1;158.3;158.3\n"
                 "2026-03-02T06:30:00Z,ICE,250,0;2.5,170;170\n")
    ev = read_train_events_csv(p)
    a, b = ev.events
    assert a.time == dt.datetime(2026, 3, 2, 5, 12, 40, 250000, tzinfo=UTC)
    assert a.speed_m_s == pytest.approx(297.4 / 3.6)
    np.testing.assert_array_equal(a.axle_position_m, [0, 2.5, 17.375, 19.875])
    np.testing.assert_allclose(a.static_axle_load_n, [160.1e3, 160.1e3, 158.3e3, 158.3e3])
    assert ev.total_cycles == 6 and list(ev.axles) == [4, 2]
    buf = io.StringIO()
    write_train_events_csv(buf, ev)
    (tmp_path / "e2.csv").write_text(buf.getvalue())
    again = read_train_events_csv(tmp_path / "e2.csv")
    for x, y in zip(ev, again):
        assert x.time == y.time and x.train_type == y.train_type
        assert x.speed_m_s == pytest.approx(y.speed_m_s, abs=0.01 / 3.6)
        np.testing.assert_array_equal(x.axle_position_m, y.axle_position_m)
        np.testing.assert_allclose(x.static_axle_load_n, y.static_axle_load_n, rtol=1e-5)


def test_cycles_between_dates_count_axles():
    t0 = dt.datetime(2026, 1, 1, tzinfo=UTC)
    ev = TrainEvents(tuple(_ev(t0 + dt.timedelta(hours=h), n=4 + h % 2) for h in range(48)))
    day1 = ev.cycles_between(t0, t0 + dt.timedelta(days=1))
    assert day1 == 12 * 4 + 12 * 5  # [t0, t0 + 1 day): hours 0..23, start included, end excluded
    assert day1 + ev.cycles_between(t0 + dt.timedelta(days=1), t0 + dt.timedelta(days=3)) == ev.total_cycles
    assert len(ev.between(t0, t0 + dt.timedelta(hours=2))) == 2
    with pytest.raises(InputError, match="before start"):
        ev.cycles_between(t0 + dt.timedelta(days=1), t0)


@pytest.mark.parametrize("row, message", [
    ("2026-03-02T06:12:40,S103,297,0;2.5,160;160\n2026-03-02T06:12:39,S103,297,0;2.5,160;160",
     r":4: time .* time runs backwards"),
    ("02/03/2026 06:12,S103,297,0;2.5,160;160", r":3: time '02/03/2026 06:12' is not an ISO 8601"),
    ("2026-03-02T06:12:40,S103,0,0;2.5,160;160", ":3: train speed must be > 0"),
    ("2026-03-02T06:12:40,S103,297,0;2.5,160", ":3: 2 axle positions but 1 axle loads"),
    ("2026-03-02T06:12:40,S103,297,1;2.5,160;160", ":3: axle positions must start at 0"),
    ("2026-03-02T06:12:40,S103,297,0;2.5,160000;160000", r":3: static axle loads must be > 0 and <= 400 kN"),
    ("2026-03-02T06:12:40,S103,297,0;a,160;160", ":3: axle positions '0;a'"),
])
def test_csv_refusals(tmp_path, row, message):
    p = tmp_path / "e.csv"
    p.write_text(HEAD + row + "\n")
    with pytest.raises(InputError, match=message):
        read_train_events_csv(p)


def test_not_a_train_event_csv(tmp_path):
    p = tmp_path / "e.csv"
    p.write_text("time,train_type,speed_kmh,axle_positions_m,static_axle_loads_kn\n")
    with pytest.raises(InputError, match="not a train-event CSV"):
        read_train_events_csv(p)


def test_events_out_of_order_refused():
    t0 = dt.datetime(2026, 1, 1, tzinfo=UTC)
    with pytest.raises(InputError, match="time runs backwards"):
        TrainEvents((_ev(t0), _ev(t0 - dt.timedelta(seconds=1))))
