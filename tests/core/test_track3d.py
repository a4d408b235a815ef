"""The two-rail track against closed forms and against its own full (undecoupled) assembly.

Tolerances: the decoupling is exact algebra, so the decoupled solution and the full assembly
agree to round-off of sparse direct solves on ~3 000 DOFs (1e-10 relative to the peak); the
modal closed forms likewise (dense generalised eigenproblem, 1e-8 relative).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from track_twin.core.errors import ConfigError
from track_twin.core.track import Track, TrackConfig, static_response
from track_twin.core.track3d import Track3D, static_response_3d

X0 = 45.1  # inside a bay: the load's own element's local flexibility counts
F = 83.4e3


@pytest.fixture(scope="module")
def t3():
    return Track3D(TrackConfig())


def _full_static(t3, x, forces, rails):
    full = t3.full
    u = full.solve_static(full.load_vector(x, forces, rails))
    w = np.stack([u[full.rail_w[r]] for r in (0, 1)])
    return u, w


def test_symmetric_load_is_the_2d_deflection(t3):
    r2 = static_response(Track(TrackConfig()), X0, F)
    r3 = static_response_3d(t3, [X0, X0], [F, F], [0, 1])
    peak = np.max(r2.rail_deflection_m)
    for rail in (0, 1):
        assert np.max(np.abs(r3.rail_deflection_m[rail] - r2.rail_deflection_m)) < 1e-10 * peak
        assert np.max(np.abs(r3.seat_displacement_m[rail] - r2.sleeper_deflection_m)) < 1e-10 * peak
    assert np.max(np.abs(r3.sleeper_roll_rad)) < 1e-14
    assert np.allclose(r3.deflection_under_loads_m, r2.deflection_under_loads_m[0], rtol=1e-10, atol=0)
    # the full assembly, without the decoupling
    u, w = _full_static(t3, [X0, X0], [F, F], [0, 1])
    for rail in (0, 1):
        assert np.max(np.abs(w[rail] - r2.rail_deflection_m)) < 1e-10 * peak
    assert np.max(np.abs(u[t3.full.z_dof] - r2.sleeper_deflection_m)) < 1e-10 * peak


def test_antisymmetric_load_closed_form(t3):
    """F down on the left, F up on the right: statics does not see the sleeper's inertia, and
    each seat has its own pad-ballast-subgrade chain, so the closed form is the 2D deflection
    with opposite signs, no bounce, and roll = 2 d / s."""
    r2 = static_response(Track(TrackConfig()), X0, F)
    r3 = static_response_3d(t3, [X0, X0], [F, -F], [0, 1])
    peak = np.max(r2.rail_deflection_m)
    assert np.max(np.abs(r3.rail_deflection_m[0] - r2.rail_deflection_m)) < 1e-10 * peak
    assert np.max(np.abs(r3.rail_deflection_m[1] + r2.rail_deflection_m)) < 1e-10 * peak
    assert np.max(np.abs(r3.sleeper_bounce_m)) < 1e-12 * peak
    roll = 2 * r2.sleeper_deflection_m / t3.rail_spacing_m
    assert np.max(np.abs(r3.sleeper_roll_rad - roll)) < 1e-10 * np.max(roll)
    u, w = _full_static(t3, [X0, X0], [F, -F], [0, 1])
    assert np.max(np.abs(u[t3.full.phi_dof] - roll)) < 1e-10 * np.max(roll)
    assert np.max(np.abs(w[1] + r2.rail_deflection_m)) < 1e-10 * peak


def test_one_rail_is_half_the_sum(t3):
    """One rail loaded = (symmetric + antisymmetric)/2; statically the other rail stays put
    (each seat's chain is its own), the sleeper rolls by d/s and bounces by d/2."""
    sym = static_response_3d(t3, [X0, X0], [F, F], [0, 1])
    anti = static_response_3d(t3, [X0, X0], [F, -F], [0, 1])
    one = static_response_3d(t3, X0, F, 0)
    peak = np.max(sym.rail_deflection_m)
    half = 0.5 * (sym.rail_deflection_m + anti.rail_deflection_m)
    assert np.max(np.abs(one.rail_deflection_m - half)) < 1e-12 * peak
    assert np.max(np.abs(one.rail_deflection_m[1])) < 1e-12 * peak
    assert np.allclose(one.sleeper_bounce_m, 0.5 * sym.sleeper_bounce_m, rtol=0, atol=1e-12 * peak)
    u, w = _full_static(t3, X0, F, 0)
    assert np.max(np.abs(w - one.rail_deflection_m)) < 1e-10 * peak


def test_right_rail_load_mirrors_left(t3):
    left = static_response_3d(t3, X0, F, 0)
    right = static_response_3d(t3, X0, F, 1)
    assert np.allclose(left.rail_deflection_m[0], right.rail_deflection_m[1], rtol=0, atol=1e-15)
    assert np.allclose(left.sleeper_roll_rad, -right.sleeper_roll_rad, rtol=0, atol=1e-15)


def test_sleeper_mass_and_roll_inertia(t3):
    cfg = TrackConfig()
    assert t3.sleeper_mass_kg == 2 * cfg.sleeper_mass_kg
    assert t3.sleeper_roll_inertia_kg_m2 == pytest.approx(320.0 * 2.6**2 / 12)
    assert t3.antisymmetric_sleeper_mass_kg == pytest.approx(2 * 320.0 * 2.6**2 / 12 / 1.5**2)
    assert t3.antisymmetric.config.sleeper_mass_kg == t3.antisymmetric_sleeper_mass_kg


def _eig(M, K):
    w = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)
    return np.sqrt(np.abs(w))


def test_modes_are_those_of_the_two_decoupled_tracks():
    """Eigenfrequencies of the full two-rail track (10 bays, massive ballast nodes so M is
    definite) = the union of the symmetric and antisymmetric 2D tracks'."""
    cfg = TrackConfig(length_m=6.0, elements_per_bay=2, ballast_mass_kg=50.0)
    t3 = Track3D(cfg, sleeper_roll_inertia_kg_m2=150.0)  # not the two-point-mass value
    full = _eig(t3.full.M, t3.full.K)
    both = np.sort(np.concatenate([_eig(t3.symmetric.M, t3.symmetric.K),
                                   _eig(t3.antisymmetric.M, t3.antisymmetric.K)]))
    assert full.shape == both.shape
    assert np.allclose(full, both, rtol=1e-8, atol=1e-6)
    # and they differ from the symmetric track's alone: the roll inertia counts
    assert not np.allclose(_eig(t3.symmetric.M, t3.symmetric.K), _eig(t3.antisymmetric.M, t3.antisymmetric.K), rtol=1e-3)


def test_sleeper_bounce_and_roll_closed_form_rigid_rail():
    """Rails pinned at the end sleepers of a two-bay track (rigid-rail limit at those seats):
    each end sleeper bounces at sqrt(2 k / M_s) and rolls at sqrt(s^2 k / (2 I_s)), k = k_p + the
    ballast-subgrade series stiffness of one seat."""
    cfg = TrackConfig(length_m=1.2, elements_per_bay=1, boundary="pinned", ballast_mass_kg=1e-3)
    t3 = Track3D(cfg)
    kbc = 1 / (1 / cfg.ballast_stiffness_n_per_m + 1 / cfg.subgrade_stiffness_n_per_m)
    k = cfg.pad_stiffness_n_per_m + kbc
    wb = np.sqrt(2 * k / t3.sleeper_mass_kg)
    wr = np.sqrt(t3.rail_spacing_m**2 * k / (2 * t3.sleeper_roll_inertia_kg_m2))
    w = _eig(t3.full.M, t3.full.K)
    # the tiny ballast-node mass shifts the sleeper modes by ~m_b/M_s (k_b/(k_b+k_c))^2 ~ 1e-6
    for target in (wb, wr):
        assert np.min(np.abs(w - target)) / target < 1e-5
    assert np.sum(np.abs(w - wb) / wb < 1e-5) == 2  # the two end sleepers (not the middle one)


def test_bad_geometry_is_refused():
    with pytest.raises(ConfigError, match="sleeper length"):
        Track3D(TrackConfig(), sleeper_length_m=1.0)
    with pytest.raises(ConfigError, match="roll inertia"):
        Track3D(TrackConfig(), sleeper_roll_inertia_kg_m2=-1.0)
