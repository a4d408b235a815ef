"""``track-twin passage``: one vehicle (or moving force) over the track, coupled through Hertz contact."""

from __future__ import annotations

import argparse

import numpy as np

from ...core.errors import ConfigError
from ...scenario.assemble import build_scenario
from ...core.limits import warn_implausible
from ..api import (DT_S, ELEMENTS_PER_BAY, GAP_M, add_config, add_json, add_measured, add_plot, check_plot, config_of,
                   emit, measured_kwargs, speed_kmh)

HELP = "simulate one passage of a vehicle over the track (HHT-alpha, Hertz contact)"
DESCRIPTION = (
    "Simulate a vehicle running over the track section and report the wheel-rail contact "
    "forces, the dynamic amplification and the per-sleeper response (d, the sleeper's largest "
    "downward displacement, is the settlement-law input). Forces and displacements are positive "
    "down; levels positive up. Without --irregularity the rail is smooth unless the config has "
    "an `irregularity` section (or --generated is given: the paper's PSD profile)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", choices=("2d", "3d"), default="2d",
                   help="2d: one rail side (default); 3d: the two-rail track with a 3D vehicle, "
                   "left and right rail levels")
    p.add_argument("--vehicle", default=None, metavar="NAME",
                   help="moving-force, moving-mass, quarter-bogie, half-bogie, half-vehicle, train, "
                   "paper-quarter-bogie (default: the config's, else paper-quarter-bogie); with "
                   "--model 3d: ice3-3d (default) or a 2D model name, extruded to two rails")
    p.add_argument("--same-rails", action="store_true",
                   help="--model 3d: the same level on both rails (default: a survey's two rails, "
                   "or independent left/right draws of the generated profile)")
    p.add_argument("--preset", default=None, help="vehicle preset: ice3, paper-quarter-bogie or FILE.yaml")
    p.add_argument("--speed-kmh", type=speed_kmh(), default=None, metavar="V", help="speed (km/h; default 360)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--irregularity", metavar="FILE.csv",
                     help="rail-top profile, columns x_m,level_m (m, level positive up), or a survey "
                     "CSV (track-twin survey import)")
    src.add_argument("--generated", action="store_true",
                     help="use the generated profile of the config's `irregularity` section "
                     "(default: German low PSD, 3-25 m, scaled to the intervention limit)")
    p.add_argument("--dt", type=DT_S, default=None, metavar="S", help="time step (s; default 1e-4)")
    p.add_argument("--elements-per-bay", type=ELEMENTS_PER_BAY, default=None, metavar="N",
                   help="rail elements between two sleepers (default 4)")
    p.add_argument("--backend", choices=("auto", "c", "numpy"), default="auto",
                   help="stepping loop: compiled kernel (c) or numpy reference (default: auto)")
    p.add_argument("--max-gap-m", type=GAP_M, default=0.0, metavar="M",
                   help="interpolate gaps of missing levels (NaN) up to M metres in --irregularity "
                   "(default 0: a profile with gaps is refused)")
    add_measured(p)
    add_config(p)
    add_json(p)
    add_plot(p)


#: A contact force above this multiple of the static wheel load is legal but, on a ballasted
#: track, the sign of levels given in mm read as m (measured amplifications are below ~3).
DAF_WARN = 10.0


def run(args: argparse.Namespace) -> int:
    check_plot(args)
    config = config_of(args)
    if args.model == "3d":
        return _run_3d(args, config)
    if args.same_rails:
        raise ConfigError("--same-rails applies to --model 3d only")
    smooth = not (args.generated or "irregularity" in config)
    scenario = build_scenario(
        config, vehicle=args.vehicle, preset=args.preset, speed_kmh=args.speed_kmh,
        dt_s=args.dt, elements_per_bay=args.elements_per_bay,
        irregularity_csv=args.irregularity, max_gap_m=args.max_gap_m, smooth=smooth and args.irregularity is None,
        **measured_kwargs(args),
    )
    result = scenario.run(backend=args.backend)
    out = {**result.summary(), "scenario": scenario.describe()}
    s = result.summary()
    if s["dynamic_amplification"] > DAF_WARN:
        text = (f"the largest contact force is {s['dynamic_amplification']:.3g} x the static wheel "
                f"load (above {DAF_WARN:g} x): check the irregularity's unit (levels in m, not mm)")
        out["warnings"] = [text]
        warn_implausible(text)
    lines = [
        f"{s['vehicle']} at {s['speed_kmh']:.0f} km/h over {scenario.track.config.length_m:g} m "
        f"({scenario.profile_source}), dt {s['dt_s']:g} s, {s['steps']} steps: {s['status']}",
        f"  contact force       {s['min_contact_force_n'] / 1e3:8.2f} .. {s['max_contact_force_n'] / 1e3:8.2f} kN"
        f"   (static {np.max(result.static_wheel_loads_n) / 1e3:.2f} kN)",
        f"  dynamic amplification {s['dynamic_amplification']:.3f}   contact loss {s['contact_loss_s'] * 1e3:.1f} ms",
        f"  max sleeper deflection d {s['max_sleeper_deflection_m'] * 1e3:.3f} mm"
        f"   ballast compression {s['max_ballast_compression_m'] * 1e3:.3f} mm",
        f"  max rail-seat load  {s['max_rail_seat_load_n'] / 1e3:.2f} kN   max rail deflection "
        f"{s['max_rail_deflection_m'] * 1e3:.3f} mm",
        f"  solve {s['wall_time_s']:.3f} s ({s['backend']} loop)",
    ]
    lines += [f"  note: {n}" for n in scenario.notes]
    if scenario.section is not None:
        out["input_band_m"] = list(scenario.section.band_m) or None
    if args.plot:
        _plot(result, scenario, args.plot)
        out["plot"] = args.plot
        lines.append(f"  figure: {args.plot}")
    emit(args, out, lines)
    return 0 if result.success else 1


def _plot(result, scenario, path: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 8), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(3, 1)
    for k in range(result.contact_force_n.shape[1]):
        ax1.plot(result.wheel_x_m[:, k], result.contact_force_n[:, k] / 1e3, lw=0.8)
    ax1.axhline(np.max(result.static_wheel_loads_n) / 1e3, color="k", ls=":", lw=0.8, label="static")
    ax1.set(xlabel="wheel position (m)", ylabel="contact force (kN)",
            title=f"{result.vehicle}, {result.speed_m_s * 3.6:.0f} km/h")
    ax1.legend(loc="upper right")
    if scenario.profile is not None:
        ax1b = ax1.twinx()
        ax1b.plot(scenario.profile.x_m, scenario.profile.level_m * 1e3, color="0.6", lw=0.6)
        ax1b.set_ylabel("rail level (mm, up)", color="0.4")
    ax2.plot(result.sleeper_x_m, result.sleeper_deflection_max_m * 1e3, ".-", ms=3, label="d (sleeper)")
    ax2.plot(result.sleeper_x_m, result.ballast_compression_max_m * 1e3, ".-", ms=3, label="ballast compression")
    ax2.plot(result.node_x_m, result.rail_deflection_max_m * 1e3, lw=0.8, label="rail")
    ax2.set(xlabel="x (m)", ylabel="max deflection (mm, down)")
    ax2.legend(loc="upper right")
    ax3.plot(result.sleeper_x_m, result.rail_seat_load_max_n / 1e3, ".-", ms=3)
    ax3.set(xlabel="x (m)", ylabel="max rail-seat load (kN)")
    fig.savefig(path, dpi=110)


def _run_3d(args: argparse.Namespace, config) -> int:
    from ...scenario.assemble3d import build_scenario_3d

    if args.backend == "c":
        raise ConfigError("the 3D passage has the numpy loop only (--backend auto or numpy)")
    if args.rail is not None:
        raise ConfigError("--rail applies to --model 2d: the 3D passage uses both rails of a survey")
    smooth = not (args.generated or "irregularity" in config)
    scenario = build_scenario_3d(
        config, vehicle=args.vehicle, preset=args.preset, speed_kmh=args.speed_kmh, dt_s=args.dt,
        elements_per_bay=args.elements_per_bay, irregularity_csv=args.irregularity,
        max_gap_m=args.max_gap_m, smooth=smooth and args.irregularity is None,
        same_rails=args.same_rails, from_km=args.from_km, to_km=args.to_km, band_m=args.band_m,
    )
    result = scenario.run()
    s = result.summary()
    out = {**s, "scenario": scenario.describe(),
           "per_sleeper": {"x_m": result.sleeper_x_m,
                           "bounce_max_m": result.sleeper_bounce_max_m,
                           "roll_max_rad": result.sleeper_roll_max_rad,
                           "roll_min_rad": result.sleeper_roll_min_rad,
                           "seat_deflection_max_m": {"left": result.seat_deflection_max_m[0],
                                                     "right": result.seat_deflection_max_m[1]}}}
    if s["dynamic_amplification"] > DAF_WARN:
        text = (f"the largest contact force is {s['dynamic_amplification']:.3g} x the static wheel "
                f"load (above {DAF_WARN:g} x): check the irregularity's unit (levels in m, not mm)")
        out["warnings"] = [text]
        warn_implausible(text)
    lines = [
        f"{s['vehicle']} (3D, two rails) at {s['speed_kmh']:.0f} km/h over "
        f"{scenario.track.config.length_m:g} m ({scenario.profile_source}), dt {s['dt_s']:g} s, "
        f"{s['steps']} steps: {s['status']}",
    ]
    for side in ("left", "right"):
        r = s[side]
        lines.append(
            f"  {side:5s} rail: contact force {r['min_contact_force_n'] / 1e3:8.2f} .. "
            f"{r['max_contact_force_n'] / 1e3:8.2f} kN, amplification {r['dynamic_amplification']:.3f}, "
            f"max seat deflection {r['max_seat_deflection_m'] * 1e3:.3f} mm, max rail-seat load "
            f"{r['max_rail_seat_load_n'] / 1e3:.2f} kN")
    lines += [
        f"  static wheel load {np.max(result.static_wheel_loads_n) / 1e3:.2f} kN, contact loss "
        f"{s['contact_loss_s'] * 1e3:.1f} ms",
        f"  sleepers: max bounce {s['max_sleeper_bounce_m'] * 1e3:.3f} mm, max |roll| "
        f"{s['max_abs_sleeper_roll_rad'] * 1e3:.4f} mrad",
        f"  solve {s['wall_time_s']:.3f} s ({s['backend']} loop)",
    ]
    lines += [f"  note: {n}" for n in scenario.notes]
    if args.plot:
        _plot_3d(result, scenario, args.plot)
        out["plot"] = args.plot
        lines.append(f"  figure: {args.plot}")
    emit(args, out, lines)
    return 0 if result.success else 1


def _plot_3d(result, scenario, path: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 9), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(3, 1)
    for k in range(result.contact_force_n.shape[1]):
        left = result.wheel_rails[k] == 0
        ax1.plot(result.wheel_x_m[:, k], result.contact_force_n[:, k] / 1e3, lw=0.7,
                 color="tab:blue" if left else "tab:red", label=None if k > 1 else ("left" if left else "right"))
    ax1.axhline(np.max(result.static_wheel_loads_n) / 1e3, color="k", ls=":", lw=0.8, label="static")
    ax1.set(xlabel="wheel position (m)", ylabel="contact force (kN)",
            title=f"{result.vehicle}, {result.speed_m_s * 3.6:.0f} km/h, two rails")
    ax1.legend(loc="upper right")
    for rail, name, c in ((0, "left", "tab:blue"), (1, "right", "tab:red")):
        ax2.plot(result.sleeper_x_m, result.seat_deflection_max_m[rail] * 1e3, ".-", ms=3, color=c,
                 label=f"rail seat, {name}")
    ax2.plot(result.sleeper_x_m, result.sleeper_bounce_max_m * 1e3, "k-", lw=0.8, label="sleeper bounce")
    ax2.set(xlabel="x (m)", ylabel="max displacement (mm, down)")
    ax2.legend(loc="upper right")
    ax3.plot(result.sleeper_x_m, result.sleeper_roll_max_rad * 1e3, ".-", ms=3, label="max")
    ax3.plot(result.sleeper_x_m, result.sleeper_roll_min_rad * 1e3, ".-", ms=3, label="min")
    ax3.set(xlabel="x (m)", ylabel="sleeper roll (mrad, left down)")
    ax3.legend(loc="upper right")
    fig.savefig(path, dpi=110)
