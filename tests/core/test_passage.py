"""The coupled vehicle/track passage: backends, static start, low-speed statics, linearity, a
moving-oscillator benchmark and bad input.

References are independent of the code under test: the static response of the track
(:func:`static_response`, a separate solve), the vehicle's static balance written from its
matrices, and — for the moving oscillator — a modal Galerkin solution of a simply supported
Euler–Bernoulli beam written here and integrated with scipy's ``solve_ivp`` (DOP853).

Tolerances, each with its reason:

* C kernel vs numpy reference, 1e-10 relative: the two loops do the same arithmetic; the C
  kernel's only approximations are the windowed columns of A_t^-1 (truncated below 1e-16 of
  their peak) and a different factorisation order, so they agree to round-off (~1e-14 measured).
* static start, 1e-9 relative: a direct banded solve of a well-conditioned system (~1e-13).
* low speed, 0.5 %: the required bound.  What remains physically at 15 km/h is the sleeper-passing
  variation of the static deflection felt through the wheel inertia and the 3.8 Hz suspension
  mode (~0.05 % on a shear-stiff rail, ~0.35 % on the UIC60 Timoshenko rail once the local shear
  deflection under the wheel is counted); 0.5 % leaves room for that and nothing else.
* linearity, 1e-6 relative: the required bound (the track is linear; measured ~1e-14).
* moving oscillator, 1e-3 of the peak: see :func:`test_moving_oscillator_on_simply_supported_beam`.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.signal import butter, sosfiltfilt

from track_twin.core.errors import ConfigError, InputError, TrackTwinError
from track_twin.core.integrator import IntegrationConfig
from track_twin.core.passage import PassageConfig, run_passage, track_response
from track_twin.core.passage.kernel import kernel_expected
from track_twin.core.profile import Profile, read_profile_csv
from track_twin.core.track import Track, TrackConfig, static_response
from track_twin.core.vehicles import GRAVITY_M_S2, build_vehicle
from track_twin.scenario.presets import load_vehicle
from track_twin.scenario.assemble import build_scenario

VEHICLES = (
    "moving-force",
    "moving-mass",
    "quarter-bogie",
    "half-bogie",
    "half-vehicle",
    "train",
    "paper-quarter-bogie",
)

# The kernel is part of the build: a missing one fails these tests (backend="c" raises)
# unless TRACK_TWIN_NO_KERNEL=1 asks for the numpy loop.
needs_kernel = pytest.mark.skipif(not kernel_expected(), reason="TRACK_TWIN_NO_KERNEL=1: numpy loop only")


def _hertz(vehicle):
    from track_twin.core.contact import ContactConfig

    if np.asarray(vehicle.M).shape[0] == 0:
        return None
    return ContactConfig().coefficient(vehicle.wheel_radius_m, vehicle.hertz_coefficient)


class Case:
    """A vehicle on a track long enough for it: 30 m, or 240 m for the 8-car train (~197 m of
    axles), the last wheel starting 10 m in (about 12/β from the end, see track.py)."""

    def __init__(self, name: str, elements_per_bay: int = 4):
        self.vehicle = load_vehicle(name)
        self.C_H = _hertz(self.vehicle)
        self.extent = float(-np.min(self.vehicle.wheel_offsets_m))
        length = 30.0 if self.extent < 10.0 else 240.0
        self.track = Track(TrackConfig(length_m=length, elements_per_bay=elements_per_bay))
        self.start = 10.2  # a sleeper (17 bays)

    def passage(self, speed_m_s: float, travel_m: float, **kw) -> PassageConfig:
        return PassageConfig(
            speed_m_s=speed_m_s, start_x_m=self.start, end_x_m=self.start + self.extent + travel_m,
            monitor_x_m=(), **kw,
        )

    def run(self, passage, dt=1e-4, **kw):
        return run_passage(
            self.track, self.vehicle, passage=passage, integration=IntegrationConfig(dt_s=dt),
            hertz_coefficient=self.C_H, **kw,
        )


@pytest.fixture(scope="module", params=VEHICLES)
def case(request):
    return Case(request.param)


def _short_wave(track: Track) -> Profile:
    """1 mm amplitude, 3.1 m wavelength (not commensurate with the 0.6 m bay)."""
    x = np.arange(0.0, track.node_x_m[-1] + 0.025, 0.025)
    return Profile(x, 1e-3 * np.sin(2 * np.pi * x / 3.1))


# --------------------------------------------------------------------------------------------
# 1. contract over every vehicle model
# --------------------------------------------------------------------------------------------


@needs_kernel
def test_c_kernel_equals_numpy_reference(case):
    # 50 m/s over an irregularity: enough dynamics (DAF ~1.6) to exercise the Newton loop.
    # 0.5 m of travel for the train (32 wheels: the numpy loop is the slow one), 1 m otherwise.
    travel = 0.5 if case.extent > 10 else 1.0
    p = case.passage(50.0, travel, lead_in_m=0.3)
    prof = _short_wave(case.track)
    rc = case.run(p, irregularity=prof, backend="c")
    rn = case.run(p, irregularity=prof, backend="numpy")
    assert rc.success and rn.success and rc.backend == "c" and rn.backend == "numpy"
    assert rc.steps == rn.steps >= 100
    if case.C_H is not None:
        assert rn.dynamic_amplification > 1.2  # the check is not on a quasi-static run
    for attr in (
        "contact_force_n", "rail_deflection_under_wheel_m", "vehicle_state_m",
        "sleeper_deflection_max_m", "ballast_compression_max_m", "rail_seat_load_max_n",
        "rail_deflection_max_m",
    ):
        a, b = getattr(rc, attr), getattr(rn, attr)
        scale = np.max(np.abs(b)) if b.size else 1.0
        assert np.max(np.abs(a - b), initial=0.0) <= 1e-10 * scale, attr


def test_starts_from_static_equilibrium(case):
    r = case.run(case.passage(15 / 3.6, 0.1))
    veh = case.vehicle
    F0 = r.contact_force_n[0]
    np.testing.assert_allclose(F0, veh.static_wheel_loads_n, rtol=1e-9)
    # the track under the wheels: its steady moving state under F0 (the run-in), which at
    # 15 km/h differs from the static deflection of an independent solve only by the slight
    # dynamic effect of the moving loads (measured <= 2.2e-4 relative; 2e-3 allows for it
    # and still fails a start with the track at rest or a wrong load)
    st = static_response(case.track, r.wheel_x_m[0], F0)
    np.testing.assert_allclose(r.rail_deflection_under_wheel_m[0], st.deflection_under_loads_m, rtol=2e-3)
    # the vehicle: K q0 + E F0 = g (its static balance with the contact forces, N)
    if veh.M.shape[0]:
        q0 = r.vehicle_state_m[0]
        resid = veh.K @ q0 - veh.gravity_n
        resid[list(veh.wheel_dofs)] += F0
        assert np.max(np.abs(resid)) <= 1e-9 * np.max(veh.gravity_n)
        # and the wheels sit on the rail at the Hertz compression of their static load
        delta = q0[list(veh.wheel_dofs)] - r.rail_deflection_under_wheel_m[0]
        np.testing.assert_allclose(delta, (F0 / case.C_H) ** (2 / 3), rtol=1e-9)


def test_no_start_up_jolt(case):
    """Smooth track, 15 km/h: the contact force of every wheel over the first 0.1 s stays
    within 0.5 % of its static load (a start away from equilibrium rings the ~1 kHz contact
    mode and the suspension at once, by far more than this)."""
    r = case.run(case.passage(15 / 3.6, 15 / 3.6 * 0.1))
    dev = np.max(np.abs(r.contact_force_n / r.static_wheel_loads_n - 1.0))
    assert r.success
    assert dev < 5e-3, (
        f"{case.vehicle.name}: contact force deviates {100 * dev:.2f} % from the static load in "
        "the first 0.1 s at 15 km/h on a smooth track (see the docstring of "
        "test_low_speed_smooth_track_gives_static_load for the known cause)"
    )


# --------------------------------------------------------------------------------------------
# 2. smooth track, low speed
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("elements_per_bay", [4, 8])
@pytest.mark.parametrize("name", VEHICLES)
def test_low_speed_smooth_track_gives_static_load(name, elements_per_bay):
    """15 km/h over 1.2 m (two bays) of smooth track: F = static load within 0.5 %.

    The rail deflection under a wheel includes the local shear deflection of the Timoshenko
    rail under the load (``Track.local_flexibility``, ≈ F·ξ(1-ξ)·L_e/κGA, 15 µm mid-element at
    83 kN), which the element's shape functions miss: without it the slope of the deflection
    under a moving load jumps by ≈ F/κGA ≈ 4e-4 at every node and kicks the wheel at each node
    crossing (a 0.7–1.3 % force ripple at 4 and 8 elements per bay that does not shrink with
    the mesh).
    """
    c = Case(name, elements_per_bay)
    r = c.run(c.passage(15 / 3.6, 1.2))
    assert r.success and r.steps > 2500
    dev = np.max(np.abs(r.contact_force_n / r.static_wheel_loads_n - 1.0))
    assert dev < 5e-3, f"{name}, {elements_per_bay} el/bay: max |F/P0 - 1| = {100 * dev:.2f} % > 0.5 %"


# --------------------------------------------------------------------------------------------
# 3. linearity: the track response to the coupled run's forces is the coupled track response
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper-quarter-bogie", "half-vehicle"])
def test_track_response_reproduces_coupled_solution(name):
    c = Case(name)
    ic = IntegrationConfig(dt_s=1e-4)
    prof = _short_wave(c.track)
    p = c.passage(50.0, 3.0, lead_in_m=0.5)
    r = run_passage(c.track, c.vehicle, passage=p, integration=ic, hertz_coefficient=c.C_H, irregularity=prof)
    assert r.success and r.dynamic_amplification > 1.2
    tr = track_response(c.track, r.wheel_x_m, r.contact_force_n, integration=ic)
    for attr in (
        "sleeper_deflection_max_m", "sleeper_deflection_min_m", "ballast_compression_max_m",
        "rail_seat_load_max_n", "rail_deflection_under_wheel_m", "rail_deflection_max_m",
    ):
        a, b = getattr(tr, attr), getattr(r, attr)
        assert np.max(np.abs(a - b)) <= 1e-6 * np.max(np.abs(b)), attr


# --------------------------------------------------------------------------------------------
# 4. moving oscillator on a simply supported beam (modal Galerkin reference)
# --------------------------------------------------------------------------------------------

# Beam of the size of Yang & Yau's (1997) benchmark span: L = 25 m, m = 2303 kg/m; EI chosen
# for a 4.0 Hz first mode.  2-DOF vehicle: sprung mass on a damped spring tuned to the beam's
# first mode (the interaction is then strongest), over an unsprung wheel on a Hertz contact.
L_B, M_B, EI_B = 25.0, 2303.0, 5.83e9
M_S, M_W, K_1, C_1 = 5750.0, 500.0, 3.63e6, 1.45e4
C_H_B = 1.0e11
V_B = 100 / 3.6


def _beam_track() -> Track:
    # Euler–Bernoulli limit of the Timoshenko rail: a huge area with a tiny density keeps ρA
    # and makes shear (∝ EI/κGA) and rotary inertia (∝ ρI) negligible (< 1e-4 on mode 1).
    # "No supports": every sleeper is a 1 g mass tied to the rail by a stiff pad (so the
    # sleeper at mid-span records the rail's deflection history) and to the ground by a
    # 1e-3 N/m spring; all support damping is zero.
    area = 1.0e4
    cfg = TrackConfig(
        length_m=L_B, sleeper_spacing_m=0.5, elements_per_bay=2, rail_area_m2=area,
        rail_second_moment_m4=EI_B / 210e9, density_kg_m3=M_B / area, shear_coefficient=1.0,
        pad_stiffness_n_per_m=1e10, pad_damping_ns_per_m=0.0, sleeper_mass_kg=1e-3,
        ballast_stiffness_n_per_m=1e-3, ballast_damping_ns_per_m=0.0,
        subgrade_stiffness_n_per_m=None, boundary="pinned",
    )
    return Track(cfg)


def _modal_reference(t_eval: np.ndarray, n_modes: int = 16):
    """Simply supported Euler–Bernoulli beam, modes sin(jπx/L), with the 2-DOF oscillator on
    the same Hertz law; starts at static equilibrium with the wheel at x = 0.  Returns the
    mid-span deflection, the sprung-mass and wheel displacements and the contact force."""
    g = GRAVITY_M_S2
    lam = np.arange(1, n_modes + 1) * np.pi / L_B
    w2 = EI_B / M_B * lam**4
    mod_mass = M_B * L_B / 2
    n = n_modes

    def contact(y, x):
        phi = np.sin(lam * x)
        return phi, C_H_B * max(y[2 * n + 1] - phi @ y[:n], 0.0) ** 1.5

    def rhs(t, y):
        phi, P = contact(y, min(V_B * t, L_B))
        vs, vw = y[2 * n + 2], y[2 * n + 3]
        fs = K_1 * (y[2 * n] - y[2 * n + 1]) + C_1 * (vs - vw)
        return np.concatenate(
            [y[n : 2 * n], -w2 * y[:n] + phi * P / mod_mass, [vs, vw, g - fs / M_S, g + (fs - P) / M_W]]
        )

    P0 = (M_S + M_W) * g
    y0 = np.zeros(2 * n + 4)
    y0[2 * n + 1] = (P0 / C_H_B) ** (2 / 3)
    y0[2 * n] = y0[2 * n + 1] + M_S * g / K_1
    sol = solve_ivp(rhs, (0.0, L_B / V_B), y0, method="DOP853", rtol=1e-10, atol=1e-13,
                    t_eval=t_eval, max_step=2e-4)
    assert sol.success
    y = sol.y
    mid = np.sin(lam * L_B / 2) @ y[:n]
    force = np.array([contact(y[:, i], min(V_B * t, L_B))[1] for i, t in enumerate(t_eval)])
    return mid, y[2 * n], y[2 * n + 1], force


def test_moving_oscillator_on_simply_supported_beam():
    """Mid-span deflection history, sprung-mass displacement and contact force of a 2-DOF
    oscillator crossing a simply supported beam at 100 km/h, against the modal solution.

    Tolerance 1e-3 of each quantity's peak (dynamic part for the oscillator): the reference
    changes by 6e-5 between 16 and 24 modes (truncation) and by < 1e-8 with its tolerance; the
    twin changes by 2e-6 between dt = 1e-4 and 5e-5 s.  Measured differences are ~6e-5; 1e-3
    is still ~30× tighter than the 3 % dynamic amplification of the mid-span deflection that
    the test is about, and fails for a wrong mass, stiffness, gravity or coupling.
    Measured: mid-span 6.0e-5, sprung mass 5.3e-5 (of peak); 50 Hz low-passed force 3.2e-4.
    """
    track = _beam_track()
    veh = build_vehicle("quarter-bogie", {
        "name": "moving oscillator", "wheel_radius_m": 0.46,
        "quarter_bogie": {"wheel_mass_kg": M_W, "sprung_mass_kg": M_S,
                          "primary_stiffness_n_per_m": K_1, "primary_damping_ns_per_m": C_1},
    })
    p = PassageConfig(speed_m_s=V_B, start_x_m=0.0, end_x_m=L_B, lead_in_m=0.0, monitor_x_m=(L_B / 2,))
    r = run_passage(track, veh, passage=p, integration=IntegrationConfig(dt_s=1e-4), hertz_coefficient=C_H_B)
    assert r.success and r.steps == 9000
    mid, zs, zw, force = _modal_reference(r.time_s)

    def rel(a, b):
        return np.max(np.abs(a - b)) / np.max(np.abs(b))

    static_mid = (M_S + M_W) * GRAVITY_M_S2 * L_B**3 / (48 * EI_B)
    assert 1.02 < np.max(mid) / static_mid < 1.06  # a dynamic case (+3 %), not a static one
    assert rel(r.monitor_deflection_m[:, 0], mid) < 1e-3
    zs_t = r.vehicle_state_m[:, 0]
    assert rel(zs_t - zs_t[0], zs - zs[0]) < 1e-3
    zw_t = r.vehicle_state_m[:, 1]
    assert rel(zw_t - zw_t[0], zw - zw[0]) < 1e-3
    # contact force: below 50 Hz (beam and oscillator modes) the dynamic part agrees to 1e-3;
    # the raw force also carries a ±90 N ring of the ~300 Hz wheel-on-contact mode excited by
    # the wheel crossing element nodes (3 % of the ±3 kN dynamic part, 0.15 % of the load),
    # hence 0.5 % of the static load on the raw signal
    P0 = (M_S + M_W) * GRAVITY_M_S2
    low = butter(4, 50.0, fs=1 / r.dt_s, output="sos")
    assert rel(sosfiltfilt(low, r.contact_force_n[:, 0] - P0), sosfiltfilt(low, force - P0)) < 1e-3
    assert np.max(np.abs(r.contact_force_n[:, 0] - force)) < 5e-3 * P0
    # the envelope the passage keeps per node agrees with the history's maximum
    i_mid = int(np.argmin(np.abs(track.node_x_m - L_B / 2)))
    assert r.rail_deflection_max_m[i_mid] == pytest.approx(np.max(mid), rel=1e-3)


# --------------------------------------------------------------------------------------------
# 7. bad input: one-line errors
# --------------------------------------------------------------------------------------------


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert text and "\n" not in text
    return text


def test_unknown_vehicle():
    with pytest.raises(ConfigError) as e:
        load_vehicle("tram")
    assert "unknown vehicle `tram`" in _one_line(e.value)
    with pytest.raises(ConfigError) as e:
        build_scenario(vehicle="tram")
    assert "tram" in _one_line(e.value)


@pytest.mark.parametrize("speed", [0.0, -3.0])
def test_speed_not_positive(speed):
    with pytest.raises(ConfigError) as e:
        PassageConfig(speed_m_s=speed)
    assert "speed_m_s" in _one_line(e.value)
    with pytest.raises(ConfigError) as e:
        build_scenario(speed_kmh=speed, smooth=True)
    assert "speed" in _one_line(e.value)


@pytest.mark.parametrize(
    "body, words",
    [
        ("x_m,level_m\n0,0\n1,abc\n2,0\n", ["line 3", "not a number"]),
        ("0,0\nfoo,0.001\n", ["line 2", "position"]),
        ("0,0\nnan,0.001\n2,0\n", ["line 2", "position", "missing"]),
        # NaN levels over more than the 1 m gap the reader may interpolate
        ("\n".join(f"{0.1 * i:.1f},{'nan' if 10 <= i < 30 else '0'}" for i in range(60)), ["gap"]),
    ],
)
def test_bad_profile_csv(tmp_path, body, words):
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(InputError) as e:
        read_profile_csv(path)
    msg = _one_line(e.value)
    assert all(w in msg for w in words), msg
    with pytest.raises(InputError) as e:
        build_scenario(irregularity_csv=str(path), max_gap_m=1.0)
    assert _one_line(e.value) == msg


def test_passage_refuses_nan_levels_unless_asked(tmp_path):
    """A passage over a profile with a short NaN gap: refused by default (one line naming the
    gap), run over the interpolated rail with ``max_gap_m``."""
    path = tmp_path / "gap.csv"
    path.write_text("\n".join(f"{0.1 * i:.1f},{'nan' if i == 300 else '0.0'}" for i in range(901)))
    with pytest.raises(InputError) as e:
        build_scenario(irregularity_csv=str(path))
    assert "gap" in _one_line(e.value) and "x = 30" in _one_line(e.value)
    sc = build_scenario(irregularity_csv=str(path), max_gap_m=0.5)
    assert np.all(np.isfinite(sc.profile.level_m)) and any("interpolated" in n for n in sc.notes)


def test_dt_too_large_for_contact():
    sc = build_scenario(dt_s=3e-4, smooth=True)
    with pytest.raises(ConfigError) as e:
        sc.run()
    msg = _one_line(e.value)
    assert "dt_s" in msg and "contact" in msg and "Hz" in msg
    # ... while a step that resolves it runs
    assert build_scenario(dt_s=1e-4, smooth=True, speed_kmh=100).run().success


def test_errors_share_the_root():
    for exc in (ConfigError("x"), InputError("y")):
        assert isinstance(exc, TrackTwinError)
