"""``track-twin sweep``: contact-force amplification vs speed over irregularity realisations.

Runs the coupled passage of the scenario (default: the paper's case — Table 3 track,
paper-quarter-bogie, German-low profile scaled to the EN 13848-5 intervention limit) at each
speed for each realisation (irregularity seeds seed, seed+1, ...; the same profile at every
speed) and reports per speed the envelope and mean of the dynamic amplification (max contact
force / static load), the minimum force, the contact-loss time and the maximum sleeper
deflection (the paper's Fig. 15), plus the force histories of the first realisation (Fig. 14).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ...core.errors import ConfigError
from ...core.vehicles import vehicle_names
from ...core.sweep import DEFAULT_SPEEDS_KMH
from ..api import (DT_S, ELEMENTS_PER_BAY, REALISATIONS, Progress, add_config, add_json, add_plot, check_output_dir,
                   check_plot, config_of, emit, speed_kmh, to_json, warn_speed)

HELP = "dynamic amplification of the contact force vs speed over irregularity realisations"
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", choices=("2d", "3d"), default="2d",
                        help="2d (default) or 3d: the two-rail track with a 3D vehicle (default ice3-3d)")
    parser.add_argument("--compare-2d", action="store_true",
                        help="--model 3d: also run the 2D model on the same irregularity (the mean of "
                        "the two rails) and compare the envelopes (the paper's Fig. 18)")
    parser.add_argument("--same-rails", action="store_true",
                        help="--model 3d: the same generated level on both rails (default: independent draws)")
    parser.add_argument("--vehicle", metavar="NAME",
                        help="vehicle model (default: the config's, else paper-quarter-bogie): "
                        + ", ".join(vehicle_names()) + "; with --model 3d also ice3-3d (default there)")
    parser.add_argument("--preset", metavar="P", help="vehicle data preset (ice3, paper-quarter-bogie or a .yaml)")
    parser.add_argument("--speeds-kmh", type=speed_kmh(), nargs="+", metavar="V",
                        default=list(DEFAULT_SPEEDS_KMH), help="speeds, km/h (default 200 240 280 320 360)")
    parser.add_argument("--realisations", type=REALISATIONS, default=3, metavar="N",
                        help="irregularity realisations per speed (default 3)")
    parser.add_argument("--line-speed-kmh", type=speed_kmh(), metavar="V",
                        help="line speed selecting the EN 13848-5 limit the profile is scaled to "
                        "(default: the config's, else the highest sweep speed)")
    parser.add_argument("--dt", type=DT_S, metavar="S", help="time step, s (default 1e-4)")
    parser.add_argument("--elements-per-bay", type=ELEMENTS_PER_BAY, metavar="N", help="rail elements per sleeper bay")
    parser.add_argument("--out", metavar="DIR",
                        help="write sweep.json, fig15_daf.png and fig14_forces.png into DIR")
    parser.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    add_config(parser)
    add_json(parser)
    add_plot(parser)


def run(args: argparse.Namespace) -> int:
    # the figure module imports matplotlib: only when this verb runs (every CLI call builds
    # every verb's parser)
    from ...scenario.figures import save
    from ...scenario.speed_sweep import daf_figure, force_history_figure, scenario_sweep, sweep_figure

    if args.model == "3d":
        return _run_3d(args)
    if args.compare_2d or args.same_rails:
        raise ConfigError("--compare-2d and --same-rails apply to --model 3d only")
    if args.vehicle is not None and args.vehicle not in vehicle_names():
        raise ConfigError(f"unknown vehicle `{args.vehicle}` (choices: {', '.join(vehicle_names())})")
    if args.realisations < 1:
        raise ConfigError(f"`--realisations` must be >= 1, got {args.realisations}")
    bad = [v for v in args.speeds_kmh if not (math.isfinite(v) and v > 0)]
    if bad:
        raise ConfigError(f"`--speeds-kmh` must be > 0 km/h, got {bad[0]:g}")
    check_output_dir(args.out, flag="--out")
    check_plot(args)
    for v in (*args.speeds_kmh, args.line_speed_kmh):
        warn_speed("--speeds-kmh" if v is not args.line_speed_kmh else "--line-speed-kmh", v)
    config = config_of(args)
    bar = Progress(len(args.speeds_kmh) * args.realisations, "sweep", enabled=not args.quiet)
    result, desc = scenario_sweep(
        config, speeds_kmh=args.speeds_kmh, realisations=args.realisations, vehicle=args.vehicle,
        preset=args.preset, dt_s=args.dt, elements_per_bay=args.elements_per_bay,
        line_speed_kmh=args.line_speed_kmh, progress=lambda done, total, note: bar.update(done, note),
    )
    out = {**desc, **result.to_dict(histories=False)}
    if args.out:
        d = Path(args.out)
        d.mkdir(parents=True, exist_ok=True)
        (d / "sweep.json").write_text(to_json({**desc, **result.to_dict()}) + "\n")
        save(daf_figure(result), d / "fig15_daf.png")
        save(force_history_figure(result), d / "fig14_forces.png")
        out["out_dir"] = str(d)
    if args.plot:
        save(sweep_figure(result), args.plot)
        out["plot"] = args.plot
    emit(args, out, list(_lines(result, desc, out)))
    return 0


def _fmt(x: float, scale: float = 1.0, spec: str = ".3f") -> str:
    return "n/a" if not np.isfinite(x) else format(x * scale, spec)


def _lines(result, desc, out):
    P0 = result.static_wheel_load_n
    yield (
        f"sweep: {desc['vehicle']}, {len(result.speeds_kmh)} speeds x {len(result.seeds)} realisations "
        f"({desc['irregularity']}, scaled for {desc['irregularity_line_speed_kmh']:g} km/h), "
        f"dt {desc['dt_s']:g} s, {desc['elements_per_bay']} el/bay"
    )
    for note in desc.get("notes", []):
        yield f"note: {note}"
    yield f"static wheel load {np.min(P0) / 1e3:.1f} kN" + ("" if np.ptp(P0) == 0 else f" .. {np.max(P0) / 1e3:.1f} kN")
    yield ""
    yield f"{'V (km/h)':>9} {'DAF max':>8} {'DAF mean':>9} {'F min (kN)':>11} {'loss (ms)':>10} {'d max (mm)':>11}"
    for row in result.per_speed():
        yield (
            f"{row['speed_kmh']:>9g} {_fmt(row['dynamic_amplification']['envelope']):>8} "
            f"{_fmt(row['dynamic_amplification']['mean']):>9} "
            f"{_fmt(row['min_contact_force_n']['envelope'], 1e-3, '.1f'):>11} "
            f"{_fmt(row['contact_loss_s']['envelope'], 1e3, '.1f'):>10} "
            f"{_fmt(row['max_sleeper_deflection_m']['envelope'], 1e3, '.3f'):>11}"
        )
    for f in result.failures:
        yield f"not converged: {f}"
    yield ""
    yield f"solve time {result.wall_time_s:.2f} s ({result.elapsed_s:.2f} s with set-up)"
    if "out_dir" in out:
        yield f"wrote {out['out_dir']}/sweep.json, fig15_daf.png, fig14_forces.png"
    if "plot" in out:
        yield f"wrote {out['plot']}"


def _run_3d(args: argparse.Namespace) -> int:
    from ...scenario.compare3d import comparison_figure, sweep_3d
    from ...scenario.figures import save

    bad = [v for v in args.speeds_kmh if not (math.isfinite(v) and v > 0)]
    if bad:
        raise ConfigError(f"`--speeds-kmh` must be > 0 km/h, got {bad[0]:g}")
    if args.realisations < 1:
        raise ConfigError(f"`--realisations` must be >= 1, got {args.realisations}")
    check_output_dir(args.out, flag="--out")
    check_plot(args)
    for v in (*args.speeds_kmh, args.line_speed_kmh):
        warn_speed("--speeds-kmh" if v is not args.line_speed_kmh else "--line-speed-kmh", v)
    config = config_of(args)
    bar = Progress(len(args.speeds_kmh) * args.realisations, "sweep 3d", enabled=not args.quiet)
    res = sweep_3d(config, speeds_kmh=args.speeds_kmh, realisations=args.realisations,
                   vehicle=args.vehicle, preset=args.preset, dt_s=args.dt,
                   elements_per_bay=args.elements_per_bay, line_speed_kmh=args.line_speed_kmh,
                   same_rails=args.same_rails, compare_2d=args.compare_2d,
                   progress=lambda done, total, note: bar.update(done, note))
    out = dict(res)
    if args.out:
        d = Path(args.out)
        d.mkdir(parents=True, exist_ok=True)
        name = "compare_2d_3d" if args.compare_2d else "sweep_3d"
        (d / f"{name}.json").write_text(to_json(res) + "\n")
        save(comparison_figure(res), d / f"{name}.png")
        out["out_dir"] = str(d)
        out["files"] = [f"{name}.json", f"{name}.png"]
    if args.plot:
        save(comparison_figure(res), args.plot)
        out["plot"] = args.plot
    emit(args, out, list(_lines_3d(res, out)))
    return 0


def _lines_3d(res, out):
    sc = res["scenario"]
    yield (f"sweep (3D, two rails): {sc['vehicle']}, {len(res['speeds_kmh'])} speeds x "
           f"{len(res['seeds'])} realisations ({sc['irregularity']}), dt {sc['dt_s']:g} s, "
           f"{sc['elements_per_bay']} el/bay")
    for note in sc.get("notes", []):
        yield f"note: {note}"
    yield ""
    head = f"{'V (km/h)':>9} {'DAF 3D':>7} {'left':>6} {'right':>6}"
    if "envelope_2d" in res:
        head += f" {'DAF 2D':>7} {'3D/2D':>6}"
    yield head
    for i, v in enumerate(res["speeds_kmh"]):
        row = (f"{v:>9g} {_fmt(res['envelope_3d'][i]):>7} {_fmt(res['envelope_3d_left'][i]):>6} "
               f"{_fmt(res['envelope_3d_right'][i]):>6}")
        if "envelope_2d" in res:
            row += f" {_fmt(res['envelope_2d'][i]):>7} {_fmt(res['envelope_ratio_3d_over_2d'][i]):>6}"
        yield row
    for f in res["failures"]:
        yield f"not converged: {f}"
    yield ""
    if "envelope_2d" in res:
        yield (f"largest envelope difference 3D vs 2D: {res['max_relative_envelope_difference'] * 100:.1f} %; "
               f"solve time 3D {res['wall_time_3d_s']:.2f} s, 2D {res['wall_time_2d_s']:.2f} s")
    else:
        yield f"solve time {res['wall_time_3d_s']:.2f} s"
    if "out_dir" in out:
        yield f"wrote {out['out_dir']}/" + ", ".join(out["files"])
    if "plot" in out:
        yield f"wrote {out['plot']}"
