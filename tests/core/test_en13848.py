"""EN 13848 processing: D1/D2 filters, SD per 200 m, isolated defects, limits and verdict.

Goldens are sines and hand-built signals whose filtered amplitude, SD and defect extents are
known in closed form; the limit table is checked against the shipped data file read here with
the standard library's csv module.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from track_twin.core import _butterworth, en13848
from track_twin.core.en13848 import (
    CLASSES,
    DEFAULT_LIMIT_TABLE,
    Limits,
    QualityConfig,
    band_filter,
    band_gain,
    evaluate,
    isolated_defects,
    limits_for,
    load_limit_table,
    segment_sd,
)
from track_twin.core.errors import ConfigError, InputError
from track_twin.core.profile import Profile

DX = 0.1


def _sine(lam, amp=1.0, length=1000.0, dx=DX, phase=0.0):
    x = np.arange(int(round(length / dx)) + 1) * dx
    return x, amp * np.sin(2 * np.pi * x / lam + phase)


def _fit(x, y, lam):
    """Least-squares amplitude and phase of y ≈ A·sin(2πx/λ + φ) on the interior half."""
    m = slice(len(x) // 4, 3 * len(x) // 4)
    arg = 2 * np.pi * x[m] / lam
    basis = np.column_stack([np.sin(arg), np.cos(arg)])
    (a, b), *_ = np.linalg.lstsq(basis, y[m], rcond=None)
    return math.hypot(a, b), math.atan2(b, a)


def _table_rows():
    with open(DEFAULT_LIMIT_TABLE, newline="") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    return list(csv.DictReader(lines))


# -- filters ----------------------------------------------------------------------------------
@pytest.mark.parametrize("phase", [0.0, 1.0])
def test_d1_passes_10m_sine_without_loss_or_phase_shift(phase):
    x, z = _sine(10.0, 1e-3, phase=phase)
    d1 = band_filter(z, DX, (3.0, 25.0))
    amp, ph = _fit(x, d1, 10.0)
    assert abs(amp / 1e-3 - 1.0) < 0.01  # the required bound; the filter gives 3e-8
    assert abs(amp / 1e-3 - 1.0) < 1e-6
    assert abs(ph - phase) < 1e-6  # zero phase (one causal pass of the same filter: 0.30 rad)


def test_d1_removes_50m_sine_which_d2_passes():
    x, z = _sine(50.0, 1e-3)
    a1, _ = _fit(x, band_filter(z, DX, (3.0, 25.0)), 50.0)
    a2, ph2 = _fit(x, band_filter(z, DX, (25.0, 70.0)), 50.0)
    assert a1 / 1e-3 <= 0.10  # >= 90 % removed
    assert a2 / 1e-3 >= 0.99 and abs(ph2) < 1e-5


def test_analytic_gain_matches_the_filtered_sines():
    for lam in (4.0, 10.0, 25.0, 40.0):
        x, z = _sine(lam)
        amp, _ = _fit(x, band_filter(z, DX, (3.0, 25.0)), lam)
        assert amp == pytest.approx(float(band_gain(lam, DX, (3.0, 25.0))[0]), rel=1e-3, abs=1e-4)
    assert float(band_gain(25.0, DX, (3.0, 25.0))[0]) == pytest.approx(0.5, rel=1e-6)


def test_isolated_bump_keeps_its_position():
    # a symmetric dip stays symmetric and centred after zero-phase filtering
    x = np.arange(0, 400, DX)
    z = -5e-3 * np.exp(-0.5 * ((x - 200.3) / 1.5) ** 2)
    d1 = band_filter(z, DX, (3.0, 25.0))
    k = int(np.argmin(d1))
    assert abs(x[k] - 200.3) <= DX
    i = np.searchsorted(x, 200.3)
    np.testing.assert_allclose(d1[i - 100:i][::-1], d1[i + 1:i + 101], atol=1e-5 * 5e-3 + 2e-6)


def test_too_coarse_spacing_is_refused():
    with pytest.raises(InputError, match="too coarse"):
        band_filter(np.zeros(100), 1.5, (3.0, 25.0))


# -- the numpy Butterworth against scipy.signal ------------------------------------------------
# scipy.signal is the reference here (nobody in this project wrote it); the package itself no
# longer imports it.  Cases: the D1 (3-25 m) and D2 (25-70 m) bands of QualityConfig at
# spacings 0.05-0.5 m, orders 2/4/6 (4 is the default filter_order) and the odd orders 3/5,
# whose real prototype pole gives two real band-pass poles in D1 (λ ratio 8.3 > 3 + 2√2) and a
# conjugate pair in D2 (ratio 2.8).
_CASES = [
    (dx, band, order)
    for dx in (0.05, 0.1, 0.25, 0.5)
    for band in ((3.0, 25.0), (25.0, 70.0))
    for order in (2, 3, 4, 5, 6)
]


def _scipy_sos(dx, band, order):
    from scipy import signal

    return signal.butter(order, [1.0 / band[1], 1.0 / band[0]], btype="bandpass", fs=1.0 / dx,
                         output="sos")


@pytest.mark.parametrize("dx, band, order", _CASES)
def test_sos_frequency_response_is_scipy_butter(dx, band, order):
    from scipy import signal

    fs = 1.0 / dx
    ours = en13848._sos(dx, band, order)
    ref = _scipy_sos(dx, band, order)
    assert ours.shape == ref.shape == (order, 6)
    np.testing.assert_array_equal(ours[1:, :3], np.tile([1.0, 0.0, -1.0], (order - 1, 1)))
    assert ours[0, 1] == 0.0 and ours[0, 2] == -ours[0, 0]  # zeros at z = +1 and z = -1
    np.testing.assert_array_equal(ours[:, 3], 1.0)
    f = np.concatenate([np.linspace(0.0, fs / 2, 4001), [1.0 / band[1], 1.0 / band[0]]])
    _, h_ref = signal.sosfreqz(ref, worN=f, fs=fs)
    h = _butterworth.sos_response(ours, f, fs)
    # 1e-10 of the peak gain (1): both are the same design in double precision; the poles
    # nearest the unit circle (D2 at 0.05 m, 1 - |p| ~ 4e-3) amplify coefficient rounding
    # (1e-16) to 1.1e-11 at worst over these cases, while any design error (gain, an edge, a
    # pole) is >= 1e-4
    assert np.max(np.abs(h - h_ref)) <= 1e-10 * np.max(np.abs(h_ref))
    lam = np.array([2.1, band[0], 5.0, 10.0, band[1], 50.0, 100.0, 1000.0])
    lam = lam[lam > 2 * dx]
    g_ref = np.abs(signal.sosfreqz(ref, worN=1.0 / lam, fs=fs)[1]) ** 2
    np.testing.assert_allclose(band_gain(lam, dx, band, order), g_ref, rtol=0, atol=1e-10)


def _random_profile(rng, n, dx):
    # a random walk (long waves dominate, as on real track) plus white noise and a sine
    x = np.arange(n) * dx
    return (1e-4 * np.cumsum(rng.standard_normal(n)) + 1e-3 * rng.standard_normal(n)
            + 2e-3 * np.sin(2 * np.pi * x / 11.0 + rng.uniform(0, 6)))


@pytest.mark.parametrize("dx, band, order", _CASES)
def test_band_filter_is_scipy_sosfiltfilt(dx, band, order):
    from scipy import signal

    rng = np.random.default_rng(int(dx * 1000) + 7 * order + int(band[0]))
    # a long profile, and one of two longest wavelengths (shorter than the pad of six: the
    # padding reflects repeatedly)
    for n in (int(round(700.0 / dx)), int(round(2 * band[1] / dx))):
        z = _random_profile(rng, n, dx)
        pad = int(math.ceil(en13848._PAD_WAVELENGTHS * band[1] / dx))
        zp = np.pad(z, pad, mode="reflect", reflect_type="odd")
        ref = signal.sosfiltfilt(_scipy_sos(dx, band, order), zp, padtype=None)[pad:pad + n]
        out = band_filter(z, dx, band, order)
        assert out.shape == ref.shape
        # 1e-10 of the output RMS: rounding in the two recursions (forward substitution here,
        # scipy's direct form II transposed there) grows with the slowest poles' time constants
        # to 2.5e-11 of the RMS at worst (D2 at 0.05 m, mostly scipy's own rounding: 2.5e-11
        # from an extended-precision recursion, this code 6e-12); a wrong initial condition,
        # gain or pole is orders of magnitude larger
        rms = math.sqrt(float(np.mean(ref**2)))
        assert np.max(np.abs(out - ref)) <= 1e-10 * rms


def test_low_level_sosfiltfilt_and_zi_are_scipy():
    from scipy import signal

    sos = _scipy_sos(0.1, (3.0, 25.0), 4)
    np.testing.assert_allclose(_butterworth.sosfilt_zi(sos), signal.sosfilt_zi(sos), rtol=1e-12,
                               atol=1e-14 * np.abs(sos[0, 0]))
    # a filter with a non-zero DC gain, so that every section's zi is used
    lp = signal.butter(4, 0.05, output="sos")
    np.testing.assert_allclose(_butterworth.sosfilt_zi(lp), signal.sosfilt_zi(lp), rtol=1e-10,
                               atol=1e-12)
    x = np.cumsum(np.random.default_rng(3).standard_normal(3000))
    ref = signal.sosfiltfilt(lp, x, padtype=None)
    assert np.max(np.abs(_butterworth.sosfiltfilt(lp, x) - ref)) <= 1e-10 * np.sqrt(np.mean(ref**2))


def test_band_filter_errors_are_scipy_butter_s():
    with pytest.raises(ValueError, match="nonnegative integer"):
        band_filter(np.zeros(100), DX, (3.0, 25.0), 2.5)
    with pytest.raises(ValueError, match="Wn\\[0\\] must be less than Wn\\[1\\]"):
        band_gain(10.0, DX, (25.0, 3.0))
    with pytest.raises(ValueError, match="0 < Wn < fs/2"):
        band_gain(10.0, 1.5, (3.0, 25.0))


NO_SCIPY_SIGNAL = r"""
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == "scipy.signal" or name.startswith("scipy.signal."):
            raise ImportError(f"blocked: {name}")
        return None
sys.meta_path.insert(0, Block())
import numpy as np
import track_twin.core.irregularity
from track_twin.core.en13848 import band_filter, band_gain, evaluate
from track_twin.core.profile import Profile
x = np.arange(0.0, 500.0, 0.25)
rep = evaluate(Profile(x, 7e-3 * np.sin(2 * np.pi * x / 10.0)))
band_filter(np.sin(x), 0.25, (25.0, 70.0), 4)
band_gain([5.0, 10.0], 0.25, (3.0, 25.0))
assert "scipy.signal" not in sys.modules
print(rep.quality_class)
"""


def test_filtering_never_imports_scipy_signal():
    # in a fresh interpreter: this test process has scipy.signal loaded by the tests above
    proc = subprocess.run([sys.executable, "-c", NO_SCIPY_SIGNAL], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "alert"


# -- SD per segment ---------------------------------------------------------------------------
def test_sd_per_200m_of_a_sine_is_amplitude_over_root2():
    x, z = _sine(10.0, 2e-3, length=1090.0)
    segs = segment_sd(x, band_filter(z, DX, (3.0, 25.0)), 200.0)
    assert [s.complete for s in segs] == [True] * 5 + [False]
    assert [s.start_m for s in segs] == [0, 200, 400, 600, 800, 1000]
    assert all(s.n_samples == 2000 for s in segs[:5])
    for s in segs[1:5]:  # interior segments: 20 whole periods each
        assert s.sd_m == pytest.approx(2e-3 / math.sqrt(2), rel=1e-4)
    assert segs[-1].end_m == pytest.approx(1090.1)


# -- isolated defects -------------------------------------------------------------------------
def _limits(al=4e-3, il=6e-3, ial=16e-3):
    return Limits(300.0, al, il, ial, 1e-3, "test row", False, 0.5, "test")


def test_defects_have_extent_peak_and_severity():
    # triangles of half-width 2 m: |d| crosses AL where the triangle is at AL/peak of its height
    x = np.arange(0, 100, 0.01)
    d = np.zeros_like(x)
    for centre, peak in ((20.0, -5e-3), (50.0, 8e-3), (80.0, -20e-3), (90.0, 3e-3)):
        d += peak * np.clip(1 - np.abs(x - centre) / 2.0, 0, None)
    found = isolated_defects(x, d, _limits())
    assert [f.severity for f in found] == ["alert", "intervention", "immediate_action"]
    for f, (centre, peak) in zip(found, ((20.0, -5e-3), (50.0, 8e-3), (80.0, -20e-3))):
        half = 2.0 * (1 - 4e-3 / abs(peak))
        assert f.peak_x_m == pytest.approx(centre, abs=1e-9)
        assert f.peak_m == pytest.approx(peak, rel=1e-9)
        assert f.start_m == pytest.approx(centre - half, abs=1e-6)
        assert f.end_m == pytest.approx(centre + half, abs=1e-6)
        assert f.length_m == pytest.approx(2 * half, abs=1e-6)


def test_reaching_a_limit_counts_despite_rounding():
    x = np.arange(5.0)
    d = np.array([0, 0, 6e-3 * (1 - 1e-12), 0, 0])
    (f,) = isolated_defects(x, d, _limits())
    assert f.severity == "intervention"


# -- limits -----------------------------------------------------------------------------------
def test_limit_table_is_the_data_file():
    rows = _table_rows()
    tab = load_limit_table()
    assert "EN 13848-5" in tab.source and "UNCONFIRMED" in tab.source
    assert len(tab.rows) == len(rows) == 5
    for r, t in zip(rows, tab.rows):
        assert t.v_max_kmh == float(r["v_max_kmh"])
        assert t.il_range_m == pytest.approx((float(r["il_min_mm"]) * 1e-3, float(r["il_max_mm"]) * 1e-3))
        assert t.ial_m == pytest.approx(float(r["ial_mm"]) * 1e-3)


@pytest.mark.parametrize(
    "speed, row, pos, al, il, ial, sd",
    [
        (80, "V <= 80 km/h", 0.0, 12, 17, 28, 2.3),
        (81, "80 < V <= 120 km/h", 1.0, 12, 17, 26, 2.7),
        (300, "230 < V <= 300 km/h", 0.5, 6, 8, 16, 1.25),
        (200, "160 < V <= 230 km/h", 0.5, 7, 9.5, 20, 1.55),
    ],
)
def test_limits_for_speed_and_position(speed, row, pos, al, il, ial, sd):
    lim = limits_for(speed, QualityConfig(limit_position=pos))
    assert lim.row == row and not lim.above_table and lim.note == ""
    assert (lim.al_m, lim.il_m, lim.ial_m, lim.sd_alert_m) == pytest.approx(
        (al * 1e-3, il * 1e-3, ial * 1e-3, sd * 1e-3), rel=1e-12)


def test_speed_above_the_table_says_which_row():
    lim = limits_for(350.0)
    assert lim.above_table and lim.row == "230 < V <= 300 km/h"
    assert "350 km/h is above" in lim.note and "230 < V <= 300 km/h" in lim.note
    rep = evaluate(Profile(*_sine(10.0, 1e-3, length=300.0)), None, 350.0)
    assert lim.note in rep.notes and "above the table" in rep.verdict


def test_edited_table_and_overrides_are_used(tmp_path):
    text = DEFAULT_LIMIT_TABLE.read_text().replace("230,300,4,8,6,10,16", "230,300,4,6.5,7,7,16")
    f = tmp_path / "t.csv"
    f.write_text(text)
    assert limits_for(300, QualityConfig(limit_table=str(f))).il_m == pytest.approx(7e-3)
    lim = limits_for(300, QualityConfig(il=9e-3, al=5e-3))
    assert (lim.al_m, lim.il_m, lim.overridden) == (5e-3, 9e-3, ("al", "il"))
    with pytest.raises(InputError, match="AL < IL"):
        limits_for(300, QualityConfig(il=3e-3))


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda t: t.replace("# source:", "# origin:"), "must state its source"),
        (lambda t: t.replace("120,160,6", "120,160,x"), "every cell must be a number"),
        (lambda t: t.replace("160,230,5,9", "170,230,5,9"), "contiguous"),
        (lambda t: t.replace("v_min_kmh,", "vmin,"), "header must be"),
    ],
)
def test_bad_limit_tables_are_refused(tmp_path, edit, words):
    f = tmp_path / "t.csv"
    f.write_text(edit(DEFAULT_LIMIT_TABLE.read_text()))
    with pytest.raises(InputError, match=words):
        load_limit_table(f)


# -- the report -------------------------------------------------------------------------------
def test_sine_between_al_and_il_is_alert_with_one_defect_per_half_wave():
    x, z = _sine(10.0, 7e-3, length=400.0)
    rep = evaluate(Profile(x, z), QualityConfig(), 300.0)  # AL 6, IL 8 mm
    assert rep.d1_max_m == pytest.approx(7e-3, rel=1e-3)
    assert rep.quality_class == "alert"
    interior = [d for d in rep.defects if 50 < d.peak_x_m < 350]
    assert len(interior) == 60  # 30 periods, two peaks each
    assert all(d.severity == "alert" and abs(abs(d.peak_m) - 7e-3) < 1e-5 for d in interior)
    # |sin θ| >= 6/7 for θ in [asin(6/7), π - asin(6/7)]: run length λ/2π·(π - 2·asin(6/7));
    # the crossings are linearly interpolated between samples 0.1 m apart (error ~ 3e-3 m)
    expected = 10.0 / (2 * math.pi) * (math.pi - 2 * math.asin(6 / 7))
    assert all(d.length_m == pytest.approx(expected, abs=5e-3) for d in interior)
    assert rep.verdict.startswith("ALERT: D1 max 7.00 mm") and "\n" not in rep.verdict


def test_sd_alone_raises_the_class_to_alert():
    x, z = _sine(10.0, 2e-3, length=400.0)  # SD 1.41 mm > 1.25 mm, peak 2 mm < AL 6 mm
    rep = evaluate(Profile(x, z), QualityConfig(), 300.0)
    assert rep.defects == () and rep.quality_class == "alert"
    assert rep.sd_max_m == pytest.approx(2e-3 / math.sqrt(2), rel=1e-3)
    assert rep.sd_per_segment_m.shape == (2,)


def test_flat_profile_is_ok_and_report_is_json():
    rep = evaluate(Profile(np.arange(0, 300, 0.25), np.zeros(1200)), QualityConfig(), 250.0)
    assert rep.quality_class == "ok" and rep.d1_max_m == 0.0 and rep.defects == ()
    assert rep.quality_class in CLASSES
    d = json.loads(json.dumps(rep.to_dict()))
    assert d["limits"]["row"] == "230 < V <= 300 km/h" and d["quality_class"] == "ok"
    assert len(rep.to_dict(signals=True)["d1_m"]) == 1200


def test_nonuniform_profile_is_resampled_and_says_so():
    x = np.sort(np.concatenate([np.arange(0, 300, 0.1), [12.345]]))
    rep = evaluate(Profile(x, 1e-3 * np.sin(2 * np.pi * x / 10)), QualityConfig(), 200.0)
    assert any("resampled" in n for n in rep.notes)
    assert rep.d1_max_m == pytest.approx(1e-3, rel=0.02)


def test_quality_config_rejects_unknown_keys_and_bad_bands():
    with pytest.raises(ConfigError, match="unknown config key `quality.foo`"):
        QualityConfig.from_mapping({"foo": 1})
    with pytest.raises(ConfigError, match="d1_band"):
        QualityConfig(d1_band=(25.0, 3.0))
    with pytest.raises(ConfigError, match="limit_position"):
        QualityConfig(limit_position=1.5)
