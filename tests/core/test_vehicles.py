"""Vehicle models: closed-form eigenfrequencies, the contract every model meets, presets, errors.

Closed forms are written here from the physics (energy of each spring), not from the code:
the model's eigen-analysis is held against them at 1e-9 relative — ``scipy.linalg.eigh`` on
these well-conditioned (n <= 80, eigenvalue spread <= 1e5) problems is accurate to ~1e-13, so
1e-9 fails on any modelling error and never on round-off.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from track_twin.core.contact import linearised_stiffness
from track_twin.core.errors import ConfigError
from track_twin.core.vehicles import (
    BUILTIN_PRESETS,
    GRAVITY_M_S2 as G,
    MODEL_NAMES,
    VehicleConfig,
    VehiclePreset,
    build_vehicle,
    modes,
    static_state,
    train_axle_positions,
    vehicle_names,
)
from track_twin.core.vehicles.ice3_3d import BUILTIN_PRESETS_3D
from track_twin.scenario.presets import PRESET_DIR, load_preset, load_vehicle, preset_names

REL = 1e-9  # see module docstring
C_FORMULA = 9.3768e10  # N/m^1.5: paper eq. 2 with the REFERENCE values (test_contact checks it)
C_PAPER = 1.356e11


@pytest.fixture(scope="module")
def ice3_raw():
    return load_preset("ice3")


@pytest.fixture(scope="module")
def ice3(ice3_raw):
    return VehiclePreset.from_mapping(ice3_raw)


def _hz(omega2):
    return np.sqrt(np.asarray(omega2, dtype=float)) / (2 * math.pi)


def _two_dof(m1, m2, k11, k12, k22):
    """Both roots of det([[k11, k12], [k12, k22]] - w^2 diag(m1, m2)) = 0, as frequencies (Hz)."""
    a = m1 * m2
    b = -(k11 * m2 + k22 * m1)
    c = k11 * k22 - k12**2
    disc = math.sqrt(b * b - 4 * a * c)
    return _hz([(-b - disc) / (2 * a), (-b + disc) / (2 * a)])


# ------------------------------------------------------------------------------------------------
# The paper's vehicle and closed forms
# ------------------------------------------------------------------------------------------------


def test_paper_quarter_bogie_reproduces_the_papers_frequencies():
    # The paper quotes 220.9 Hz and 3.82 Hz; tolerance: the last quoted figure.
    v = load_vehicle("paper-quarter-bogie")
    m = modes(v, C_PAPER)
    assert v.static_wheel_loads_n[0] == pytest.approx(83.4e3, abs=50)  # "83.4 kN"
    assert m.frequencies_hz[0] == pytest.approx(3.82, abs=0.05)
    assert m.frequencies_hz[1] == pytest.approx(220.9, abs=1.0)
    assert m.dominant_dofs == ("sprung_bounce", "wheel_1")


@pytest.mark.parametrize("name, preset", [("quarter-bogie", "ice3"), ("paper-quarter-bogie", None)])
def test_quarter_bogie_closed_form(name, preset):
    v = load_vehicle(name, preset)
    ms, mw = np.diag(v.M)
    k1 = v.K[0, 0]
    kh = linearised_stiffness(v.static_wheel_loads_n[0], C_PAPER)
    # m_s m_w w^4 - (k1 m_w + (k1 + kH) m_s) w^2 + k1 kH = 0
    np.testing.assert_allclose(modes(v, C_PAPER).frequencies_hz, _two_dof(ms, mw, k1, -k1, k1 + kh), rtol=REL)
    np.testing.assert_allclose(modes(v, support="fixed").frequencies_hz, _hz([k1 / ms]), rtol=REL)


def test_ice3_quarter_bogie_is_the_reference_derivation(ice3_raw):
    # Derived from Goicolea (2014): wheel 900 kg, bogie share 875 kg, k1 1.2 MN/m, c1 10 kN s/m,
    # 1/8 of the body (5 975 kg) carried as a load; static wheel load ≈ 76 kN.
    v = load_vehicle("quarter-bogie", "ice3")
    np.testing.assert_allclose(np.diag(v.M), [875.0, 900.0], rtol=1e-15)
    assert v.K[0, 0] == 1.2e6 and v.C[0, 0] == 1.0e4
    np.testing.assert_allclose(v.gravity_n, [(875.0 + 5975.0) * G, 900.0 * G], rtol=1e-15)
    assert v.static_wheel_loads_n[0] == pytest.approx(76e3, rel=0.01)


def test_moving_mass_on_the_rail_is_the_hertz_oscillator():
    v = load_vehicle("moving-mass", "ice3")
    kh = linearised_stiffness(v.static_wheel_loads_n[0], C_FORMULA)
    np.testing.assert_allclose(modes(v, C_FORMULA).frequencies_hz, _hz([kh / 900.0]), rtol=REL)
    assert modes(v, support="fixed").frequencies_hz.size == 0


def test_half_bogie_bounce_and_pitch_decouple(ice3_raw):
    b = ice3_raw["bogie"]
    m, inertia, a, k1 = b["mass_kg"] / 2, b["pitch_inertia_kg_m2"] / 2, b["wheelbase_m"], b["primary_stiffness_n_per_m"]
    mw = ice3_raw["wheelset_mass_kg"] / 2
    v = load_vehicle("half-bogie", "ice3")
    # Fixed wheels: w_z^2 = 2 k1 / m, w_theta^2 = 2 k1 (a/2)^2 / I (one rail side).
    np.testing.assert_allclose(
        modes(v, support="fixed").frequencies_hz, _hz([2 * k1 / m, 2 * k1 * (a / 2) ** 2 / inertia]), rtol=REL
    )
    # On the rail: symmetric set (bounce, wheels in phase) and antisymmetric set (pitch, wheels
    # in antiphase), each a 2-DOF system with generalised wheel mass 2 m_w.
    kh = linearised_stiffness(v.static_wheel_loads_n[0], C_FORMULA)
    sym = _two_dof(m, 2 * mw, 2 * k1, -2 * k1, 2 * k1 + 2 * kh)
    anti = _two_dof(inertia, 2 * mw, 2 * k1 * (a / 2) ** 2, -2 * k1 * a / 2, 2 * k1 + 2 * kh)
    np.testing.assert_allclose(modes(v, C_FORMULA).frequencies_hz, np.sort(np.r_[sym, anti]), rtol=REL)


def _half_vehicle_fixed_closed_form(raw, car_index=0):
    car = raw["cars"][car_index]
    b, s = raw["bogie"], raw["secondary"]
    mc, ic = car["body_mass_kg"] / 2, car["body_pitch_inertia_kg_m2"] / 2
    mb, ib = b["mass_kg"] / 2, b["pitch_inertia_kg_m2"] / 2
    k1, k2 = b["primary_stiffness_n_per_m"], s["stiffness_n_per_m"]
    a, d = b["wheelbase_m"], raw["bogie_centre_distance_m"]
    # bogies in phase with the body bounce: V = 1/2 2k2 (zb - zc)^2 + 1/2 4k1 zb^2
    bounce = _two_dof(mc, 2 * mb, 2 * k2, -2 * k2, 2 * k2 + 4 * k1)
    # bogies in antiphase with the body pitch: V = 1/2 2k2 (z - d/2 theta)^2 + 1/2 4k1 z^2
    pitch = _two_dof(ic, 2 * mb, 2 * k2 * (d / 2) ** 2, -2 * k2 * d / 2, 2 * k2 + 4 * k1)
    bogie_pitch = _hz([2 * k1 * (a / 2) ** 2 / ib] * 2)
    return bounce, pitch, bogie_pitch, (mc, ic, k1, k2, d)


def test_half_vehicle_on_fixed_wheels_closed_form(ice3_raw):
    bounce, pitch, bogie_pitch, (mc, ic, k1, k2, d) = _half_vehicle_fixed_closed_form(ice3_raw)
    m = modes(load_vehicle("half-vehicle", "ice3"), support="fixed")
    np.testing.assert_allclose(m.frequencies_hz, np.sort(np.r_[bounce, pitch, bogie_pitch]), rtol=REL)
    assert m.dominant_dofs[:2] == ("body_bounce", "body_pitch")
    # Quasi-static check: the secondary spring in series with the two primaries of a bogie,
    # k_eq = k2 2k1 / (k2 + 2k1); neglecting the bogie inertia errs by O((f_body/f_bogie)^2).
    k_eq = k2 * 2 * k1 / (k2 + 2 * k1)
    tol = (bounce[0] / bounce[1]) ** 2
    assert _hz(2 * k_eq / mc) == pytest.approx(m.frequencies_hz[0], rel=tol)
    assert _hz(2 * k_eq * (d / 2) ** 2 / ic) == pytest.approx(m.frequencies_hz[1], rel=tol)


def test_half_vehicle_on_a_stiff_rail_tends_to_fixed_wheels():
    v = load_vehicle("half-vehicle", "ice3")
    fixed = modes(v, support="fixed").frequencies_hz
    # At the real C_H the bogie modes sit 4e-4 below their fixed-wheel values.  C_H x 1e6 makes
    # k_H 1e4 x stiffer (C^(2/3)): the shift drops to O(k1/kH) ~ 1e-7, and round-off is
    # ~ eps * (largest/smallest eigenvalue) ~ 1e-7, hence rtol 1e-5.
    real = modes(v, C_FORMULA).frequencies_hz[:6]
    assert np.max(np.abs(real / fixed - 1)) > 1e-4
    stiff = modes(v, C_FORMULA * 1e6).frequencies_hz[:6]
    np.testing.assert_allclose(stiff, fixed, rtol=1e-5)


def test_ice3_body_modes_against_the_3d_model(ice3):
    # Table 2 of the paper (3D multibody ICE3): 0.640, 0.760, 0.947, 1.127, 3.281 Hz, which
    # include roll and yaw; only bounce and pitch exist here.  Qualitative comparison: the 2D
    # body bounce (0.80 Hz) and pitch (1.09 Hz) must fall inside the span of the 3D body modes
    # below the 3.281 Hz one, 0.640-1.127 Hz, with pitch above bounce as in the 3D list.
    m = modes(load_vehicle("half-vehicle", "ice3"), C_FORMULA)
    bounce, pitch = m.frequencies_hz[:2]
    assert m.dominant_dofs[:2] == ("body_bounce", "body_pitch")
    assert 0.640 <= bounce < pitch <= 1.127


def test_damping_ratios_against_the_state_space_solution():
    # Modal damping phi' C phi / (2 w phi' M phi) is exact for classical damping only; the
    # suspension damping here is not classical, so compare with the exact complex eigenvalues:
    # |lambda| within 1 % of the undamped frequency, zeta within 3 % (errors O(zeta^2) and of
    # the off-diagonal modal damping).
    for name, preset, c_h in (("paper-quarter-bogie", None, C_PAPER), ("half-vehicle", "ice3", C_FORMULA)):
        v = load_vehicle(name, preset)
        m = modes(v, c_h)
        K = v.K.copy()
        K[list(v.wheel_dofs), list(v.wheel_dofs)] += m.contact_stiffness_n_per_m
        n = v.n_dofs
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(v.M, K), -np.linalg.solve(v.M, v.C)]])
        lam = np.linalg.eigvals(A)
        lam = lam[lam.imag > 0]
        lam = lam[np.argsort(np.abs(lam))]
        np.testing.assert_allclose(np.abs(lam) / (2 * math.pi), m.frequencies_hz, rtol=0.01)
        np.testing.assert_allclose(-lam.real / np.abs(lam), m.damping_ratios, rtol=0.03)


def test_mode_shapes_are_normalised_eigenvectors():
    v = load_vehicle("half-vehicle", "ice3")
    m = modes(v, C_FORMULA)
    K = v.K.copy()
    K[list(v.wheel_dofs), list(v.wheel_dofs)] += m.contact_stiffness_n_per_m
    w2 = (2 * math.pi * m.frequencies_hz) ** 2
    resid = K @ m.shapes - v.M @ m.shapes * w2
    assert np.max(np.abs(resid)) <= 1e-9 * np.max(np.abs(K @ m.shapes))
    np.testing.assert_allclose(np.max(m.shapes, axis=0), 1.0, rtol=0, atol=1e-15)
    gram = m.shapes.T @ v.M @ m.shapes
    off = gram - np.diag(np.diag(gram))
    assert np.max(np.abs(off)) <= 1e-9 * np.max(np.diag(gram))
    np.testing.assert_allclose(m.energy_shares.sum(axis=0), 1.0, rtol=1e-12)
    fixed = modes(v, support="fixed")
    assert np.all(fixed.shapes[list(v.wheel_dofs)] == 0.0)


# ------------------------------------------------------------------------------------------------
# Train consist
# ------------------------------------------------------------------------------------------------


def test_train_axle_positions(ice3_raw, ice3):
    v = load_vehicle("train", "ice3")
    off = v.wheel_offsets_m
    assert v.n_wheels == 32 and v.n_dofs == 80
    # Car 1 (nose in front): wheelbase 2.5 m, bogie centres 17.375 m apart.
    np.testing.assert_allclose(off[:4], [0.0, -2.5, -17.375, -19.875], atol=1e-12)
    # Leading axle 3.51 m behind the nose: nose overhang 25.835 - 17.375 - 3.70 = 4.76 m, minus 1.25.
    assert train_axle_positions(ice3)[0] == pytest.approx(3.51, abs=1e-12)
    # Car c >= 2 starts at the sum of the lengths before it; its first axle is 3.70 - 1.25 behind.
    lengths = [c["length_m"] for c in ice3_raw["cars"]]
    starts = np.cumsum([0.0] + lengths[:-1])
    for c in range(1, 8):
        assert off[4 * c] == pytest.approx(3.51 - (starts[c] + 3.70 - 1.25), abs=1e-9)
    # Last axle: 200.32 m of cars, nose overhang 4.76 m at the rear: 200.32 - 4.76 + 1.25 = 196.81 m.
    assert sum(lengths) == pytest.approx(200.32, abs=1e-9)
    assert off[-1] == pytest.approx(3.51 - 196.81, abs=1e-9)
    # Per car the pattern repeats (0, -2.5, -17.375, -19.875).
    np.testing.assert_allclose((off.reshape(8, 4).T - off[::4]).T, np.tile(off[:4], (8, 1)), atol=1e-9)


def test_train_modes_are_the_cars_modes(ice3_raw):
    # No inter-car coupling in the 2D model: the train's spectrum is the union of its cars'.
    t = modes(load_vehicle("train", "ice3"), support="fixed").frequencies_hz
    cars = np.concatenate(
        [np.sort(np.r_[b, p, bp]) for b, p, bp, _ in (_half_vehicle_fixed_closed_form(ice3_raw, i) for i in range(8))]
    )
    np.testing.assert_allclose(t, np.sort(cars), rtol=REL)
    # cars 4 and 5 (41 200 kg bodies) differ from the others
    per_car = [load_vehicle(VehicleConfig(model="half-vehicle", car=c)) for c in (1, 4)]
    assert modes(per_car[0], support="fixed").frequencies_hz[0] < modes(per_car[1], support="fixed").frequencies_hz[0]


def test_short_train():
    v = load_vehicle(VehicleConfig(model="train", train_cars=2))
    assert v.n_wheels == 8 and v.n_dofs == 20
    assert v.dof_names[10] == "car2_body_bounce" and v.dof_names[-1] == "car2_wheel_4"


# ------------------------------------------------------------------------------------------------
# The contract every model meets
# ------------------------------------------------------------------------------------------------

CASES = [(name, "ice3") for name in MODEL_NAMES] + [
    ("moving-force", "paper-quarter-bogie"),
    ("moving-mass", "paper-quarter-bogie"),
    ("paper-quarter-bogie", None),
]


def _expected_wheel_loads(name, raw):
    """Static wheel loads from the raw preset numbers (one rail side), N."""
    if "quarter_bogie" in raw:
        q = raw["quarter_bogie"]
        return [(q["wheel_mass_kg"] + q["sprung_mass_kg"]) * G + q.get("carried_load_n", 0.0)]
    per_wheel = lambda car: (  # noqa: E731 - wheel + bogie/4 + body/8
        raw["wheelset_mass_kg"] / 2 + raw["bogie"]["mass_kg"] / 4 + car["body_mass_kg"] / 8
    ) * G
    n = {"moving-force": 1, "moving-mass": 1, "quarter-bogie": 1, "half-bogie": 2, "half-vehicle": 4}
    if name == "train":
        return [per_wheel(c) for c in raw["cars"] for _ in range(4)]
    return [per_wheel(raw["cars"][0])] * n[name]


@pytest.mark.parametrize("name, preset", CASES)
def test_vehicle_contract(name, preset):
    v = load_vehicle(name, preset)
    raw = load_preset(preset or "paper-quarter-bogie")
    n, nw = v.n_dofs, v.n_wheels
    assert v.M.shape == v.C.shape == v.K.shape == (n, n)
    assert v.gravity_n.shape == (n,) and v.static_wheel_loads_n.shape == (nw,) and nw >= 1
    assert len(set(v.dof_names)) == n
    assert len(v.wheel_dofs) == (nw if n else 0)
    assert v.wheel_radius_m > 0
    # offsets: 0 first, non-increasing
    assert v.wheel_offsets_m[0] == 0.0
    assert np.all(np.diff(v.wheel_offsets_m) <= 0.0)
    # static wheel loads: from the preset's own numbers (rel 1e-12: a few additions of exact data)
    np.testing.assert_allclose(v.static_wheel_loads_n, _expected_wheel_loads(v.name, raw), rtol=1e-12)
    if n == 0:
        return
    for mat in (v.M, v.C, v.K):
        np.testing.assert_array_equal(mat, mat.T)
    assert np.linalg.eigvalsh(v.M).min() > 0.0
    scale = np.abs(v.K).max() or 1.0
    assert np.linalg.eigvalsh(v.K).min() >= -1e-12 * scale
    assert np.linalg.eigvalsh(v.C).min() >= -1e-12 * (np.abs(v.C).max() or 1.0)
    # global equilibrium: all weight goes to the wheels
    assert v.gravity_n.sum() == pytest.approx(v.static_wheel_loads_n.sum(), rel=1e-12)
    # springs do not resist a rigid vertical translation (1 on bounce/wheel DOFs, 0 on pitch)
    r = np.array([0.0 if d.endswith("pitch") else 1.0 for d in v.dof_names])
    assert np.abs(v.K @ r).max() <= 1e-12 * scale
    # wheels held fixed: K-partition statics give back the stated wheel loads ...
    w = list(v.wheel_dofs)
    f = [i for i in range(n) if i not in w]
    u_f = np.linalg.solve(v.K[np.ix_(f, f)], v.gravity_n[f]) if f else np.zeros(0)
    reaction = v.gravity_n[w] - v.K[np.ix_(w, f)] @ u_f
    np.testing.assert_allclose(reaction, v.static_wheel_loads_n, rtol=1e-9)
    # ... and so do uneven wheel positions (every model is statically determinate on its wheels)
    uw = np.random.default_rng(3).uniform(-5e-3, 5e-3, len(w))
    st_ = static_state(v, uw)
    np.testing.assert_allclose(st_.u_m[w], uw, rtol=0, atol=0)
    np.testing.assert_allclose(st_.contact_forces_n, v.static_wheel_loads_n, rtol=1e-9)
    # wheels on a sloped line w = s x (x = offset <= 0: the rear wheels higher, i.e. front end
    # down): the bodies follow rigidly with pitch = +s (positive front end down), which ties
    # each wheel DOF to the body point at its own offset.
    s_ = 1e-3
    du = static_state(v, s_ * v.wheel_offsets_m).u_m - static_state(v).u_m
    pitch = [i for i, d in enumerate(v.dof_names) if d.endswith("pitch")]
    np.testing.assert_allclose(du[pitch], s_, rtol=1e-9)
    # the static state is an equilibrium of K u = g - P on the wheels
    P = np.zeros(n)
    P[w] = st_.contact_forces_n
    np.testing.assert_allclose(v.K @ st_.u_m, v.gravity_n - P, rtol=0, atol=1e-9 * v.gravity_n.max())


@settings(derandomize=True, max_examples=60, deadline=None)
@given(
    ms=st.floats(100.0, 1e5),
    mw=st.floats(100.0, 5e3),
    k1=st.floats(1e5, 1e8),
    c1=st.floats(0.0, 1e5),
    carried=st.floats(0.0, 2e5),
)
def test_any_quarter_bogie_matches_its_closed_form(ms, mw, k1, c1, carried):
    data = {
        "name": "custom",
        "wheel_radius_m": 0.46,
        "quarter_bogie": {
            "wheel_mass_kg": mw,
            "sprung_mass_kg": ms,
            "primary_stiffness_n_per_m": k1,
            "primary_damping_ns_per_m": c1,
            "carried_load_n": carried,
        },
    }
    v = build_vehicle(VehicleConfig(model="quarter-bogie", preset="custom.yaml"), data)
    load = (ms + mw) * G + carried
    assert v.static_wheel_loads_n[0] == pytest.approx(load, rel=1e-12)
    kh = linearised_stiffness(load, C_PAPER)
    # relative eigenvalue accuracy degrades with the stiffness ratio kH/k1 (up to ~1e5 here)
    np.testing.assert_allclose(modes(v, C_PAPER).frequencies_hz, _two_dof(ms, mw, k1, -k1, k1 + kh), rtol=1e-7)


# ------------------------------------------------------------------------------------------------
# Config, overrides, presets, bad input
# ------------------------------------------------------------------------------------------------


def test_names_and_presets():
    assert vehicle_names() == (
        "moving-force", "moving-mass", "quarter-bogie", "half-bogie", "half-vehicle", "train", "paper-quarter-bogie",
    )
    # the 3D presets share the directory (tests/core/vehicles/test_vehicle3d.py reads them)
    assert preset_names() == tuple(sorted(BUILTIN_PRESETS + BUILTIN_PRESETS_3D))
    for p in preset_names():
        text = (PRESET_DIR / f"{p}.yaml").read_text()
        assert text.startswith("#") and "Source:" in text  # each file states its source
    for p in BUILTIN_PRESETS:
        assert VehiclePreset.from_mapping(load_preset(p)).name == p


def test_overrides_apply():
    v = load_vehicle(VehicleConfig(model="paper-quarter-bogie", primary_damping_ns_per_m=0.0))
    assert not v.C.any()
    mf = load_vehicle(VehicleConfig(model="moving-force", static_wheel_load_n=1e5))
    np.testing.assert_array_equal(mf.static_wheel_loads_n, [1e5])
    mm = load_vehicle(VehicleConfig(model="moving-mass", static_wheel_load_n=1e5))
    assert mm.gravity_n[0] == 1e5 and mm.M[0, 0] == 900.0
    hv = load_vehicle(VehicleConfig(model="half-vehicle", secondary_stiffness_n_per_m=7e5))
    assert hv.K[0, 0] == pytest.approx(2 * 7e5)


def _one_line(exc_info):
    text = str(exc_info.value)
    assert text and "\n" not in text
    return text


@pytest.mark.parametrize("bad", ["tgv", "", "Quarter-Bogie"])
def test_unknown_vehicle_names_the_choices(bad, ice3_raw):
    with pytest.raises(ConfigError) as info:
        build_vehicle(bad, ice3_raw)
    text = _one_line(info)
    assert "unknown vehicle" in text and all(n in text for n in vehicle_names())


def _with(raw, path, value):
    out = copy.deepcopy(raw)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


@pytest.mark.parametrize(
    "path, value, match",
    [
        (("bogie", "mass_kg"), -3500.0, r"`bogie.mass_kg` must be > 0 kg, got -3500"),
        (("bogie", "primary_stiffness_n_per_m"), -1.2e6, r"`bogie.primary_stiffness_n_per_m` must be > 0 N/m"),
        (("secondary", "damping_ns_per_m"), -1.0, r"`secondary.damping_ns_per_m` must be >= 0"),
        (("cars", 0, "body_mass_kg"), 0.0, r"`cars\[\].body_mass_kg` must be > 0 kg"),
        (("wheelset_mass_kg",), "heavy", r"must be a number kg"),
        (("bogie", "stiffness"), 1.0, r"unknown config key `bogie.stiffness`"),
        (("colour",), "red", r"unknown preset key `colour`"),
    ],
)
def test_bad_preset_data_is_one_line(ice3_raw, path, value, match):
    with pytest.raises(ConfigError, match=match) as info:
        build_vehicle("half-vehicle", _with(ice3_raw, path, value))
    assert _one_line(info).startswith("vehicle preset `ice3`: ")


def test_missing_preset_value(ice3_raw):
    raw = copy.deepcopy(ice3_raw)
    del raw["bogie"]["wheelbase_m"]
    with pytest.raises(ConfigError, match=r"`bogie.wheelbase_m` is required"):
        build_vehicle("half-bogie", raw)


@pytest.mark.parametrize(
    "mapping, match",
    [
        ({"primary_stiffness_n_per_m": -1.0}, r"`vehicle.primary_stiffness_n_per_m` must be > 0 N/m, got -1"),
        ({"static_wheel_load_n": -5.0}, r"`vehicle.static_wheel_load_n` must be > 0 N"),
        ({"model": "maglev"}, r"`vehicle.model` must be one of"),
        ({"model": "half-vehicle", "static_wheel_load_n": 1e5}, r"applies to moving-force, moving-mass only"),
        ({"model": "half-bogie", "train_cars": 2}, r"`vehicle.train_cars` applies to train only"),
        ({"model": "paper-quarter-bogie", "preset": "ice3"}, r"implies preset paper-quarter-bogie"),
        ({"preset": "ice4"}, r"`vehicle.preset` must be one of ice3, paper-quarter-bogie"),
        ({"mass": 1.0}, r"unknown config key `vehicle.mass`"),
    ],
)
def test_bad_vehicle_config_is_one_line(mapping, match):
    with pytest.raises(ConfigError, match=match) as info:
        VehicleConfig.from_mapping(mapping)
    _one_line(info)


def test_model_needs_data_the_preset_lacks():
    with pytest.raises(ConfigError, match="cannot build the half-vehicle model") as info:
        load_vehicle("half-vehicle", "paper-quarter-bogie")
    assert "quarter-bogie" in _one_line(info)


def test_wrong_preset_data_for_the_named_preset(ice3_raw):
    with pytest.raises(ConfigError, match="needs preset `paper-quarter-bogie`"):
        build_vehicle("paper-quarter-bogie", ice3_raw)
    with pytest.raises(ConfigError, match="needs preset `paper-quarter-bogie`"):
        build_vehicle(VehicleConfig(model="moving-force", preset="paper-quarter-bogie"), ice3_raw)
    # a bare model name takes whatever data it is given
    paper = load_preset("paper-quarter-bogie")
    assert build_vehicle("moving-force", paper).static_wheel_loads_n[0] == pytest.approx(8500 * G)


def test_moving_mass_load_below_its_own_weight():
    with pytest.raises(ConfigError, match="own weight"):
        load_vehicle(VehicleConfig(model="moving-mass", static_wheel_load_n=100.0))


def test_train_cars_out_of_range():
    with pytest.raises(ConfigError, match=r"must be in 1..8"):
        load_vehicle(VehicleConfig(model="train", train_cars=9))


def test_models_are_immutable():
    v = load_vehicle("half-vehicle", "ice3")
    with pytest.raises(ValueError):
        v.K[0, 0] = 0.0
    with pytest.raises(AttributeError):
        v.name = "x"
