"""``track-twin irregularity``: generate a vertical profile from a PSD, or judge one by EN 13848.

``generate`` synthesizes a rail-top level profile (m, positive up) from a PSD in a wavelength
band, optionally scaled so that its D1 maximum mean-to-peak (or worst SD per 200 m) equals an
EN 13848-5 limit for the line speed or a value in mm, and writes it as CSV ``x_m,level_m``.

``analyze`` reads such a CSV (generated, predicted or measured; short gaps interpolated) and
reports D1/D2, the SD per 200 m, the isolated defects beyond AL/IL/IAL, the reverse PSD check
against a target spectrum and a one-line verdict; ``--plot`` draws profile, D1 with the limit
lines and the PSD against the target.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from ...core.en13848 import evaluate
from ...core.errors import InputError
from ...core.irregularity import (
    PSD_NAMES,
    IrregularityConfig,
    band_variance,
    check_psd,
    generate,
    psd_model,
)
from ...core.profile import read_profile_csv, write_profile_csv
from ..api import (GAP_M, LIMIT_POSITION, add_config, add_json, add_plot, check_output_file, check_plot, config_of,
                   emit, number, section, speed_kmh, warn_speed)

HELP = "generate a track profile from a PSD, or judge one by EN 13848 (D1, SD, defects)"
DESCRIPTION = __doc__.split("\n\n")[0]


def _band(values):
    return [float(v) for v in values]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", parser_class=type(parser))

    g = sub.add_parser("generate", help="synthesize a profile from a PSD and write it as CSV",
                       description="Synthesize a vertical profile (rail-top level, m, positive "
                       "up) from a PSD in a wavelength band; same seed, same profile.")
    g.add_argument("--psd", metavar="NAME",
                   help=f"PSD model: {', '.join(PSD_NAMES)} (default: config or german_low)")
    g.add_argument("--psd-table", metavar="FILE.csv",
                   help="PSD table omega_rad_per_m,psd_m2_per_rad_per_m (implies --psd table)")
    g.add_argument("--length-m", type=number(0.0, 1e5, unit="m", lo_open=True), metavar="L", help="section length, m")
    g.add_argument("--dx-m", type=number(0.0, 100.0, unit="m", lo_open=True), metavar="DX", help="sample spacing, m")
    g.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), metavar="S", help="random seed")
    g.add_argument("--band-m", type=number(0.0, 1e5, unit="m", lo_open=True), nargs=2, metavar=("MIN", "MAX"),
                   help="wavelength band, m (default 3 25)")
    g.add_argument("--scale-to", metavar="il|al|ial|VALUE_MM",
                   help="scale the metric to an EN 13848-5 limit at --speed-kmh, or to a value in mm")
    g.add_argument("--scale-metric", choices=("peak", "sd"),
                   help="what scaling sets: D1 max mean-to-peak (peak, default) or worst SD per 200 m")
    g.add_argument("--speed-kmh", type=speed_kmh(), metavar="V", help="line speed, km/h (for --scale-to il|al|ial)")
    g.add_argument("--limit-position", type=LIMIT_POSITION, metavar="P",
                   help="where AL/IL sit inside the table's ranges: 0 lower end .. 1 upper end (default 0.5)")
    g.add_argument("--out", required=True, metavar="FILE.csv", help="output CSV x_m,level_m")
    add_config(g)
    add_json(g)
    g.set_defaults(_action=run_generate)

    a = sub.add_parser("analyze", help="EN 13848 quality of a profile CSV",
                       description="EN 13848 processing of a profile CSV x_m,level_m (m, positive "
                       "up): D1/D2, SD per 200 m, isolated defects, verdict.")
    a.add_argument("file", metavar="FILE.csv", help="profile CSV x_m,level_m (header optional)")
    a.add_argument("--speed-kmh", type=speed_kmh(), required=True, metavar="V", help="line speed, km/h")
    a.add_argument("--psd", metavar="NAME", help="target PSD of the reverse check (default: config or german_low)")
    a.add_argument("--psd-table", metavar="FILE.csv", help="target PSD table (implies --psd table)")
    a.add_argument("--max-gap-m", type=GAP_M, metavar="G",
                   help="longest gap interpolated, m (default 1)")
    a.add_argument("--limit-position", type=LIMIT_POSITION, metavar="P",
                   help="where AL/IL sit inside the table's ranges: 0 lower end .. 1 upper end (default 0.5)")
    # a survey CSV (track-twin survey import) is judged on the line's chainage instead
    a.add_argument("--segment-origin-km", type=float, metavar="KM",
                   help="survey CSV: chainage where the 200 m segments start, km (default: the "
                   "survey's start rounded down to a multiple of 200 m)")
    a.add_argument("--rail", nargs="+", choices=("left", "right", "mean"), metavar="RAIL",
                   help="survey CSV: rails judged, any of left right mean (default mean)")
    add_config(a)
    add_json(a)
    add_plot(a)
    a.set_defaults(_action=run_analyze)


def run(args: argparse.Namespace) -> int:
    action = getattr(args, "_action", None)
    if action is None:
        raise InputError("choose an action: generate or analyze (see --help)")
    return action(args)


def _mm(v: float) -> str:
    return f"{v * 1e3:.2f} mm"


def _irregularity_config(args, config) -> IrregularityConfig:
    mapping = dict(config.get("irregularity") or {})
    if args.scale_to is not None:
        mapping.pop("scale_to", None)
        mapping.pop("scale_value", None)
        key = args.scale_to.strip().lower()
        if key in ("al", "il", "ial"):
            mapping["scale_to"] = key
        else:
            try:
                value_mm = float(key)
            except ValueError:
                raise InputError(f"--scale-to must be il, al, ial or a value in mm, got {args.scale_to!r}") from None
            if not (math.isfinite(value_mm) and value_mm > 0):
                raise InputError(f"--scale-to value must be > 0 mm, got {args.scale_to!r}")
            mapping["scale_value"] = value_mm * 1e-3
    psd = args.psd
    if args.psd_table is not None:
        psd = "table"
    if psd is not None:
        psd = psd.strip().lower().replace("-", "_")
    metric = {"peak": "d1_peak", "sd": "d1_sd", None: None}[args.scale_metric]
    return IrregularityConfig.from_mapping(
        mapping,
        psd=psd,
        psd_table_file=args.psd_table,
        length=args.length_m,
        dx=args.dx_m,
        seed=args.seed,
        band=_band(args.band_m) if args.band_m else None,
        scale_metric=metric,
        line_speed_kmh=args.speed_kmh,
    )


def run_generate(args: argparse.Namespace) -> int:
    check_output_file(args.out, flag="--out", create_parents=True)
    config = config_of(args)
    cfg = _irregularity_config(args, config)
    quality = section(config, "quality", limit_position=args.limit_position)
    gen = generate(cfg, quality)
    prof = gen.profile
    write_profile_csv(args.out, prof)
    target_sd = math.sqrt(band_variance(gen.psd, cfg.band))
    sd = float(np.std(prof.level_m))
    sd_raw = sd / gen.scaling.factor if gen.scaling else sd
    result = {
        "out": args.out,
        "n_samples": prof.n,
        "x_start_m": float(prof.x_m[0]),
        "x_end_m": float(prof.x_m[-1]),
        "dx_m": cfg.dx,
        "psd": gen.psd.name,
        "seed": cfg.seed,
        "band_m": list(cfg.band),
        "sd_m": sd,
        "psd_band_sd_m": target_sd,
        "scaling": gen.scaling.to_dict() if gen.scaling else None,
    }
    lines = [
        f"wrote {args.out}: {prof.n} samples, x = {prof.x_m[0]:g}-{prof.x_m[-1]:g} m at "
        f"{cfg.dx:g} m (level in m, positive up)",
        f"PSD {gen.psd.name} ({gen.psd.description}), band {cfg.band[0]:g}-{cfg.band[1]:g} m, "
        f"seed {cfg.seed}: SD {_mm(sd_raw)} before scaling (PSD integrated over the band: "
        f"{_mm(target_sd)})",
    ]
    sc = gen.scaling
    if sc is not None:
        what = "D1 max mean-to-peak" if sc.metric == "d1_peak" else "worst SD of D1 per segment"
        if sc.limits is not None:
            lim = sc.limits
            origin = (f"{sc.limit.upper()} at {lim.speed_kmh:g} km/h, row {lim.row}, limit position "
                      f"{lim.position:g}; {lim.source}")
        else:
            origin = "value given"
        lines.append(f"scaled {what} {_mm(sc.before_m)} -> {_mm(sc.target_m)} ({origin}): "
                     f"factor {sc.factor:.6g}; SD now {_mm(sd)}")
        if sc.limits is not None and sc.limits.note:
            lines.append(f"note: {sc.limits.note}")
    emit(args, result, lines)
    return 0


def run_analyze(args: argparse.Namespace) -> int:
    check_plot(args)
    warn_speed("--speed-kmh", args.speed_kmh)
    config = config_of(args)
    quality = section(config, "quality", limit_position=args.limit_position, max_gap=args.max_gap_m)
    irr = config.get("irregularity") or {}
    name = args.psd or irr.get("psd") or "german_low"
    table = args.psd_table or irr.get("psd_table_file")
    if args.psd_table is not None:
        name = "table"
    from ...field.section import is_survey_csv

    if is_survey_csv(args.file):
        return _analyze_survey(args, quality)
    if args.segment_origin_km is not None or args.rail:
        raise InputError("--segment-origin-km and --rail apply to a survey CSV (track-twin survey import)")
    target = psd_model(name, table_file=table)
    profile, gaps = read_profile_csv(args.file, max_gap_m=quality.max_gap)
    report = evaluate(profile, quality, args.speed_kmh)
    band = quality.d1_band
    check = check_psd(profile, target, band, leak_bins=0)
    result = {
        "file": args.file,
        "n_samples": profile.n,
        "x_start_m": float(profile.x_m[0]),
        "x_end_m": float(profile.x_m[-1]),
        "dx_m": profile.dx_m,
        "gaps": gaps.to_dict(),
        "quality": report.to_dict(),
        "psd_check": {"target": target.name, **check.to_dict()},
    }
    lim = report.limits
    lines = [
        f"profile {args.file}: {profile.n} samples, x = {profile.x_m[0]:g}-{profile.x_m[-1]:g} m "
        f"at {profile.dx_m:g} m",
        "gaps: none" if not gaps.gaps else f"gaps: {len(gaps.gaps)} (max {gaps.max_gap_m:g} m)",
        *[f"  {line}" for line in gaps.lines()],
        f"limits at {lim.speed_kmh:g} km/h (row {lim.row}, position {lim.position:g}): AL "
        f"{_mm(lim.al_m)}, IL {_mm(lim.il_m)}, IAL {_mm(lim.ial_m)}, SD alert {_mm(lim.sd_alert_m)}"
        + (f" (overridden: {', '.join(lim.overridden)})" if lim.overridden else ""),
        f"  source: {lim.source}",
        f"D1 ({band[0]:g}-{band[1]:g} m) max mean-to-peak {_mm(report.d1_max_m)} at x = "
        f"{report.d1_max_x_m:.1f} m; D2 ({quality.d2_band[0]:g}-{quality.d2_band[1]:g} m) max "
        f"{_mm(report.d2_max_m)}",
        f"SD of D1 per {quality.segment_length:g} m: "
        + ", ".join(f"{s.start_m:g}-{s.end_m:g} m {_mm(s.sd_m)}{'' if s.complete else ' (partial)'}"
                    for s in report.segments[:12])
        + (f", ... ({len(report.segments)} segments)" if len(report.segments) > 12 else ""),
        f"isolated defects: {len(report.defects)}",
    ]
    for d in report.defects[:20]:
        lines.append(f"  x = {d.start_m:.2f}-{d.end_m:.2f} m ({d.length_m:.2f} m), peak "
                     f"{d.peak_m * 1e3:+.2f} mm at {d.peak_x_m:.2f} m: {d.severity}")
    if len(report.defects) > 20:
        lines.append(f"  ... and {len(report.defects) - 20} more (see --json)")
    lines.append(
        f"PSD check against {target.name} in {band[0]:g}-{band[1]:g} m: power ratio "
        f"{check.ratio:.3g} (1 = same power; spread expected from {check.n_segments} segment(s) of "
        f"{check.estimate.segment_m:g} m: +/-{check.expected_rel_sd:.2g})"
    )
    lines += [f"note: {n}" for n in report.notes]
    lines.append(f"verdict: {report.verdict}")
    if args.plot:
        _plot(args.plot, profile, report, check, target)
        result["plot"] = args.plot
        lines.append(f"wrote {args.plot}")
    emit(args, result, lines)
    return 0


def _plot(path, profile, report, check, target) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lim = report.limits
    fig, ax = plt.subplots(3, 1, figsize=(9, 9), constrained_layout=True)
    ax[0].plot(profile.x_m, profile.level_m * 1e3, lw=0.8)
    ax[0].set(xlabel="x (m)", ylabel="level (mm, up)", title="rail-top level")
    ax[1].plot(report.x_m, report.d1_m * 1e3, lw=0.8, color="k", label="D1")
    for value, name, color in ((lim.al_m, "AL", "gold"), (lim.il_m, "IL", "orange"),
                               (lim.ial_m, "IAL", "red")):
        for sign in (1, -1):
            ax[1].axhline(sign * value * 1e3, color=color, ls="--", lw=1,
                          label=f"{name} {value * 1e3:.1f} mm" if sign > 0 else None)
    for d in report.defects:
        ax[1].axvspan(d.start_m, d.end_m, color="red", alpha=0.15)
    ax[1].set(xlabel="x (m)", ylabel="D1 (mm)",
              title=f"D1 longitudinal level, {lim.speed_kmh:g} km/h ({lim.row}): {report.quality_class}")
    ax[1].legend(loc="upper right", fontsize=8, ncol=4)
    est = check.estimate
    keep = est.omega > 0
    ax[2].loglog(est.omega[keep], est.psd[keep], lw=0.8, label=f"Welch ({est.n_segments} seg.)")
    w = est.omega[keep]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = target(w)
    ax[2].loglog(w, s, "k--", lw=1, label=f"target {target.name}")
    if abs(check.ratio - 1.0) > 0.05:
        ax[2].loglog(w, s * check.ratio, "k:", lw=1,
                     label=f"target × {check.ratio:.3g} (band power ratio)")
    b = check.band_m
    ax[2].axvspan(2 * np.pi / b[1], 2 * np.pi / b[0], color="grey", alpha=0.15,
                  label=f"{b[0]:g}-{b[1]:g} m")
    ax[2].set(xlabel="Ω (rad/m)", ylabel="S (m²/(rad/m), one-sided)", title="PSD of the profile")
    finite = est.psd[keep][est.psd[keep] > 0]
    if finite.size:
        ax[2].set_ylim(max(finite.min(), finite.max() * 1e-8), finite.max() * 10)
    ax[2].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _analyze_survey(args: argparse.Namespace, quality) -> int:
    """A survey CSV: D1 and D2 SD per 200 m segment of the line's chainage, per rail."""
    from ...field.survey import read_survey_csv
    from ...field.survey_quality import survey_quality

    if args.plot:
        raise InputError("--plot is for profile CSVs x_m,level_m; a survey CSV is reported as text or --json")
    survey = read_survey_csv(args.file)
    origin = None if args.segment_origin_km is None else args.segment_origin_km * 1000.0
    q = survey_quality(survey, quality, args.speed_kmh, rails=tuple(args.rail or ("mean",)), origin_m=origin)
    emit(args, {"file": args.file, **q.to_dict()}, [f"file {args.file}", *q.lines()])
    return 0
