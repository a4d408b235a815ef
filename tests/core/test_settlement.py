"""Settlement laws: unit conversion, Table 1 data, closed forms, monotonicity, config errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from track_twin.core.errors import ConfigError, InputError
from track_twin.core.settlement import (
    GUERIN_SETS,
    GuerinLaw,
    SatoLaw,
    SettlementConfig,
    AccumulatedSettlement,
    ShentonLaw,
    WithConsolidation,
    guerin_alpha_si,
)

# The seed paper's Table 1, typed again (independent of the module's table).
TABLE1 = {
    "guerin": (1.44e-6, 2.51),
    "guerin_text": (0.48e-6, 2.51),
    "bordin": (2.50e-6, 1.17),
    "al_shaer_lt350_normal": (9.67e-6, 1.46),
    "al_shaer_lt350_soft": (3.05e-6, 2.41),
    "al_shaer_gt350_normal": (1.10e-6, 1.5),
    "al_shaer_gt350_soft": (1.33e-6, 1.56),
}


def _laws():
    laws = {f"guerin:{name}": GuerinLaw.from_set(name) for name in GUERIN_SETS}
    laws["shenton"] = ShentonLaw(k1_m=2.0e-4, k2_m=1.0e-9)
    laws["shenton_d"] = ShentonLaw(2.0e-4, 1.0e-9, deflection_exponent=1.5)
    laws["sato"] = SatoLaw(gamma_m=1.0e-3, a_per_cycle=2.0e-5, b_m_per_cycle=2.0e-9)
    laws["sato_d"] = SatoLaw(1.0e-3, 2.0e-5, 2.0e-9, deflection_exponent=2.0)
    laws["guerin+consolidation"] = WithConsolidation(
        GuerinLaw.from_set("guerin"), 5.0e-4, 1.0e5, deflection_exponent=1.0
    )
    return laws


LAWS = _laws()
D_M = np.array([0.0, 0.4e-3, 0.8e-3, 1.0e-3, 1.3e-3, 2.0e-3])  # typical sleeper deflections


def test_table1_sets_are_the_papers():
    assert set(GUERIN_SETS) == set(TABLE1)
    for name, (alpha, beta) in TABLE1.items():
        assert GUERIN_SETS[name].alpha_mm == alpha and GUERIN_SETS[name].beta == beta


@pytest.mark.parametrize("name", list(TABLE1))
def test_guerin_si_conversion(name):
    alpha, beta = TABLE1[name]
    assert guerin_alpha_si(alpha, beta) == pytest.approx(alpha * 10 ** (-3 * (1 - beta)), rel=1e-15)
    law = GuerinLaw.from_set(name)
    # d = 1 mm: dτ/dN = α mm/cycle = α·1e-3 m/cycle; d = 2 mm: α·2^β mm/cycle.  rel 1e-12:
    # only floating-point rounding of the power separates the two routes.
    assert law.rate(1.0e-3)[()] == pytest.approx(alpha * 1e-3, rel=1e-12)
    assert law.rate(2.0e-3)[()] == pytest.approx(alpha * 2.0**beta * 1e-3, rel=1e-12)


@pytest.mark.parametrize("name", list(TABLE1))
def test_guerin_constant_deflection_is_n_alpha_d_beta(name):
    alpha, beta = TABLE1[name]
    law = GuerinLaw.from_set(name)
    n = 1.0e6
    expected_m = n * alpha * (D_M * 1e3) ** beta / 1e3  # computed in the law's mm units
    state = AccumulatedSettlement.initial(D_M.size)
    for dn in [50_000.0] * 20:
        state = state.advanced(dn, law.settle(D_M, dn, state))
    np.testing.assert_allclose(state.tau_m, expected_m, rtol=1e-9, atol=0.0)


@pytest.mark.parametrize("name", list(LAWS))
def test_contract_accumulation_matches_closed_form(name):
    """Every law: uneven blocks at constant d sum to the law's closed form (rel 1e-9)."""
    law = LAWS[name]
    rng = np.random.default_rng(7)
    blocks = rng.uniform(1.0, 1.0e5, size=40)
    blocks[0] = 3.0  # a tiny first block exercises the steep start of the N-laws
    state = AccumulatedSettlement.initial(D_M.size)
    for dn in blocks:
        inc = law.settle(D_M, dn, state)
        assert np.all(inc >= 0.0)
        state = state.advanced(dn, inc)
    total = float(np.sum(blocks))
    assert state.cycles == pytest.approx(total, rel=1e-15)
    np.testing.assert_allclose(state.tau_m, law.closed_form(D_M, total), rtol=1e-9, atol=1e-18)
    np.testing.assert_array_equal(law.closed_form(D_M, 0.0), 0.0 * D_M)


@pytest.mark.parametrize("name", list(LAWS))
def test_contract_rate_is_derivative_of_closed_form(name):
    """rate(d, N) = dS/dN: central difference over ±1 % of N = 2e5 (rel 1e-4, O(h²) ≈ 1e-5)."""
    law = LAWS[name]
    n, h = 2.0e5, 2.0e3
    d = D_M[1:]
    fd = (law.closed_form(d, n + h) - law.closed_form(d, n - h)) / (2 * h)
    np.testing.assert_allclose(law.rate(d, AccumulatedSettlement(n, np.zeros(d.size))), fd, rtol=1e-4)


def test_consolidation_closed_form_by_hand():
    law = WithConsolidation(GuerinLaw(1.0e-6, 2.0), amplitude_m=5.0e-4, cycles=1.0e5)
    # at N = N0 and d = 1 mm: Guérin 1e5·1e-6 mm = 0.1 mm, consolidation 0.5 mm·(1 - 1/e)
    expected = 1.0e-4 + 5.0e-4 * (1.0 - math.exp(-1.0))
    assert law.closed_form(1.0e-3, 1.0e5)[()] == pytest.approx(expected, rel=1e-12)


def test_shenton_and_sato_by_hand():
    # Shenton, N = 1e5: 2e-4·(1e5)^0.2 + 1e-9·1e5 = 2e-4·10 + 1e-4 = 2.1e-3 m
    assert ShentonLaw(2.0e-4, 1.0e-9).closed_form(1e-3, 1e5)[()] == pytest.approx(2.1e-3, rel=1e-12)
    # Sato, a·N = 1: 1e-3·(1 - e^-1) + 2e-9·5e4
    got = SatoLaw(1.0e-3, 2.0e-5, 2.0e-9).closed_form(1e-3, 5.0e4)[()]
    assert got == pytest.approx(1e-3 * (1 - math.exp(-1)) + 1e-4, rel=1e-12)
    # deflection scaling (d/d_ref)^m: twice the deflection, m = 2 -> four times the settlement
    law = SatoLaw(1.0e-3, 2.0e-5, 2.0e-9, deflection_exponent=2.0, reference_deflection_m=1e-3)
    assert law.closed_form(2e-3, 5e4)[()] == pytest.approx(4 * got, rel=1e-12)


def test_no_settlement_without_downward_deflection():
    law = GuerinLaw.from_set("guerin")
    np.testing.assert_array_equal(law.settle(np.array([-1e-4, 0.0]), 1e5), [0.0, 0.0])
    with pytest.raises(InputError, match="d_m"):
        law.settle(np.array([np.nan]), 1e5)
    with pytest.raises(InputError, match="n_cycles"):
        law.settle(np.array([1e-3]), -1.0)


@settings(derandomize=True, max_examples=60, deadline=None)
@given(
    law_index=st.integers(0, len(LAWS) - 1),
    d_mm=st.lists(st.floats(-0.5, 3.0, allow_nan=False), min_size=1, max_size=8),
    blocks=st.lists(st.floats(0.0, 2.0e5, allow_nan=False), min_size=1, max_size=12),
)
def test_settlement_never_decreases(law_index, d_mm, blocks):
    """Any law, any deflections (the loop changes them between blocks), any blocks: τ grows."""
    law = list(LAWS.values())[law_index]
    state = AccumulatedSettlement.initial(len(d_mm))
    d = np.asarray(d_mm) * 1e-3
    for k, dn in enumerate(blocks):
        d_k = np.roll(d, k) * (1.0 + 0.1 * k)  # a different deflection every block
        inc = law.settle(d_k, dn, state)
        assert np.all(inc >= 0.0)
        new = state.advanced(dn, inc)
        assert np.all(new.tau_m >= state.tau_m)
        state = new


def test_config_builds_each_law():
    g = SettlementConfig().build()
    assert isinstance(g, GuerinLaw) and g.alpha_mm == 1.44e-6 and g.beta == 2.51
    t = SettlementConfig(coefficient_set="guerin_text").build()
    assert t.alpha_mm == 0.48e-6
    o = SettlementConfig(coefficient_set="bordin", alpha=3.0e-6).build()
    assert (o.alpha_mm, o.beta) == (3.0e-6, 1.17)
    s = SettlementConfig.from_mapping(
        {"law": "shenton", "shenton_k1": 1e-4, "shenton_k2": 0}
    ).build()
    assert isinstance(s, ShentonLaw)
    c = SettlementConfig(consolidation_settlement=1e-3).build()
    assert isinstance(c, WithConsolidation)
    assert c.closed_form(1e-3, 1e9)[()] == pytest.approx(1.44e-6 * 1e9 * 1e-3 + 1e-3, rel=1e-12)


@pytest.mark.parametrize(
    "mapping, key",
    [
        ({"law": "unknown"}, "settlement.law"),
        ({"coefficient_set": "nope"}, "settlement.coefficient_set"),
        ({"alpha": -1.0}, "settlement.alpha"),
        ({"law": "sato", "sato_gamma": 1e-3, "sato_a": 1e-5}, "settlement.sato_b"),
        ({"law": "shenton"}, "settlement.shenton_k1"),
        ({"lawn": "guerin"}, "settlement.lawn"),
    ],
)
def test_bad_settlement_config(mapping, key):
    with pytest.raises(ConfigError) as exc:
        SettlementConfig.from_mapping(mapping)
    msg = str(exc.value)
    assert f"`{key}`" in msg and "\n" not in msg
