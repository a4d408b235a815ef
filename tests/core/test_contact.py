"""Hertz contact (paper eq. 2): coefficient, force law, inverse, linearisation, config."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from track_twin.core.contact import (
    ContactConfig,
    dforce,
    force,
    hertz_coefficient,
    linearised_stiffness,
    static_compression,
)
from track_twin.core.errors import ConfigError, InputError

C_PAPER = 1.356e11  # N/m^1.5, G^(-3/2) of the paper-reproducing set (G = 3.79e-8 m/N^(2/3))
PROPS = settings(derandomize=True, max_examples=200, deadline=None)
DELTAS = st.floats(min_value=-1e-3, max_value=1e-3, allow_nan=False)
LOADS = st.floats(min_value=0.0, max_value=1e6, allow_nan=False)
COEFFS = st.floats(min_value=1e10, max_value=1e12)


def test_coefficient_matches_reference_value():
    # The paper's eq. 2 with E = 210 GPa, nu = 0.3, r_w = 0.46 m, r_r = 0.30 m -> "C_H ≈ 9.4e10".
    # Quoted to two figures, so half a unit of the last figure (0.05e10) is the tolerance.
    c = hertz_coefficient(210e9, 0.3, 0.30, 0.46)
    assert abs(c - 9.4e10) <= 0.05e10


def test_coefficient_scales_as_the_formula_says():
    # C_H ∝ E/(1-nu^2) and ∝ (r_r r_w)^(1/4): doubling E doubles it, 16 x r_r doubles it.
    c = hertz_coefficient(210e9, 0.3, 0.30, 0.46)
    assert hertz_coefficient(420e9, 0.3, 0.30, 0.46) == pytest.approx(2 * c, rel=1e-14)
    assert hertz_coefficient(210e9, 0.3, 4.80, 0.46) == pytest.approx(2 * c, rel=1e-14)
    assert hertz_coefficient(210e9, 0.0, 0.30, 0.46) == pytest.approx(c * (1 - 0.09), rel=1e-14)


def test_paper_flexibility_gives_the_preset_coefficient():
    # The paper-reproducing set: G = 3.79e-8 m/N^(2/3), C_H = G^(-3/2) ≈ 1.356e11.  G has 3 figures
    # (rounding ±0.005/3.79 = 0.13 %), so C_H is known to 1.5 x 0.13 % = 0.2 %.
    assert 3.79e-8**-1.5 == pytest.approx(C_PAPER, rel=2e-3)


def test_force_values_and_vectorisation():
    assert force(1e-4, 1e11) == pytest.approx(1e11 * 1e-6, rel=1e-14)
    d = np.array([[-1e-4, 0.0], [1e-4, 4e-4]])
    f = force(d, 1e11)
    assert f.shape == d.shape
    np.testing.assert_allclose(f, [[0.0, 0.0], [1e5, 8e5]], rtol=1e-14)
    np.testing.assert_allclose(dforce(d, 1e11), [[0.0, 0.0], [1.5e9, 3.0e9]], rtol=1e-14)
    assert isinstance(force(1e-4, 1e11), float)


def test_linearised_stiffness_at_the_paper_load():
    # k_H = 1.5 C_H^(2/3) F^(1/3) at 83.4 kN: the stiffness that puts a 900 kg wheel (plus k1) at
    # 220.9 Hz, i.e. k_H + k1 = 900 (2 pi 220.9)^2 = 1.7337e9 N/m; REFERENCE quotes 4 figures.
    k = linearised_stiffness(83385.0, C_PAPER)
    assert k + 4.39e6 == pytest.approx(900.0 * (2 * math.pi * 220.9) ** 2, rel=2e-3)


@PROPS
@given(d1=DELTAS, d2=DELTAS, c=COEFFS)
def test_force_is_monotonic(d1, d2, c):
    lo, hi = min(d1, d2), max(d1, d2)
    assert force(lo, c) <= force(hi, c)
    assert dforce(lo, c) <= dforce(hi, c)  # convex on delta > 0, flat (0) below


@PROPS
# subnormal penetrations (< 2.2e-308 m) excluded: c * eps**1.5 there rounds differently from the
# law's own evaluation order, which says nothing about continuity
@given(eps=st.floats(min_value=0.0, max_value=1e-9, allow_subnormal=False), c=COEFFS)
def test_force_is_continuous_at_zero(eps, c):
    # No jump at first contact: |F(±eps)| <= C eps^1.5 (<= 1e-2.5 N for eps <= 1 nm, C <= 1e12).
    assert force(-eps, c) == 0.0
    assert 0.0 <= force(eps, c) <= c * eps**1.5 * (1 + 1e-12)
    assert force(eps, c) <= 1e12 * (1e-9) ** 1.5 * (1 + 1e-12)
    assert dforce(-eps, c) == 0.0 and dforce(eps, c) <= 1.5 * c * math.sqrt(eps) * (1 + 1e-12)


@PROPS
@given(F=LOADS, c=COEFFS)
def test_static_compression_inverts_force(F, c):
    # Round trip through a cube root and a 3/2 power: a few ulps (rel 1e-12 leaves margin).
    delta = static_compression(F, c)
    assert delta >= 0.0
    assert force(delta, c) == pytest.approx(F, rel=1e-12, abs=1e-300)


@PROPS
@given(F=st.floats(min_value=1.0, max_value=1e6), c=COEFFS)
def test_linearised_stiffness_is_the_tangent(F, c):
    delta = static_compression(F, c)
    assert linearised_stiffness(F, c) == pytest.approx(dforce(delta, c), rel=1e-12)
    # central difference, step 1e-4 delta: truncation error ~ (h/delta)^2 / 24 ≈ 4e-10
    h = 1e-4 * delta
    fd = (force(delta + h, c) - force(delta - h, c)) / (2 * h)
    assert linearised_stiffness(F, c) == pytest.approx(fd, rel=1e-7)


def test_bad_input_is_rejected():
    with pytest.raises(InputError, match="cannot pull"):
        static_compression(-1.0, 1e11)
    with pytest.raises(InputError):
        linearised_stiffness(np.array([1.0, np.nan]), 1e11)
    with pytest.raises(ConfigError, match="C_H"):
        force(1e-4, 0.0)
    with pytest.raises(ConfigError, match="nu"):
        hertz_coefficient(210e9, 0.5, 0.3, 0.46)
    with pytest.raises(ConfigError, match="r_wheel"):
        hertz_coefficient(210e9, 0.3, 0.3, -0.46)


def test_config_chooses_the_coefficient():
    cfg = ContactConfig()
    formula = hertz_coefficient(210e9, 0.3, 0.30, 0.46)
    assert cfg.coefficient(0.46) == pytest.approx(formula, rel=1e-15)
    assert cfg.source() == "formula"
    assert cfg.coefficient(0.46, preset_coefficient=C_PAPER) == C_PAPER
    assert cfg.source(C_PAPER) == "preset"
    no_preset = ContactConfig(use_preset_coefficient=False)
    assert no_preset.coefficient(0.46, preset_coefficient=C_PAPER) == pytest.approx(formula, rel=1e-15)
    given_ = ContactConfig.from_mapping({"hertz_coefficient_n_per_m1_5": 1.0e11})
    assert given_.coefficient(0.46, preset_coefficient=C_PAPER) == 1.0e11
    assert given_.source(C_PAPER) == "given"
    own_radius = ContactConfig(wheel_radius_m=0.43)
    assert own_radius.coefficient(0.46) == pytest.approx(hertz_coefficient(210e9, 0.3, 0.30, 0.43))
    with pytest.raises(ConfigError, match="wheel_radius_m"):
        cfg.coefficient(None)


@pytest.mark.parametrize(
    "mapping, match",
    [
        ({"youngs_modulus_pa": -1.0}, r"`contact.youngs_modulus_pa` must be > 0 Pa, got -1"),
        ({"poisson_ratio": 0.5}, r"`contact.poisson_ratio` must be < 0.5"),
        ({"rail_radius": 0.3}, r"unknown config key `contact.rail_radius`"),
        ({"hertz_coefficient_n_per_m1_5": 0}, r"must be > 0 N/m\^1.5"),
    ],
)
def test_config_rejects_bad_values_in_one_line(mapping, match):
    with pytest.raises(ConfigError, match=match) as info:
        ContactConfig.from_mapping(mapping)
    assert "\n" not in str(info.value)
