r"""Dipped rail joint: the twin's P2 force against Jenkins et al. (1974).

Jenkins' formula (Jenkins et al., 1974), for a joint of total dip angle 2α passed at speed V by an
unsprung mass m_u carrying the static load P0:

.. math::
    P_2 = P_0 + 2\alpha V \sqrt{\frac{m_u}{m_u + m_t}}
          \left[1 - \frac{c_t \pi}{4\sqrt{k_t (m_u + m_t)}}\right] \sqrt{k_t m_u}

Equivalent track parameters, all from the twin's own track (Table 3, 4 el/bay), at the joint:

* k_t — static point stiffness, 1 / (deflection under a unit load) from
  :func:`static_response` (79.6 MN/m);
* m_t, c_t — from the point dynamic stiffness :math:`D(\omega) = 1/H(\omega)` of
  :func:`receptance`, written as a single-mass track :math:`D = k_t - \omega^2 m_t + i\omega c_t`
  at the P2 frequency itself, :math:`f_2 = \sqrt{k_t/(m_u + m_t)}/2\pi` (a fixed point, 4
  iterations): m_t = (k_t − Re D)/ω², c_t = Im D/ω (230 kg, 4.6 kN·s/m at 42.3 Hz).  That is
  Jenkins' lumped track fitted where P2 happens; the static k_t keeps the formula's meaning.

The wheel is the moving mass of the ``paper-quarter-bogie`` preset (m_u = 900 kg, P0 = 83.4 kN):
above the 3.8 Hz primary suspension the sprung mass does not take part in P2 (Jenkins'
assumption).  The dip has the shape Jenkins assumed — two straight legs meeting at the joint
with a slope change 2α — with 2 m legs, each reached from level rail through a half-cosine
slope transition 3 m long (a sharp kink there would start a P2-like transient of its own; the
3 m transition lasts ~2.5 P2 periods and the residue has decayed before the joint: the filtered
force on the straight leg stays within 3 % of P0).

P2 is the maximum, within one P2 period after the joint, of the force low-passed by a 4th-order
Butterworth filter at 100 Hz run forward and backward (zero phase, gain 0.999 at 42 Hz): P1,
the short wheel/rail-mass impact peak right after the joint, is removed; cut-offs from 75 to
150 Hz move P2 by 1.1 %, 200 Hz starts to let P1 through (+5 %).

Tolerance ±15 % on P2 (the requirement).  Measured with 2α = 5 mrad: P2 = 112.4 kN against
122.7 kN (0.92) at 120 km/h, 123.7 against 142.4 kN (0.87) at 180 km/h.  The twin's dynamic
increment P2 − P0 is 0.68–0.74 of Jenkins', close to what the lumped wheel + track-mass model
behind the formula gives when the track mass shares the wheel's momentum at P1 (factor
m_u/(m_u + m_t) = 0.80): 0.93 and 0.86 of that, checked within ±15 % too.  For a larger 2αV
(10 mrad at 180 km/h, increment > P0) the total P2 falls outside ±15 % (0.83) for that reason,
and the wheel loses contact after P1; the increment is not exactly linear in 2α either
(Hertz contact: 2.5 → 5 mrad multiplies it by 1.90 at 120 km/h, 2.04 at 180 km/h).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from track_twin.core.integrator import IntegrationConfig
from track_twin.core.passage import PassageConfig, run_passage
from track_twin.core.profile import Profile
from track_twin.core.track import Track, TrackConfig, receptance, static_response
from track_twin.scenario.presets import load_vehicle

JOINT_X = 30.3  # mid-bay of the 60 m model (sleepers every 0.6 m from 0)
LEG_M, TRANSITION_M = 2.0, 3.0
DT = 5e-5


@pytest.fixture(scope="module")
def setup():
    track = Track(TrackConfig(length_m=60.0))
    wheel = load_vehicle("moving-mass", preset="paper-quarter-bogie")
    m_u = float(wheel.M[0, 0])
    P0 = float(wheel.static_wheel_loads_n[0])
    k_t = 1.0 / static_response(track, JOINT_X, 1.0).deflection_under_loads_m[0]
    m_t = c_t = 0.0
    for _ in range(4):
        f2 = np.sqrt(k_t / (m_u + m_t)) / (2 * np.pi)
        D = 1.0 / receptance(track, JOINT_X, [f2]).receptance_m_per_n[0]
        w = 2 * np.pi * f2
        m_t, c_t = (k_t - D.real) / w**2, D.imag / w
    f2 = np.sqrt(k_t / (m_u + m_t)) / (2 * np.pi)
    return {"track": track, "wheel": wheel, "m_u": m_u, "P0": P0, "k_t": k_t, "m_t": m_t,
            "c_t": c_t, "f2": f2}


def jenkins_p2(s, two_alpha, V):
    m_u, m_t, k_t, c_t = s["m_u"], s["m_t"], s["k_t"], s["c_t"]
    bracket = 1 - c_t * np.pi / (4 * np.sqrt(k_t * (m_u + m_t)))
    return s["P0"] + two_alpha * V * np.sqrt(m_u / (m_u + m_t)) * bracket * np.sqrt(k_t * m_u)


def dip(two_alpha: float, length_m: float = 60.0) -> Profile:
    """Rail level (m, up): V-shaped dip of total angle 2α at JOINT_X, legs LEG_M long, each
    reached through a half-cosine slope transition TRANSITION_M long."""
    a = two_alpha / 2
    s_grid = np.linspace(0.0, LEG_M + TRANSITION_M, 20001)
    slope = np.where(s_grid <= LEG_M, a, a * 0.5 * (1 + np.cos(np.pi * (s_grid - LEG_M) / TRANSITION_M)))
    climb = np.concatenate([[0.0], np.cumsum(0.5 * (slope[1:] + slope[:-1]) * np.diff(s_grid))])
    x = np.arange(0.0, length_m + 1e-9, 0.005)
    s = np.minimum(np.abs(x - JOINT_X), s_grid[-1])
    return Profile(x, -(climb[-1] - np.interp(s, s_grid, climb)))


def passage_force(s, two_alpha, V, cutoff_hz=100.0):
    p = PassageConfig(speed_m_s=V, start_x_m=JOINT_X - LEG_M - TRANSITION_M - 3.0,
                      end_x_m=JOINT_X + 4.0, lead_in_m=0.0, monitor_x_m=())
    r = run_passage(s["track"], s["wheel"], passage=p, integration=IntegrationConfig(dt_s=DT),
                    hertz_coefficient=s["wheel"].hertz_coefficient, irregularity=dip(two_alpha))
    assert r.success, r.message
    x, F = r.wheel_x_m[:, 0], r.contact_force_n[:, 0]
    low = sosfiltfilt(butter(4, cutoff_hz, fs=1 / DT, output="sos"), F)
    after = (x >= JOINT_X) & (x <= JOINT_X + V / s["f2"])
    leg = (x > JOINT_X - LEG_M + 0.2) & (x < JOINT_X - 0.3)
    return {"P1": F[after].max(), "P2": low[after].max(), "leg": low[leg], "min": F.min()}


def test_equivalent_track(setup):
    # sanity of the derived lumped track (values quoted in the docstring)
    assert 7.0e7 < setup["k_t"] < 9.0e7
    assert 150.0 < setup["m_t"] < 350.0  # a few metres of rail plus a sleeper share
    assert 0.0 < setup["c_t"] < 2.0e4
    assert 35.0 < setup["f2"] < 50.0


@pytest.mark.parametrize("kmh", [120.0, 180.0])
def test_p2_against_jenkins(setup, kmh):
    two_alpha, V = 0.005, kmh / 3.6
    res = passage_force(setup, two_alpha, V)
    P0 = setup["P0"]
    # the wheel arrives at the joint in steady state and stays in contact
    assert np.max(np.abs(res["leg"] / P0 - 1)) < 0.03
    assert res["min"] > 0.2 * P0
    assert res["P1"] > res["P2"] > 1.2 * P0
    P2_j = jenkins_p2(setup, two_alpha, V)
    assert res["P2"] == pytest.approx(P2_j, rel=0.15), (
        f"P2 = {res['P2'] / 1e3:.1f} kN, Jenkins {P2_j / 1e3:.1f} kN"
    )
    # the increment against the lumped wheel + track-mass model Jenkins' formula idealises:
    # momentum shared with the track mass at P1, then the P2 oscillation of both masses
    m_u, m_t = setup["m_u"], setup["m_t"]
    lumped = (P2_j - P0) * m_u / (m_u + m_t)
    assert res["P2"] - P0 == pytest.approx(lumped, rel=0.15)


def test_p2_filter_choice_does_not_matter(setup):
    V = 180 / 3.6
    # between 75 and 150 Hz P2 moves by 1.1 % (measured); 200 Hz would let P1 in (+5 %)
    p = [passage_force(setup, 0.005, V, cutoff_hz=fc)["P2"] for fc in (75.0, 100.0, 150.0)]
    assert max(p) / min(p) - 1 < 0.015
