"""``track-twin forecast``: the section's future quality from a calibration posterior, with bands."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from ...core.errors import InputError
from ..api import add_json, check_output_dir, emit, to_json

HELP = "forecast SD per segment, D1 max and the dates of AL/IL from a `track-twin calibrate` posterior"
DESCRIPTION = (
    "forecast: from the posterior of `track-twin calibrate` (its DIR or DIR/posterior.json), the "
    "distribution of the section's future: SD of D1 per 200 m segment and D1 max against load cycles "
    "and dates (5/50/95 %), the cycles and date at which AL, IL and IAL (D1 max) and the SD alert "
    "limit are reached, per segment the probability of reaching IL by --by, and the baseline: a "
    "linear trend of SD per segment through the same surveys with its 90 % interval. Writes "
    "DIR/forecast.json and the fan chart DIR/fan.png (unless --no-figures)."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("posterior", metavar="POSTERIOR", help="output directory of `track-twin calibrate`, "
                        "or its posterior.json")
    parser.add_argument("--years", type=float, default=10.0, help="horizon after the last survey, years (default 10)")
    parser.add_argument("--by", metavar="DATE", help="date of the probability of reaching IL (default: the horizon's end)")
    parser.add_argument("--draws", type=int, default=400, help="posterior draws used (default 400)")
    parser.add_argument("--out", metavar="DIR", required=True, help="output directory, new or empty")
    parser.add_argument("--no-figures", action="store_true", help="do not write the fan chart")
    add_json(parser)


def run(args: argparse.Namespace) -> int:
    from ...calibration import CalibrationData, Posterior, forecast

    t0 = time.perf_counter()
    p = Path(args.posterior)
    pj = p / "posterior.json" if p.is_dir() else p
    out = check_output_dir(args.out, flag="--out")
    if out.exists() and any(out.iterdir()):
        raise InputError(f"--out {out} already exists and is not empty")
    if not 1 <= args.draws <= 100000:
        raise InputError(f"--draws must be 1 to 100000, got {args.draws}")
    try:
        doc = json.loads(pj.read_text(encoding="utf-8"))
    except OSError as e:
        raise InputError(f"{pj}: cannot read ({e.strerror})") from None
    except ValueError as e:
        raise InputError(f"{pj}: not JSON ({e})") from None
    if not isinstance(doc, dict) or "posterior" not in doc:
        raise InputError(f"{pj}: not a posterior of `track-twin calibrate` (no `posterior`)")
    if doc.get("law", "guerin") != "guerin":
        raise InputError(f"{pj}: a posterior of {doc['law']}'s law; forecast runs Guérin's law only")
    post = Posterior.from_dict(doc["posterior"])
    if args.draws > post.samples.shape[0]:
        raise InputError(f"--draws {args.draws} is more than the posterior's {post.samples.shape[0]} samples")
    data = CalibrationData.load(pj.parent / "data.npz")
    result = forecast(post, data, years=args.years, by_date=args.by, n_draws=args.draws)
    result["converged"] = bool(post.converged)
    result["elapsed_s"] = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    (out / "forecast.json").write_text(to_json(result) + "\n", encoding="utf-8")
    figs = []
    if not args.no_figures:
        from ...scenario.calibration_figures import forecast_figures

        figs = forecast_figures(result, out)
    r = result["reach"]
    lines = [f"forecast from {data.dates[-1]} over {args.years:g} years ({data.cycles_per_day:,.0f} cycles/day), "
             f"{result['n_draws']} posterior draws"]
    for key, name in (("d1_max_al", "AL"), ("d1_max_il", "IL")):
        d = r[key]["date"]
        lines.append(f"  D1 max reaches {name} ({1e3 * result['limits'][key.split('_')[-1] + '_m']:.1f} mm): "
                     f"{d['median'] or 'beyond'} (5 %: {d['p05'] or 'beyond'}, 95 %: {d['p95'] or 'beyond'})")
    for s, b in zip(result["segments"], result["baseline"]["segments"]):
        lines.append(f"  segment km {s['start_chainage_m'] / 1e3:.3f}: SD now {1e3 * s['sd_m']['median'][0]:.3f} mm, "
                     f"in {args.years:g} y {1e3 * s['sd_m']['median'][-1]:.3f} mm (90 %: {1e3 * s['sd_m']['p05'][-1]:.3f}"
                     f"-{1e3 * s['sd_m']['p95'][-1]:.3f}); linear trend {1e3 * b['sd_m']['median'][-1]:.3f} mm; "
                     f"P(IL by {result['by_date']}) = {s['p_reach_il_by_date']:.2f}")
    lines.append(f"  wrote {out / 'forecast.json'}" + "".join(f", {p.name}" for p in figs)
                 + f" in {result['elapsed_s']:.1f} s")
    emit(args, result, lines)
    return 0
