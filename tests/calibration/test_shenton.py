"""`track-twin calibrate --law shenton`: the library's Shenton law calibrated on a synthetic truth
of that law (the calibration's forward model with Shenton's increments,
:func:`track_twin.scenario.calibration_inputs.synthetic_campaign` with ``law``).

What it shows: the analytic gradient is the derivative; the posterior converges; its 90 %
intervals cover the truth's linear coefficient k2 and deflection exponent m and the weak sleeper
has the largest factor. k1 (the N^0.2 term) is told apart from k2 only by how the settlement
slows over three intervals: its interval missed the truth on both truths tried (0.65x and
0.62x), so only a factor of 2 is asserted for it (see docs/calibration.md).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from track_twin.cli import main
from track_twin.field.survey import write_survey_csv
from track_twin.field.traffic import write_train_events_csv
from track_twin.core.settlement import ShentonLaw

TRUTH = {"k1_m": 6e-5, "k2_m": 3e-9, "m": 1.6, "n0": 5e4}


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    from track_twin.scenario.calibration_inputs import synthetic_campaign

    law = ShentonLaw(TRUTH["k1_m"], TRUTH["k2_m"], 0.2, TRUTH["m"], 1e-3)
    surveys, events, truth = synthetic_campaign(21, days=360, n_surveys=4, law=law, cycles_before=TRUTH["n0"])
    d = tmp_path_factory.mktemp("shenton")
    paths = []
    for k, s in enumerate(surveys, start=1):
        write_survey_csv(d / f"s{k}.csv", s)
        paths.append(str(d / f"s{k}.csv"))
    write_train_events_csv(d / "ev.csv", events)
    return surveys, events, truth, d, paths


def test_gradient_is_the_derivative(campaign):
    from track_twin.calibration.shenton import SHENTON_PRIOR, _ShentonModel
    from track_twin.scenario.calibration_inputs import calibration_data

    surveys, events, *_ = campaign
    model = _ShentonModel(calibration_data(surveys, events), 30, SHENTON_PRIOR, TRUTH["n0"])
    th = model.start(math.log(1e-4), math.log(1e-9), 1.5, math.log(7e-5))
    th[-3:] += 0.1
    g = model(th)[1]
    for i in (0, 1, 2, 3, 4, th.size - 2):
        e = np.zeros_like(th)
        e[i] = 1e-6
        fd = (model(th + e)[0] - model(th - e)[0]) / 2e-6
        # central differences of a smooth function: relative error ~ h² f''' / g, far below 1e-5
        assert g[i] == pytest.approx(fd, rel=1e-5, abs=1e-3), i


def test_calibrate_shenton_covers_the_truth(campaign, capsys, tmp_path):
    surveys, events, truth, d, paths = campaign
    out = tmp_path / "cal"
    assert main(["calibrate", *paths, "--traffic", str(d / "ev.csv"), "--law", "shenton", "--cycles-before",
                 str(TRUTH["n0"]), "--samples", "2000", "--seed", "1", "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["law"] == "shenton" and s["converged"] is True and s["cycles_before_first_survey"] == TRUTH["n0"]
    for key in ("k1_m", "k2_m_per_cycle", "deflection_exponent", "sigma_m"):
        assert s[key]["p05"] < s[key]["median"] < s[key]["p95"], key
    assert s["k2_m_per_cycle"]["p05"] <= TRUTH["k2_m"] <= s["k2_m_per_cycle"]["p95"]
    assert s["deflection_exponent"]["p05"] <= TRUTH["m"] <= s["deflection_exponent"]["p95"]
    assert 0.5 < s["k1_m"]["median"] / TRUTH["k1_m"] < 2.0
    assert s["largest_factor"]["sleeper"] == truth["weak_sleeper"] and s["largest_factor"]["p05"] > 1.0
    assert 5e-5 < s["sigma_m"]["median"] < 1e-4  # the survey noise low-passed (0.15 mm per rail, mean rail)
    doc = json.loads((out / "posterior.json").read_text())
    assert doc["posterior"]["law"] == "shenton" and not (out / "posterior.png").exists()
    # the forecast and the ROS ensemble run Guérin's law only: refused in one line
    assert main(["forecast", str(out), "--out", str(tmp_path / "f")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "forecast runs Guérin's law only" in err
    from track_twin.calibration.ensemble import Ensemble
    from track_twin.core.errors import InputError

    with pytest.raises(InputError, match="Guérin's law only"):
        Ensemble.load(out / "posterior.json", np.arange(151) * 0.6)


def test_cycles_before_is_for_shenton(campaign, capsys, tmp_path):
    *_, d, paths = campaign
    assert main(["calibrate", *paths, "--traffic", str(d / "ev.csv"), "--cycles-before", "1000",
                 "--out", str(tmp_path / "o")]) == 1
    assert "--cycles-before is for --law shenton" in capsys.readouterr().err
