"""The prediction loop engine, driven by synthetic responders with known solutions."""

from __future__ import annotations

import datetime as dt
import json
import math

import numpy as np
import pytest

from track_twin.core.errors import ConfigError, InputError
from track_twin.core.settlement_loop import (
    PredictionConfig,
    SettlementAccumulator,
    TrafficComponent,
    crossing_cycles,
    run_prediction,
)
from track_twin.core.settlement import GuerinLaw, SatoLaw, SettlementConfig

GUERIN = GuerinLaw.from_set("guerin")  # α = 1.44e-6 mm^(1-β)/cycle, β = 2.51
XS = np.arange(150) * 0.6  # 150 sleepers, 0.6 m apart (the paper's spacing)
XG = np.arange(0.0, XS[-1] + 1e-9, 0.15)  # level grid, sleepers on grid nodes


def to_level(tau_m):
    """Settlement carried to the rail line: the level drops by τ, linear between sleepers."""
    return -np.interp(XG, XS, tau_m)


def level_at_sleepers(level_m):
    return np.interp(XS, XG, level_m)


def constant(d_m):
    return lambda i, level: {"sleeper_deflection_max_m": np.full(XS.size, d_m)}


# --- a responder whose deflection grows with the local depth of the profile -----------------
# d_j = d0 - g·z_j (z = level at the sleeper, up): a sleeper that has settled (or sits in a dip)
# deflects more.  Per sleeper dτ/dN = α (u0 + gτ)^β with u0 = d0 - g·z0, whose solution is
# u(N) = [u0^(1-β) - (β-1)·g·α·N]^(1/(1-β)), τ = (u - u0)/g — the loop's reference.
D0, G = 1.0e-3, 0.15
LEVEL0 = 0.5e-3 * np.sin(2 * np.pi * XG / 12.0)


def feedback(i, level):
    return {"sleeper_deflection_max_m": D0 - G * level_at_sleepers(level)}


def feedback_exact(n):
    u0 = D0 - G * level_at_sleepers(LEVEL0)
    b, a = GUERIN.beta, GUERIN.alpha_si
    u = (u0 ** (1 - b) - (b - 1) * G * a * n) ** (1 / (1 - b))
    return (u - u0) / G


def run_feedback(**kw):
    cfg = PredictionConfig(y_max=0.05, **kw)  # y_max out of reach: all runs stop at N_max
    return run_prediction(cfg, feedback, to_level, LEVEL0, law=GUERIN)


# --------------------------------------------------------------------------------------------
def test_constant_deflection_gives_n_alpha_d_beta():
    d = 1.1e-3
    res = run_prediction(PredictionConfig(), constant(d), to_level, np.zeros(XG.size), law=GUERIN)
    expected = 1.0e6 * 1.44e-6 * (d * 1e3) ** 2.51 * 1e-3  # N·α·d^β in mm, to m
    assert res.stop_reason == "N_max reached"
    assert res.load_cycles == 1.0e6
    assert res.iterations == 20 and res.passages == 21  # 20 blocks + the final profile
    np.testing.assert_allclose(res.records[-1].tau_m, expected, rtol=1e-9)
    assert res.max_settlement_m == pytest.approx(expected, rel=1e-9)
    assert [r.load_cycles for r in res.records] == [50_000.0 * k for k in range(21)]


def test_y_max_stop_is_met_exactly():
    d = 1.8e-3  # 6.3e-9 m/cycle: y_max at N ≈ 7.9e5 < N_max
    rate = GUERIN.rate(d)[()]
    res = run_prediction(PredictionConfig(), constant(d), to_level, np.zeros(XG.size), law=GUERIN)
    assert res.stop_reason == "y_max reached"
    # clipped: τ_max = y_max to the bisection's 1e-12 of ΔN, never below
    assert 0.005 <= res.max_settlement_m <= 0.005 * (1 + 1e-9)
    assert res.load_cycles == pytest.approx(0.005 / rate, rel=1e-9)
    unclipped = run_prediction(
        PredictionConfig(clip_last=False), constant(d), to_level, np.zeros(XG.size), law=GUERIN
    )
    assert unclipped.stop_reason == "y_max reached"
    assert unclipped.load_cycles == 50_000.0 * math.ceil(0.005 / rate / 50_000.0)
    assert unclipped.max_settlement_m > 0.005


def test_n_max_stop_clips_the_last_block():
    res = run_prediction(
        PredictionConfig(delta_cycles=30_000.0, n_max=100_000.0), constant(1e-3), to_level,
        np.zeros(XG.size), law=GUERIN,
    )
    assert res.stop_reason == "N_max reached"
    assert [r.delta_cycles for r in res.records] == [30_000.0, 30_000.0, 30_000.0, 10_000.0, 0.0]
    assert res.load_cycles == 100_000.0


def test_max_iterations_stop():
    res = run_prediction(
        PredictionConfig(max_iterations=3), constant(1e-3), to_level, np.zeros(XG.size), law=GUERIN
    )
    assert res.stop_reason == "max_iterations reached" and res.iterations == 3
    assert res.load_cycles == 150_000.0


def test_traffic_mix_shares_the_cycles():
    cfg = PredictionConfig.from_mapping({
        "n_max": 2.0e5,
        "traffic": [
            {"vehicle": "paper-quarter-bogie", "speed_kmh": 200, "share": 0.3},
            {"vehicle": "paper-quarter-bogie", "speed_kmh": 360, "share": 0.7},
        ],
    })
    calls = []

    def respond(i, level):
        calls.append(i)
        return {"sleeper_deflection_max_m": np.full(XS.size, (0.9e-3, 1.3e-3)[i]),
                "max_contact_force_n": np.array([70e3, 80e3 + 1e3 * i])}

    res = run_prediction(cfg, respond, to_level, np.zeros(XG.size), law=GUERIN)
    rates = GUERIN.rate(np.array([0.9e-3, 1.3e-3]))
    expected = 2.0e5 * (0.3 * rates[0] + 0.7 * rates[1])
    assert res.max_settlement_m == pytest.approx(expected, rel=1e-9)
    assert calls == [0, 1] * (res.iterations + 1)
    assert res.records[0].max_contact_force_n == (80e3, 81e3)
    assert res.records[0].deflection_m.shape == (2, XS.size)


def test_settlement_and_levels_are_monotone_through_the_loop():
    res = run_feedback(delta_cycles=100_000.0)
    tau = res.tau_history_m
    assert np.all(np.diff(tau, axis=0) >= 0.0)
    levels = np.array([r.level_m for r in res.records])
    np.testing.assert_allclose(levels[-1], LEVEL0 + to_level(tau[-1]), rtol=0, atol=1e-15)
    assert np.all(np.diff(levels, axis=0) <= 1e-18)  # the rail only goes down


def test_halving_delta_n_and_adaptive():
    """Explicit scheme: first order in ΔN; extrapolated + adaptive: < 1 % with fewer passages.

    Measured (max τ at N = 1e6 ≈ 2.50 mm): ΔN = 50 000 → −2.64 %, 25 000 → −1.35 % (the
    halving changes the result by 1.3 %); adaptive 0.25 mm + extrapolated → −0.78 % in
    11 passages.  The tolerances leave margin around those numbers but fail on a wrong order.
    """
    exact = feedback_exact(1.0e6).max()
    full = run_feedback(delta_cycles=50_000.0, scheme="explicit")
    half = run_feedback(delta_cycles=25_000.0, scheme="explicit")
    err_full = full.max_settlement_m / exact - 1
    err_half = half.max_settlement_m / exact - 1
    assert abs(half.max_settlement_m / full.max_settlement_m - 1) < 0.02
    assert 0.45 < err_half / err_full < 0.55  # first order: halving ΔN halves the error
    smart = run_feedback(adaptive=True, max_increment=2.5e-4, scheme="extrapolated")
    assert abs(smart.max_settlement_m / exact - 1) < 0.01
    assert abs(smart.max_settlement_m / exact - 1) < abs(err_half)
    assert smart.passages < half.passages and smart.passages < full.passages
    # every adaptive block respects the bound on the current rates (d of its first passage)
    for r, nxt in zip(smart.records[:-1], smart.records[1:]):
        inc = GUERIN.settle(r.deflection_m[0], r.delta_cycles)
        assert inc.max() <= 2.5e-4 * (1 + 1e-9) or r.delta_cycles == 1000.0


def test_extrapolated_scheme_is_second_order():
    exact = feedback_exact(1.0e6).max()
    e1 = run_feedback(delta_cycles=50_000.0, scheme="extrapolated").max_settlement_m / exact - 1
    e2 = run_feedback(delta_cycles=25_000.0, scheme="extrapolated").max_settlement_m / exact - 1
    assert abs(e1) < 0.005  # measured −0.20 %
    assert 0.2 < e2 / e1 < 0.3  # second order: halving ΔN quarters the error (measured 0.254)


def test_adaptive_respects_min_and_growth():
    cfg = PredictionConfig(adaptive=True, max_increment=1e-9, min_delta_cycles=20_000.0,
                           n_max=1e5, delta_cycles=10_000.0)
    res = run_prediction(cfg, constant(1e-3), to_level, np.zeros(XG.size), law=GUERIN)
    assert [r.delta_cycles for r in res.records[:-1]] == [20_000.0] * 5
    cfg = PredictionConfig(adaptive=True, max_increment=1.0, delta_cycles=10_000.0, n_max=1e5)
    res = run_prediction(cfg, constant(1e-3), to_level, np.zeros(XG.size), law=GUERIN)
    assert [r.delta_cycles for r in res.records[:-1]] == [20_000.0, 40_000.0, 40_000.0]


def test_curve_law_in_the_loop_uses_accumulated_cycles():
    """Sato in the loop at constant d equals its closed form S(N) (time hardening)."""
    law = SatoLaw(1.0e-3, 1.0e-5, 1.0e-9)
    res = run_prediction(PredictionConfig(), constant(1e-3), to_level, np.zeros(XG.size), law=law)
    assert res.max_settlement_m == pytest.approx(law.closed_form(1e-3, 1e6)[()], rel=1e-9)


def test_crossing_cycles_by_hand():
    n = [0.0, 50_000.0, 100_000.0, 150_000.0]
    v = [1.0e-3, 2.0e-3, 4.0e-3, 3.0e-3]
    assert crossing_cycles(n, v, 3.0e-3) == pytest.approx(75_000.0, rel=1e-12)
    assert crossing_cycles(n, v, 1.5e-3) == pytest.approx(25_000.0, rel=1e-12)
    assert crossing_cycles(n, v, 0.5e-3) == 0.0  # already reached at the start
    assert crossing_cycles(n, v, 5.0e-3) is None  # not reached: no extrapolation


def test_limits_and_dates_from_assess():
    d = 1.0e-3
    rate = GUERIN.rate(d)[()]  # 1.44e-9 m/cycle

    # metric grows with the square of the settlement: interpolation is not exact, so compute
    # by hand from the two records around the limit
    def assess(level):
        return {"dip_sq_m": 1e3 * float(np.min(level)) ** 2}

    cfg = PredictionConfig(n_max=5e5, traffic_rate=1000.0, start_date="2025-01-01")
    res = run_prediction(cfg, constant(d), to_level, np.zeros(XG.size), assess=assess, law=GUERIN,
                         limits={"dip_sq_m": {"alert": 1.0e-4, "intervention": 1.0}})
    vals = [1e3 * (rate * 50_000.0 * k) ** 2 for k in range(11)]
    np.testing.assert_allclose([r.metrics["dip_sq_m"] for r in res.records], vals, rtol=1e-9)
    k = next(i for i, v in enumerate(vals) if v >= 1e-4)
    n_hand = 50_000.0 * (k - 1) + (1e-4 - vals[k - 1]) * 50_000.0 / (vals[k] - vals[k - 1])
    assert res.cycles_to_alert == pytest.approx(n_hand, rel=1e-9)
    assert res.cycles_to_intervention is None
    out = res.to_dict()
    assert out["days_to_alert"] == pytest.approx(n_hand / 1000.0, rel=1e-9)
    expected_date = dt.date(2025, 1, 1) + dt.timedelta(days=n_hand / 1000.0)
    assert out["date_alert"] == expected_date.isoformat()
    assert out["cycles_to_intervention"] is None and out["date_intervention"] is None
    json.dumps(out, allow_nan=False)


def test_result_is_json_able_and_complete():
    res = run_prediction(PredictionConfig(n_max=1e5), constant(1e-3), to_level, np.zeros(XG.size),
                         law=GUERIN, sleeper_x_m=XS, grid_x_m=XG)
    out = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    for key in ("load_cycles", "iterations", "max_settlement_m", "mean_settlement_m",
                "stop_reason", "cycles_to_intervention", "records"):
        assert key in out
    assert len(out["records"]) == 3 and len(out["records"][1]["tau_m"]) == XS.size
    assert out["law"]["alpha_mm"] == 1.44e-6


def test_accumulator_alone():
    """The ROS settlement_accumulator's path: advance with measured deflections."""
    acc = SettlementAccumulator(PredictionConfig(n_max=1e5), GUERIN, 3)
    step = acc.advance(np.array([1e-3, 2e-3, 0.0]))
    assert step.delta_cycles == 50_000.0 and step.stop_reason is None
    np.testing.assert_allclose(step.increment_m, GUERIN.settle([1e-3, 2e-3, 0.0], 5e4), rtol=1e-12)
    assert acc.advance(np.array([1e-3, 2e-3, 0.0])).stop_reason == "N_max reached"
    with pytest.raises(InputError, match="stopped"):
        acc.advance(np.array([1e-3, 2e-3, 0.0]))
    with pytest.raises(InputError, match="shape"):
        SettlementAccumulator(PredictionConfig(), GUERIN, 3).advance(np.zeros(4))


@pytest.mark.parametrize(
    "mapping, key",
    [
        ({"delta_cycles": 0}, "prediction.delta_cycles"),
        ({"delta_cycles": -5e4}, "prediction.delta_cycles"),
        ({"y_max": 0.0}, "prediction.y_max"),
        ({"y_max": -0.005}, "prediction.y_max"),
        ({"n_max": 0}, "prediction.n_max"),
        ({"scheme": "rk4"}, "prediction.scheme"),
        ({"start_date": "tomorrow"}, "prediction.start_date"),
        ({"traffic": [{"share": 0.5}, {"share": 0.4}]}, "prediction.traffic"),
        ({"traffic": [{"share": 1.0, "speed": 300}]}, "prediction.traffic[0].speed"),
        ({"traffic": [{"share": 0.5}, {"share": 0.5, "speed_kmh": -1}]},
         "prediction.traffic[1].speed_kmh"),
        ({"traffic": []}, "prediction.traffic"),
        ({"traffic": ["fast"]}, "prediction.traffic[0]"),
        ({"dn": 5e4}, "prediction.dn"),
    ],
)
def test_bad_prediction_config(mapping, key):
    with pytest.raises(ConfigError) as exc:
        PredictionConfig.from_mapping(mapping)
    msg = str(exc.value)
    assert f"`{key}`" in msg and "\n" not in msg


def test_shares_within_tolerance_and_replace():
    cfg = PredictionConfig(traffic=[{"share": 1 / 3}, {"share": 1 / 3}, {"share": 1 / 3}])
    assert len(cfg.traffic) == 3 and isinstance(cfg.traffic[0], TrafficComponent)
    assert cfg.replace(delta_cycles=1e4).traffic == cfg.traffic
    assert "traffic" not in {p.name for p in PredictionConfig.param_table()}
    assert cfg.to_dict()["traffic"][0]["speed_kmh"] == 360.0
    with pytest.raises(ConfigError, match="sum to 1"):
        PredictionConfig(traffic=[{"share": 0.5}, {"share": 0.5 + 2e-9}])


def test_bad_callables():
    cfg = PredictionConfig(n_max=1e5)
    with pytest.raises(InputError, match="sleeper_deflection_max_m"):
        run_prediction(cfg, lambda i, z: {}, to_level, np.zeros(XG.size))
    with pytest.raises(InputError, match="settlement_to_level"):
        run_prediction(cfg, constant(1e-3), lambda t: t, np.zeros(XG.size))
    with pytest.raises(InputError, match="limit metric"):
        run_prediction(cfg, constant(1e-3), to_level, np.zeros(XG.size),
                       assess=lambda z: {"sd": 0.0}, limits={"d1": {"alert": 1e-3}})
    with pytest.raises(ConfigError, match="unknown limit level"):
        run_prediction(cfg, constant(1e-3), to_level, np.zeros(XG.size),
                       assess=lambda z: {"sd": 0.0}, limits={"sd": {"warning": 1e-3}})


def test_force_from_a_history_attribute():
    class Passage:  # like the coupled passage's result object: arrays, no summary key
        def __init__(self):
            self.sleeper_deflection_max_m = np.full(XS.size, 1e-3)
            self.contact_force_n = np.array([[7.0e4, 9.1e4], [8.0e4, 7.5e4]])

    res = run_prediction(PredictionConfig(n_max=1e5), lambda i, z: Passage(), to_level,
                         np.zeros(XG.size), law=GUERIN)
    assert res.records[0].max_contact_force_n == (9.1e4,)


def test_law_from_settlement_config():
    cfg = PredictionConfig(n_max=1e5)
    res = run_prediction(cfg, constant(1e-3), to_level, np.zeros(XG.size),
                         law=SettlementConfig(coefficient_set="guerin_text"))
    assert res.max_settlement_m == pytest.approx(1e5 * 0.48e-6 * 1e-3, rel=1e-9)


def test_registered_sections(tmp_path):
    """The YAML registry finds both sections; a traffic list in YAML builds the mix."""
    from track_twin.scenario.config import load_config, section

    p = tmp_path / "c.yaml"
    p.write_text(
        "settlement:\n  coefficient_set: al_shaer_gt350_soft\n"
        "prediction:\n  delta_cycles: 25000\n  traffic:\n"
        "    - {vehicle: paper-quarter-bogie, speed_kmh: 300, share: 0.25}\n"
        "    - {vehicle: paper-quarter-bogie, speed_kmh: 360, share: 0.75}\n"
    )
    cfg = load_config(p)
    pred = section(cfg, "prediction", y_max=0.004)
    assert pred.delta_cycles == 25000.0 and pred.y_max == 0.004
    assert [c.speed_kmh for c in pred.traffic] == [300.0, 360.0]
    assert section(cfg, "settlement").build().alpha_mm == 1.33e-6
    p.write_text("prediction:\n  traffic:\n    - {share: 0.25}\n")
    with pytest.raises(ConfigError, match="sum to 1"):
        load_config(p)
