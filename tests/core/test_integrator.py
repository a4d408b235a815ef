"""HHT-alpha: coefficients, spectral radius, energy conservation at alpha = 0, and the
selective damping of alpha < 0 seen through the real stepping loop (``track_response``).

The simulations use a short undamped Table 3 track (18 m, all dampings 0, a 50 kg mass at the
ballast/subgrade node so that M is definite and the modes exist), released from the static
deflection under a 100 kN load at 9 m: every mode from the 72 Hz full-track family up to the
15 kHz element modes is excited.  In free vibration a linear, undamped system integrated by
HHT-alpha decouples exactly into its modes, each integrated as the SDOF oscillator of
``spectral_radius`` with Omega = omega dt — which is what makes the modal checks below exact
statements about the stepping loop rather than about a formula.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from track_twin.core.integrator import IntegrationConfig, hht_coefficients, spectral_radius
from track_twin.core.passage import track_response
from track_twin.core.track import Track, TrackConfig

DT = 1.0e-4
X_LOAD = 9.0


@pytest.fixture(scope="module")
def free_track():
    tr = Track(
        TrackConfig(
            length_m=18.0, ballast_mass_kg=50.0, pad_damping_ns_per_m=0.0, ballast_damping_ns_per_m=0.0
        )
    )
    M, K = tr.M.toarray(), tr.K.toarray()
    w2, phi = sla.eigh(K, M)
    return tr, M, K, np.sqrt(w2), phi


def release(track, n_steps, alpha, dt=DT):
    """Final state after ``n_steps`` of free vibration from the static deflection under
    100 kN at X_LOAD (the force is applied at t = 0 and 0 afterwards)."""
    x = np.full((n_steps + 1, 1), X_LOAD)
    f = np.zeros((n_steps + 1, 1))
    f[0] = 1.0e5
    res = track_response(track, x, f, integration=IntegrationConfig(dt_s=dt, alpha=alpha))
    assert res.success and res.steps == n_steps
    return res.final_state


def test_hht_coefficients():
    """beta = (1 - alpha)^2 / 4, gamma = 1/2 - alpha (Hilber, Hughes & Taylor 1977): Newmark's
    average acceleration (1/4, 1/2) at alpha = 0."""
    assert hht_coefficients(0.0) == (0.25, 0.5)
    for a in (-0.05, -0.1, -0.3, -1 / 3):
        b, g = hht_coefficients(a)
        assert b == pytest.approx((1 - a) ** 2 / 4, rel=1e-15) and g == pytest.approx(
            0.5 - a, rel=1e-15
        )


@pytest.mark.parametrize("alpha", [-0.05, -0.1, -0.2, -0.3])
def test_spectral_radius_high_frequency_limit(alpha):
    """rho(Omega -> infinity) = (1 + alpha) / (1 - alpha) (HHT 1977).  The approach is
    O(Omega^-2), slower as alpha nears -1/3 (at Omega = 1e4: 2e-8 at alpha = -0.1, 1.5e-6 at
    -0.3); at Omega = 1e6 every case is below 2e-10: tolerance 1e-8."""
    assert spectral_radius(alpha, [1e6])[0] == pytest.approx((1 + alpha) / (1 - alpha), abs=1e-8)


def test_spectral_radius_high_frequency_limit_alpha_one_third():
    """At alpha = -1/3 the two principal roots meet at infinity, so the limit 1/2 is approached
    only as ~Omega^-2/3 (measured 1.7e-3 at 1e4, 7.8e-5 at 1e6): tolerance 2e-4 at 1e6."""
    assert spectral_radius(-1 / 3, [1e6])[0] == pytest.approx(0.5, abs=2e-4)


def test_spectral_radius_alpha_zero_and_bounds():
    """alpha = 0 (trapezoidal rule) has no numerical damping at any Omega (rho = 1 to 1e-12);
    every alpha in [-1/3, 0] is unconditionally stable (rho <= 1) and rho decreases with
    alpha at fixed Omega (more negative alpha, more damping)."""
    om = np.geomspace(1e-3, 1e4, 60)
    assert np.max(np.abs(spectral_radius(0.0, om) - 1.0)) < 1e-12
    prev = spectral_radius(0.0, om)
    for a in (-0.05, -0.1, -0.2, -0.3, -1 / 3):
        r = spectral_radius(a, om)
        assert np.all(r <= 1 + 1e-12)
        assert np.all(r <= prev + 1e-12)
        prev = r


@pytest.mark.parametrize("alpha", [-0.05, -0.1, -0.3])
def test_spectral_radius_small_frequency_order(alpha):
    """Low frequencies are not damped: 1 - rho = O(Omega^3) or smaller (second-order accuracy;
    a first-order dissipative scheme such as Newmark with gamma > 1/2 has 1 - rho ~ Omega^2).

    Measured: 1 - rho ~ c Omega^4 (log-log slope 4.00 between Omega = 0.01 and 0.1; c = 0.010
    at alpha = -0.1), i.e. an algorithmic damping ratio ~ Omega^3.  Asserted: the slope between
    Omega = 0.01 and 0.1 is >= 3 (it cannot be resolved below 0.01, where 1 - rho < 1e-10
    approaches round-off), and 1 - rho <= Omega^3 over [0.01, 0.3].
    """
    om = np.array([0.01, 0.1])
    loss = 1 - spectral_radius(alpha, om)
    slope = np.log(loss[1] / loss[0]) / np.log(om[1] / om[0])
    assert slope >= 3.0
    grid = np.geomspace(0.01, 0.3, 20)
    assert np.all(1 - spectral_radius(alpha, grid) <= grid**3)


@pytest.mark.parametrize("massless_ballast", [False, True])
def test_energy_conserved_alpha_zero(free_track, massless_ballast):
    """Undamped free vibration with alpha = 0 conserves E = 1/2 v'Mv + 1/2 u'Ku over 100 periods
    of the dominant mode.

    The dominant mode is the one carrying most of the initial strain energy (72.3 Hz, a
    full-track mode); 100 periods = 13 835 steps of 1e-4 s.  The force drops from 100 kN to 0
    over the first step, during which the trapezoidal rule does work, so E is referred to the
    state after step 1.  Required within 0.1 %; the trapezoidal rule conserves this discrete
    energy exactly for a linear undamped system, so we assert 1e-10 (round-off accumulated over
    1.4e4 steps; measured 2e-14) — also with a massless ballast node (the default), where M is
    singular.
    """
    tr, M, K, om, phi = free_track
    q = phi.T @ M @ tr.solve_static(tr.load_vector(X_LOAD, 1.0e5))
    dominant = int(np.argmax(om**2 * q**2))  # modal strain energy 1/2 omega^2 q^2
    period = 2 * np.pi / om[dominant]
    assert 70.0 < 1 / period < 75.0
    if massless_ballast:
        tr = Track(TrackConfig(length_m=18.0, pad_damping_ns_per_m=0.0, ballast_damping_ns_per_m=0.0))
        M, K = tr.M.toarray(), tr.K.toarray()
    u0 = tr.solve_static(tr.load_vector(X_LOAD, 1.0e5))
    n100 = int(round(100 * period / DT))

    def energy(s):
        return 0.5 * s["v"] @ M @ s["v"] + 0.5 * s["u"] @ K @ s["u"]

    e1 = energy(release(tr, 1, 0.0))
    assert e1 > 0.9 * 0.5 * u0 @ K @ u0
    for n in (n100 // 3, n100):
        drift = abs(energy(release(tr, n, 0.0)) / e1 - 1)
        print(f"energy drift after {n} steps ({n * DT / period:.0f} periods): {drift:.1e}")
        assert drift < 1e-10


@pytest.mark.parametrize("alpha", [-0.1, -0.3])
def test_negative_alpha_damps_only_high_frequencies(free_track, alpha):
    """Free vibration over 2000 steps of 1e-4 s, decomposed on the modes of the track.

    Mode amplitude A_i = sqrt(q_i^2 + (qdot_i / omega_i)^2), compared between step 1 and step
    2000, for the modes excited above 1e-6 of the largest (below that round-off blurs them):

    * low modes (Omega <= 0.1, f <= 159 Hz: the full-track family): lose < 0.5 % (measured
      0.15 % at alpha = -0.1, 0.26 % at -0.3);
    * high modes (Omega >= 1.5, f >= 2.4 kHz: the element-scale modes): fall below 1e-6 of
      their initial amplitude (measured ~1e-10: round-off floor);
    * wherever measurable, the decay is the one ``spectral_radius`` predicts:
      |ln(A_i(n)/A_i(1)) - (n - 1) ln rho(Omega_i)| <= 0.15 Omega_i^2 + 1e-6.  For alpha != 0,
      A_i is not the scheme's invariant and oscillates by O(Omega^2) relative (measured
      coefficient <= 0.09);
    * the same run with alpha = 0 keeps every mode's amplitude to 1e-6 (the trapezoidal rule
      conserves A_i exactly): the damping is alpha's, not the track's.
    """
    tr, M, _, om, phi = free_track
    n = 2000
    omega_dt = om * DT

    def amplitude(s):
        return np.hypot(phi.T @ M @ s["u"], (phi.T @ M @ s["v"]) / om)

    a1 = amplitude(release(tr, 1, alpha))
    an = amplitude(release(tr, n, alpha))
    seen = a1 > 1e-6 * a1.max()
    ratio = an / a1
    low = seen & (omega_dt <= 0.1)
    high = seen & (omega_dt >= 1.5)
    assert low.sum() >= 10 and high.sum() >= 10
    assert np.min(ratio[low]) > 0.995
    assert np.max(ratio[high]) < 1e-6
    rho = spectral_radius(alpha, omega_dt)
    measurable = seen & (rho ** (n - 1) > 1e-8)
    dev = np.abs(np.log(ratio) - (n - 1) * np.log(rho))
    assert np.all(dev[measurable] <= 0.15 * omega_dt[measurable] ** 2 + 1e-6)

    a1_0 = amplitude(release(tr, 1, 0.0))
    an_0 = amplitude(release(tr, n, 0.0))
    seen0 = a1_0 > 1e-6 * a1_0.max()
    assert np.max(np.abs(an_0[seen0] / a1_0[seen0] - 1)) < 1e-6
