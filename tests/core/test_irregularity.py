"""PSD models, synthesis, the Welch reverse check and scaling to EN 13848-5 limits.

The targets are the published spectra (German low/high, FRA classes 1-6, SNCF), re-typed here and integrated in closed
form; the PSD estimate is scipy.signal.welch; nothing in these checks reuses the code under
test except the function being tested.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from track_twin.core.en13848 import DEFAULT_LIMIT_TABLE, QualityConfig, evaluate
from track_twin.core.errors import ConfigError, InputError
from track_twin.core.irregularity import (
    PSD_NAMES,
    IrregularityConfig,
    band_variance,
    check_psd,
    generate,
    generate_profile,
    psd_model,
    psd_table,
    read_psd_table_csv,
    scale_profile,
    scale_target,
    synthesize_profile,
    welch_psd,
)

BAND = (3.0, 25.0)
W0, W1 = 2 * math.pi / BAND[1], 2 * math.pi / BAND[0]


# -- the published spectra, integrated in closed form -----------------------------------
def _german_integral(a_v, w0, w1, wc=0.8246, wr=0.0206):
    # A·wc²/((w²+wr²)(w²+wc²)) = A·wc²/(wc²-wr²)·[1/(w²+wr²) - 1/(w²+wc²)]
    f = lambda w: math.atan(w / wr) / wr - math.atan(w / wc) / wc  # noqa: E731
    return a_v * wc**2 / (wc**2 - wr**2) * (f(w1) - f(w0))


def _fra_integral(a_v_cm2, w0, w1, k=0.25, wc=0.8245):
    # k·A·wc²/(w²(w²+wc²)) = k·A·[1/w² - 1/(w²+wc²)]
    f = lambda w: -1 / w - math.atan(w / wc) / wc  # noqa: E731
    return k * a_v_cm2 * 1e-4 * (f(w1) - f(w0))


def _sncf_integral(a, w0, w1, n0=0.0489):
    # over n = Ω/2π: ∫ A/(1+n/n0)³ dn = -A·n0/2·(1+n/n0)^-2
    f = lambda n: -a * n0 / 2 / (1 + n / n0) ** 2  # noqa: E731
    return f(w1 / (2 * math.pi)) - f(w0 / (2 * math.pi))


_TABLE_C = 2.0e-7  # user table: S = C·Ω^-3 m²/(rad/m), sampled at 30 log-spaced points


def _table_model():
    w = np.geomspace(0.05, 10.0, 30)
    return psd_table(w, _TABLE_C * w**-3.0)


def _closed_form(name, w0=W0, w1=W1):
    fra = dict(zip([f"fra{i}" for i in range(1, 7)], (1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339)))
    if name == "german_low":
        return _german_integral(4.032e-7, w0, w1)
    if name == "german_high":
        return _german_integral(1.080e-6, w0, w1)
    if name in fra:
        return _fra_integral(fra[name], w0, w1)
    if name == "sncf_good":
        return _sncf_integral(0.509 * 3.08e-4, w0, w1)
    if name == "sncf_poor":
        return _sncf_integral(1.790 * 3.08e-4, w0, w1)
    if name == "table":
        return _TABLE_C / 2 * (w0**-2 - w1**-2)
    raise KeyError(name)


def _model(name):
    return _table_model() if name == "table" else psd_model(name)


ALL = list(PSD_NAMES)


def test_every_name_is_covered():
    assert set(ALL) == {"german_low", "german_high", "sncf_good", "sncf_poor", "table",
                        *(f"fra{i}" for i in range(1, 7))}


@pytest.mark.parametrize("name", ALL)
def test_band_variance_equals_the_closed_form(name):
    assert band_variance(_model(name), BAND) == pytest.approx(_closed_form(name), rel=1e-8)


def test_spot_values_and_ordering():
    # German low at Ω = 1 rad/m, FRA class 6 at Ω = 0.5 rad/m, by hand from the published formulas
    assert float(psd_model("german_low")(1.0)) == pytest.approx(
        4.032e-7 * 0.8246**2 / ((1 + 0.0206**2) * (1 + 0.8246**2)), rel=1e-12)
    assert float(psd_model("fra6")(0.5)) == pytest.approx(
        0.25 * 0.0339e-4 * 0.8245**2 / (0.25 * (0.25 + 0.8245**2)), rel=1e-12)
    sd = [math.sqrt(band_variance(psd_model(f"fra{i}"), BAND)) for i in range(1, 7)]
    assert sd == sorted(sd, reverse=True)  # class 1 worst ... class 6 best
    assert psd_model("German-Low") is psd_model("german_low")


# -- synthesis --------------------------------------------------------------------------------
N_SEEDS = 12


@pytest.fixture(scope="module")
def profiles():
    """N_SEEDS profiles of 4096 m at 0.25 m for every model (about 0.5 s in all)."""
    return {name: [synthesize_profile(_model(name), 4096.0, 0.25, seed, BAND)
                   for seed in range(N_SEEDS)] for name in ALL}


@pytest.mark.parametrize("name", ALL)
def test_variance_matches_the_band_integral(name, profiles):
    # required within 5 %; the harmonic amplitudes tile the band exactly, so it is ~1e-9
    target = _closed_form(name)
    for p in profiles[name]:
        assert np.var(p.level_m) == pytest.approx(target, rel=0.05)
        assert np.var(p.level_m) == pytest.approx(target, rel=1e-6)
    # the paper's 90 m section too (a period of 90.1 m: few harmonics, same variance)
    short = synthesize_profile(_model(name), 90.0, 0.1, 7, BAND)
    assert np.var(short.level_m) == pytest.approx(target, rel=0.05)


@pytest.mark.parametrize("name", ALL)
def test_welch_band_power_matches_the_target(name, profiles):
    """Mean over seeds of the Welch band power / target power is 1 within 4 standard errors.

    One check has K = 15 segments of 512 m (Hann, 50 % overlap): the variance of a Welch bin is
    v_K·S² with v_K = (1/K)(1 + 2Σ(1-j/K)c_j²) ≈ 1.07/K, and ~150 correlated bins (ρ = 4/9, 1/36
    for adjacent / next) lying under a steep spectrum give ``expected_rel_sd`` ≈ 0.06 (see
    check_psd).  Averaging N_SEEDS independent profiles divides it by √N_SEEDS, so the
    tolerance 4·0.06/√12 ≈ 0.07 fails with probability < 1e-4 for a correct generator and
    catches any factor-2 (one-/two-sided) or 2π (Hz vs rad/m) error.
    """
    model = _model(name)
    checks = [check_psd(p, model, BAND, segment_m=512.0) for p in profiles[name]]
    assert checks[0].n_segments == 15 and checks[0].n_bins > 100
    sigma = checks[0].expected_rel_sd
    assert 0.02 < sigma < 0.1  # the derivation gives ~0.06 here; guards the formula itself
    ratio = np.mean([c.ratio for c in checks])
    assert abs(ratio - 1.0) <= 4 * sigma / math.sqrt(N_SEEDS), (ratio, sigma)


@pytest.mark.parametrize("name", ALL)
def test_welch_shape_matches_in_sub_bands(name, profiles):
    """The same in three sub-bands (bin sums, no leakage allowance): the shape, not only the
    total power.  The sub-band edges are kept ≥ 5 bins away from the band edges, where the Hann
    main lobe (±2 bins) loses power outside the band; across the interior edges the leakage in
    and out cancels to first order (measured bias < 1 %, well inside the tolerance)."""
    model = _model(name)
    for sub in ((3.5, 6.0), (6.0, 10.0), (10.0, 20.0)):
        checks = [check_psd(p, model, sub, segment_m=512.0, leak_bins=0) for p in profiles[name]]
        sigma = checks[0].expected_rel_sd
        ratio = np.mean([c.ratio for c in checks])
        assert abs(ratio - 1.0) <= 4 * sigma / math.sqrt(N_SEEDS), (sub, ratio, sigma)


def test_the_check_detects_a_wrong_convention():
    # a generator off by the one-/two-sided factor 2 fails both the check and its tolerance
    model = psd_model("german_low")
    p = synthesize_profile(model, 4096.0, 0.25, 0, BAND)
    c = check_psd(p.scaled(math.sqrt(2)), model, BAND, segment_m=512.0)
    assert c.ratio == pytest.approx(2.0, rel=0.1) and not c.within(4)
    assert check_psd(p, model, BAND, segment_m=512.0).within(4)


def test_welch_units_on_a_sine():
    # a sine of amplitude a carries a²/2 of variance: the estimate integrates to it
    x = np.arange(0, 2048, 0.25)
    from track_twin.core.profile import Profile

    est = welch_psd(Profile(x, 2e-3 * np.sin(2 * np.pi * x / 8.0)), 256.0)
    dw = est.omega[1] - est.omega[0]
    assert np.sum(est.psd) * dw == pytest.approx(2e-6, rel=1e-3)
    assert est.omega[np.argmax(est.psd)] == pytest.approx(2 * math.pi / 8.0, abs=dw)


def test_same_seed_same_profile_and_band_limited():
    a = synthesize_profile("fra5", 500.0, 0.2, 42)
    b = synthesize_profile("fra5", 500.0, 0.2, 42)
    c = synthesize_profile("fra5", 500.0, 0.2, 43)
    np.testing.assert_array_equal(a.level_m, b.level_m)
    assert not np.allclose(a.level_m, c.level_m)
    assert a.n == 2501 and a.x_m[-1] == pytest.approx(500.0) and a.is_uniform
    # no power outside the band: FFT over the period
    spec = np.abs(np.fft.rfft(a.level_m)) ** 2
    w = 2 * math.pi * np.fft.rfftfreq(a.n, 0.2)
    outside = (w < W0 * (1 - 1e-9)) | (w > W1 * (1 + 1e-9))
    assert spec[outside].sum() < 1e-20 * spec.sum()
    assert abs(a.level_m.mean()) < 1e-15


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(length_m=20.0, dx_m=0.1), "shorter than the longest wavelength"),
        (dict(length_m=100.0, dx_m=1.6), "too coarse"),
        (dict(length_m=-1.0, dx_m=0.1), "length must be > 0"),
    ],
)
def test_synthesis_refuses_bad_sections(kwargs, words):
    with pytest.raises(InputError, match=words):
        synthesize_profile("german_low", seed=0, **kwargs)


def test_table_psd_from_csv_and_its_range(tmp_path):
    f = tmp_path / "psd.csv"
    w = np.geomspace(0.2, 3.0, 12)
    f.write_text("# measured\nomega_rad_per_m,psd_m2_per_rad_per_m\n"
                 + "".join(f"{float(a)!r},{float(_TABLE_C * a**-3.0)!r}\n" for a in w))
    m = read_psd_table_csv(f)
    assert float(m(1.0)) == pytest.approx(_TABLE_C, rel=1e-9)  # log-log exact on a power law
    assert psd_model("table", table_file=f).omega_range == pytest.approx((0.2, 3.0))
    with pytest.raises(InputError, match="not the whole band"):
        synthesize_profile(m, 200.0, 0.1, 0, (2.0, 25.0))
    f.write_text("0.1,1e-6\n0.2,abc\n")
    with pytest.raises(InputError, match="line 2"):
        read_psd_table_csv(f)
    with pytest.raises(InputError, match="unknown PSD"):
        psd_model("italian")


# -- scaling ----------------------------------------------------------------------------------
def _il_300_from_file(position):
    with open(DEFAULT_LIMIT_TABLE, newline="") as fh:
        rows = list(csv.DictReader(ln for ln in fh if ln.strip() and not ln.startswith("#")))
    row = next(r for r in rows if float(r["v_max_kmh"]) == 300.0)
    lo, hi = float(row["il_min_mm"]), float(row["il_max_mm"])
    return (lo + position * (hi - lo)) * 1e-3


@pytest.mark.parametrize("position", [0.0, 0.5, 1.0])
def test_scaling_to_il_hits_the_table_value(position):
    q = QualityConfig(limit_position=position)
    target, lim = scale_target("il", 300.0, quality=q)
    assert target == pytest.approx(_il_300_from_file(position), rel=1e-12)
    p = synthesize_profile("german_high", 600.0, 0.1, 3)
    scaled, res = scale_profile(p, target, quality=q)
    rep = evaluate(scaled, q, 300.0)
    assert abs(rep.d1_max_m / target - 1.0) < 1e-9
    assert rep.quality_class == "intervention"
    assert res.factor == pytest.approx(target / res.before_m)


def test_scaling_the_sd_to_the_alert_limit():
    q = QualityConfig()
    target, lim = scale_target("al", 250.0, "d1_sd", q)
    assert target == pytest.approx(1.25e-3)
    scaled, _ = scale_profile(synthesize_profile("sncf_poor", 1000.0, 0.25, 9), target, "d1_sd", q)
    assert abs(evaluate(scaled, q, 250.0).sd_max_m / target - 1.0) < 1e-9
    with pytest.raises(InputError, match="only an alert limit"):
        scale_target("il", 250.0, "d1_sd", q)


def test_edited_table_changes_the_target(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text(DEFAULT_LIMIT_TABLE.read_text().replace("230,300,4,8,6,10,16", "230,300,4,8,9,9,16"))
    cfg = IrregularityConfig(length=300.0, seed=1, scale_to="il", line_speed_kmh=280.0)
    gen = generate(cfg, QualityConfig(limit_table=str(f)))
    assert gen.scaling.target_m == pytest.approx(9e-3, rel=1e-15) and gen.scaling.limits.row == "230 < V <= 300 km/h"
    assert abs(evaluate(gen.profile, QualityConfig(limit_table=str(f)), 280.0).d1_max_m / 9e-3 - 1) < 1e-9


def test_generate_profile_from_config_and_above_the_table():
    cfg = IrregularityConfig.from_mapping({"psd": "fra6", "length": 90.0, "dx": 0.1, "seed": 5,
                                           "scale_to": "il", "line_speed_kmh": 360.0})
    gen = generate(cfg)
    assert gen.scaling.limits.above_table and "360 km/h is above" in gen.scaling.limits.note
    np.testing.assert_array_equal(generate_profile(cfg).level_m, gen.profile.level_m)
    p = generate_profile(IrregularityConfig(scale_value=4e-3))
    assert abs(evaluate(p, None, 300.0).d1_max_m / 4e-3 - 1) < 1e-9


@pytest.mark.parametrize(
    "mapping, words",
    [
        ({"colour": 1}, "unknown config key `irregularity.colour`"),
        ({"psd": "italian"}, "must be one of"),
        ({"scale_to": "il"}, "line_speed_kmh"),
        ({"scale_to": "il", "scale_value": 0.001, "line_speed_kmh": 300}, "exclusive"),
        ({"band": [25, 3]}, "band"),
        ({"dx": 2.0}, "half the shortest wavelength"),
        ({"psd": "table"}, "psd_table_file"),
    ],
)
def test_irregularity_config_is_validated(mapping, words):
    with pytest.raises(ConfigError, match=words):
        IrregularityConfig.from_mapping(mapping)
