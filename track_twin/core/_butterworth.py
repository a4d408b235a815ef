"""Digital Butterworth band-pass in second-order sections: design, frequency response and
zero-phase (forward-backward) filtering, with numpy and ``scipy.linalg`` only.

This replaces ``scipy.signal.butter(N, [f_lo, f_hi], "bandpass", fs=fs, output="sos")``,
``sosfreqz`` and ``sosfiltfilt(..., padtype=None)`` for :mod:`track_twin.core.en13848`:
importing ``scipy.signal`` costs 0.7-0.9 s per process (it pulls in ``scipy.stats`` and more),
which every CLI call and every ROS node would pay.

Design (the textbook digital Butterworth, as scipy.signal does it)
------------------------------------------------------------------
* Normalise the band edges to the Nyquist frequency, ``W = f / (fs/2)`` (so 0 < W < 1), and
  design with a sampling frequency of 2: the bilinear transform with pre-warping gives the same
  digital filter for any ``fs`` (scipy.signal does the same).
* Analog order-N low-pass prototype, cut-off 1 rad/s: poles ``p_k = exp(iπ(2k+N+1)/(2N))``,
  k = 0..N-1 (the left half of the unit circle), no zeros, gain 1.
* Pre-warped band edges ``w = 2·fs·tan(π f / fs)`` (= ``4·tan(π W / 2)`` at fs = 2);
  ``bw = w_hi - w_lo``, ``w0² = w_lo·w_hi``.
* Low-pass → band-pass: each prototype pole p gives the two roots of ``s² - p·bw·s + w0² = 0``;
  N zeros at s = 0; gain ``bw^N``.
* Bilinear transform ``z = (2fs + s)/(2fs - s)``: the zeros at s = 0 go to z = +1, the N zeros
  at infinity to z = -1, and the gain becomes ``bw^N·(2fs)^N / Π(2fs - s_pole)`` (real).
* Second-order sections: each has its zeros at z = +1 and z = -1, ``b = g·[1, 0, -1]``, and one
  conjugate pole pair (or, for the prototype's real pole of an odd order with a wide band, two
  real poles), ``a = [1, -(q1 + q2), q1·q2]``.  The overall gain g sits on the first section
  (as in scipy's ``zpk2sos``); sections are ordered by increasing pole radius.  The pairing is
  structural (by prototype pole), not by a tolerance on the imaginary part.

Filtering
---------
Each section is the direct-form-II-transposed recursion of ``scipy.signal.sosfilt``; written
out it is ``y[n] + a1·y[n-1] + a2·y[n-2] = b0·x[n] + b1·x[n-1] + b2·x[n-2]`` with the initial
state (zi1, zi2) added to the right-hand side at n = 0 and n = 1.  That is a unit lower
triangular banded system, solved by LAPACK ``dtbtrs`` (forward substitution, no pivoting:
exactly the recursion, at compiled speed).  :func:`sosfiltfilt` is scipy's with
``padtype=None``: the steady-state initial conditions of a unit step (``sosfilt_zi``, each
section's scaled by the DC gain of those before it) times the first sample, a forward pass,
then the same on the time-reversed output.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["bandpass_sos", "sos_response", "sosfilt", "sosfilt_zi", "sosfiltfilt"]


def bandpass_sos(order: int, f_lo: float, f_hi: float, fs: float) -> np.ndarray:
    """Digital Butterworth band-pass, -3 dB at ``f_lo`` and ``f_hi``, as second-order sections.

    Parameters
    ----------
    order : int
        Order N of the low-pass prototype (the band-pass has 2N poles, N sections).
    f_lo, f_hi : float
        Band edges, in the units of ``fs`` (0 < f_lo < f_hi < fs/2).
    fs : float
        Sampling frequency.

    Returns
    -------
    numpy.ndarray, shape (N, 6)
        Rows ``[b0, b1, b2, 1, a1, a2]`` (one row ``[1, 0, 0, 1, 0, 0]`` for N = 0).

    Raises
    ------
    ValueError
        As ``scipy.signal.butter``: band edges not > 0, not increasing or not below fs/2, or
        an order that is not a nonnegative integer.
    """
    fs = float(fs)
    wn = np.array([f_lo, f_hi], dtype=float) / (fs / 2)
    if np.any(wn <= 0):
        raise ValueError("filter critical frequencies must be greater than 0")
    if not wn[0] < wn[1]:
        raise ValueError("Wn[0] must be less than Wn[1]")
    if abs(int(order)) != order:
        raise ValueError("Filter order must be a nonnegative integer")
    n = int(order)
    if np.any(wn >= 1):
        raise ValueError("Digital filter critical frequencies must be 0 < Wn < fs/2 "
                         f"(fs={fs} -> fs/2={fs / 2})")
    if n == 0:
        return np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    two_fs = 4.0  # 2·fs with the design sampling frequency fs = 2
    w_lo, w_hi = (two_fs * math.tan(math.pi * w / 2) for w in wn)  # pre-warped, rad/s
    bw = w_hi - w_lo
    w0sq = w_lo * w_hi
    pairs = []  # analog band-pass poles, two per section: a conjugate pair or two real poles
    for k in range((n + 1) // 2):  # prototype poles in the upper half plane, then the real one
        if 2 * k + n + 1 == 2 * n:  # the real pole p = -1 (odd N): roots of s² + bw·s + w0²
            disc = np.sqrt(complex(bw * bw / 4 - w0sq))
            pairs.append((-bw / 2 + disc, -bw / 2 - disc))
            continue
        p = np.exp(1j * math.pi * (2 * k + n + 1) / (2 * n))
        half = p * bw / 2
        disc = np.sqrt(half * half - w0sq)
        for s in (half + disc, half - disc):  # their conjugates are conj(p)'s two roots
            pairs.append((s, np.conj(s)))
    sos = np.zeros((n, 6))
    denom = 1.0  # Π(2fs - s) over all 2N poles, section by section (each factor is real)
    for i, (s1, s2) in enumerate(pairs):
        q1 = (two_fs + s1) / (two_fs - s1)
        q2 = (two_fs + s2) / (two_fs - s2)
        sos[i] = (1.0, 0.0, -1.0, 1.0, -(q1 + q2).real, (q1 * q2).real)
        denom *= ((two_fs - s1) * (two_fs - s2)).real
    radius = np.sqrt(np.abs(sos[:, 5]))
    sos = sos[np.argsort(radius, kind="stable")]
    sos[0, :3] *= (bw * two_fs) ** n / denom
    return sos


def sos_response(sos, f, fs: float) -> np.ndarray:
    """Complex frequency response ``H(e^{iω})`` of the cascade at frequencies ``f`` (units of
    ``fs``), ``ω = 2π f / fs``; as ``scipy.signal.sosfreqz(sos, worN=f, fs=fs)[1]``."""
    sos = np.asarray(sos, dtype=float)
    zm1 = np.exp(-2j * np.pi * np.asarray(f, dtype=float) / fs)
    h = np.ones(zm1.shape, dtype=complex)
    for b0, b1, b2, a0, a1, a2 in sos:
        h *= (b0 + (b1 + b2 * zm1) * zm1) / (a0 + (a1 + a2 * zm1) * zm1)
    return h


def sosfilt_zi(sos) -> np.ndarray:
    """Initial states, shape (n_sections, 2), for the steady state of a unit step input; as
    ``scipy.signal.sosfilt_zi`` (``a0 = 1`` assumed, which :func:`bandpass_sos` gives)."""
    sos = np.asarray(sos, dtype=float)
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for i, (b0, b1, b2, _a0, a1, a2) in enumerate(sos):
        g = (b0 + b1 + b2) / (1.0 + a1 + a2)  # DC gain: the steady output for a unit input
        z2 = b2 - a2 * g
        zi[i] = scale * (b1 - a1 * g + z2), scale * z2
        scale *= g
    return zi


def sosfilt(sos, x, zi=None) -> np.ndarray:
    """Filter a 1-D signal through the cascade (direct form II transposed, as
    ``scipy.signal.sosfilt``), starting from the states ``zi`` (n_sections, 2) or from rest."""
    from scipy.linalg.lapack import dtbtrs  # scipy.linalg: on first use, like scipy.signal was

    sos = np.asarray(sos, dtype=float)
    y = np.array(x, dtype=float)  # a copy, worked on in place
    if y.ndim != 1:
        raise ValueError(f"sosfilt here filters 1-D signals, got shape {y.shape}")
    n = y.size
    ab = np.zeros((3, n), order="F")  # lower band storage of the unit lower triangular matrix
    for i, (b0, b1, b2, _a0, a1, a2) in enumerate(sos):
        r = b0 * y
        r[1:] += b1 * y[:-1]
        r[2:] += b2 * y[:-2]
        if zi is not None:
            r[:2] += zi[i][: min(n, 2)]
        ab[1, : n - 1] = a1
        ab[2, : n - 2] = a2
        sol, info = dtbtrs(ab, r[:, None], uplo="L", diag="U", overwrite_b=1)
        if info != 0:  # pragma: no cover - a unit diagonal is never singular
            raise ValueError(f"LAPACK dtbtrs failed (info {info})")
        y = sol[:, 0]
    return y


def sosfiltfilt(sos, x) -> np.ndarray:
    """Zero-phase forward-backward filtering of a 1-D signal, as
    ``scipy.signal.sosfiltfilt(sos, x, padtype=None)``."""
    sos = np.asarray(sos, dtype=float)
    x = np.asarray(x, dtype=float)
    zi = sosfilt_zi(sos)
    y = sosfilt(sos, x, zi * x[0])
    y = sosfilt(sos, y[::-1], zi * y[-1])
    return y[::-1]
