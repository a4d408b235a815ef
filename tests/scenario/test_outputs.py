"""Prediction writers: JSON and CSV round-trips in memory and in tmp_path."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from track_twin.core.settlement_loop import PredictionConfig, run_prediction
from track_twin.core.settlement import GuerinLaw
from track_twin.scenario.outputs import (
    write_json,
    write_outputs,
    write_settlement_csv,
    write_sleeper_csv,
)

XS = np.arange(10) * 0.6
XG = np.arange(0.0, XS[-1] + 1e-9, 0.3)


@pytest.fixture(scope="module")
def result():
    cfg = PredictionConfig(n_max=1.5e5, traffic_rate=2000.0, start_date="2030-06-01")

    def respond(i, level):
        d = 1e-3 - 0.2 * np.interp(XS, XG, level) + 1e-4 * np.sin(XS)
        return {"sleeper_deflection_max_m": d, "max_contact_force_n": 8e4}

    return run_prediction(
        cfg, respond, lambda t: -np.interp(XG, XS, t), np.zeros(XG.size),
        assess=lambda z: {"peak_m": float(np.max(np.abs(z)))}, law=GuerinLaw.from_set("bordin"),
        limits={"peak_m": {"alert": 1e-4}}, sleeper_x_m=XS, grid_x_m=XG,
    )


def test_json_round_trip(result):
    buf = io.StringIO()
    write_json(result, buf)
    back = json.loads(buf.getvalue())
    assert back["load_cycles"] == result.load_cycles
    assert back["stop_reason"] == result.stop_reason
    assert back["cycles_to_alert"] == pytest.approx(result.cycles_to_alert, rel=1e-15)
    np.testing.assert_array_equal(back["records"][-1]["tau_m"], result.records[-1].tau_m)
    np.testing.assert_array_equal(back["records"][1]["level_m"], result.records[1].level_m)
    small = io.StringIO()
    write_json(result, small, levels=False)
    assert "level_m" not in json.loads(small.getvalue())["records"][0]


def test_settlement_csv(result):
    buf = io.StringIO()
    write_settlement_csv(result, buf)
    rows = list(csv.DictReader(io.StringIO(buf.getvalue())))
    assert len(rows) == len(result.records)
    for row, rec in zip(rows, result.records):
        assert float(row["load_cycles"]) == rec.load_cycles
        assert float(row["max_settlement_m"]) == rec.max_settlement_m  # repr round-trips
        assert float(row["days"]) == rec.load_cycles / 2000.0
        assert float(row["peak_m"]) == rec.metrics["peak_m"]
        assert float(row["max_contact_force_n[0]"]) == 8e4


def test_sleeper_csv(result):
    buf = io.StringIO()
    write_sleeper_csv(result, buf)
    rows = list(csv.DictReader(io.StringIO(buf.getvalue())))
    assert len(rows) == len(result.records) * XS.size
    tau = np.array([float(r["tau_m"]) for r in rows]).reshape(len(result.records), XS.size)
    np.testing.assert_array_equal(tau, result.tau_history_m)
    assert float(rows[3]["x_m"]) == XS[3]


def test_write_outputs(result, tmp_path):
    paths = write_outputs(result, tmp_path / "out")
    assert all(p.is_file() and p.stat().st_size > 0 for p in paths.values())
    assert json.loads(paths["json"].read_text())["iterations"] == result.iterations
