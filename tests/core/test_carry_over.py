"""Carry-over of settlement to the rail line: paper, bending and voids against independent
references (a direct-stiffness beam on discrete supports, a bounded least-squares LCP solve).

The reference beam: Timoshenko elements between sleepers with the exact static stiffness of
the shear-deformable beam; pad, ballast and subgrade in series at each sleeper.  The track
model's elements (four per bay, interdependent interpolation) are exact for nodal loads too,
so both give the same nodal statics up to round-off: tolerance 1e-8 of the settlement.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from track_twin.core import carry_over as co
from track_twin.core.passage import ConstantLoads, PassageConfig, kernel_available, run_passage
from track_twin.core.passage.numpy_loop import run_numpy
from track_twin.core.passage.problem import prepare
from track_twin.core.passage.voids import run_numpy_voids
from track_twin.core.integrator import IntegrationConfig
from track_twin.core.track import Track

J = 75  # the settled sleeper, at 45 m


@pytest.fixture(scope="module")
def track():
    return Track()


def beam_on_supports(track: Track, support_on: np.ndarray) -> np.ndarray:
    """Stiffness (2 DOFs per sleeper: w, θ) of the rail on series springs at ``support_on``."""
    cfg = track.config
    L = cfg.sleeper_spacing_m
    EI = cfg.youngs_modulus_pa * cfg.second_moment_m4
    kGA = cfg.shear_coefficient * cfg.shear_modulus_pa * cfg.area_m2
    phi = 12 * EI / (kGA * L * L)
    ke = EI / ((1 + phi) * L**3) * np.array([
        [12, 6 * L, -12, 6 * L],
        [6 * L, (4 + phi) * L * L, -6 * L, (2 - phi) * L * L],
        [-12, -6 * L, 12, -6 * L],
        [6 * L, (2 - phi) * L * L, -6 * L, (4 + phi) * L * L],
    ])
    ns = track.sleeper_x_m.size
    K = np.zeros((2 * ns, 2 * ns))
    for e in range(ns - 1):
        d = slice(2 * e, 2 * e + 4)
        K[d, d] += ke
    ks = cfg.support_stiffness_n_per_m
    K[0::2, 0::2] += np.diag(ks * support_on)
    return K


def test_uniform_and_long_wave_settlement_paper_equals_bending(track):
    """A settlement smooth on the characteristic length: paper and bending agree within the
    bound the beam theory gives.  For τ = τ0 (1 + sin kx) the bending rail line is
    τ0 (1 + H sin kx), H = 1/(1 + EI k⁴ a/k_s) (Winkler beam under a moving ground,
    EI k⁴ a / k_s = 2.4e-4 at 30 m), and the paper's linear interpolation errs by at most
    a² k² τ0 / 8 (2.0e-3 τ0): |bending - paper| <= τ0 (2.4e-4 + 2.0e-3) + discreteness."""
    x = np.linspace(0.0, 90.0, 901)
    xs = track.sleeper_x_m
    t0 = 1e-3
    np.testing.assert_allclose(co.paper_rail_line(track, np.full(xs.size, 2e-3), x), 2e-3, rtol=1e-15)
    for lam in (30.0, 15.0):
        k = 2 * np.pi / lam
        tau = t0 * (1 + np.sin(k * xs))
        cfg = track.config
        beam = cfg.youngs_modulus_pa * cfg.second_moment_m4 * k**4 * cfg.sleeper_spacing_m / cfg.support_stiffness_n_per_m
        interp = cfg.sleeper_spacing_m**2 * k**2 / 8
        bound = t0 * (beam + interp) * 1.05  # 5 %: the discrete supports vs the Winkler bed
        inner = (x > 15) & (x < 75)  # away from the free rail ends
        diff = track.settled_rail_deflection(tau, x) - co.paper_rail_line(track, tau, x)
        assert np.max(np.abs(diff[inner])) < bound
        # and the bound is not loose by orders: the difference is of the beam's size
        assert np.max(np.abs(diff[inner])) > 0.1 * t0 * beam


def test_one_settled_sleeper_bending_is_the_beam_on_supports_paper_is_not(track):
    """One sleeper settled by τ0: bending gives the beam-on-supports solution with that
    support's ground moved (direct stiffness reference, 1e-8 τ0); paper gives τ0 at the
    sleeper and 0 at its neighbours, so the two differ by τ0 (1 - k_s G_jj) at the sleeper."""
    ns = track.sleeper_x_m.size
    tau = np.zeros(ns)
    t0 = 1e-3
    tau[J] = t0
    K = beam_on_supports(track, np.ones(ns))
    f = np.zeros(2 * ns)
    f[2 * J] = track.config.support_stiffness_n_per_m * t0
    w_ref = np.linalg.solve(K, f)[0::2]
    w_bend = track.settled_rail_deflection(tau, track.sleeper_x_m)
    np.testing.assert_allclose(w_bend, w_ref, atol=1e-8 * t0)
    w_paper = co.paper_rail_line(track, tau, track.sleeper_x_m)
    assert w_paper[J] == t0 and w_paper[J - 1] == w_paper[J + 1] == 0.0
    # the rail bridges the sleeper: it follows 37.5 % of τ0 and spreads the rest
    assert 0.3 < w_ref[J] / t0 < 0.45
    np.testing.assert_allclose((w_paper - w_bend)[J], t0 - w_ref[J], atol=1e-8 * t0)


def lcp_reference(track: Track, tau: np.ndarray) -> np.ndarray:
    """The rest state by another method: the contact LCP as a bounded least-squares problem.

    Energy ½uᵀK'u - f_gᵀu + ½k_b Σ max(b_jᵀu - τ_j, 0)² with max(s, 0)² = min_{q>=0} (s+q)²;
    eliminating u (K u = f_g + k_b B p, p = τ - q) leaves min ½pᵀHp - cᵀp subject to p <= τ,
    H = k_b I - k_b² BᵀK⁻¹B, c = k_b BᵀK⁻¹f_g, a bounded QP solved with scipy's L-BFGS-B."""
    kb = track.config.ballast_stiffness_n_per_m
    ns = tau.size
    B = np.zeros((track.n_dof, ns))
    B[track.sleeper_dof, np.arange(ns)] = 1.0
    ok = track.ballast_dof >= 0
    B[track.ballast_dof[ok], np.arange(ns)[ok]] = -1.0
    fg = co.self_weight_load(track)
    KiB = track.solve_static(B)
    H = kb * np.eye(ns) - kb * kb * (B.T @ KiB)
    c = kb * (B.T @ track.solve_static(fg))
    # H is only semi-definite (the rail and sleepers float without their ballast springs), so
    # the bounded QP is solved as such, in mm and kN, with exact gradient: L-BFGS-B.
    s_p, s_f = 1e-3, 1e3
    Hs, cs = H * s_p * s_p / (s_f * s_p), c * s_p / (s_f * s_p)

    def fun(z):
        Hz = Hs @ z
        return 0.5 * z @ Hz - cs @ z, Hz - cs

    sol = minimize(fun, tau / s_p, jac=True, method="L-BFGS-B",
                   bounds=[(None, t / s_p) for t in tau],
                   options={"ftol": 0.0, "gtol": 1e-13, "maxiter": 100_000, "maxcor": 50})
    p = sol.x * s_p
    return track.solve_static(fg + kb * (B @ p))


def test_void_rest_state_matches_the_lcp_reference(track):
    """Rest on a settled surface (one deep sleeper, one random field): the active-set rest
    state equals the bounded-QP solution of the same LCP (within 1e-10 m, measured 3e-12 m: L-BFGS-B's
    accuracy with a gradient tolerance of 1e-13 on this conditioning)."""
    ns = track.sleeper_x_m.size
    rng = np.random.default_rng(3)
    fields = [np.zeros(ns), np.zeros(ns), 1e-3 * rng.random(ns)]
    fields[1][J] = 1.2e-3
    for tau in fields:
        rest = co.void_rest_state(track, tau)
        u_ref = lcp_reference(track, tau)
        scale = max(np.max(tau), 1e-4)
        np.testing.assert_allclose(rest.u_m, u_ref, atol=1e-10)
        assert np.all(rest.ballast_force_n >= 0)
    # the random field leaves many sleepers hanging; the single one hangs alone
    assert np.sum(~co.void_rest_state(track, fields[2]).closed) > 10
    assert np.flatnonzero(~co.void_rest_state(track, fields[1]).closed).tolist() == [J]


def test_hanging_sleeper_static_under_the_wheel_and_neighbour_seat_loads(track):
    """A sleeper settled by more than its static deflection under the wheel hangs at rest and
    its void closes under the wheel; the rail-seat loads (pad forces) are those of the beam on
    supports with that support acting only beyond the void (direct stiffness reference,
    1e-8 relative), and the neighbours carry more than on a sound track."""
    ns = track.sleeper_x_m.size
    P = 83.385e3
    f = track.load_vector(np.array([track.sleeper_x_m[J]]), np.array([P]))
    sound = track.rail_seat_load(track.solve_static(f))
    d_static = track.sleeper_displacement(track.solve_static(f))[J]
    for tau_j, closes in ((d_static * 1.3, True), (5e-3, False)):
        tau = np.zeros(ns)
        tau[J] = tau_j
        rest = co.void_rest_state(track, tau)
        g = rest.void_m
        assert g[J] > d_static and np.flatnonzero(g > 0).tolist() == [J]
        u, closed, _ = co.static_with_voids(track, g, f, unilateral=g > 0)
        assert closed[J] == closes
        seat = track.rail_seat_load(u)
        # reference: the support acts with k_s (w - g) when closed, not at all when open
        K = beam_on_supports(track, np.where(np.arange(ns) == J, float(closes), 1.0))
        fr = np.zeros(2 * ns)
        fr[2 * J] = P + (track.config.support_stiffness_n_per_m * g[J] if closes else 0.0)
        w = np.linalg.solve(K, fr)[0::2]
        ks = track.config.support_stiffness_n_per_m
        ref = ks * w
        ref[J] = ks * (w[J] - g[J]) if closes else 0.0
        np.testing.assert_allclose(seat, ref, atol=1e-8 * P)
        rise = seat[J + 1] - sound[J + 1]
        assert rise > 0.1 * sound[J + 1]
        if not closes:
            # with the sleeper gone, its neighbours carry most of the load the sleeper carried
            assert rise > 0.3 * sound[J]


def test_void_free_voids_passage_is_todays_passage(track):
    """Zero voids: run_passage takes today's path bit for bit; and the voids loop itself, run
    without voids, equals the numpy loop to 1e-14 (it is the same algebra)."""
    veh = ConstantLoads(np.array([1.0e5]))
    cfg = PassageConfig(start_x_m=40.0, end_x_m=44.0, run_in_m=0.0)
    a = run_passage(track, veh, passage=cfg)
    b = run_passage(track, veh, passage=cfg, void_m=np.zeros(track.sleeper_x_m.size))
    assert b.backend == a.backend and b.void_m is None
    for name in ("sleeper_deflection_max_m", "rail_seat_load_max_n", "rail_deflection_max_m"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    integ = IntegrationConfig()
    wx = 40.0 + np.arange(400)[:, None] * 100.0 * integ.dt_s
    Pn = prepare(track, veh, wx, np.zeros_like(wx), np.full_like(wx, 1e5), integ, 0.0, ())
    ref = run_numpy(Pn)
    got = run_numpy_voids(Pn, np.zeros(track.sleeper_x_m.size))
    for key in ("d_max", "rs_max", "w_max"):
        np.testing.assert_allclose(got[key], ref[key], rtol=1e-14, atol=1e-14 * np.max(np.abs(ref[key])))


@pytest.mark.slow
def test_quasi_static_passage_over_a_hanging_sleeper_matches_the_static_solution(track):
    """A 2 m/s moving force over a hanging sleeper: the void is open at rest and while the
    load is far, closes under it, and the envelopes of d and rail-seat load match the static
    solutions with the load at each position (within 1 %: the dynamic part at 2 m/s, a bay in
    0.3 s against the track's ~50 Hz, is below (3/50)² ~ 0.4 %)."""
    ns = track.sleeper_x_m.size
    P = 83.385e3
    f = track.load_vector(np.array([track.sleeper_x_m[J]]), np.array([P]))
    d_static = track.sleeper_displacement(track.solve_static(f))[J]
    tau = np.zeros(ns)
    tau[J] = 1.3 * d_static
    g = co.void_rest_state(track, tau).void_m
    speed, dt = 2.0, 2e-3
    res = run_passage(track, ConstantLoads(np.array([P])),
                      passage=PassageConfig(speed_m_s=speed, start_x_m=42.0, end_x_m=48.0,
                                            run_in_m=0.0, lead_in_m=0.0),
                      integration=IntegrationConfig(dt_s=dt), void_m=g)
    assert res.backend == ("c-voids" if kernel_available() else "numpy-voids") and res.success
    assert 0 < res.support_open_steps[J] < res.steps  # open at rest, closed under the load
    d_env = np.full(ns, -np.inf)
    rs_env = np.full(ns, -np.inf)
    for x in res.wheel_x_m[::10, 0]:
        u, _, _ = co.static_with_voids(track, g, track.load_vector(np.array([x]), np.array([P])),
                                       unilateral=g > 0)
        d_env = np.maximum(d_env, track.sleeper_displacement(u))
        rs_env = np.maximum(rs_env, track.rail_seat_load(u))
    near = slice(J - 3, J + 4)
    np.testing.assert_allclose(res.sleeper_deflection_max_m[near], d_env[near], rtol=0.01)
    np.testing.assert_allclose(res.rail_seat_load_max_n[near], rs_env[near], rtol=0.01)
    # the law's d is the compression beyond the void
    assert res.support_compression_max_m[J] == pytest.approx(res.sleeper_deflection_max_m[J] - g[J])
