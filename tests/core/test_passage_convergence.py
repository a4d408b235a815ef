"""Convergence of the coupled passage on the paper's case.

The case: Table 3 track (90 m), ``paper-quarter-bogie``, 360 km/h, the default German-low
profile scaled to the intervention limit (``build_scenario()`` defaults), wheel from 10 to 80 m.

Bounds: between dt = 1e-4 and 5e-5 s, and between 4 and 8 elements per bay,

* the maximum sleeper deflection (the Guérin d) changes by < 1 %,
* the 0.6 m moving average of the contact force changes by < 1 % — measured as the largest
  difference of the two moving-average histories, compared at the same wheel positions,
  relative to the peak of the moving average,
* the peak contact force changes by < 2 %.

The peak force is also compared between 8 and 16 elements per bay, to show that it is not
mesh dependent (the wheel crossing element nodes can excite the contact resonance).

Measured (C kernel), ratios new/old − 1:

==========================  =========  ================  ==========
pair                        d_max      moving average    peak force
==========================  =========  ================  ==========
dt 1e-4 → 5e-5, 4 el/bay    −0.01 %    0.15 %            −1.23 %
dt 1e-4 → 5e-5, 8 el/bay    −0.11 %    0.31 %            −1.22 %
4 → 8 el/bay, dt 1e-4       +0.13 %    0.35 %            +0.29 %
4 → 8 el/bay, dt 5e-5       +0.03 %    0.11 %            +0.30 %
8 → 16 el/bay, dt 1e-4      −0.10 %    0.26 %            −0.34 %
==========================  =========  ================  ==========

The peak force (166.5 / 167.0 / 166.4 kN at 4 / 8 / 16 el/bay) is mesh independent because
the contact flexibility includes the local shear compliance of the Timoshenko rail under the
wheel (``Track.local_flexibility``): the element's shape functions alone miss it, and the
interpolated deflection under a moving load would then have a slope jump ≈ F/κGA at every
node — a vertical velocity kick V·F/κGA ≈ 0.04 m/s per node at 100 m/s, forcing at the
element-passing frequency V/L_e (667 Hz at 4 el/bay, near the ~1 kHz contact resonance).
"""

from __future__ import annotations

import numpy as np
import pytest

from track_twin.scenario.assemble import build_scenario

CASES = [(1e-4, 4), (5e-5, 4), (1e-4, 8), (5e-5, 8), (1e-4, 16)]


@pytest.fixture(scope="module")
def runs():
    out = {}
    for dt, epb in CASES:
        r = build_scenario(dt_s=dt, elements_per_bay=epb).run()
        assert r.success, r.message
        out[(dt, epb)] = r
    return out


def moving_average(r, window_m: float = 0.6):
    """0.6 m (one bay) moving average of the wheel's contact force, at the window centres."""
    x, F = r.wheel_x_m[:, 0], r.contact_force_n[:, 0]
    n = max(int(round(window_m / (x[1] - x[0]))), 1)
    k = np.ones(n) / n
    return np.convolve(x, k, mode="valid"), np.convolve(F, k, mode="valid")


def changes(a, b) -> dict[str, float]:
    """Relative changes from run ``a`` to run ``b`` of the three quantities."""
    xa, ma = moving_average(a)
    xb, mb = moving_average(b)
    inside = (xa >= xb[0]) & (xa <= xb[-1])
    return {
        "d_max": np.max(b.sleeper_deflection_max_m) / np.max(a.sleeper_deflection_max_m) - 1,
        "moving_average": np.max(np.abs(ma[inside] - np.interp(xa[inside], xb, mb))) / np.max(ma),
        "peak_force": np.max(b.contact_force_n) / np.max(a.contact_force_n) - 1,
    }


def _check(runs, pairs, bounds):
    failures = []
    for ka, kb in pairs:
        c = changes(runs[ka], runs[kb])
        for name, bound in bounds.items():
            if not abs(c[name]) < bound:
                failures.append(
                    f"{name} changes by {100 * c[name]:+.2f} % (bound {100 * bound:g} %) from "
                    f"dt={ka[0]:g} s, {ka[1]} el/bay to dt={kb[0]:g} s, {kb[1]} el/bay"
                )
    assert not failures, "; ".join(failures)


def test_paper_case_is_dynamic(runs):
    # the check means something only if the case is far from static: DAF ~2, contact loss
    r = runs[(1e-4, 4)]
    assert r.steps == 7000 and r.dynamic_amplification > 1.5


def test_time_step_convergence(runs):
    _check(runs, [((1e-4, 4), (5e-5, 4)), ((1e-4, 8), (5e-5, 8))],
           {"d_max": 0.01, "moving_average": 0.01, "peak_force": 0.02})


def test_mesh_convergence_of_sleeper_deflection_and_average_force(runs):
    _check(runs, [((1e-4, 4), (1e-4, 8)), ((5e-5, 4), (5e-5, 8))],
           {"d_max": 0.01, "moving_average": 0.01})


def test_peak_force_is_mesh_independent(runs):
    """4 → 8 el/bay at both steps, and 8 → 16 el/bay: the peak contact force within 2 %."""
    _check(runs, [((1e-4, 4), (1e-4, 8)), ((5e-5, 4), (5e-5, 8)), ((1e-4, 8), (1e-4, 16))],
           {"peak_force": 0.02})
