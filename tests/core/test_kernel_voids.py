"""Voided sleepers in the compiled kernel: held to the numpy reference loop (run_numpy_voids)
step for step, and a void-free track through the voids entry point equal to the plain passage
bit for bit.

Tolerance 1e-12 of each quantity's largest value: the kernel solves with the split L D L^T factor
and the Woodbury identity over windowed columns (dropped rows below 1e-16 of the peak), the
reference refactors the step matrix of each open set; both are exact up to round-off, which
the void-free kernel already shows at ~1e-14 on the histories.  The final accelerations carry
the round-off of the stiffest modes (~1e-12 relative also without voids): 1e-11 there.
"""

from __future__ import annotations

import numpy as np
import pytest

from track_twin.core.carry_over import void_rest_state
from track_twin.core.integrator import IntegrationConfig
from track_twin.core.passage import ConstantLoads, PassageConfig, run_passage
from track_twin.core.passage import kernel
from track_twin.core.passage.kernel import kernel_expected
from track_twin.core.passage.problem import prepare
from track_twin.scenario.assemble import build_scenario

needs_kernel = pytest.mark.skipif(not kernel_expected(), reason="TRACK_TWIN_NO_KERNEL=1: numpy loop only")

HISTORIES = (
    "contact_force_n", "rail_deflection_under_wheel_m", "vehicle_state_m", "monitor_deflection_m",
    "sleeper_deflection_max_m", "sleeper_deflection_min_m", "ballast_compression_max_m",
    "rail_seat_load_max_n", "rail_seat_load_min_n", "rail_deflection_max_m",
    "rail_deflection_min_m", "support_compression_max_m",
)


@pytest.fixture(scope="module")
def coupled():
    """The bench's quick coupled case: 1/4 bogie at 360 km/h over the scaled German-low
    profile, 10 to 14 m (400 steps)."""
    return build_scenario({"passage": {"start_x_m": 10.0, "end_x_m": 14.0}},
                          vehicle="paper-quarter-bogie", speed_kmh=360.0)


def _voids(track, settle_m: dict[int, float]) -> np.ndarray:
    tau = np.zeros(track.sleeper_x_m.size)
    for j, t in settle_m.items():
        tau[j] = t
    return void_rest_state(track, tau).void_m


def _assert_same(c, n, rel=1e-12):
    assert c.success and n.success and c.steps == n.steps
    for name in HISTORIES:
        a, b = getattr(c, name), getattr(n, name)
        scale = np.max(np.abs(b)) if b.size else 1.0
        assert np.max(np.abs(a - b), initial=0.0) <= rel * scale, name
    for k, tol in (("u", rel), ("v", rel), ("a", 10 * rel), ("F", rel)):
        a, b = c.final_state[k], n.final_state[k]
        assert np.max(np.abs(a - b), initial=0.0) <= tol * np.max(np.abs(b)), k
    assert np.array_equal(c.support_open_steps, n.support_open_steps)


@needs_kernel
def test_coupled_passage_over_a_hanging_sleeper_c_equals_numpy(coupled):
    """One sleeper at 12 m settled 1 mm: it hangs at rest (void 0.9 mm), the wheel closes it
    and it reopens behind; the kernel's passage equals the reference's."""
    track = coupled.track
    J = int(np.argmin(np.abs(track.sleeper_x_m - 12.0)))
    g = _voids(track, {J: 1.0e-3})
    assert np.flatnonzero(g > 0).tolist() == [J]
    c = coupled.run(void_m=g, backend="c")
    n = coupled.run(void_m=g, backend="numpy")
    assert c.backend == "c-voids" and n.backend == "numpy-voids"
    _assert_same(c, n)
    assert 0 < c.support_open_steps[J] < c.steps  # it opened and closed
    # the law's d is the compression beyond the void, and the void did close under the wheel
    assert 0 < c.support_compression_max_m[J] < c.sleeper_deflection_max_m[J] - 0.5 * g[J]


@needs_kernel
def test_moving_force_over_three_voids_c_equals_numpy():
    """Prescribed forces (no vehicle DOFs: the other contact branch), three neighbouring voids
    of different depths, one the load never closes; the active set iterates (more than one
    solve in some steps) and the kernel settles on the same sets as the reference."""
    from track_twin.core.track import Track

    track = Track()
    J = int(np.argmin(np.abs(track.sleeper_x_m - 42.0)))
    g = _voids(track, {J: 6e-4, J + 1: 4e-4, J - 2: 5e-3})
    assert np.sum(g > 0) == 3
    veh = ConstantLoads(np.array([1.2e5]))
    cfg = PassageConfig(speed_m_s=80.0, start_x_m=40.0, end_x_m=44.0, run_in_m=0.0)
    c = run_passage(track, veh, passage=cfg, void_m=g, backend="c")
    n = run_passage(track, veh, passage=cfg, void_m=g, backend="numpy")
    _assert_same(c, n)
    steps = c.support_open_steps[g > 0]
    assert steps.min() < c.steps  # the load closes the shallow voids
    assert c.support_open_steps[J - 2] == c.steps  # and never the 5 mm one


@needs_kernel
def test_kernel_set_iteration_counters_equal_the_reference(coupled):
    """The raw loops: the same Newton and active-set counters (the same work was done)."""
    from track_twin.core.passage.voids import run_numpy_voids

    track = coupled.track
    integ = IntegrationConfig()
    J = int(np.argmin(np.abs(track.sleeper_x_m - 12.0)))
    g = _voids(track, {J: 1.0e-3, J + 1: 8e-4})
    wx = 11.0 + np.arange(300)[:, None] * 100.0 * integ.dt_s
    P = prepare(track, ConstantLoads(np.array([1.0e5])), wx, np.zeros_like(wx),
                np.full_like(wx, 1e5), integ, 0.0, ())
    c = kernel.run(P, g)
    n = run_numpy_voids(P, g)
    assert c["status"] == n["status"] == 0
    assert np.array_equal(c["support_open_steps"], n["support_open_steps"])
    assert c["support_set_iterations_max"] == n["support_set_iterations_max"] >= 2
    assert c["support_set_unsettled"] == n["support_set_unsettled"]
    for key in ("d_max", "rs_max", "w_max", "bc_max"):
        scale = np.max(np.abs(n[key]))
        assert np.max(np.abs(c[key] - n[key])) <= 1e-12 * scale, key


@needs_kernel
def test_void_free_track_through_the_voids_entry_is_the_plain_kernel_bit_for_bit(coupled):
    """All voids zero: run_passage runs the plain kernel (backend "c", no void fields), and the
    kernel itself given a zero void field takes the void-free loop: every output identical."""
    zeros = np.zeros(coupled.track.sleeper_x_m.size)
    a = coupled.run(backend="c")
    b = coupled.run(backend="c", void_m=zeros)
    assert a.backend == b.backend == "c" and b.void_m is None and b.support_open_steps is None
    for name in HISTORIES[:-1]:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for k in a.final_state:
        assert np.array_equal(a.final_state[k], b.final_state[k]), k
    track = coupled.track
    integ = IntegrationConfig()
    wx = 11.0 + np.arange(200)[:, None] * 100.0 * integ.dt_s
    P = prepare(track, ConstantLoads(np.array([1.0e5])), wx, np.zeros_like(wx),
                np.full_like(wx, 1e5), integ, 0.0, ())
    x, y = kernel.run(P), kernel.run(P, zeros)
    assert "support_open_steps" not in y
    for key in ("F_hist", "w_hist", "d_max", "d_min", "bc_max", "rs_max", "rs_min", "w_max", "w_min"):
        assert np.array_equal(x[key], y[key]), key
