"""``track-twin static``: the track's static response to point loads (the paper's Fig. 10).

Rail deflection line, sleeper displacements d and rail-seat (pad) loads of the discrete
Timoshenko track under one or more point loads, with Zimmermann's closed form for the same
track beside them (Euler–Bernoulli rail on the smeared Winkler foundation k = k_d / a).
All outputs positive down / compressive.
"""

from __future__ import annotations

import argparse

import numpy as np

from ...core.errors import InputError
from ...core.track import Track, static_response
from ..api import ELEMENTS_PER_BAY, POSITION_M, add_config, add_json, add_plot, check_plot, config_of, emit, number, section

HELP = "static response to point loads: rail deflection, sleeper d, rail-seat loads (Fig. 10)"
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ")

#: Default wheel load when --load-kn is not given (kN).
DEFAULT_LOAD_KN = 100.0
#: Largest point load accepted, kN: 100x a heavy wheel (the track model is linear; beyond
#: this the number is a unit mistake).
MAX_LOAD_KN = 1e4


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--load-kn",
        type=number(0.0, MAX_LOAD_KN, unit="kN", lo_open=True),
        action="append",
        metavar="P",
        help=f"point load, kN, downward (repeat with --at-m for several loads; default {DEFAULT_LOAD_KN:g} "
        "at every --at-m)",
    )
    parser.add_argument(
        "--at-m",
        type=POSITION_M,
        action="append",
        required=True,
        metavar="X",
        help="load position along the rail, m (repeatable; the n-th --at-m goes with the n-th --load-kn)",
    )
    parser.add_argument(
        "--elements-per-bay", type=ELEMENTS_PER_BAY, metavar="N", help="rail elements per sleeper bay"
    )
    add_config(parser)
    add_json(parser)
    add_plot(parser)


def zimmermann(cfg, x_m: np.ndarray, loads_x_m: np.ndarray, loads_n: np.ndarray) -> dict:
    r"""Zimmermann's beam on a Winkler foundation for the same track, loads superposed.

    :math:`k = k_d / a` (k_d: pad, ballast and subgrade in series), :math:`\beta = (k/4EI)^{1/4}`,
    :math:`w(x) = \sum_i P_i\beta/2k\, e^{-\beta|x-x_i|}(\cos + \sin)\beta|x-x_i|`,
    :math:`M(x) = \sum_i P_i/4\beta\, e^{-\beta|x-x_i|}(\cos - \sin)\beta|x-x_i|`; the rail-seat
    load of sleeper j is :math:`k\,a\,w(x_j)` and its displacement that load over the ballast and
    subgrade springs in series.  Rail self-weight is not included (as in the model).
    """
    a = cfg.sleeper_spacing_m
    k = cfg.support_stiffness_n_per_m / a
    ei = cfg.youngs_modulus_pa * cfg.second_moment_m4
    beta = (k / (4.0 * ei)) ** 0.25

    def superpose(x, sign):
        r = beta * np.abs(np.asarray(x, dtype=float)[..., None] - loads_x_m)
        return np.sum(np.exp(-r) * (np.cos(r) + sign * np.sin(r)) * loads_n, axis=-1)

    w = beta / (2 * k) * superpose(x_m, +1.0)
    under = beta / (2 * k) * superpose(loads_x_m, +1.0)
    moment = superpose(loads_x_m, -1.0) / (4 * beta)
    seat = k * a * w
    flex_below = 1.0 / cfg.ballast_stiffness_n_per_m + (
        1.0 / cfg.subgrade_stiffness_n_per_m if cfg.subgrade_stiffness_n_per_m is not None else 0.0
    )
    return {
        "foundation_modulus_n_per_m2": k,
        "beta_per_m": beta,
        "characteristic_length_m": 1.0 / beta,
        "rail_deflection_m": float(np.max(under)),
        "rail_deflection_under_loads_m": under,
        "bending_moment_under_loads_n_m": moment,
        "max_rail_seat_load_n": float(np.max(seat)),
        "sleeper_deflection_m": float(np.max(seat) * flex_below),
        "rail_deflection_line_m": w,
    }


def _loads(args) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(args.at_m, dtype=float)
    if args.load_kn is None:
        p = np.full(x.shape, DEFAULT_LOAD_KN)
    elif len(args.load_kn) != len(args.at_m):
        raise InputError(
            f"give one --load-kn per --at-m (got {len(args.load_kn)} loads and {len(args.at_m)} positions)"
        )
    else:
        p = np.asarray(args.load_kn, dtype=float)
    bad = ~np.isfinite(p) | (p <= 0)
    if np.any(bad):
        raise InputError(f"--load-kn must be a finite downward load > 0 kN, got {p[bad][0]:g}")
    return x, p * 1e3


def run(args: argparse.Namespace) -> int:
    check_plot(args)
    cfg = section(config_of(args), "track", elements_per_bay=args.elements_per_bay)
    x, p = _loads(args)
    track = Track(cfg)
    res = static_response(track, x, p)  # raises InputError for a load off the rail
    z = zimmermann(cfg, track.sleeper_x_m, x, p)
    z_line = zimmermann(cfg, track.node_x_m, x, p)["rail_deflection_line_m"]
    model = res.to_dict()
    zim = {k: v for k, v in z.items() if k != "rail_deflection_line_m"}
    result = {
        **model,
        "track": {
            "length_m": cfg.length_m,
            "sleeper_spacing_m": cfg.sleeper_spacing_m,
            "elements_per_bay": cfg.elements_per_bay,
            "rail": cfg.rail,
            "shear_coefficient": cfg.shear_coefficient,
            "boundary": cfg.boundary,
            "support_stiffness_n_per_m": cfg.support_stiffness_n_per_m,
        },
        "zimmermann": zim,
        "model_over_zimmermann": {
            "rail_deflection": model["rail_deflection_m"] / zim["rail_deflection_m"],
            "sleeper_deflection": model["sleeper_deflection_m"] / zim["sleeper_deflection_m"],
            "max_rail_seat_load": model["max_rail_seat_load_n"] / zim["max_rail_seat_load_n"],
        },
        "sleeper_x_m": track.sleeper_x_m,
        "sleeper_deflection_line_m": res.sleeper_deflection_m,
        "rail_seat_load_line_n": res.rail_seat_load_n,
        "node_x_m": track.node_x_m,
        "rail_deflection_line_m": res.rail_deflection_m,
    }
    lines = list(_lines(cfg, res, model, zim))
    if args.plot:
        _plot(args.plot, track, res, z_line, z, x, p)
        result["plot"] = args.plot
        lines.append(f"wrote {args.plot}")
    emit(args, result, lines)
    return 0


def _lines(cfg, res, model, zim):
    sub = (
        f"{cfg.subgrade_stiffness_n_per_m / 1e6:.4g}"
        if cfg.subgrade_stiffness_n_per_m is not None
        else "rigid"
    )
    yield (
        f"track: {cfg.length_m:g} m, sleepers every {cfg.sleeper_spacing_m:g} m, "
        f"{cfg.elements_per_bay} Timoshenko elements/bay ({cfg.rail}, kappa {cfg.shear_coefficient:g}), "
        f"{cfg.boundary} ends"
    )
    yield (
        f"support: pad {cfg.pad_stiffness_n_per_m / 1e6:.4g}, "
        f"ballast {cfg.ballast_stiffness_n_per_m / 1e6:.4g}, "
        f"subgrade {sub} MN/m in series = {cfg.support_stiffness_n_per_m / 1e6:.4g} MN/m per sleeper"
    )
    yield "loads: " + ", ".join(
        f"{pn / 1e3:g} kN at {xn:g} m" for xn, pn in zip(res.load_x_m, res.load_n)
    )
    yield ""
    yield f"{'(positive down / compressive)':<34}{'model':>10}{'Zimmermann':>12}{'ratio':>8}"
    rows = (
        (
            "rail deflection under load (mm)",
            model["rail_deflection_m"] * 1e3,
            zim["rail_deflection_m"] * 1e3,
        ),
        (
            "sleeper deflection d (mm)",
            model["sleeper_deflection_m"] * 1e3,
            zim["sleeper_deflection_m"] * 1e3,
        ),
        (
            "max rail-seat load (kN)",
            model["max_rail_seat_load_n"] / 1e3,
            zim["max_rail_seat_load_n"] / 1e3,
        ),
    )
    for name, m, zv in rows:
        yield f"{name:<34}{m:>10.4f}{zv:>12.4f}{m / zv:>8.3f}"
    yield f"{'max ballast compression (mm)':<34}{model['max_ballast_compression_m'] * 1e3:>10.4f}"
    yield f"{'sum of rail-seat loads (kN)':<34}{model['sum_rail_seat_loads_n'] / 1e3:>10.3f}"
    yield (
        f"Zimmermann: k = {zim['foundation_modulus_n_per_m2'] / 1e6:.4g} MN/m^2, "
        f"1/beta = {zim['characteristic_length_m']:.4g} m, moment under the load "
        f"{np.max(zim['bending_moment_under_loads_n_m']) / 1e3:.2f} kN m (Euler-Bernoulli rail, "
        "smeared supports)"
    )


def _plot(path, track, res, z_line, z, loads_x, loads_n) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    cfg = track.config
    span = 5.0 * z["characteristic_length_m"]
    lo = max(float(np.min(loads_x)) - span, 0.0)
    hi = min(float(np.max(loads_x)) + span, float(track.node_x_m[-1]))
    # the rail line between nodes from the element's own (exact, static) shape functions
    xf = np.linspace(lo, hi, 800)
    u = track.solve_static(track.load_vector(loads_x, loads_n))
    dofs, wts = track.interpolation(xf)
    w_line = np.sum(wts * u[dofs], axis=-1)
    w_zim = zimmermann(cfg, xf, loads_x, loads_n)["rail_deflection_line_m"]
    zs = zimmermann(cfg, track.sleeper_x_m, loads_x, loads_n)["rail_deflection_line_m"]
    seat_zim = z["foundation_modulus_n_per_m2"] * cfg.sleeper_spacing_m * zs
    d_zim = seat_zim * z["sleeper_deflection_m"] / z["max_rail_seat_load_n"]
    s = (track.sleeper_x_m >= lo) & (track.sleeper_x_m <= hi)

    fig = Figure(figsize=(9, 8), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.subplots(3, 1, sharex=True)
    ax[0].plot(xf, w_line * 1e3, color="k", lw=1.2, label="model (Timoshenko rail, discrete supports)")
    ax[0].plot(
        xf, w_zim * 1e3, color="tab:red", lw=1.0, ls="--", label="Zimmermann (Euler-Bernoulli, smeared)"
    )
    ax[0].set_ylabel("rail deflection (mm, down)")
    ax[1].plot(
        track.sleeper_x_m[s],
        res.sleeper_deflection_m[s] * 1e3,
        "o-",
        ms=3,
        color="tab:blue",
        label="model",
    )
    ax[1].plot(
        track.sleeper_x_m[s],
        d_zim[s] * 1e3,
        "x",
        ms=4,
        color="tab:red",
        label="Zimmermann seat load / k_bc",
    )
    ax[1].set_ylabel("sleeper displacement d (mm, down)")
    ax[2].bar(
        track.sleeper_x_m[s],
        res.rail_seat_load_n[s] / 1e3,
        width=0.3 * cfg.sleeper_spacing_m,
        color="tab:green",
        label="model",
    )
    ax[2].plot(
        track.sleeper_x_m[s],
        seat_zim[s] / 1e3,
        "x",
        ms=4,
        color="tab:red",
        label="Zimmermann k a w(x_j)",
    )
    ax[2].set_ylabel("rail-seat load (kN, compression)")
    ax[2].set_xlabel("x (m)")
    ax[0].invert_yaxis()
    ax[1].invert_yaxis()
    for a in ax:
        a.grid(True, lw=0.3)
        a.legend(loc="lower right" if a is not ax[2] else "upper right", fontsize=8)
        for xl in loads_x:
            a.axvline(xl, color="0.6", lw=0.6, ls=":")
    loads = ", ".join(f"{p / 1e3:g} kN at {x:g} m" for x, p in zip(loads_x, loads_n))
    ax[0].set_title(f"static response: {loads}")
    fig.savefig(path, dpi=110)
