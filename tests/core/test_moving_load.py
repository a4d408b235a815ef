"""Moving constant force: closed-form steady state, convergence on the paper's track, the ends,
and the two stepping loops held together.

Closed form (Euler-Bernoulli beam on a Winkler foundation): a constant load moving at v along an undamped Euler-Bernoulli beam
on a Winkler foundation has the steady-state peak deflection
w_max / w_static = 1 / sqrt(1 - (v / v_cr)^2), v_cr = (4 k EI / m^2)^(1/4).
"""

from __future__ import annotations

import numpy as np
import pytest

from track_twin.core.integrator import IntegrationConfig
from track_twin.core.passage import ConstantLoads, PassageConfig, run_passage, track_response
from track_twin.core.passage.kernel import kernel_expected
from track_twin.core.track import Track, TrackConfig, static_response

P = 1.0e5  # N

# --------------------------------------------------------------------------------------------
# critical speed
# --------------------------------------------------------------------------------------------

# An "Euler-Bernoulli-like" rail on a dense Winkler foundation with v_cr = 250 m/s.
# v_cr = omega_0 / beta (omega_0 = sqrt(k/m) the cut-off, beta = (k/4EI)^(1/4)); for a given v_cr
# the transient the load's start leaves behind clears in a distance ~ v / Omega_min ~ 1/beta, so
# a short characteristic length (1/beta = 0.5 m) keeps the model short: m = 60.21 kg/m (the 60E1
# mass), k = m (v_cr beta)^2 = 15.05 MN/m^2, EI = k / 4 beta^4 = 0.235 MN m^2.  Shear and rotary
# inertia are removed as in test_track.py (shear area x 1e4, density / 1e4: rho*A unchanged).
VCR, BETA, MASS = 250.0, 2.0, 60.21
K_W = MASS * (VCR * BETA) ** 2
EI_W = K_W / (4 * BETA**4)


def critical_speed_track() -> Track:
    a = 0.05  # m: beta a = 0.1
    return Track(
        TrackConfig(
            length_m=60.0,
            sleeper_spacing_m=a,
            elements_per_bay=1,
            rail_second_moment_m4=EI_W / 210e9,
            rail_area_m2=76.70e-4 * 1e4,
            density_kg_m3=MASS / (76.70e-4 * 1e4),
            shear_coefficient=1.0,
            pad_stiffness_n_per_m=K_W * a,
            pad_damping_ns_per_m=0.0,
            ballast_stiffness_n_per_m=1e6 * K_W * a,
            ballast_damping_ns_per_m=0.0,
            subgrade_stiffness_n_per_m=None,
            sleeper_mass_kg=1e-6,
        )
    )


def omega_min(v: float) -> float:
    """Lowest load-frame frequency at which the beam radiates: min over wavenumbers of
    omega(kappa) - v kappa, omega^2 = (EI kappa^4 + k) / m (> 0 for v < v_cr)."""
    kap = np.linspace(0.0, 20 * BETA, 40001)
    return float(np.min(np.sqrt((EI_W * kap**4 + K_W) / MASS) - v * kap))


@pytest.mark.parametrize("ratio", [0.5, 0.8])
def test_steady_state_follows_critical_speed_law(ratio):
    """Undamped (all dampings 0, alpha = 0) moving 100 kN at v = 0.5 and 0.8 v_cr (125 and 200
    m/s): the deflection under the load in the steady window stays within 2 % (the required
    tolerance) of w_static / sqrt(1 - (v/v_cr)^2).

    The load starts on an undeflected rail and is ramped in with a half cosine over
    T = 20 / Omega_min (8 m at 0.5, 30 m at 0.8): without damping, a load that starts at full
    value leaves a transient that never leaves (measured -7/+7 % at 0.5 and -14/+15 % at 0.8
    over 20-50 m with ``run_passage``; part of it travels with the load at its group
    velocity), whereas a ramp whose spectrum lies below Omega_min radiates almost nothing
    (amplitude ~ 1/(Omega_min T)).
    Window: 5 m after the ramp to 5 m before the end.  Measured in it: 0.997-1.003 (0.5) and
    0.996-1.004 (0.8) of the law; unchanged (to 1e-4) with dt halved or the supports halved, so
    the residue is the ramp's.  dt = 5e-5 s (the load moves 0.5-1 cm = a/10-a/5 per step; the
    steady deflection's time scale 1/(beta v sqrt(1-r^2)) is >= 80 steps).  w_static: the same
    model's static deflection (which is Zimmermann's to 1e-6).
    """
    track = critical_speed_track()
    v = ratio * VCR
    dt = 5e-5
    x0, x_end = 5.0, 55.0
    ramp_s = 20.0 / omega_min(v)
    n = int(round((x_end - x0) / (v * dt)))
    t = np.arange(n + 1) * dt
    x = (x0 + v * t)[:, None]
    force = (P * 0.5 * (1 - np.cos(np.pi * np.clip(t / ramp_s, 0.0, 1.0))))[:, None]
    res = track_response(track, x, force, integration=IntegrationConfig(dt_s=dt, alpha=0.0))
    assert res.success
    w_static = static_response(track, 30.0, P).deflection_under_loads_m[0]
    w_zimmermann = P * BETA / (2 * K_W)
    assert w_static == pytest.approx(w_zimmermann, rel=1e-4)
    window = (x[:, 0] >= x0 + v * ramp_s + 5.0) & (x[:, 0] <= x_end - 5.0)
    assert window.sum() > 1000
    amp = res.rail_deflection_under_wheel_m[window, 0] / w_static * np.sqrt(1 - ratio**2)
    print(f"v/v_cr = {ratio}: w / (w_static / sqrt(1 - r^2)) in [{amp.min():.4f}, {amp.max():.4f}]")
    assert amp.max() < 1.02 and amp.min() > 0.98


# --------------------------------------------------------------------------------------------
# the paper's track
# --------------------------------------------------------------------------------------------


def _paper_passage(elements_per_bay=4, dt=1e-4, boundary="free", backend="auto"):
    track = Track(TrackConfig(elements_per_bay=elements_per_bay, boundary=boundary))
    return run_passage(
        track,
        ConstantLoads(P),
        passage=PassageConfig(speed_m_s=100.0, start_x_m=10.0, end_x_m=80.0),
        integration=IntegrationConfig(dt_s=dt),
        backend=backend,
    )


def test_convergence_paper_track_360kmh():
    """Table 3 track, 100 kN at 100 m/s from 10 to 80 m, HHT alpha = -0.1: halving dt
    (1e-4 -> 5e-5 s) and doubling the elements per bay (4 -> 8) each change the maximum
    sleeper deflection by < 0.5 % (the required criterion), both for the maximum over all
    sleepers (which the start transient sets, see test_sleeper_envelope_uniform_in_window)
    and for the maximum over the steady part 45-75 m.

    Measured: max over all 1.00030 mm, dt/2 -6.2e-5, 8 elements/bay +2.1e-5; max over 45-75 m
    0.90069 mm, dt/2 -1.8e-5, 8 elements/bay +5.2e-5.
    """
    base = _paper_passage()
    x = base.sleeper_x_m
    steady = (x >= 45.0) & (x <= 75.0)
    for res in (_paper_passage(dt=5e-5), _paper_passage(elements_per_bay=8)):
        assert res.success
        for sel in (slice(None), steady):
            d0 = np.max(base.sleeper_deflection_max_m[sel])
            d1 = np.max(res.sleeper_deflection_max_m[sel])
            print(f"max d {d0 * 1e3:.5f} -> {d1 * 1e3:.5f} mm ({d1 / d0 - 1:+.1e})")
            assert abs(d1 / d0 - 1) < 5e-3


def _ramped_passage(boundary, ramp_m=10.0, x0=10.0, x1=80.0, v=100.0, dt=1e-4):
    """The paper's passage with the 100 kN force ramped in (half cosine over ``ramp_m``)."""
    n = int(round((x1 - x0) / (v * dt)))
    x = (x0 + v * dt * np.arange(n + 1))[:, None]
    s = np.clip((x[:, 0] - x0) / ramp_m, 0.0, 1.0)
    f = (P * 0.5 * (1 - np.cos(np.pi * s)))[:, None]
    return track_response(
        Track(TrackConfig(boundary=boundary)), x, f, integration=IntegrationConfig(dt_s=dt)
    )


def _window_d(boundary, margin):
    """d over the analysed 70 m of the paper's moving-force passage, on a model with
    ``margin`` metres of track before and after it."""
    length = round((70.0 + 2 * margin) / 0.6) * 0.6  # a whole number of bays
    track = Track(TrackConfig(length_m=length, boundary=boundary))
    res = run_passage(
        track, ConstantLoads(P),
        passage=PassageConfig(speed_m_s=100.0, start_x_m=margin, end_x_m=70.0 + margin,
                              monitor_x_m=()),
        integration=IntegrationConfig(dt_s=1e-4),
    )
    x = res.sleeper_x_m - margin
    return res.sleeper_deflection_max_m[(x >= 0.0) & (x <= 70.0)]


def test_boundary_conditions_do_not_reach_the_window_moving_force():
    """How far the ends reach into the analysed section, for the paper's moving-force passage
    (100 kN, 360 km/h, the track in its steady moving state from t = 0).

    In the steady state the load trails a wake of waves (the sleeper-passing excitation, 167 Hz,
    is above the track's 75 Hz cut-on) that reaches the ends and comes back.  With the paper's
    10 m margins the three end conditions change d in the section by < 0.1 % of its peak
    (measured 8e-4, i.e. < 0.3 % in the Guérin rate d^2.51); with 30 m margins by < 5e-5
    (measured 2.8e-5): the margin is the boundary treatment, and it is a parameter
    (``track.length_m``, ``passage.start_x_m``/``end_x_m``).  The 1e-3 bound is the measured
    value with 25 % headroom; a start-up transient (a start from rest at full load, 4.2e-3)
    or a wrong margin fails it.
    """
    for margin, bound in ((10.0, 1e-3), (30.0, 5e-5)):
        d0 = _window_d("free", margin)
        for bc in ("pinned", "clamped"):
            rel = np.max(np.abs(_window_d(bc, margin) - d0)) / np.max(d0)
            print(f"{margin:g} m margins, {bc} vs free: max |delta d| / max d = {rel:.1e}")
            assert rel <= bound


def test_boundary_conditions_moving_force_smooth_start():
    """As above with the force ramped in over 10 m (``track_response``): the three ends agree
    to 1e-4 over 10-80 m (measured 1.9e-5 pinned, 8.4e-6 clamped): the 10 m margin of the
    paper's model keeps the ends away once the start is smooth."""
    ref = _ramped_passage("free")
    window = (ref.sleeper_x_m >= 10.0) & (ref.sleeper_x_m <= 80.0)
    d0 = ref.sleeper_deflection_max_m
    for bc in ("pinned", "clamped"):
        d = _ramped_passage(bc).sleeper_deflection_max_m
        assert np.max(np.abs(d - d0)[window]) <= 1e-4 * np.max(d0)


def test_sleeper_envelope_uniform_in_window():
    """The Guérin d of the paper's moving-force passage is the same at every sleeper of the
    window 13-77 m (3 m = 3.6/beta inside the start and end of the load's run), to 1 %: the
    track is bay-periodic and the load constant, so in the steady state every sleeper sees the
    same passage (the time step samples the load's position every 1 cm; the smooth-start run
    below varies by 0.08 %).

    Currently FAILS (spread 6.7 %): d = 1.0003 mm at 10.8 m, 0.874-0.933 mm over 13-20 m,
    ringing until ~50 m, around a steady 0.8995 mm — the start-up transient of a force that
    starts at full value and speed on a rail at rest.  It puts an 11 % (d^2.51: +30 % Guérin
    settlement rate) hump at the start of every section, which the settlement loop would grow
    into an artificial defect.
    """
    res = _paper_passage()
    x, d = res.sleeper_x_m, res.sleeper_deflection_max_m
    window = (x >= 13.0) & (x <= 77.0)
    spread = d[window].max() / d[window].min() - 1
    print(f"d over 13-77 m: {d[window].min() * 1e3:.4f}-{d[window].max() * 1e3:.4f} mm ({spread:.1%})")
    assert spread < 0.01


def test_sleeper_envelope_uniform_smooth_start():
    """With the force ramped in over 10 m, d over 23-77 m is uniform to 0.5 % (measured 0.08 %)
    and its value, 0.8995 mm, is 1.065 x the static d under a load over a sleeper (0.8443 mm)."""
    res = _ramped_passage("free")
    x, d = res.sleeper_x_m, res.sleeper_deflection_max_m
    window = (x >= 23.0) & (x <= 77.0)
    assert d[window].max() / d[window].min() - 1 < 5e-3
    d_static = static_response(Track(TrackConfig()), 45.0, P).sleeper_deflection_m.max()
    assert 1.03 < np.median(d[window]) / d_static < 1.10


# --------------------------------------------------------------------------------------------
# the two stepping loops, and track_response == run_passage
# --------------------------------------------------------------------------------------------


def _short_passage(backend):
    track = Track(TrackConfig(length_m=30.0))
    return run_passage(
        track,
        ConstantLoads([P, 0.8 * P], [0.0, -2.5]),
        passage=PassageConfig(speed_m_s=100.0, start_x_m=10.0, end_x_m=16.0, monitor_x_m=(12.0, 13.0)),
        integration=IntegrationConfig(dt_s=1e-4),
        backend=backend,
    )


FIELDS = (
    "sleeper_deflection_max_m",
    "sleeper_deflection_min_m",
    "ballast_compression_max_m",
    "rail_seat_load_max_n",
    "rail_seat_load_min_n",
    "rail_deflection_max_m",
    "rail_deflection_min_m",
    "monitor_deflection_m",
    "rail_deflection_under_wheel_m",
    "contact_force_n",
)


@pytest.mark.skipif(not kernel_expected(), reason="TRACK_TWIN_NO_KERNEL=1: numpy loop only")
def test_c_kernel_matches_numpy_reference():
    """Two moving forces (100 and 80 kN, 2.5 m apart), 350 steps on a 30 m Table 3 track: the
    C kernel and the numpy loop agree to 1e-12 of each output's largest value (measured
    <= 1e-14), and in the final u and v; the final acceleration to 1e-10 (measured 3e-12): it
    is u's increment divided by beta dt^2 ~ 3e-9 s^2, so the different factorisations'
    round-off is amplified there."""
    c, n = _short_passage("c"), _short_passage("numpy")
    assert c.backend == "c" and n.backend == "numpy" and c.steps == n.steps == 350
    for name in FIELDS:
        a, b = getattr(c, name), getattr(n, name)
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)), name
    for key, tol in (("u", 1e-12), ("v", 1e-12), ("a", 1e-10)):
        a, b = c.final_state[key], n.final_state[key]
        assert np.max(np.abs(a - b)) <= tol * np.max(np.abs(b)), key


@pytest.mark.parametrize("backend", ["auto", "numpy"])
def test_track_response_of_constant_forces_equals_run_passage(backend):
    """``track_response`` given the moving forces' positions and constant values reproduces
    ``run_passage(ConstantLoads)`` (same loop, same start from static equilibrium): every
    output to 1e-14 relative (measured: identical)."""
    ref = _short_passage(backend)
    res = track_response(
        Track(TrackConfig(length_m=30.0)),
        ref.wheel_x_m,
        ref.contact_force_n,
        integration=IntegrationConfig(dt_s=1e-4),
        monitor_x_m=(12.0, 13.0),
        backend=backend,
    )
    for name in FIELDS:
        a, b = getattr(res, name), getattr(ref, name)
        assert a.shape == b.shape and np.max(np.abs(a - b)) <= 1e-14 * np.max(np.abs(b)), name
