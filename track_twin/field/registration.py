"""Registration of two surveys of the same track: the chainage offset that lines them up.

Two runs over the same stretch rarely agree on chainage: odometers drift and are reset at
different marker posts, so the same dip appears metres apart.  :func:`register` finds the
offset to *add to OTHER's chainage* so that it lines up with REF.

Method
------
1. Both surveys' levels (one rail, or the mean of both) are put on one common chainage grid
   at REF's step (linear interpolation across short gaps; samples in longer gaps are masked).
2. Each is band-passed to the EN 13848 D1 band (3–25 m) with the project's zero-phase
   Butterworth (:func:`track_twin.core.en13848.band_filter`, numpy only): long waves (the
   vertical alignment, survey drift) would otherwise dominate the correlation and flatten its
   peak, and short waves below 3 m are mostly measurement noise.
3. The normalised (Pearson) cross-correlation is computed at every whole-sample lag inside
   ``±search_m``, each over the samples valid in both at that lag.
4. The best lag is refined below one sample by a parabola through the peak and its two
   neighbours; the correlation reported is the parabola's peak value.

When it refuses, and why
------------------------
* **Too little overlap**: fewer than ``min_overlap_m`` (default 100 m, four of the longest D1
  wavelengths) of common chainage at the worst lag searched.  A correlation over one or two
  25 m waves can be high for unrelated profiles.
* **Peak at the edge of the search**: the true offset may be outside ``±search_m``.
* **Correlation too weak**: the best correlation must reach ``max(min_correlation,
  z · σ₀)``.  ``min_correlation`` (0.5) is a floor: repeat surveys of the same track correlate
  at 0.9 or better in the D1 band, while the same filter applied to two independent profiles
  gives correlations whose standard deviation σ₀ ≈ 1/√N_eff, with N_eff the effective number
  of independent sample pairs of the two band-limited signals (Bretherton et al. 1999:
  ``N_eff = N / Σ_k ρ_a(k)·ρ_b(k)``, from the signals' own autocorrelations).  ``z`` = 4: the
  chance that unrelated profiles exceed 4 σ₀ at one lag is 3e-5, and below 1e-3 over the
  few dozen independent lags (one per ~6 m of D1 correlation length) of a ±20 m search.
  Short overlaps, where σ₀ is large, are therefore refused even above the 0.5 floor.
  A weak best correlation at the edge of the search is reported as weak.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.en13848 import band_filter
from ..core.errors import InputError
from ..core.profile import _runs
from .survey import Survey

__all__ = ["D1_BAND_M", "Registration", "register"]

#: The band correlated, m: EN 13848 D1.
D1_BAND_M = (3.0, 25.0)
#: z-score the best correlation must reach against unrelated profiles (see module docstring).
NULL_Z = 4.0


@dataclass(frozen=True)
class Registration:
    """Result of :func:`register` (lengths in m, correlations dimensionless)."""

    offset_m: float  # add to OTHER's chainage to line it up with REF
    correlation: float  # at offset_m (parabola peak)
    correlation_unshifted: float  # at offset 0 (nearest whole-sample lag)
    lag_samples: int  # whole-sample lag of the peak
    step_m: float  # grid step of the correlation
    overlap_m: float  # common chainage at offset 0
    search_m: float
    rail: str
    threshold: float  # correlation required
    null_sd: float  # σ₀ of the correlation of unrelated profiles
    n_effective: float

    def to_dict(self) -> dict:
        return dict(self.__dict__, band_m=list(D1_BAND_M))


def _on_grid(s: Survey, rail: str, grid: np.ndarray, max_gap_m: float) -> np.ndarray:
    """Level of ``rail`` at ``grid`` (m); NaN outside the survey and inside gaps > max_gap_m."""
    c = s.chainage_m
    z = s.level(rail)
    ok = np.isfinite(z)
    if ok.sum() < 2:
        raise InputError(f"survey {s.source or ''} has fewer than 2 valid {rail} levels".replace("  ", " "))
    out = np.interp(grid, c[ok], z[ok], left=np.nan, right=np.nan)
    out[(grid < c[ok][0]) | (grid > c[ok][-1])] = np.nan
    # mask grid points inside a run of missing samples (or a chainage jump) longer than max_gap_m
    cv = c[ok]
    jump = np.flatnonzero(np.diff(cv) > max_gap_m)
    for i in jump:
        out[(grid > cv[i]) & (grid < cv[i + 1])] = np.nan
    return out


def _d1(z: np.ndarray, step: float) -> np.ndarray:
    """D1 band of ``z`` with NaN runs kept NaN: each valid run is filtered on its own."""
    out = np.full_like(z, np.nan)
    for i0, i1 in _runs(np.isfinite(z)):
        if (i1 - i0 + 1) * step >= 2 * D1_BAND_M[1]:
            out[i0:i1 + 1] = band_filter(z[i0:i1 + 1], step, D1_BAND_M)
    return out


def _corr(a: np.ndarray, b: np.ndarray) -> tuple[float, int]:
    ok = np.isfinite(a) & np.isfinite(b)
    n = int(ok.sum())
    if n < 8:
        return math.nan, n
    x, y = a[ok] - a[ok].mean(), b[ok] - b[ok].mean()
    den = math.sqrt(float(x @ x) * float(y @ y))
    return (float(x @ y) / den if den > 0 else math.nan), n


def _n_effective(a: np.ndarray, b: np.ndarray) -> float:
    """Bretherton's effective number of independent pairs of two autocorrelated signals."""
    def acf(x):
        x = np.where(np.isfinite(x), x, 0.0)
        x = x - x[x != 0].mean() if np.any(x != 0) else x
        f = np.fft.rfft(x, 2 * x.size)
        r = np.fft.irfft(f * np.conj(f))[: x.size]
        return r / r[0] if r[0] > 0 else r

    ra, rb = acf(a), acf(b)
    n = int(np.sum(np.isfinite(a) & np.isfinite(b)))
    kmax = n // 4  # beyond a quarter of the record the estimates are noise
    s = 1.0 + 2.0 * float(np.sum(ra[1:kmax] * rb[1:kmax] * (1 - np.arange(1, kmax) / n)))
    return max(n / max(s, 1.0), 1.0)


def register(
    ref: Survey,
    other: Survey,
    *,
    rail: str = "mean",
    search_m: float = 20.0,
    min_overlap_m: float = 100.0,
    min_correlation: float = 0.5,
    max_gap_m: float = 1.0,
    null_z: float = NULL_Z,
) -> Registration:
    """Chainage offset (m) to add to ``other`` so that it lines up with ``ref``.

    Parameters
    ----------
    ref, other : Survey
        Two surveys of the same track.
    rail : str
        ``left``, ``right`` or ``mean``.
    search_m : float
        Offsets searched: ``-search_m .. +search_m``, m.
    min_overlap_m : float
        Least common chainage at every offset searched, m.
    min_correlation : float
        Floor of the correlation accepted (see the module docstring for the data-driven part).
    max_gap_m : float
        Gaps in either survey up to this length (m) are interpolated; longer ones are masked.
    null_z : float
        z-score against unrelated profiles the correlation must reach (default 4, see the
        module docstring); a caller that already knows the surveys are of the same short
        section (a replay) may lower it and report the correlation.

    Returns
    -------
    Registration

    Raises
    ------
    InputError
        The surveys do not overlap enough, the peak is at the edge of the search, or the
        best correlation is below the threshold — saying which and by how much.
    """
    if not (math.isfinite(search_m) and search_m > 0):
        raise InputError(f"the search range `search_m` must be > 0 m, got {search_m!r}")
    h = float(ref.step_m)
    if not h < D1_BAND_M[0] / 2:
        raise InputError(f"survey step {h:g} m is too coarse for the D1 band (needs < {D1_BAND_M[0] / 2:g} m)")
    lo, hi = max(ref.start_m, other.start_m), min(ref.end_m, other.end_m)
    overlap = hi - lo
    if overlap - search_m < min_overlap_m:
        have = "do not overlap" if overlap <= 0 else f"overlap over {overlap:.1f} m only"
        raise InputError(
            f"the surveys {have} (REF km {ref.start_m / 1000:.3f}-{ref.end_m / 1000:.3f}, OTHER km "
            f"{other.start_m / 1000:.3f}-{other.end_m / 1000:.3f}); registration needs at least "
            f"{min_overlap_m:g} m of common chainage at every offset searched (±{search_m:g} m)"
        )
    # one grid over both, on multiples of h, so that a whole-sample lag is an exact shift
    g0 = math.floor(min(ref.start_m, other.start_m) / h) * h
    n = int(math.ceil((max(ref.end_m, other.end_m) - g0) / h)) + 1
    grid = g0 + h * np.arange(n)
    a = _d1(_on_grid(ref, rail, grid, max_gap_m), h)
    b = _d1(_on_grid(other, rail, grid, max_gap_m), h)
    K = int(math.ceil(search_m / h))
    lags = np.arange(-K, K + 1)
    cc = np.full(lags.size, np.nan)
    for j, k in enumerate(lags):
        # REF(c) against OTHER(c - k h): OTHER's sample j-k sits under REF's sample j
        if k >= 0:
            r, _ = _corr(a[k:], b[:n - k])
        else:
            r, _ = _corr(a[:n + k], b[-k:])
        cc[j] = r
    if not np.any(np.isfinite(cc)):
        raise InputError("no valid D1 levels in common at any offset searched (gaps everywhere?)")
    j = int(np.nanargmax(cc))
    zero = float(cc[K])
    common = np.isfinite(a) & np.isfinite(b)
    neff = _n_effective(np.where(common, a, np.nan), np.where(common, b, np.nan))
    sd0 = 1.0 / math.sqrt(neff)
    thr = max(min_correlation, float(null_z) * sd0)
    if j in (0, lags.size - 1) and cc[j] >= thr:
        raise InputError(
            f"the best correlation ({cc[j]:.2f}) is at the edge of the search (offset {lags[j] * h:+.2f} m): "
            f"the offset may be larger than the search range `search_m` {search_m:g} m"
        )
    if j in (0, lags.size - 1):  # weak and at the edge: no interior neighbours to refine with
        c_m = c_p = c_0 = cc[j]
    else:
        c_m, c_0, c_p = cc[j - 1], cc[j], cc[j + 1]
    den = c_m - 2 * c_0 + c_p
    delta = 0.5 * (c_m - c_p) / den if den < 0 and np.isfinite(den) else 0.0
    delta = float(np.clip(delta, -0.5, 0.5))
    peak = float(min(c_0 - 0.25 * (c_m - c_p) * delta, 1.0))
    if not peak >= thr:
        raise InputError(
            f"the best correlation {peak:.2f} (offset {(lags[j] + delta) * h:+.2f} m) is below the {thr:.2f} "
            f"needed to trust it (floor {min_correlation:g}; unrelated profiles of this overlap scatter by "
            f"±{sd0:.2f}): are these surveys of the same track?"
        )
    return Registration(
        offset_m=float((lags[j] + delta) * h), correlation=peak, correlation_unshifted=zero,
        lag_samples=int(lags[j]), step_m=h, overlap_m=float(overlap), search_m=float(search_m),
        rail=rail, threshold=float(thr), null_sd=float(sd0), n_effective=float(neff),
    )
