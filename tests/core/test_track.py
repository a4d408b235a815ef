"""Track model against references nobody here wrote.

* the Timoshenko element against the closed-form matrices (Przemieniecki 1968; Friedman &
  Kosmatka 1993) and against the exact static and modal solutions of Timoshenko beams;
* the static response against Zimmermann's beam on a Winkler foundation in the
  limit of dense supports, with the paper's discrete Table 3 track reported beside it;
* the receptance of the Table 3 track: pinned-pinned resonance (the 1030-1060 Hz derived for a Timoshenko rail on 0.60 m bays),
  the anti-resonance above a sleeper, the full-track resonance;
* the ends do not reach the analysed section (static loads; the moving force is in
  ``test_moving_load.py``);
* bad input fails with one line naming the problem.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from track_twin.scenario.config import load_config
from track_twin.core.errors import ConfigError, InputError, TrackTwinError
from track_twin.core.track import (
    Track,
    TrackConfig,
    receptance,
    static_response,
    timoshenko_element_matrices,
    timoshenko_shape,
)

# 60E1 steel rail (EN 13674-1), the defaults of TrackConfig
E, NU, RHO = 210e9, 0.3, 7850.0
G = E / (2 * (1 + NU))
A_RAIL, I_RAIL = 76.70e-4, 3038e-8
EI = E * I_RAIL
P = 1.0e5  # N, the reference 100 kN

# "Stiff shear": TrackConfig caps shear_coefficient at 1, and kappa = 1 still leaves 2.2 % of
# shear deflection on the Table 3 foundation (measured, see test_kappa_one_is_not_stiff_enough).
# The Euler-Bernoulli limit is reached instead with a 1e4 times larger shear area and the
# density divided by 1e4, so that rho*A (the rail mass) is unchanged and rho*I (rotary inertia)
# vanishes: both Timoshenko corrections then drop by 1e4.
SHEAR_STIFF = 1.0e4


def winkler_track(spacing_m: float, k_n_per_m2: float, *, length_m: float = 60.0, **kw) -> Track:
    """A Timoshenko rail on dense supports that reproduce a Winkler foundation of modulus k.

    Pad stiffness k*a per sleeper; ballast 1e6 times stiffer (the sleeper is effectively
    grounded), rigid subgrade, a sleeper mass of 1 mg (only matters dynamically), shear made
    stiff as explained at ``SHEAR_STIFF``.
    """
    args = dict(
        length_m=length_m,
        sleeper_spacing_m=spacing_m,
        elements_per_bay=1,
        pad_stiffness_n_per_m=k_n_per_m2 * spacing_m,
        ballast_stiffness_n_per_m=1e6 * k_n_per_m2 * spacing_m,
        subgrade_stiffness_n_per_m=None,
        sleeper_mass_kg=1e-6,
        shear_coefficient=1.0,
        rail_area_m2=A_RAIL * SHEAR_STIFF,
        density_kg_m3=RHO / SHEAR_STIFF,
    )
    args.update(kw)
    return Track(TrackConfig(**args))


def zimmermann(x_m, k_n_per_m2, ei=EI, load=P):
    """w(x) = P beta / 2k exp(-beta|x|)(cos beta|x| + sin beta|x|), beta = (k / 4EI)^(1/4)."""
    beta = (k_n_per_m2 / (4 * ei)) ** 0.25
    bx = beta * np.abs(np.asarray(x_m, dtype=float))
    return load * beta / (2 * k_n_per_m2) * np.exp(-bx) * (np.cos(bx) + np.sin(bx)), beta


#: Winkler modulus of the Table 3 supports: pad, ballast, subgrade in series over 0.60 m.
K_TABLE3 = TrackConfig().support_stiffness_n_per_m / 0.60


def bending_moment_at_node(track: Track, u: np.ndarray, node: int) -> float:
    """Sagging moment M = -EI dtheta/dx (N m) at a rail node, from the element on its left.

    The rotation is quadratic in the element, so the three-point backward difference in xi is
    exact; between supports the interdependent element is exact, so this is the discrete
    model's moment, not an approximation of it.
    """
    cfg = track.config
    e = node - 1
    dofs = track.element_dofs[e]
    ue = np.where(dofs >= 0, u[np.maximum(dofs, 0)], 0.0)
    _, nt = timoshenko_shape(np.array([1.0, 0.75, 0.5]), track.element_length_m, track.phi)
    th = nt @ ue
    dth_dxi = (3 * th[0] - 4 * th[1] + th[2]) / (2 * 0.25)
    return -cfg.youngs_modulus_pa * cfg.second_moment_m4 * dth_dxi / track.element_length_m


# --------------------------------------------------------------------------------------------
# element
# --------------------------------------------------------------------------------------------


def przemieniecki(le, e, g, a, i, rho, kappa):
    """Closed-form Timoshenko beam element matrices, DOFs (w1, theta1, w2, theta2).

    Stiffness: Przemieniecki (1968), *Theory of Matrix Structural Analysis*, ch. 5.
    Consistent mass (translational + rotary inertia) of the same interdependent interpolation:
    Friedman & Kosmatka (1993), Comput. Struct. 47(3).
    """
    p = 12 * e * i / (kappa * g * a * le * le)
    L = le
    k = (
        e
        * i
        / ((1 + p) * L**3)
        * np.array(
            [
                [12, 6 * L, -12, 6 * L],
                [6 * L, (4 + p) * L * L, -6 * L, (2 - p) * L * L],
                [-12, -6 * L, 12, -6 * L],
                [6 * L, (2 - p) * L * L, -6 * L, (4 + p) * L * L],
            ]
        )
    )
    m11 = 13 / 35 + 7 * p / 10 + p * p / 3
    m12 = (11 / 210 + 11 * p / 120 + p * p / 24) * L
    m13 = 9 / 70 + 3 * p / 10 + p * p / 6
    m14 = -(13 / 420 + 3 * p / 40 + p * p / 24) * L
    m22 = (1 / 105 + p / 60 + p * p / 120) * L * L
    m24 = -(1 / 140 + p / 60 + p * p / 120) * L * L
    mt = np.array(
        [[m11, m12, m13, m14], [m12, m22, -m14, m24], [m13, -m14, m11, -m12], [m14, m24, -m12, m22]]
    ) * (rho * a * L / (1 + p) ** 2)
    r12 = (1 / 10 - p / 2) * L
    r22 = (2 / 15 + p / 6 + p * p / 3) * L * L
    r24 = (-1 / 30 - p / 6 + p * p / 6) * L * L
    mr = np.array(
        [
            [6 / 5, r12, -6 / 5, r12],
            [r12, r22, -r12, r24],
            [-6 / 5, -r12, 6 / 5, -r12],
            [r12, r24, -r12, r22],
        ]
    ) * (rho * i / ((1 + p) ** 2 * L))
    return k, mt + mr


@pytest.mark.parametrize("le", [0.01, 0.075, 0.15, 0.6, 3.0])
def test_element_matrices_equal_the_closed_forms(le):
    """K and M of the element equal Przemieniecki's / Friedman-Kosmatka's closed forms.

    Tolerance 1e-12 of the largest entry: the element integrates polynomials of degree <= 6
    with 6-point Gauss-Legendre, i.e. exactly, so only round-off (~1e-16) separates the two.
    The lengths span phi = 3600 (shear dominated) to phi = 0.04 (slender).
    """
    k, m = timoshenko_element_matrices(le, E, G, A_RAIL, I_RAIL, RHO, 0.34)
    k_ref, m_ref = przemieniecki(le, E, G, A_RAIL, I_RAIL, RHO, 0.34)
    assert np.max(np.abs(k - k_ref)) <= 1e-12 * np.max(np.abs(k_ref))
    assert np.max(np.abs(m - m_ref)) <= 1e-12 * np.max(np.abs(m_ref))


@settings(max_examples=200, derandomize=True, deadline=None)
@given(
    le=st.floats(1e-3, 10.0),
    e=st.floats(1e9, 1e12),
    nu=st.floats(0.0, 0.49),
    a=st.floats(1e-4, 1.0),
    slender=st.floats(1e-4, 1.0),  # i = slender * a^2: radius of gyration up to the depth
    rho=st.floats(1.0, 2e4),
    kappa=st.floats(0.1, 1.0),
)
def test_element_matrices_symmetric_and_definite(le, e, nu, a, slender, rho, kappa):
    """K symmetric positive semi-definite with exactly the two rigid-body modes in its null
    space; M symmetric positive definite; over random element parameters (fixed seed).

    Tolerances: symmetry to 1e-13 of the largest entry (round-off); "zero" eigenvalues of K
    are those below 1e-9 of the largest (K's own condition: (4+phi)L^2 vs 12 spans up to
    ~1e8 for these parameters, so round-off in the null space is ~1e-8 of the largest at
    worst); K annihilates the rigid translation (1, 0, 1, 0) and the rigid rotation
    (0, 1, L, 1) to 1e-9 of ||K||.
    """
    g = e / (2 * (1 + nu))
    i = slender * a * a
    k, m = timoshenko_element_matrices(le, e, g, a, i, rho, kappa)
    for mat in (k, m):
        assert np.max(np.abs(mat - mat.T)) <= 1e-13 * np.max(np.abs(mat))
    # scale theta DOFs by L so that the entries are commensurable before the eigen-analysis
    s = np.diag([1.0, 1.0 / le, 1.0, 1.0 / le])
    lam_k = np.linalg.eigvalsh(s @ k @ s)
    lam_m = np.linalg.eigvalsh(s @ m @ s)
    top = lam_k[-1]
    assert np.all(lam_k >= -1e-9 * top)
    assert np.sum(lam_k > 1e-9 * top) == 2  # two deformation modes: bending and shear
    assert lam_m[0] > 0
    norm = np.max(np.abs(k))
    for rigid in (np.array([1.0, 0.0, 1.0, 0.0]), np.array([0.0, 1.0, le, 1.0])):
        assert np.max(np.abs(k @ rigid)) <= 1e-9 * norm * max(1.0, le)


@pytest.mark.parametrize("kappa", [0.34, 1.0])
@pytest.mark.parametrize("length", [0.15, 0.6, 3.0])
def test_cantilever_tip_with_one_element(kappa, length):
    """One element, clamped at node 1, tip load P: w = PL^3/3EI + PL/(kappa G A) and
    theta = PL^2/2EI, the exact Timoshenko solution (Timoshenko & Gere).

    Tolerance 1e-12 relative: the interdependent element is exact statically (no distributed
    load), so only the 2x2 solve's round-off remains.
    """
    k, _ = timoshenko_element_matrices(length, E, G, A_RAIL, I_RAIL, RHO, kappa)
    w, th = np.linalg.solve(k[2:, 2:], [P, 0.0])
    w_ref = P * length**3 / (3 * EI) + P * length / (kappa * G * A_RAIL)
    assert w == pytest.approx(w_ref, rel=1e-12)
    assert th == pytest.approx(P * length**2 / (2 * EI), rel=1e-12)


def _assemble_beam(span, n_el, kappa=0.34):
    le = span / n_el
    ke, me = timoshenko_element_matrices(le, E, G, A_RAIL, I_RAIL, RHO, kappa)
    n = 2 * (n_el + 1)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for e in range(n_el):
        s = slice(2 * e, 2 * e + 4)
        K[s, s] += ke
        M[s, s] += me
    return K, M


def test_simply_supported_midspan_load_exact():
    """Simply supported beam, midspan load, two elements: w = PL^3/48EI + PL/(4 kappa G A)
    exactly (1e-12 relative, round-off only)."""
    span = 0.6
    K, M = _assemble_beam(span, 2)
    free = [1, 2, 3, 5]  # w1 = w3 = 0
    f = np.zeros(6)
    f[2] = P
    u = np.linalg.solve(K[np.ix_(free, free)], f[free])
    ref = P * span**3 / (48 * EI) + P * span / (4 * 0.34 * G * A_RAIL)
    assert u[1] == pytest.approx(ref, rel=1e-12)


def timoshenko_ss_frequency(n, span, kappa=0.34, ei=EI, rho=RHO, area=A_RAIL, inertia=I_RAIL):
    """n-th flexural frequency (Hz) of a simply supported Timoshenko beam: the lower root of
    rho^2 I/(kappa G) w^4 - [rho A + (rho I + EI rho/(kappa G)) k^2] w^2 + EI k^4 = 0,
    k = n pi / L (Timoshenko 1921; Han, Benaroya & Wei 1999)."""
    kn = n * np.pi / span
    roots = np.roots(
        [
            rho**2 * inertia / (kappa * G),
            -(rho * area + (rho * inertia + ei * rho / (kappa * G)) * kn**2),
            ei * kn**4,
        ]
    )
    return float(np.sqrt(np.min(roots.real)) / (2 * np.pi))


def test_simply_supported_frequencies_converge_to_timoshenko():
    """First three frequencies of a simply supported 60E1 rail of one bay (0.60 m, kappa 0.34:
    the pinned-pinned span) converge to the Timoshenko frequency equation.

    Measured relative errors (mode 1, 2, 3): 4 el. 1.1/7.5/11.8 %, 8 el. 0.27/1.9/5.0 %,
    16 el. 0.069/0.47/1.2 %, 32 el. 0.017/0.12/0.31 %.  Asserted: every error positive (consistent
    mass gives upper bounds), decreasing, at the second-order rate (error ratio per halving in
    [3.5, 4.5]: as h -> 0, phi ~ 1/h^2 grows and the interdependent element tends to linear
    interpolation, hence O(h^2)), and below 0.5 % for 32 elements.
    """
    span = 0.6
    exact = np.array([timoshenko_ss_frequency(n, span) for n in (1, 2, 3)])
    errs = []
    for n_el in (8, 16, 32):
        K, M = _assemble_beam(span, n_el)
        free = [i for i in range(K.shape[0]) if i not in (0, K.shape[0] - 2)]
        w2 = sla.eigh(
            K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True, subset_by_index=[0, 2]
        )
        errs.append(np.sqrt(w2) / (2 * np.pi) / exact - 1)
    errs = np.array(errs)
    assert np.all(errs > 0)
    ratio = errs[:-1] / errs[1:]
    assert np.all((ratio > 3.5) & (ratio < 4.5)), ratio
    assert np.all(errs[-1] < 5e-3)


# --------------------------------------------------------------------------------------------
# static: Zimmermann
# --------------------------------------------------------------------------------------------


def test_dense_supports_converge_to_zimmermann():
    """Rail deflection under a 100 kN point load on supports of decreasing spacing, each
    support k*a with k the Table 3 foundation modulus (51.3 MN/m^2), shear made stiff.

    Criterion (the requirement): within 1 % of Zimmermann's P beta / 2k under the load and along
    the whole deflection line (max |w - w_Z| over +-6/beta, relative to P beta / 2k), for
    spacings <= 0.2 m; and the error falls monotonically as the spacing shrinks from 0.6 m to
    0.1 m (discreteness dominates there; below it the 1e-4 residual shear flexibility, ~2e-6,
    is what is left).  Measured (worst of load point and line): 0.6 m 0.23 %, 0.3 m 0.012 %,
    0.2 m 0.0020 %, 0.1 m 3.3e-6, 0.05 m 2.9e-6.  The load sits on a support (x = 30 m,
    10 m = 12/beta from the ends).
    """
    x0 = 30.0
    w0, beta = zimmermann(0.0, K_TABLE3)
    xs = x0 + np.linspace(-6 / beta, 6 / beta, 241)
    errors = {}
    for a in (0.6, 0.3, 0.2, 0.1, 0.05):
        tr = winkler_track(a, K_TABLE3)
        r = static_response(tr, x0, P)
        u = tr.solve_static(tr.load_vector(x0, P))
        dofs, wts = tr.interpolation(xs)
        line = np.sum(wts * u[dofs], axis=-1)
        err_under = abs(r.deflection_under_loads_m[0] / w0 - 1)
        err_line = np.max(np.abs(line - zimmermann(xs - x0, K_TABLE3)[0])) / w0
        errors[a] = max(err_under, err_line)
        print(
            f"spacing {a:.2f} m: w(load) = {r.deflection_under_loads_m[0] * 1e3:.5f} mm, "
            f"Zimmermann {w0 * 1e3:.5f} mm, error under load {err_under:.2e}, line {err_line:.2e}"
        )
        if a <= 0.2:
            assert err_under < 0.01 and err_line < 0.01
    seq = [errors[a] for a in (0.6, 0.3, 0.2, 0.1)]
    assert all(x > y for x, y in zip(seq, seq[1:])), errors


def test_kappa_one_is_not_stiff_enough():
    """Why SHEAR_STIFF: on the densest supports with the real 60E1 area and kappa = 1 (the
    largest TrackConfig accepts) the shear flexibility still adds 2.17 % to Zimmermann's
    deflection — more than the required 1 %.  Asserted between 1.5 % and 3 % (EI beta^2 /
    kappa G A = 1.5 % is the first-order estimate of the shear term).
    """
    tr = winkler_track(0.05, K_TABLE3, shear_coefficient=1.0, rail_area_m2=A_RAIL, density_kg_m3=RHO)
    w0, _ = zimmermann(0.0, K_TABLE3)
    excess = static_response(tr, 30.0, P).deflection_under_loads_m[0] / w0 - 1
    assert 0.015 < excess < 0.03, excess


def test_zimmermann_moment_and_rail_seat_load_dense_supports():
    """Moment under the load M0 = P / 4 beta and the largest rail-seat load P beta a / 2
    (= k w0 a) on 0.05 m supports, both within 1 %: the smeared foundation of Zimmermann is
    approached to O((beta a)^2) = 0.35 %; measured -0.059 % (moment) and 2e-6 (seat load).
    The seat loads also sum to P (static equilibrium, 1e-9)."""
    a, x0 = 0.05, 30.0
    tr = winkler_track(a, K_TABLE3)
    _, beta = zimmermann(0.0, K_TABLE3)
    u = tr.solve_static(tr.load_vector(x0, P))
    node = int(round(x0 / tr.element_length_m))
    m0 = bending_moment_at_node(tr, u, node)
    assert m0 == pytest.approx(P / (4 * beta), rel=0.01)
    r = static_response(tr, x0, P)
    assert r.rail_seat_load_n.max() == pytest.approx(P * beta * a / 2, rel=0.01)
    assert r.rail_seat_load_n.sum() == pytest.approx(P, rel=1e-9)


def test_table3_track_beside_zimmermann(record_property):
    """The paper's discrete Table 3 track (Timoshenko 60E1, kappa 0.34, sleepers 0.60 m,
    k_d = 30.8 MN/m per support) beside Zimmermann for the same smeared modulus.

    Measured: w(load) / w_Z = 1.0506 over a sleeper, 1.0817 mid-bay (shear adds ~5 %, see
    test_kappa_one_is_not_stiff_enough; the mid-bay position adds discreteness); largest
    rail-seat load / (P beta a / 2) = 1.051 (over a sleeper), 0.919 (mid-bay: two sleepers
    share).  Asserted: the discrete track is softer than Zimmermann's — deflection 2-12 %
    larger (shear flexibility of kappa = 0.34 is 4-6 %, discreteness up to
    +3 % mid-bay); rail-seat load within +-10 % of P beta a / 2 (Zimmermann's estimate is a
    smeared one; the closed form is only approximate for discrete supports); seat loads sum to P to 1e-9.
    """
    tr = Track(TrackConfig())
    w0, beta = zimmermann(0.0, K_TABLE3)
    seat_ref = P * beta * 0.60 / 2
    for x0, label in ((45.0, "over a sleeper"), (45.3, "mid-bay")):
        r = static_response(tr, x0, P)
        ratio = r.deflection_under_loads_m[0] / w0
        seat = r.rail_seat_load_n.max() / seat_ref
        print(
            f"Table 3, load {label}: w = {r.deflection_under_loads_m[0] * 1e3:.4f} mm vs "
            f"Zimmermann {w0 * 1e3:.4f} mm (x{ratio:.4f}); sleeper d = "
            f"{r.sleeper_deflection_m.max() * 1e3:.4f} mm; max rail-seat load "
            f"{r.rail_seat_load_n.max() / 1e3:.2f} kN vs P beta a/2 = {seat_ref / 1e3:.2f} kN (x{seat:.3f})"
        )
        record_property(f"deflection_ratio_{x0}", ratio)
        record_property(f"seat_load_ratio_{x0}", seat)
        assert 1.02 < ratio < 1.12
        assert 0.90 < seat < 1.10
        assert r.rail_seat_load_n.sum() == pytest.approx(P, rel=1e-9)


def test_static_superposition_and_symmetry():
    """Linear model: two loads give the sum of the single-load responses (1e-12), and a load
    at the middle of a symmetric track gives a symmetric deflection line (1e-12)."""
    tr = Track(TrackConfig())
    a = static_response(tr, 45.3, P).rail_deflection_m
    b = static_response(tr, 47.8, 0.8 * P).rail_deflection_m
    ab = static_response(tr, [45.3, 47.8], [P, 0.8 * P]).rail_deflection_m
    assert np.max(np.abs(ab - a - b)) <= 1e-12 * np.max(ab)
    w = static_response(tr, 45.0, P).rail_deflection_m
    assert np.max(np.abs(w - w[::-1])) <= 1e-12 * np.max(w)


# --------------------------------------------------------------------------------------------
# receptance
# --------------------------------------------------------------------------------------------


def test_pinned_pinned_resonance_table3():
    """Receptance of the Table 3 track (kappa = 0.34, 4 elements per bay), 900-1200 Hz in 1 Hz
    steps.

    * mid-bay (45.3 m): the peak lies in the 1030-1060 Hz derived for a Timoshenko rail on 0.60 m bays (measured 1043 Hz) and
      within 2 % of the simply supported Timoshenko bay, 1032.8 Hz (the FE bay of 4 elements is
      1.1 % stiff, test_simply_supported_frequencies_converge_to_timoshenko);
    * above a sleeper (45.0 m): the minimum — the anti-resonance, the pinned-pinned mode having
      its node there — within 3 % of the mid-bay peak (measured 1056 Hz), and the mid-bay
      magnitude exceeds the above-sleeper one there by more than 10x.
    """
    tr = Track(TrackConfig())
    f = np.arange(900.0, 1201.0, 1.0)
    mid = receptance(tr, 45.3, f)
    over = receptance(tr, 45.0, f)
    f_pp = f[np.argmax(mid.magnitude)]
    f_anti = f[np.argmin(over.magnitude)]
    print(
        f"pinned-pinned: mid-bay peak {f_pp:.0f} Hz, above-sleeper anti-resonance {f_anti:.0f} Hz, "
        f"Timoshenko bay {timoshenko_ss_frequency(1, 0.6):.1f} Hz"
    )
    assert 1030.0 <= f_pp <= 1060.0
    assert f_pp == pytest.approx(timoshenko_ss_frequency(1, 0.6), rel=0.02)
    assert abs(f_anti / f_pp - 1) < 0.03
    i = np.argmin(over.magnitude)
    assert mid.magnitude[i] > 10 * over.magnitude[i]


def test_full_track_resonance_table3():
    """The low resonances of the Table 3 track against the cut-on frequencies of the smeared
    two-layer model (rail 60.21 kg/m on pads k_p/a over sleepers m_s/a on ballast+subgrade
    k_bc/a): 75.2 Hz (rail and sleepers in phase: the full-track resonance) and 295.5 Hz
    (in antiphase: rail on pads).

    Measured on a log grid of 400 points over 10-3000 Hz (1.4 % spacing): 75.05 Hz and 287.7 Hz.
    Asserted: a receptance peak within 3 % of each (grid spacing + the shift of a damped
    infinite beam's peak below its cut-on), the sleeper moving in phase with the rail at the
    first (Re(u_s / w) > 0) and in antiphase at the second (< 0).
    """
    cfg = TrackConfig()
    tr = Track(cfg)
    f = np.geomspace(10, 3000, 400)
    r = receptance(tr, 45.0, f)
    peaks = r.peaks_hz()
    a = cfg.sleeper_spacing_m
    kbc = 1 / (1 / cfg.ballast_stiffness_n_per_m + 1 / cfg.subgrade_stiffness_n_per_m)
    mr = RHO * A_RAIL
    K2 = np.array([[1, -1], [-1, 1]]) * cfg.pad_stiffness_n_per_m / a + np.diag([0, kbc / a])
    M2 = np.diag([mr, cfg.sleeper_mass_kg / a])
    cut_on = np.sqrt(sla.eigh(K2, M2, eigvals_only=True)) / (2 * np.pi)
    K, C, M = tr.K.tocsc(), tr.C.tocsc(), tr.M.tocsc()
    dofs, w = tr.point_vector(45.0)
    sleeper = tr.sleeper_dof[int(round(45.0 / a))]
    import scipy.sparse.linalg as spla

    for fc, sign in zip(cut_on, (+1, -1)):
        near = peaks[np.abs(peaks / fc - 1) < 0.03]
        print(f"cut-on {fc:.1f} Hz: receptance peak(s) {near}")
        assert near.size >= 1
        om = 2 * np.pi * near[0]
        load = np.zeros(tr.n_dof, dtype=complex)
        np.add.at(load, dofs, w)
        u = spla.spsolve((K - om * om * M + 1j * om * C).tocsc(), load)
        assert sign * (u[sleeper] / (w @ u[dofs])).real > 0


# --------------------------------------------------------------------------------------------
# ends
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("x_load", [10.0, 45.3, 80.0])
def test_boundary_conditions_do_not_reach_the_window_static(x_load):
    """Free, pinned and clamped ends give the same sleeper deflections over the analysed
    window 10-80 m to 1e-4 of the largest, for a load anywhere in it (worst at its edges,
    10 m = 12/beta from an end, where e^{-beta x} ~ 7e-6; measured 7e-11)."""
    window = None
    ref = None
    for bc in ("free", "pinned", "clamped"):
        tr = Track(TrackConfig(boundary=bc))
        d = static_response(tr, x_load, P).sleeper_deflection_m
        window = (tr.sleeper_x_m >= 10.0) & (tr.sleeper_x_m <= 80.0)
        if ref is None:
            ref = d
        assert np.max(np.abs(d - ref)[window]) <= 1e-4 * np.max(ref)


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert text and "\n" not in text
    return text


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"pad_stiffness_n_per_m": -1e8}, "`track.pad_stiffness_n_per_m` must be > 0"),
        ({"ballast_stiffness_n_per_m": -5.0}, "`track.ballast_stiffness_n_per_m` must be > 0"),
        ({"subgrade_stiffness_n_per_m": -8e7}, "`track.subgrade_stiffness_n_per_m` must be > 0"),
        ({"sleeper_spacing_m": 0.0}, "`track.sleeper_spacing_m` must be > 0"),
        ({"length_m": 90.1}, "whole number"),
        ({"boundary": "hinged"}, "`track.boundary` must be one of"),
    ],
)
def test_bad_track_parameters_one_line(kwargs, needle):
    """Bad parameters raise ConfigError (a TrackTwinError) at construction, one line naming
    the parameter."""
    with pytest.raises(ConfigError) as info:
        TrackConfig(**kwargs)
    assert needle in _one_line(info.value)


def test_unknown_config_key_one_line(tmp_path):
    """A typo in a YAML key fails when the file is loaded, naming section and key."""
    f = tmp_path / "track.yaml"
    f.write_text("track:\n  pad_stifness_n_per_m: 1.0e8\n")
    with pytest.raises(ConfigError) as info:
        load_config(f)
    assert "unknown config key `track.pad_stifness_n_per_m`" in _one_line(info.value)
    f.write_text("trak:\n  length_m: 90.0\n")
    with pytest.raises(ConfigError, match="unknown config section `trak`"):
        load_config(f)


@pytest.mark.parametrize("x", [-0.5, 90.01, float("nan")])
def test_load_off_the_rail_one_line(x):
    """A load (or receptance point) off the rail raises InputError naming the position."""
    tr = Track(TrackConfig())
    with pytest.raises(InputError) as info:
        static_response(tr, [45.0, x], [P, P])
    assert "off the rail" in _one_line(info.value)
    with pytest.raises(TrackTwinError, match="off the rail"):
        receptance(tr, x, [100.0])


def test_a_section_that_is_not_a_mapping_is_a_config_error():
    with pytest.raises(ConfigError, match=r"`track` must be a mapping, got list"):
        TrackConfig.from_mapping([1, 2])
