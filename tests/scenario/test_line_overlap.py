"""The windows of a line give, away from its ends, the settlement of one long model.

A 400 m line is predicted in windows of 100 m kept and as one model over the whole of it; every
window runs its wheels ``overlap_m`` before what it keeps and ``tail_m`` after it, and every
model runs to the same N (``prediction.n_max``).  What differs between a window and the long
model, and the tolerance it gives on the settlement of each kept sleeper:

* the window's wheels start from a static pose, the long model's arrive moving: the
  difference is a free vibration of the vehicle.  Its fast modes (the wheel on the track,
  tens of Hz) die out within metres; the sprung mass's decays by e every ``wake_length_m``
  (``l_w = v / sigma`` of the slowest mode, 46 m for the default vehicle at 100 m/s).  Its
  force is at most the dynamic force the suspension puts on the sprung mass in the long
  model, a fraction ``A`` of the static wheel load, so at the kept range, ``D`` metres on,
  the wheel force, and the sleepers' deflections (the track is linear), differ by at most
  ``A e^(-D / l_w) / (1 - A)`` of their own;
* Guérin's law turns a relative change of deflection into ``beta`` times that change of
  settlement (``tau ~ d^beta``), so per sleeper ``|tau_w - tau_L| <= beta A e^(-D/l_w) / (1 - A)
  tau_L``;
* the window's end: the rail's bending reach (``1 / beta_rail`` = 0.84 m, so e^-24 over the
  20 m tail) and the carry-over's (the same beam) are negligible; the wheel span of the
  one-wheel vehicle is 0;
* the lead-in's own settlement is wrong (it is in the wake) and changes the level the next
  block's passage runs over; that error is again a start transient in the lead-in, decaying
  over the same wake, so each of the ``B`` blocks adds at most the bound above: ``B`` times it.

The argument is linear: it needs the wheel to stay in contact.  The track here is a good one
(D1 1 mm mean-to-peak: ``A`` = 0.11, the wheel force within 0.78-1.22 of its static value),
where the bound is 7.2 % and the windows are within 1.6 %.  On the German-low profile
unscaled at 100 m/s the wheel leaves the rail (``A`` = 0.88): the bound says nothing (over
100 %) and the windows differ by up to 34 % per sleeper (20 % of the largest settlement) with
100 m of lead-in; the impact after a loss of contact does not forget its past the way the
linear wake does.
"""

from __future__ import annotations

import numpy as np
import pytest

from track_twin.core.irregularity import IrregularityConfig, generate
from track_twin.scenario.executors import PoolExecutor
from track_twin.scenario.line import SectionSpec, run_section, sections_from_profile, wake_length_m
from track_twin.scenario.prediction import build_prediction
from track_twin.scenario.config import section

#: two blocks of cycles (the second runs over the first's settled level), no final passage
CFG = {"prediction": {"delta_cycles": 5.0e5, "n_max": 1.0e6, "final_passage": False}}
LINE_M, SECTION_M, OVERLAP_M, TAIL_M = 400.0, 100.0, 100.0, 20.0


def _long(spec: SectionSpec) -> dict:
    return run_section(spec)


def test_windows_give_the_settlement_of_one_long_model(tmp_path):
    margin = 10.0  # the default model margins before and after the wheel run
    length = LINE_M + 2 * margin + OVERLAP_M + TAIL_M
    irr = IrregularityConfig.for_scenario({"seed": 3, "scale_value": 0.001}, length_m=length, line_speed_kmh=300)
    p = generate(irr).profile
    path = tmp_path / "p.csv"
    np.savetxt(path, np.c_[p.x_m + 1000.0, p.level_m], delimiter=",", header="x_m,level_m", comments="")
    line = sections_from_profile(str(path), CFG, section_m=SECTION_M, overlap_m=OVERLAP_M, tail_m=TAIL_M)
    assert len(line.sections) == 4 and line.to_m - line.from_m >= LINE_M - 1.0
    first, last = line.sections[0], line.sections[-1]
    # one model over the whole line: the wheels run from the first window's start to the last's end
    whole = SectionSpec(0, first.keep_from_m, last.keep_to_m, first.run_from_m, last.run_to_m, CFG,
                        profile=str(path))
    with PoolExecutor(2) as ex:
        futs = [ex.submit(run_section, s) for s in line.sections]
        long_ = run_section(whole)
        wins = [f.result() for f in futs]
    sx = np.concatenate([w["sleeper_m"] for w in wins])
    tw = np.concatenate([w["tau_m"] for w in wins])
    np.testing.assert_allclose(sx, long_["sleeper_m"], atol=1e-9)  # one sleeper grid along the line
    tl = long_["tau_m"]
    assert np.all(tl > 0)

    # the tolerance (module docstring)
    setup = build_prediction(CFG, irregularity_csv=str(path), from_km=whole.run_from_m / 1000,
                             to_km=whole.run_to_m / 1000)
    res = setup.respond(0, setup.initial_level_m)
    veh = setup.base.vehicle
    t, q = np.asarray(res.time_s), np.asarray(res.vehicle_state_m)
    # the suspension's force on the sprung mass, less its static value (t = 0: the static pose)
    sprung = [i for i in range(veh.M.shape[0]) if i not in veh.wheel_dofs]
    force = (q @ np.asarray(veh.K).T + np.gradient(q, t, axis=0) @ np.asarray(veh.C).T)[:, sprung]
    amp = float(np.max(np.abs(force - force[0])) / np.max(res.static_wheel_loads_n))
    assert 0 < amp < 0.2 and np.min(res.contact_force_n) > 0  # the linear regime: always in contact
    lw = wake_length_m(CFG)
    assert lw == pytest.approx(46.2, abs=0.5)
    lead = min(s.keep_from_m - s.run_from_m for s in line.sections[1:])
    beta = section(CFG, "settlement").build().beta
    blocks = 2
    tol = blocks * beta * amp * np.exp(-lead / lw) / (1.0 - amp)
    rel = np.abs(tw - tl) / tl
    print(f"A = {amp:.3f}, l_w = {lw:.1f} m, D = {lead:.1f} m, beta = {beta:g}: tolerance {tol:.2%}; "
          f"worst per-sleeper difference {rel.max():.2%} (of its own), "
          f"{np.max(np.abs(tw - tl)) / tl.max():.2%} of the largest")
    # the first window starts where the long model does: the same passage but for the window's end
    # (the model stops 30 m after what is kept: e^-36 of the bending) and the Newton tolerance
    k0 = sx < first.keep_to_m
    np.testing.assert_allclose(tw[k0], tl[k0], rtol=1e-5)
    assert tol < 0.1 and rel.max() <= tol
