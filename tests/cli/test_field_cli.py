"""``track-twin field simulate``: the run directory (bag, CSVs, truth) and its refusals."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from track_twin.bag.measured import read_measured_bag
from track_twin.cli import main
from track_twin.core.settlement import SettlementConfig
from track_twin.field.sensors import read_sensor_csv, read_sensor_table
from track_twin.field.survey import read_survey_csv
from track_twin.field.traffic import read_train_events_csv

ARGS = ["--days", "3", "--trains-per-day", "2", "--increments", "1", "--seed", "9"]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim") / "run"
    assert main(["field", "simulate", "--out", str(d), *ARGS, "--json"]) == 0
    return d


def test_run_directory(out):
    assert (out / "metadata.yaml").is_file() and (out / "run_0.mcap").is_file()
    truth = yaml.safe_load((out / "truth.yaml").read_text())
    assert truth["seed"] == 9 and truth["command"].startswith("track-twin field simulate --out")
    law = SettlementConfig.from_mapping(truth["settlement"]).build()
    assert law.alpha_si == pytest.approx(truth["alpha_si"]) and law.beta == truth["beta"]
    for key in ("weak_sleeper", "noise", "survey_offsets_m", "gaps"):
        assert truth[key]


def test_csvs_hold_what_the_bag_holds(out):
    bag = read_measured_bag(out, require=("/field/survey", "/field/sensors", "/field/train_events"))
    csv = out / "csv"
    for k, s in enumerate(bag.surveys, start=1):
        c = read_survey_csv(csv / f"survey_{k}.csv")
        assert c.date == s.date and np.array_equal(c.chainage_m, s.chainage_m)
        np.testing.assert_array_equal(c.left_m, s.left_m)  # 7 decimals in both: the same numbers
    table = read_sensor_table(csv / "sensor_table.csv")
    rec = read_sensor_csv(csv / "sensors.csv", table)
    for a, b in zip(rec.passages, bag.sensors.passages):
        assert abs((a.start - b.start).total_seconds()) < 1e-6
        np.testing.assert_allclose(a.samples, b.samples, rtol=1e-6, atol=1e-12)  # 7 significant digits
    ev = read_train_events_csv(csv / "train_events.csv")
    assert [e.time for e in ev] == [e.time for e in bag.events]
    assert ev.detector_chainage_m == bag.events.detector_chainage_m


def test_refuses_a_non_empty_out(out, capsys):
    assert main(["field", "simulate", "--out", str(out), *ARGS]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "already exists and is not empty" in err[0]


def test_refuses_bad_settings(tmp_path, capsys):
    assert main(["field", "simulate", "--out", str(tmp_path / "x"), "--days", "1"]) == 1
    assert "`days` must be 3 to 3650, got 1" in capsys.readouterr().err
