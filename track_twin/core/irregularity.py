r"""Vertical track irregularity: PSD models, profile synthesis, the reverse PSD check, scaling.

Units and convention (said once, used everywhere in this module)
-----------------------------------------------------------------
Every PSD here is a **one-sided** spectral density of the rail-top level over the **angular
wavenumber** :math:`\Omega = 2\pi/\lambda` (rad/m), in **m²/(rad/m)**, normalised so that the
variance of the level is

.. math:: \sigma^2 = \int_0^\infty S(\Omega)\,\mathrm{d}\Omega .

Models quoted in other units are converted to this one on the way in:

* German low/high disturbance (Ω in rad/m, :math:`A_v` in m·rad):
  :math:`S = A_v\Omega_c^2 / ((\Omega^2+\Omega_r^2)(\Omega^2+\Omega_c^2))`,
  :math:`\Omega_c = 0.8246`, :math:`\Omega_r = 0.0206` rad/m,
  :math:`A_v = 4.032\cdot10^{-7}` (low), :math:`1.080\cdot10^{-6}` (high) m·rad.
* FRA classes 1-6 (:math:`A_v` in cm²·rad/m, S in cm²/(rad/m), converted by 1e-4 m²/cm²):
  :math:`S = k A_v \Omega_c^2 / (\Omega^2(\Omega^2+\Omega_c^2))`, k = 0.25,
  :math:`\Omega_c = 0.8245` rad/m, :math:`A_v` = 1.2107, 1.0181, 0.6816, 0.5376, 0.2095,
  0.0339 (class 1 is the worst track, class 6 the best).
* SNCF good/poor, quoted over the wavenumber n = 1/λ (cycles/m) in m²/(1/m):
  :math:`S_n = A/(1+n/n_0)^3`, :math:`n_0 = 0.0489` 1/m, :math:`A = 0.509\cdot3.08\cdot10^{-4}`
  (good) or :math:`1.790\cdot3.08\cdot10^{-4}` (poor); converted with
  :math:`S(\Omega) = S_n(\Omega/2\pi)/2\pi`, which keeps the variance.
* A user table of (Ω rad/m, S m²/(rad/m)), interpolated log-log.

The published sources do not all say whether their spectra are one- or two-sided; they
are all taken as one-sided here, and the synthesis and the Welch check below use the same
convention, so a generated profile has exactly the variance of its PSD integrated over the band
(tested).

Synthesis (random-phase harmonic sum)
-------------------------------------
On a grid of ``n`` samples at spacing ``dx`` the profile is the periodic sum

.. math:: z(x) = \sum_k A_k \cos(\Omega_k x + \varphi_k), \qquad
          \Omega_k = k\,\Delta\Omega,\ \Delta\Omega = 2\pi/(n\,dx),\qquad
          A_k = \sqrt{2 \int_{\text{bin }k} S(\Omega)\,\mathrm{d}\Omega},

over the harmonics with :math:`2\pi/\lambda_{max} \le \Omega_k \le 2\pi/\lambda_{min}`, with
independent phases :math:`\varphi_k` uniform in :math:`[0, 2\pi)` drawn from
``numpy.random.default_rng(seed)``.  Each bin is :math:`[\Omega_k \pm \Delta\Omega/2]`, the
outer two stretched or clipped to the band edges, so the bins tile the band and
:math:`\overline{z^2} = \sum A_k^2/2 = \int_{band} S\,\mathrm{d}\Omega` exactly over the period.
The sum is evaluated with an inverse real FFT.

Reverse check (the paper's Fig. 13b)
------------------------------------
:func:`welch_psd` estimates the one-sided PSD of any profile with ``scipy.signal.welch`` (Hann
window, 50 % overlap) and converts it to the convention above; :func:`check_psd` compares its
band average with a target and gives the statistical spread expected from the number of
averages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from .en13848 import Limits, QualityConfig, band_filter, limits_for, segment_sd
from .errors import ConfigError, InputError
from .limits import MAX_ARRAY_ELEMENTS, check_count
from .params import Config, param
from .profile import Profile


def _signal():
    """scipy.signal, imported on first use: it costs 0.7-0.9 s (it pulls in scipy.stats), and
    only the PSD check (:func:`welch_psd`) needs it; the prediction path never does."""
    from scipy import signal

    return signal


__all__ = [
    "PSD_NAMES",
    "GeneratedProfile",
    "IrregularityConfig",
    "SCENARIO_SCALE_TO",
    "PsdCheck",
    "PsdEstimate",
    "PsdModel",
    "ScaleResult",
    "band_variance",
    "check_psd",
    "generate",
    "generate_profile",
    "line_speed_kmh",
    "profile_metric",
    "psd_model",
    "psd_table",
    "read_psd_table_csv",
    "scale_profile",
    "scale_target",
    "synthesize_profile",
    "welch_psd",
]


# -- PSD models -------------------------------------------------------------------------------
@dataclass(frozen=True)
class PsdModel:
    """A one-sided PSD ``S(Ω)``: Ω in rad/m, S in m²/(rad/m) (see the module docstring).

    ``omega_range`` is the wavenumber range (rad/m) where the model is defined (a table's
    extent; the analytic models are defined for all Ω > 0).
    """

    name: str
    description: str
    func: Callable[[np.ndarray], np.ndarray]
    omega_range: tuple[float, float] = (0.0, math.inf)

    def __call__(self, omega_rad_per_m) -> np.ndarray:
        """PSD at ``omega_rad_per_m`` (rad/m), m²/(rad/m)."""
        w = np.asarray(omega_rad_per_m, dtype=float)
        return self.func(w)

    def covers(self, band_m) -> bool:
        """True when the wavelength band ``band_m`` (m) lies inside :attr:`omega_range`."""
        lo, hi = 2 * math.pi / band_m[1], 2 * math.pi / band_m[0]
        r0, r1 = self.omega_range
        return r0 * (1 - 1e-12) <= lo and hi <= r1 * (1 + 1e-12)


def _german(a_v: float) -> Callable[[np.ndarray], np.ndarray]:
    wc, wr = 0.8246, 0.0206

    def s(w):
        return a_v * wc**2 / ((w**2 + wr**2) * (w**2 + wc**2))

    return s


def _fra(a_v_cm2: float) -> Callable[[np.ndarray], np.ndarray]:
    k, wc = 0.25, 0.8245
    a_v = a_v_cm2 * 1e-4  # cm²·rad/m -> m²·rad/m

    def s(w):
        with np.errstate(divide="ignore"):
            return k * a_v * wc**2 / (w**2 * (w**2 + wc**2))

    return s


def _sncf(a: float) -> Callable[[np.ndarray], np.ndarray]:
    n0 = 0.0489

    def s(w):
        n = w / (2 * math.pi)
        return a / (1 + n / n0) ** 3 / (2 * math.pi)

    return s


_FRA_AV = (1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339)

_MODELS: dict[str, PsdModel] = {
    "german_low": PsdModel("german_low", "German spectrum, low disturbance", _german(4.032e-7)),
    "german_high": PsdModel("german_high", "German spectrum, high disturbance", _german(1.080e-6)),
    **{
        f"fra{i}": PsdModel(f"fra{i}", f"FRA class {i} vertical profile", _fra(av))
        for i, av in enumerate(_FRA_AV, start=1)
    },
    "sncf_good": PsdModel("sncf_good", "SNCF spectrum, good track", _sncf(0.509 * 3.08e-4)),
    "sncf_poor": PsdModel("sncf_poor", "SNCF spectrum, poor track", _sncf(1.790 * 3.08e-4)),
}

#: Names accepted by :func:`psd_model` ("table" needs a table).
PSD_NAMES: tuple[str, ...] = tuple(_MODELS) + ("table",)


def psd_table(omega_rad_per_m, psd_m2_per_rad_per_m, name: str = "table") -> PsdModel:
    """A PSD from a table, interpolated linearly in log Ω - log S.

    Parameters
    ----------
    omega_rad_per_m : array_like, shape (m,)
        Angular wavenumbers, rad/m, > 0, strictly increasing, m >= 2.
    psd_m2_per_rad_per_m : array_like, shape (m,)
        One-sided PSD at those wavenumbers, m²/(rad/m), > 0.

    Raises
    ------
    InputError
        Fewer than two rows, non-positive or non-finite values, unsorted wavenumbers.
    """
    w = np.asarray(omega_rad_per_m, dtype=float)
    s = np.asarray(psd_m2_per_rad_per_m, dtype=float)
    if w.ndim != 1 or w.shape != s.shape or w.size < 2:
        raise InputError("a PSD table needs two columns of the same length, at least 2 rows")
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(s)) and np.all(w > 0) and np.all(s > 0)):
        raise InputError("PSD table wavenumbers and PSD values must be finite and > 0")
    if not np.all(np.diff(w) > 0):
        raise InputError("PSD table wavenumbers must be strictly increasing")
    lw, ls = np.log(w), np.log(s)

    def f(q):
        q = np.asarray(q, dtype=float)
        with np.errstate(divide="ignore"):
            return np.exp(np.interp(np.log(q), lw, ls, left=np.nan, right=np.nan))

    return PsdModel(name, f"user table ({w.size} rows, {w[0]:g}-{w[-1]:g} rad/m)", f,
                    (float(w[0]), float(w[-1])))


def read_psd_table_csv(path: str | Path) -> PsdModel:
    """Read a PSD table CSV ``omega_rad_per_m,psd_m2_per_rad_per_m`` (header and ``#`` comment
    lines optional); Ω in rad/m, one-sided S in m²/(rad/m).

    Raises
    ------
    InputError
        Unreadable file or a row that is not two numbers (the message names the line).
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise InputError(f"cannot read PSD table {p}: {exc.strerror or exc}") from None
    rows = []
    for number, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if not rows and cells == ["omega_rad_per_m", "psd_m2_per_rad_per_m"]:
            continue
        try:
            if len(cells) != 2:
                raise ValueError
            rows.append((float(cells[0]), float(cells[1])))
        except ValueError:
            raise InputError(f"{p}: line {number}: expected two numbers omega_rad_per_m,"
                             "psd_m2_per_rad_per_m") from None
    arr = np.array(rows, dtype=float).reshape(-1, 2)
    try:
        return psd_table(arr[:, 0], arr[:, 1], name=f"table:{p.name}")
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None


def psd_model(name: str, *, table_file: str | Path | None = None) -> PsdModel:
    """The PSD model called ``name`` (one of :data:`PSD_NAMES`; ``-`` may stand for ``_``).

    Parameters
    ----------
    name : str
        Model name; ``"table"`` reads ``table_file`` with :func:`read_psd_table_csv`.
    table_file : str or Path, optional
        PSD table CSV (Ω rad/m, S m²/(rad/m)), needed for ``"table"``.

    Raises
    ------
    InputError
        Unknown name, or ``"table"`` without a file.
    """
    key = str(name).strip().lower().replace("-", "_")
    if key == "table":
        if table_file is None:
            raise InputError("PSD 'table' needs a table file (omega_rad_per_m,psd_m2_per_rad_per_m)")
        return read_psd_table_csv(table_file)
    try:
        return _MODELS[key]
    except KeyError:
        raise InputError(f"unknown PSD {name!r} (known: {', '.join(PSD_NAMES)})") from None


def _band_omega(band_m) -> tuple[float, float]:
    lam_lo, lam_hi = float(band_m[0]), float(band_m[1])
    if not (0 < lam_lo < lam_hi and math.isfinite(lam_hi)):
        raise InputError(f"wavelength band must be 0 < shortest < longest, got {list(band_m)} m")
    return 2 * math.pi / lam_hi, 2 * math.pi / lam_lo


def band_variance(psd: PsdModel, band_m=(3.0, 25.0)) -> float:
    """Variance of the level in a wavelength band, m²: :math:`\\int_{band} S\\,d\\Omega`.

    Parameters
    ----------
    psd : PsdModel
        One-sided PSD, m²/(rad/m).
    band_m : (float, float)
        Shortest and longest wavelength, m.
    """
    w0, w1 = _band_omega(band_m)
    from scipy import integrate  # on first use: scipy.integrate costs ~0.3 s to import

    value, _ = integrate.quad(lambda w: float(psd(w)), w0, w1, limit=200, epsrel=1e-10)
    return float(value)


# -- synthesis --------------------------------------------------------------------------------
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)


def _bin_integrals(psd: PsdModel, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """∫ S dΩ over each [lo, hi] (16-point Gauss-Legendre per bin; bins are narrow)."""
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    w = mid[:, None] + half[:, None] * _GL_X[None, :]
    return (psd(w) * _GL_W[None, :]).sum(axis=1) * half


def synthesize_profile(
    psd: PsdModel | str,
    length_m: float,
    dx_m: float,
    seed: int,
    band_m=(3.0, 25.0),
    *,
    x0_m: float = 0.0,
) -> Profile:
    """A random vertical profile with one-sided PSD ``psd`` inside a wavelength band.

    See the module docstring for the method (random-phase harmonic sum, exact band variance).

    Parameters
    ----------
    psd : PsdModel or str
        The target PSD (Ω rad/m → m²/(rad/m)) or a model name.
    length_m : float
        Section length, m; the profile has ``floor(length_m/dx_m) + 1`` samples.
    dx_m : float
        Sample spacing, m; must be < half the shortest wavelength.
    seed : int
        Seed of ``numpy.random.default_rng``: the same seed gives the same profile.
    band_m : (float, float)
        Shortest and longest wavelength, m (default 3-25 m, the paper's band and EN D1).
    x0_m : float
        Position of the first sample, m.

    Returns
    -------
    Profile
        Rail-top level, m, positive up, zero mean.

    Raises
    ------
    InputError
        Bad length/spacing/band, a band outside a table's range, or a section too short to
        hold the band (fewer than one period of the longest wavelength).
    """
    model = psd_model(psd) if isinstance(psd, str) else psd
    if not (math.isfinite(dx_m) and dx_m > 0):
        raise InputError(f"spacing must be > 0 m, got {dx_m!r}")
    if not (math.isfinite(length_m) and length_m > 0):
        raise InputError(f"length must be > 0 m, got {length_m!r}")
    w_lo, w_hi = _band_omega(band_m)
    if not dx_m < band_m[0] / 2:
        raise InputError(f"spacing {dx_m:g} m is too coarse for wavelengths down to "
                         f"{band_m[0]:g} m (needs < {band_m[0] / 2:g} m)")
    if not model.covers(band_m):
        raise InputError(f"PSD {model.name} is defined for {model.omega_range[0]:g}-"
                         f"{model.omega_range[1]:g} rad/m, not the whole band "
                         f"{band_m[0]:g}-{band_m[1]:g} m ({w_lo:g}-{w_hi:g} rad/m)")
    n = int(math.floor(length_m / dx_m + 1e-9)) + 1
    period = n * dx_m
    if period < band_m[1]:
        raise InputError(f"section of {period:g} m is shorter than the longest wavelength "
                         f"{band_m[1]:g} m of the band")
    dw = 2 * math.pi / period
    k = np.arange(int(math.ceil(w_lo / dw - 1e-9)), int(math.floor(w_hi / dw + 1e-9)) + 1)
    k = k[(k > 0) & (k < (n + 1) // 2)]  # never the Nyquist bin (real-only in an rFFT)
    if k.size == 0:  # pragma: no cover - excluded by the two checks above
        raise InputError("no harmonic falls inside the band")
    w = k * dw
    lo = np.maximum(w - dw / 2, w_lo)
    hi = np.minimum(w + dw / 2, w_hi)
    lo[0], hi[-1] = w_lo, w_hi  # the bins tile the band exactly
    amp = np.sqrt(2.0 * np.maximum(_bin_integrals(model, lo, hi), 0.0))
    rng = np.random.default_rng(int(seed))
    phase = rng.uniform(0.0, 2 * math.pi, size=k.size)
    spec = np.zeros(n // 2 + 1, dtype=complex)
    spec[k] = 0.5 * n * amp * np.exp(1j * phase)
    z = np.fft.irfft(spec, n)
    return Profile(x0_m + dx_m * np.arange(n), z)


# -- reverse check ----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PsdEstimate:
    """Welch PSD estimate: ``omega`` rad/m, ``psd`` one-sided m²/(rad/m), ``n_segments``
    averaged periodograms of ``segment_m`` m (Hann, 50 % overlap)."""

    omega: np.ndarray
    psd: np.ndarray
    n_segments: int
    segment_m: float
    nperseg: int


def welch_psd(profile: Profile, segment_m: float | None = None) -> PsdEstimate:
    """One-sided PSD estimate of a profile (Welch: Hann window, 50 % overlap, mean removed).

    Parameters
    ----------
    profile : Profile
        Rail-top level, m (non-uniform sampling is resampled linearly at the mean spacing).
    segment_m : float, optional
        Segment length, m (default: 200 m, or the whole profile if shorter).

    Returns
    -------
    PsdEstimate
        Ω in rad/m and S in m²/(rad/m): ``scipy.signal.welch`` gives S_n over n = 1/λ
        (cycles/m) in m²/(1/m); S(Ω) = S_n/2π at Ω = 2πn.
    """
    prof = profile if profile.is_uniform else profile.resampled(profile.dx_m)
    dx = prof.dx_m
    seg = 200.0 if segment_m is None else float(segment_m)
    if not seg > 0:
        raise InputError(f"Welch segment length must be > 0 m, got {segment_m!r}")
    nperseg = max(8, min(prof.n, int(round(seg / dx))))
    if nperseg > prof.n:
        raise InputError(f"profile of {prof.n} samples is too short for a PSD estimate")
    noverlap = nperseg // 2
    n_cyc, s_n = _signal().welch(prof.level_m, fs=1.0 / dx, window="hann", nperseg=nperseg,
                              noverlap=noverlap, detrend="constant", scaling="density")
    k = 1 + (prof.n - nperseg) // (nperseg - noverlap)
    return PsdEstimate(2 * math.pi * n_cyc, s_n / (2 * math.pi), int(k), nperseg * dx, nperseg)


def _welch_variance_factor(nperseg: int, k: int) -> float:
    """Var(Welch bin)/S² for K averaged Hann periodograms at 50 % overlap (Gaussian, locally
    white): (1/K)·[1 + 2 Σ_j (1 - j/K) c_j²], c_j the window's overlap correlation at lag j."""
    w = _signal().get_window("hann", nperseg)
    step = nperseg - nperseg // 2
    e = float(np.sum(w * w))
    total = 1.0
    j = 1
    while j < k and j * step < nperseg:
        c = float(np.sum(w[j * step:] * w[: nperseg - j * step])) / e
        total += 2.0 * (1.0 - j / k) * c * c
        j += 1
    return total / k


def _bin_correlation(nperseg: int, max_lag: int = 4) -> np.ndarray:
    """Correlation of periodogram bins m apart (m = 0..max_lag) for the Hann window:
    ``|Σ w² e^{-2πi m t/N}|² / (Σ w²)²`` (Gaussian white noise)."""
    w2 = _signal().get_window("hann", nperseg) ** 2
    t = np.arange(nperseg)
    lags = np.arange(max_lag + 1)
    ft = np.abs(np.exp(-2j * math.pi * np.outer(lags, t) / nperseg) @ w2) / w2.sum()
    return ft**2


@dataclass(frozen=True, eq=False)
class PsdCheck:
    """Reverse check of a profile's PSD against a target over a wavelength band.

    ``ratio`` compares the power of the Welch estimate with the target's in the band; 1 means
    the profile has the target's power there.  With ``leak_bins > 0`` (for a profile
    band-limited to exactly this band) it is the estimate summed over the band widened by
    ``leak_bins`` frequency bins each side -- where the Hann main lobe spreads the power of the
    band-edge harmonics -- times the bin width, over :func:`band_variance`.  With
    ``leak_bins = 0`` (a sub-band inside a wider spectrum, or a measured profile) it is
    ``Σ Ŝ_j / Σ S(Ω_j)`` over the bins inside the band.  ``expected_rel_sd`` is the standard
    deviation of the ratio expected for a Gaussian profile from the number of averages
    (segments × effectively independent bins); a random-phase profile with deterministic
    amplitudes scatters less.
    """

    band_m: tuple[float, float]
    ratio: float
    expected_rel_sd: float
    n_segments: int
    n_bins: int
    target_variance_m2: float
    estimate: PsdEstimate
    target: np.ndarray  # target PSD at estimate.omega, m²/(rad/m)

    def within(self, n_sigma: float = 3.0) -> bool:
        """True when ``|ratio - 1| <= n_sigma · expected_rel_sd``."""
        return abs(self.ratio - 1.0) <= n_sigma * self.expected_rel_sd

    def to_dict(self) -> dict:
        return {
            "band_m": list(self.band_m),
            "ratio": self.ratio,
            "expected_rel_sd": self.expected_rel_sd,
            "n_segments": self.n_segments,
            "n_bins": self.n_bins,
            "segment_m": self.estimate.segment_m,
            "target_variance_m2": self.target_variance_m2,
        }


def check_psd(
    profile: Profile,
    psd: PsdModel | str,
    band_m=(3.0, 25.0),
    segment_m: float | None = None,
    *,
    leak_bins: int = 2,
) -> PsdCheck:
    """Compare the Welch PSD of ``profile`` with a target PSD over a wavelength band.

    Parameters
    ----------
    profile : Profile
        Rail-top level, m.
    psd : PsdModel or str
        Target one-sided PSD, m²/(rad/m).
    band_m : (float, float)
        Shortest and longest wavelength, m.
    segment_m : float, optional
        Welch segment length, m (see :func:`welch_psd`).
    leak_bins : int
        Bins added each side of the band for the leakage of band-edge harmonics; 0 compares
        bin sums inside the band (see :class:`PsdCheck`).

    Returns
    -------
    PsdCheck
        The ratio of band powers and its expected spread: for K segments the variance of one
        bin is ``v_K·S²`` (:func:`_welch_variance_factor`), and bins m apart are correlated by
        ``ρ_m`` (4/9, 1/36 for Hann), so the relative variance of ``Σ Ŝ_j`` is
        ``v_K · Σ_jl S_j S_l ρ_|j-l| / (Σ S_j)²``.
    """
    model = psd_model(psd) if isinstance(psd, str) else psd
    est = welch_psd(profile, segment_m)
    w_lo, w_hi = _band_omega(band_m)
    dw = est.omega[1] - est.omega[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        target = np.nan_to_num(model(est.omega), nan=0.0, posinf=0.0)
    inside = (est.omega >= w_lo) & (est.omega <= w_hi)
    if inside.sum() < 1:
        raise InputError(f"no frequency bin of the PSD estimate falls inside the band "
                         f"{band_m[0]:g}-{band_m[1]:g} m (use a longer segment)")
    var_t = band_variance(model, band_m)
    if leak_bins > 0:
        wide = (est.omega >= w_lo - leak_bins * dw) & (est.omega <= w_hi + leak_bins * dw)
        ratio = float(np.sum(est.psd[wide]) * dw / var_t)
    else:
        ratio = float(np.sum(est.psd[inside]) / np.sum(target[inside]))
    s = target[inside]
    rho = _bin_correlation(est.nperseg)
    num = float(np.sum(s * s))
    for m in range(1, min(rho.size, s.size)):
        num += 2.0 * rho[m] * float(np.sum(s[m:] * s[:-m]))
    rel_var = _welch_variance_factor(est.nperseg, est.n_segments) * num / float(np.sum(s)) ** 2
    return PsdCheck((float(band_m[0]), float(band_m[1])), ratio, math.sqrt(rel_var),
                    est.n_segments, int(inside.sum()), var_t, est, target)


# -- scaling ----------------------------------------------------------------------------------
def profile_metric(profile: Profile, metric: str = "d1_peak",
                   quality: QualityConfig | None = None) -> float:
    """The EN 13848 quantity that scaling acts on, m.

    Parameters
    ----------
    profile : Profile
        Rail-top level, m.
    metric : {"d1_peak", "d1_sd"}
        ``d1_peak``: largest D1 mean-to-peak value ``max |D1|``; ``d1_sd``: worst SD of D1 over
        the segments (``quality.segment_length``, 200 m).
    quality : QualityConfig, optional
        D1 band, filter order, segment length.
    """
    cfg = quality or QualityConfig()
    prof = profile if profile.is_uniform else profile.resampled(profile.dx_m)
    d1 = band_filter(prof.level_m, prof.dx_m, cfg.d1_band, cfg.filter_order)
    if metric == "d1_peak":
        return float(np.max(np.abs(d1)))
    if metric == "d1_sd":
        return float(max(s.sd_m for s in segment_sd(prof.x_m, d1, cfg.segment_length)))
    raise InputError(f"scale metric must be d1_peak or d1_sd, got {metric!r}")


@dataclass(frozen=True)
class ScaleResult:
    """What :func:`scale_profile` did: ``metric`` went from ``before_m`` to ``target_m`` (m) by
    multiplying the levels by ``factor``; ``limits``/``limit`` say where the target came from
    (None for an explicit value)."""

    metric: str
    target_m: float
    before_m: float
    factor: float
    limit: str | None = None
    limits: Limits | None = None

    def to_dict(self) -> dict:
        return {
            "metric": self.metric,
            "target_m": self.target_m,
            "before_m": self.before_m,
            "factor": self.factor,
            "limit": self.limit,
            "limits": self.limits.to_dict() if self.limits else None,
        }


def scale_target(limit: str, speed_kmh: float, metric: str = "d1_peak",
                 quality: QualityConfig | None = None) -> tuple[float, Limits]:
    """The target value (m) of ``limit`` for a line speed, from the EN 13848-5 table.

    Parameters
    ----------
    limit : {"al", "il", "ial"}
        Which limit; for ``metric="d1_sd"`` only ``"al"`` exists (the SD alert limit).
    speed_kmh : float
        Line speed, km/h.
    metric : {"d1_peak", "d1_sd"}
    quality : QualityConfig, optional
        Limit selection (``limit_position``, overrides, table file).
    """
    lim = limits_for(speed_kmh, quality)
    key = str(limit).lower()
    if metric == "d1_sd":
        if key != "al":
            raise InputError(f"the limit table gives only an alert limit for the SD, not {limit!r}")
        return lim.sd_alert_m, lim
    values = {"al": lim.al_m, "il": lim.il_m, "ial": lim.ial_m}
    if key not in values:
        raise InputError(f"limit must be al, il or ial, got {limit!r}")
    return values[key], lim


def scale_profile(profile: Profile, target_m: float, metric: str = "d1_peak",
                  quality: QualityConfig | None = None) -> tuple[Profile, ScaleResult]:
    """Scale the levels so that ``metric`` equals ``target_m``.

    D1 filtering and the SD are linear in the levels, so one multiplication by
    ``target_m / metric(profile)`` hits the target to rounding error.

    Parameters
    ----------
    profile : Profile
        Rail-top level, m.
    target_m : float
        Target value of the metric, m, > 0.
    metric : {"d1_peak", "d1_sd"}
        See :func:`profile_metric`.
    quality : QualityConfig, optional
        D1 band, filter order and segment length used for the metric.

    Raises
    ------
    InputError
        Non-positive target, or a flat profile (metric 0) that cannot be scaled.
    """
    if not (math.isfinite(target_m) and target_m > 0):
        raise InputError(f"scaling target must be > 0 m, got {target_m!r}")
    before = profile_metric(profile, metric, quality)
    if not before > 0:
        raise InputError(f"cannot scale a profile whose {metric} is 0 (no D1 content)")
    factor = target_m / before
    return profile.scaled(factor), ScaleResult(metric, float(target_m), before, factor)


# -- configuration and the one-call generator -------------------------------------------------
@dataclass(frozen=True)
class IrregularityConfig(Config):
    """Initial vertical irregularity: PSD, section, band and scaling (SI units)."""

    SECTION = "irregularity"

    psd: str = param("german_low", unit="-", choices=PSD_NAMES, doc="PSD model of the level")
    psd_table_file: str | None = param(
        None, unit="-", doc="CSV omega_rad_per_m,psd_m2_per_rad_per_m for psd = table"
    )
    length: float = param(90.0, unit="m", gt=0.0, doc="length of the generated profile")
    dx: float = param(0.1, unit="m", gt=0.0, doc="spacing of the generated profile")
    seed: int = param(0, unit="-", ge=0, le=2**32 - 1, doc="random seed (same seed, same profile)")
    band: tuple[float, ...] = param((3.0, 25.0), unit="m", gt=0.0, doc="wavelength band generated")
    scale_to: str | None = param(
        None, unit="-", choices=("al", "il", "ial"),
        doc="scale so that the metric equals this EN 13848-5 limit at line_speed_kmh",
    )
    scale_value: float | None = param(None, unit="m", gt=0.0, le=1.0, warn_above=0.1,
                                      doc="scale the metric to this value")
    scale_metric: str = param(
        "d1_peak", unit="-", choices=("d1_peak", "d1_sd"),
        doc="what scaling sets: D1 max mean-to-peak or worst SD of D1 per segment",
    )
    line_speed_kmh: float | None = param(
        None, unit="km/h", gt=0.0,
        doc="line speed selecting the limit row (km/h, the unit of the EN 13848-5 speed classes)",
    )

    def validate(self) -> None:
        if len(self.band) != 2 or not self.band[0] < self.band[1]:
            raise ConfigError(f"`irregularity.band` must be [shortest, longest] wavelength in m, "
                              f"got {list(self.band)}")
        if not self.dx < self.band[0] / 2:
            raise ConfigError(f"`irregularity.dx` must be < {self.band[0] / 2:g} m (half the "
                              f"shortest wavelength), got {self.dx!r}")
        # the generator builds a few arrays of this many samples (FFT included): ~64 B each
        check_count(self.length / self.dx + 1, what="samples", limit=MAX_ARRAY_ELEMENTS,
                    product=f"`irregularity.length` {self.length:g} m / `dx` {self.dx:g} m",
                    bytes_each=64, error=ConfigError)
        if self.scale_to is not None and self.scale_value is not None:
            raise ConfigError("`irregularity.scale_to` and `irregularity.scale_value` are exclusive")
        if self.scale_to is not None and self.line_speed_kmh is None:
            raise ConfigError("`irregularity.line_speed_kmh` must be set when `scale_to` is")
        if self.psd == "table" and self.psd_table_file is None:
            raise ConfigError("`irregularity.psd_table_file` must be set when `psd` is table")


    @classmethod
    def for_scenario(cls, mapping: Mapping[str, Any] | None, *, length_m: float,
                     line_speed_kmh: float) -> "IrregularityConfig":
        """The generated profile of a scenario: its ``irregularity`` section over the defaults
        a scenario adds to the class's.

        A scenario's profile spans its track (``length`` = ``length_m`` unless the section
        sets it), is judged at its line speed (``line_speed_kmh``, km/h, as resolved by
        :func:`line_speed_kmh`) and, unless the section sets ``scale_to`` or
        ``scale_value``, is scaled to :data:`SCENARIO_SCALE_TO` (the paper's case: the
        intervention limit).  Every reader of a scenario (the CLI verbs, the nodes, the
        report) gets its profile through here, so they all apply the same defaults.

        Parameters
        ----------
        mapping : mapping, optional
            The config's ``irregularity`` section.
        length_m : float
            Length of the track model (m).
        line_speed_kmh : float
            The scenario's line speed (km/h).
        """
        if mapping is not None and not isinstance(mapping, Mapping):
            raise ConfigError(f"`{cls.SECTION}` must be a mapping, got {type(mapping).__name__}")
        given = dict(mapping or {})
        values: dict[str, Any] = {"length": length_m}
        if "scale_to" not in given and given.get("scale_value") is None:
            values["scale_to"] = SCENARIO_SCALE_TO
        values.update(given)
        values["line_speed_kmh"] = line_speed_kmh
        return cls.from_mapping(values)


#: What a scenario's generated profile is scaled to when its ``irregularity`` section says
#: neither ``scale_to`` nor ``scale_value``: the EN 13848-5 intervention limit (the paper's case).
SCENARIO_SCALE_TO = "il"


def line_speed_kmh(mapping: Mapping[str, Any] | None, traffic_speed_kmh: float,
                   override_kmh: float | None = None) -> float:
    """The line speed of a scenario (km/h): what selects its EN 13848-5 limit row, both for
    scaling a generated profile and for judging every geometry of a prediction.

    ``override_kmh`` when given, else the ``irregularity`` section's ``line_speed_kmh``, else
    ``traffic_speed_kmh`` (the scenario's vehicle speed).  This is the one place the line speed
    is resolved; the scenario keeps the result (``Scenario.line_speed_kmh``) for its readers.

    Raises
    ------
    ConfigError
        A line speed that is not a finite number > 0 km/h.
    """
    given = None if mapping is None or not isinstance(mapping, Mapping) else mapping.get("line_speed_kmh")
    for value, what in ((override_kmh, "the line speed"),
                        (given, "`irregularity.line_speed_kmh`"),
                        (traffic_speed_kmh, "the traffic speed")):
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{what} must be a number > 0 km/h, got {value!r}")
        return float(value)
    raise ConfigError("the line speed is not set")  # pragma: no cover - traffic speed always is


@dataclass(frozen=True, eq=False)
class GeneratedProfile:
    """A generated profile, its PSD model and what scaling did (None when not scaled)."""

    profile: Profile
    psd: PsdModel
    scaling: ScaleResult | None


def generate(config: IrregularityConfig | None = None,
             quality: QualityConfig | None = None) -> GeneratedProfile:
    """Synthesize (and optionally scale) the profile described by ``config``.

    Parameters
    ----------
    config : IrregularityConfig, optional
        PSD, length, spacing, seed, band and scaling.
    quality : QualityConfig, optional
        Limit selection and D1 processing used when scaling.
    """
    cfg = config or IrregularityConfig()
    model = psd_model(cfg.psd, table_file=cfg.psd_table_file)
    prof = synthesize_profile(model, cfg.length, cfg.dx, cfg.seed, cfg.band)
    scaling = None
    if cfg.scale_to is not None:
        target, lim = scale_target(cfg.scale_to, cfg.line_speed_kmh, cfg.scale_metric, quality)
        prof, res = scale_profile(prof, target, cfg.scale_metric, quality)
        scaling = ScaleResult(res.metric, res.target_m, res.before_m, res.factor, cfg.scale_to, lim)
    elif cfg.scale_value is not None:
        prof, scaling = scale_profile(prof, cfg.scale_value, cfg.scale_metric, quality)
    return GeneratedProfile(prof, model, scaling)


def generate_profile(config: IrregularityConfig | None = None,
                     quality: QualityConfig | None = None) -> Profile:
    """The profile of :func:`generate` (rail-top level, m, positive up)."""
    return generate(config, quality).profile
