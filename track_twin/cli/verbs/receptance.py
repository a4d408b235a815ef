"""``track-twin receptance``: point receptance of the rail, its resonances and their references.

The receptance H(f) = w/F (m/N) of the track at a rail position, on a log frequency grid,
with the resonances named: the full-track resonance (rail and sleepers in phase on the
ballast), the rail-on-pads resonance (in antiphase) and the pinned-pinned resonance (bending
wave of one bay, sleepers at its nodes: a peak mid-bay, an anti-resonance above a sleeper).
Beside them, closed-form references: the cut-on frequencies of the smeared two-layer track
and the first frequency of a simply supported Timoshenko beam of one bay.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from ...core.errors import InputError
from ...core.track import Receptance, Track, receptance
from ..api import (ELEMENTS_PER_BAY, POSITION_M, add_config, add_json, add_plot, check_plot, config_of, emit,
                   number, section)

HELP = "point receptance of the track: full-track, rail-on-pads and pinned-pinned resonances"
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ")

#: Peaks lower than this (decades of |H| above the higher of the two neighbouring minima) are
#: ripples of the finite model (end reflections), not resonances.
PROMINENCE_DECADES = 0.05
#: Refinement of a named resonance: two passes of REFINE_POINTS frequencies, over +-2 % of the
#: coarse estimate, then +-0.2 % of the first pass's best (final spacing 0.02 %).
REFINE_HALF_WIDTHS, REFINE_POINTS = (0.02, 0.002), 21
#: Most frequencies of the grid: one sparse solve each (~1 ms on the reference track), so
#: 20 000 points take about half a minute per position.
MAX_POINTS = 20_000
#: Frequencies are given in (0, 100 kHz]: the model's elements stop meaning anything far below.
FREQUENCY_HZ = number(0.0, 1e5, unit="Hz", lo_open=True)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--at-m", type=POSITION_M, required=True, metavar="X", help="rail position, m")
    parser.add_argument(
        "--fmin", type=FREQUENCY_HZ, default=10.0, metavar="HZ", help="lowest frequency, Hz (default 10)"
    )
    parser.add_argument(
        "--fmax", type=FREQUENCY_HZ, default=3000.0, metavar="HZ", help="highest frequency, Hz (default 3000)"
    )
    parser.add_argument(
        "--points", type=number(3, MAX_POINTS, integer=True), default=400, metavar="N", help="log-spaced frequencies (default 400)"
    )
    parser.add_argument(
        "--bay",
        action="store_true",
        help="also compute mid-bay and above the sleeper, in the bay of --at-m (pinned-pinned check)",
    )
    parser.add_argument(
        "--elements-per-bay", type=ELEMENTS_PER_BAY, metavar="N", help="rail elements per sleeper bay"
    )
    add_config(parser)
    add_json(parser)
    add_plot(parser)


# --------------------------------------------------------------------------------------------
# closed-form references
# --------------------------------------------------------------------------------------------


def cut_on_frequencies(cfg) -> tuple[float, float]:
    """Cut-on frequencies (Hz) of the smeared two-layer track: rail (rho A per m) on pads
    k_p/a over sleepers (m_s/a) on ballast and subgrade in series k_bc/a; the lower is the
    full-track resonance (in phase), the higher rail-on-pads (antiphase)."""
    a = cfg.sleeper_spacing_m
    mr = cfg.density_kg_m3 * cfg.area_m2
    ms = cfg.sleeper_mass_kg / a
    kp = cfg.pad_stiffness_n_per_m / a
    flex = 1.0 / cfg.ballast_stiffness_n_per_m + (
        1.0 / cfg.subgrade_stiffness_n_per_m if cfg.subgrade_stiffness_n_per_m is not None else 0.0
    )
    kb = 1.0 / flex / a
    # det([[kp - w2 mr, -kp], [-kp, kp + kb - w2 ms]]) = 0
    qa, qb, qc = mr * ms, -(kp * ms + (kp + kb) * mr), kp * kb
    disc = math.sqrt(qb * qb - 4 * qa * qc)
    w2 = sorted(((-qb - disc) / (2 * qa), (-qb + disc) / (2 * qa)))
    return tuple(math.sqrt(x) / (2 * math.pi) for x in w2)


def pinned_pinned_frequency(cfg, timoshenko: bool = True) -> float:
    """First frequency (Hz) of a simply supported beam of one bay: Timoshenko's frequency
    equation (with rotary inertia and shear), or Euler–Bernoulli (pi/2a^2) sqrt(EI/rho A)."""
    a, E, G = cfg.sleeper_spacing_m, cfg.youngs_modulus_pa, cfg.shear_modulus_pa
    A, I, rho, kap = cfg.area_m2, cfg.second_moment_m4, cfg.density_kg_m3, cfg.shear_coefficient
    k = math.pi / a
    if not timoshenko:
        return k * k * math.sqrt(E * I / (rho * A)) / (2 * math.pi)
    qa = rho * rho * I / (kap * G)
    qb = -(rho * A + (rho * I + E * I * rho / (kap * G)) * k * k)
    qc = E * I * k**4
    w2 = (-qb - math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    return math.sqrt(w2) / (2 * math.pi)


# --------------------------------------------------------------------------------------------
# extrema
# --------------------------------------------------------------------------------------------


def _extrema(freq: np.ndarray, mag: np.ndarray, kind: str) -> list[int]:
    """Indices of prominent local maxima (kind="max") or minima ("min") of log10|H|."""
    from scipy.signal import find_peaks

    y = np.log10(mag) * (1.0 if kind == "max" else -1.0)
    idx, _ = find_peaks(y, prominence=PROMINENCE_DECADES)
    return [int(i) for i in idx]


def _parabolic(freq: np.ndarray, mag: np.ndarray, i: int) -> float:
    """Vertex (Hz) of the parabola through the three log-log points around index i."""
    if i <= 0 or i >= freq.size - 1:
        return float(freq[i])
    x, y = np.log(freq[i - 1 : i + 2]), np.log(mag[i - 1 : i + 2])
    den = y[0] - 2 * y[1] + y[2]
    if den == 0:
        return float(freq[i])
    shift = 0.5 * (y[0] - y[2]) / den  # in grid steps, |shift| <= 1/2 at an extremum
    return float(np.exp(x[1] + shift * (x[2] - x[1])))


def _refine(
    track: Track, x: float, f0: float | None, kind: str, fmin: float, fmax: float
) -> float | None:
    """Frequency (Hz) of the extremum of |H| near f0, by two passes of a fine linear grid."""
    if f0 is None:
        return None
    best = f0
    for half in REFINE_HALF_WIDTHS:
        f = np.linspace(max(best * (1 - half), fmin), min(best * (1 + half), fmax), REFINE_POINTS)
        m = receptance(track, x, f).magnitude
        best = float(f[int(np.argmax(m) if kind == "max" else np.argmin(m))])
    return best


def _point(track: Track, x: float, where: str, freq: np.ndarray) -> dict:
    r: Receptance = receptance(track, x, freq)
    mag = r.magnitude
    return {
        "x_m": x,
        "where": where,
        "peaks_hz": [_parabolic(freq, mag, i) for i in _extrema(freq, mag, "max")],
        "antiresonances_hz": [_parabolic(freq, mag, i) for i in _extrema(freq, mag, "min")],
        "magnitude_m_per_n": mag,
        "phase_deg": np.degrees(np.angle(r.receptance_m_per_n)),
        "static_receptance_m_per_n": None,
    }


def _nearest(values, target, rel):
    near = [v for v in values if abs(v / target - 1) <= rel]
    return min(near, key=lambda v: abs(v / target - 1)) if near else None


def run(args: argparse.Namespace) -> int:
    check_plot(args)
    cfg = section(config_of(args), "track", elements_per_bay=args.elements_per_bay)
    if not (math.isfinite(args.fmin) and math.isfinite(args.fmax)) or not 0 < args.fmin < args.fmax:
        raise InputError(
            f"need 0 < --fmin < --fmax (Hz), got --fmin {args.fmin:g} --fmax {args.fmax:g}"
        )
    if args.points < 3:
        raise InputError(f"--points must be >= 3, got {args.points}")
    track = Track(cfg)
    track.locate(args.at_m)  # one-line error for a position off the rail, before any work
    freq = np.geomspace(args.fmin, args.fmax, args.points)
    a = cfg.sleeper_spacing_m
    length = float(track.node_x_m[-1])

    x0 = float(args.at_m)
    bay = min(int(math.floor(x0 / a)), cfg.n_bays - 1)
    mid_x, sleeper_x = (bay + 0.5) * a, min(float(round(x0 / a) * a), length)
    where = (
        "mid-bay"
        if abs(x0 - mid_x) < 1e-9
        else "above sleeper"
        if abs(x0 - sleeper_x) < 1e-9
        else "given"
    )
    positions = [(x0, where)]
    if args.bay:
        positions += [
            (x, w) for x, w in ((mid_x, "mid-bay"), (sleeper_x, "above sleeper")) if w != where
        ]
    points = [_point(track, x, where, freq) for x, where in positions]
    for p in points:
        dofs, w = track.point_vector(p["x_m"])
        f = np.zeros(track.n_dof)
        np.add.at(f, dofs, w)
        p["static_receptance_m_per_n"] = float(w @ track.solve_static(f)[dofs])

    f_full, f_pads = cut_on_frequencies(cfg)
    f_pp_t, f_pp_eb = pinned_pinned_frequency(cfg), pinned_pinned_frequency(cfg, timoshenko=False)
    given = points[0]
    mid = next((p for p in points if p["where"] == "mid-bay"), given)
    over = next((p for p in points if p["where"] == "above sleeper"), None)
    lo, hi = args.fmin, args.fmax
    resonances = {
        "full_track_hz": _refine(
            track, given["x_m"], _nearest(given["peaks_hz"], f_full, 0.25), "max", lo, hi
        ),
        "rail_on_pads_hz": _refine(
            track, given["x_m"], _nearest(given["peaks_hz"], f_pads, 0.25), "max", lo, hi
        ),
        "pinned_pinned_hz": _refine(
            track, mid["x_m"], _nearest(mid["peaks_hz"], f_pp_t, 0.15), "max", lo, hi
        ),
        "pinned_pinned_antiresonance_hz": _refine(
            track, over["x_m"], _nearest(over["antiresonances_hz"], f_pp_t, 0.15), "min", lo, hi
        )
        if over
        else None,
    }
    result = {
        "freq_hz": freq,
        "points": points,
        "resonances": resonances,
        "references": {
            "full_track_cut_on_hz": f_full,
            "rail_on_pads_cut_on_hz": f_pads,
            "pinned_pinned_timoshenko_hz": f_pp_t,
            "pinned_pinned_euler_bernoulli_hz": f_pp_eb,
            "shear_coefficient": cfg.shear_coefficient,
        },
        "track": {
            "length_m": cfg.length_m,
            "sleeper_spacing_m": a,
            "elements_per_bay": cfg.elements_per_bay,
            "rail": cfg.rail,
            "shear_coefficient": cfg.shear_coefficient,
            "boundary": cfg.boundary,
        },
    }
    lines = list(_lines(cfg, points, resonances, result["references"], freq))
    if args.plot:
        _plot(args.plot, freq, points, resonances, result["references"])
        result["plot"] = args.plot
        lines.append(f"wrote {args.plot}")
    emit(args, result, lines)
    return 0


def _fmt(f):
    return "-" if f is None else f"{f:.1f} Hz"


def _lines(cfg, points, res, ref, freq):
    yield (
        f"track: {cfg.length_m:g} m, sleepers every {cfg.sleeper_spacing_m:g} m, {cfg.elements_per_bay} "
        f"Timoshenko elements/bay ({cfg.rail}, kappa {cfg.shear_coefficient:g}); "
        f"{freq.size} frequencies {freq[0]:g}-{freq[-1]:g} Hz (log); named resonances refined to "
        f"{2 * REFINE_HALF_WIDTHS[-1] / (REFINE_POINTS - 1):.2%}"
    )
    for p in points:
        yield (
            f"x = {p['x_m']:g} m ({p['where']}): static {p['static_receptance_m_per_n'] * 1e9:.3f} mm/MN; "
            "peaks ~ "
            + (", ".join(_fmt(f) for f in p["peaks_hz"]) or "none")
            + "; anti-resonances ~ "
            + (", ".join(_fmt(f) for f in p["antiresonances_hz"]) or "none")
        )
    yield ""
    yield f"{'resonance':<34}{'model':>10}{'reference':>12}  reference is"
    rows = (
        (
            "full track (in phase)",
            res["full_track_hz"],
            ref["full_track_cut_on_hz"],
            "two-layer cut-on",
        ),
        (
            "rail on pads (antiphase)",
            res["rail_on_pads_hz"],
            ref["rail_on_pads_cut_on_hz"],
            "two-layer cut-on",
        ),
        (
            "pinned-pinned, mid-bay peak",
            res["pinned_pinned_hz"],
            ref["pinned_pinned_timoshenko_hz"],
            f"s.s. Timoshenko bay (EB {ref['pinned_pinned_euler_bernoulli_hz']:.0f} Hz)",
        ),
        (
            "pinned-pinned, above sleeper (dip)",
            res["pinned_pinned_antiresonance_hz"],
            ref["pinned_pinned_timoshenko_hz"],
            "s.s. Timoshenko bay",
        ),
    )
    for name, m, r, what in rows:
        yield f"{name:<34}{_fmt(m):>10}{_fmt(r):>12}  {what}"
    if not any(p["where"] == "above sleeper" for p in points):
        yield "(add --bay for the mid-bay and above-sleeper receptances of the pinned-pinned check)"


def _plot(path, freq, points, res, ref) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 5.5), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for p in points:
        ax.loglog(freq, p["magnitude_m_per_n"], lw=1.1, label=f"x = {p['x_m']:g} m ({p['where']})")
    for key, label, style in (
        ("full_track_hz", "full track", "tab:blue"),
        ("rail_on_pads_hz", "rail on pads", "tab:green"),
        ("pinned_pinned_hz", "pinned-pinned", "tab:red"),
    ):
        if res[key] is not None:
            ax.axvline(res[key], color=style, lw=0.7, ls=":")
            ax.annotate(
                f"{label}\n{res[key]:.0f} Hz",
                (res[key], 1.0),
                xycoords=("data", "axes fraction"),
                xytext=(3, -28),
                textcoords="offset points",
                fontsize=8,
                color=style,
            )
    ax.axvline(
        ref["pinned_pinned_timoshenko_hz"],
        color="0.5",
        lw=0.7,
        ls="--",
        label=f"s.s. Timoshenko bay {ref['pinned_pinned_timoshenko_hz']:.0f} Hz",
    )
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|receptance| (m/N)")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("point receptance of the rail")
    fig.savefig(path, dpi=110)
