"""Where β's bias on the field simulator's runs comes from: the same run calibrated with more and
more of the truth given to the calibration.  Prints JSON, one row per variant.

    PYTHONPATH=. python tools/calibration_beta_diagnosis.py [--seeds 1 2] [--mh]

Variants, each on the 4 surveys of ``track-twin field simulate --seed S`` (one survey interval =
one increment of the simulator's loop, so that the frozen loads are exact where the true d is
given):

* ``nominal``: the pipeline as ``track-twin calibrate`` runs it (the twin's nominal track, d on
  the measured geometry, offsets fitted jointly from the D1 registration);
* ``truth_track``: the truth's track (its per-sleeper stiffness and voided sleeper);
* ``truth_track_true_d``: also the truth's own deflections (the passages on the true geometry);
* ``..._true_offsets``: also the surveys' true chainage offsets, fixed (not fitted);
* ``..._one_factor``: one factor for the whole section instead of one per sleeper;
* ``exact_levels_white_noise``: the truth's noise-free levels on the calibration grid plus white
  noise of the low-passed surveys' SD (7e-5 m), true offsets, true d — the model exactly right.

``--mh`` adds the random-walk Metropolis chain of the exact posterior for ``truth_track_true_d``
(300 000 steps; about 2 minutes): is the Laplace approximation the cause?
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys

import numpy as np

from track_twin.calibration import calibrate, metropolis
from track_twin.core.settlement import GuerinLaw
from track_twin.scenario.calibration_inputs import calibration_data
from track_twin.scenario.field_simulation import SimulationSettings, simulate_run
from track_twin.scenario.replay import model_from_truth


def _row(name, data, truth, cell_sleepers=1, **extra):
    post = calibrate(data, cell_sleepers=cell_sleepers, n_samples=2000, seed=1)
    s = post.summary(data)
    true_off = -np.asarray(truth["survey_offsets_m"][1:])
    fitted = np.array([o["median"] for o in s["survey_offsets_m"]]) if s["survey_offsets_m"] else None
    return {"variant": name, "beta_truth": truth["beta"], "beta": s["beta"],
            "beta_covered": bool(s["beta"]["p05"] <= truth["beta"] <= s["beta"]["p95"]),
            "sigma_m": s["sigma_m"]["median"], "largest_factor_sleeper": s["largest_factor"]["sleeper"],
            "weak_sleeper": truth["weak_sleeper"]["index"],
            "offset_error_m": None if fitted is None else (fitted - true_off).round(3).tolist(),
            "registration_error_m": (np.asarray(data.offsets_m[1:]) - true_off).round(3).tolist(),
            **extra}, post


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--mh", action="store_true")
    a = ap.parse_args(argv)
    rows = []
    for seed in a.seeds:
        run = simulate_run(SimulationSettings(seed=seed, increments=1))
        tr = run.truth
        model = model_from_truth(tr)
        scn, track, grid = model.scenario, model.scenario.track, model.grid_x_m
        level0 = np.asarray(model.level0_m, dtype=float)
        law = GuerinLaw(tr["alpha_mm"], tr["beta"])
        # the truth's own loop, replayed: d of each interval on the true geometry, and tau
        tau = np.zeros(track.sleeper_x_m.size)
        taus, ds = [tau.copy()], []
        for t0, t1 in zip(run.survey_times, run.survey_times[1:]):
            ev = run.events.between(t0, t1)
            speed = float(np.mean([e.speed_m_s for e in ev]))
            out = dataclasses.replace(scn, passage=scn.passage.replace(speed_m_s=speed)).run(
                level0 - track.settled_rail_deflection(tau, grid))
            ds.append(np.asarray(out.sleeper_deflection_max_m, dtype=float))
            tau = tau + law.settle(ds[-1], ev.total_cycles)
            taus.append(tau.copy())
        assert abs(taus[-1].max() - tr["settlement_at_surveys_m"][-1]["max"]) < 1e-12  # the same loop

        def emit(row):
            row["seed"] = seed
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)

        emit(_row("nominal", calibration_data(run.surveys, run.events), tr)[0])
        d_tt = calibration_data(run.surveys, run.events, model=model)
        emit(_row("truth_track", d_tt, tr)[0])
        d_td = dataclasses.replace(d_tt, deflection_m=np.vstack(ds), levels_m=d_tt.levels_m.copy(),
                                   offsets_m=d_tt.offsets_m.copy())
        r, post_td = _row("truth_track_true_d", d_td, tr)
        emit(r)
        emit(_row("truth_track_true_d_one_factor", d_td, tr, cell_sleepers=d_td.sleeper_x_m.size)[0])
        d_off = dataclasses.replace(d_td, levels_m=d_td.levels_m.copy(), offsets_m=d_td.offsets_m.copy())
        for k in range(1, len(run.surveys)):
            d_off.with_offset(k, -tr["survey_offsets_m"][k])
        d_off = dataclasses.replace(d_off, raw_chainage_m=(), raw_level_m=())
        emit(_row("truth_track_true_d_true_offsets", d_off, tr)[0])
        x = d_td.x_m
        exact = np.array([np.interp(x, grid, level0 - track.settled_rail_deflection(t, grid)) for t in taus])
        rng = np.random.default_rng(seed)
        d_ex = dataclasses.replace(d_off, levels_m=exact + 7e-5 * rng.standard_normal(exact.shape))
        emit(_row("exact_levels_white_noise", d_ex, tr)[0])
        if a.mh:
            chain, acc = metropolis(d_td, post_td, n_steps=300_000, burn=50_000, seed=3)
            q = np.quantile(chain[:, 1], [0.5, 0.05, 0.95])
            emit({"variant": "truth_track_true_d_metropolis", "beta_truth": tr["beta"],
                  "beta": {"median": q[0], "p05": q[1], "p95": q[2]}, "acceptance": acc,
                  "sigma_m": float(math.exp(np.median(chain[:, 2])))})
    print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
