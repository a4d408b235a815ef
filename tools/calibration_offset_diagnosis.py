"""Are the surveys' chainage offsets what misleads β on the calibration's own truths?  Prints
JSON, one row per truth.

    PYTHONPATH=. python tools/calibration_offset_diagnosis.py [--truths 20] [--first-seed 100]
        [--factor-step-sd S]

Each truth is the coverage check's (:func:`track_twin.scenario.calibration_inputs.synthetic_campaign`,
5 surveys 120 days apart, calibrated on the first 4), calibrated twice on the same data:

* ``fit``: as ``track-twin calibrate`` runs it (offsets started at the D1 registration and
  fitted jointly with α, β, σ and the per-sleeper factors);
* ``true``: the surveys' true offsets fixed (not fitted); everything else the same.

Each row gives the registration's and the joint fit's offset errors (m), the posterior SD of
the fitted offsets (m), and per variant β's 90 % interval and whether α, β and the weak sleeper
are recovered.  ``--factor-step-sd`` overrides the factor field's neighbour-step prior SD.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

from track_twin.calibration import calibrate
from track_twin.scenario.calibration_inputs import calibration_data, synthetic_campaign


def _variant(data, truth, prior):
    s = calibrate(data, n_samples=2000, seed=1, prior=prior).summary(data)
    return {"beta_90": [s["beta"]["p05"], s["beta"]["p95"]], "beta_median": s["beta"]["median"],
            "beta_covered": bool(s["beta"]["p05"] <= truth["beta"] <= s["beta"]["p95"]),
            "alpha_covered": bool(s["alpha"]["p05"] <= truth["alpha_si"] <= s["alpha"]["p95"]),
            "weak_found": s["largest_factor"]["sleeper"] == truth["weak_sleeper"],
            "converged": s["converged"]}, s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--truths", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=100)
    ap.add_argument("--factor-step-sd", type=float, default=None)
    a = ap.parse_args(argv)
    prior = {} if a.factor_step_sd is None else {"log_factor_step_sd": a.factor_step_sd}
    rows = []
    for seed in range(a.first_seed, a.first_seed + a.truths):
        surveys, events, truth = synthetic_campaign(seed, days=480, n_surveys=5)
        data = calibration_data(surveys[:4], events)
        true_off = -np.asarray(truth["offsets_m"][1:4])
        fit, s = _variant(dataclasses.replace(data, levels_m=data.levels_m.copy(), offsets_m=data.offsets_m.copy()),
                          truth, prior)
        fixed = dataclasses.replace(data, levels_m=data.levels_m.copy(), offsets_m=data.offsets_m.copy())
        for k in range(1, 4):
            fixed.with_offset(k, float(true_off[k - 1]))
        fixed = dataclasses.replace(fixed, raw_chainage_m=(), raw_level_m=())
        true, _ = _variant(fixed, truth, prior)
        fitted = np.array([o["median"] for o in s["survey_offsets_m"]])
        rows.append({"seed": seed, "beta": truth["beta"],
                     "registration_error_m": (data.offsets_m[1:] - true_off).round(3).tolist(),
                     "fit_offset_error_m": (fitted - true_off).round(3).tolist(),
                     "fit_offset_sd_m": [round((o["p95"] - o["p05"]) / 3.29, 4) for o in s["survey_offsets_m"]],
                     "fit": fit, "true": true})
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    out = {"truths": len(rows), "prior_override": prior}
    for v in ("fit", "true"):
        out[v] = {q: float(np.mean([r[v][q] for r in rows])) for q in ("alpha_covered", "beta_covered", "weak_found")}
    out["rows"] = rows
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
