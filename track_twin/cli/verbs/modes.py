"""``track-twin modes``: eigenfrequencies and mode shapes of a vehicle model."""

from __future__ import annotations

import argparse

import numpy as np

from ...core.errors import ConfigError
from ...core.vehicles import modes, vehicle_names
from ...core.vehicles.ice3_3d import BUILTIN_PRESETS_3D, build_ice3_3d
from ...core.vehicles.modal3d import modes3d

from ...scenario.presets import load_preset_3d, load_vehicle
from ..api import add_config, add_json, config_of, emit, section

HELP = "eigenfrequencies and mode shapes of a vehicle model"
DESCRIPTION = (
    "Natural modes of a vehicle model: by default with the wheels on a rigid rail through the "
    "Hertz spring linearised at the static wheel load (how the paper's 220.9 Hz wheel mode "
    "arises), or with the wheels fixed (--support fixed). Frequencies are undamped; damping "
    "ratios are modal. Vehicles: " + ", ".join(vehicle_names()) + "; and ice3-3d, one ICE3 car as a 3D "
    "multibody system (carbody, two bogies, four wheelsets), whose modes up to --max-frequency are "
    "listed with a description read from the mode shape."
)

#: The 3D vehicle the verb knows, besides the 2D family.
VEHICLE_3D = "ice3-3d"

#: Mode shapes are printed as a table up to this many DOFs (all of them go to --json).
_SHAPE_TABLE_MAX_DOFS = 10


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--vehicle",
        metavar="NAME",
        help="vehicle model (default: the config's vehicle.model, else paper-quarter-bogie): "
        + ", ".join(vehicle_names() + (VEHICLE_3D,)),
    )
    parser.add_argument(
        "--preset",
        metavar="P",
        help="vehicle data preset: ice3, paper-quarter-bogie or a preset .yaml file "
        "(for ice3-3d: ice3-3d or a 3D preset .yaml file)",
    )
    parser.add_argument(
        "--car", type=int, metavar="N", help="car of the consist (1-based; default: vehicle.car, for ice3-3d car 2)"
    )
    parser.add_argument(
        "--max-frequency",
        type=float,
        default=40.0,
        metavar="HZ",
        help="ice3-3d: list the modes up to this frequency (default 40 Hz)",
    )
    parser.add_argument(
        "--support",
        choices=("rail", "fixed"),
        default="rail",
        help="wheels on a rigid rail through the linearised Hertz spring (default) or fixed",
    )
    add_config(parser)
    add_json(parser)


def run(args: argparse.Namespace) -> int:
    if args.vehicle == VEHICLE_3D:
        return _run_3d(args)
    if args.vehicle is not None and args.vehicle not in vehicle_names():
        raise ConfigError(
            f"unknown vehicle `{args.vehicle}` (choices: {', '.join(vehicle_names() + (VEHICLE_3D,))})"
        )
    config = config_of(args)
    vcfg = section(config, "vehicle", model=args.vehicle, preset=args.preset, car=args.car)
    contact = section(config, "contact")
    vehicle = load_vehicle(vcfg)
    c_h = contact.coefficient(vehicle.wheel_radius_m, vehicle.hertz_coefficient)
    m = modes(vehicle, c_h, support=args.support)

    result = {
        "vehicle": vcfg.model,
        "model": vehicle.name,
        "preset": vehicle.preset,
        "support": m.support,
        "hertz_coefficient_n_per_m1_5": m.hertz_coefficient,
        "hertz_coefficient_source": contact.source(vehicle.hertz_coefficient) if m.support == "rail" else None,
        "dof_names": list(m.dof_names),
        "static_wheel_loads_n": vehicle.static_wheel_loads_n,
        "contact_stiffness_n_per_m": m.contact_stiffness_n_per_m,
        "frequencies_hz": m.frequencies_hz,
        "damping_ratios": m.damping_ratios,
        "modes": [
            {
                "mode": j + 1,
                "frequency_hz": m.frequencies_hz[j],
                "damping_ratio": m.damping_ratios[j],
                "dominant_dof": m.dominant_dofs[j],
                "shape": dict(zip(m.dof_names, m.shapes[:, j])),
                "energy_share": dict(zip(m.dof_names, m.energy_shares[:, j])),
            }
            for j in range(len(m.frequencies_hz))
        ],
    }
    emit(args, result, list(_lines(vehicle, m, result)))
    return 0


def _lines(vehicle, m, result):
    where = (
        "wheels on a rigid rail through the linearised Hertz spring"
        if m.support == "rail"
        else "wheels fixed"
    )
    yield f"vehicle {result['vehicle']} (model {vehicle.name}, preset {vehicle.preset}): {vehicle.n_dofs} DOFs, {where}"
    loads = vehicle.static_wheel_loads_n
    if len(loads):
        yield (
            f"static wheel load {loads.min():.6g} N" if np.ptp(loads) == 0 else
            f"static wheel loads {loads.min():.6g} .. {loads.max():.6g} N"
        ) + f" ({vehicle.n_wheels} wheel{'s' if vehicle.n_wheels > 1 else ''}, total {loads.sum():.6g} N)"
    if m.support == "rail" and len(m.contact_stiffness_n_per_m):
        k = m.contact_stiffness_n_per_m
        yield (
            f"C_H = {m.hertz_coefficient:.4g} N/m^1.5 ({result['hertz_coefficient_source']}); "
            f"linearised contact stiffness {k.min():.4g} N/m"
        )
    if len(m.frequencies_hz) == 0:
        yield "no modes: the model has no free DOF" + (" (moving force)" if vehicle.n_dofs == 0 else " on fixed wheels")
        return
    yield ""
    yield f"{'mode':>4}  {'freq (Hz)':>10}  {'damping (%)':>11}  dominant DOF (kinetic energy %)"
    for j, f in enumerate(m.frequencies_hz):
        i = m.dof_names.index(m.dominant_dofs[j])
        yield (
            f"{j + 1:>4}  {f:>10.3f}  {100 * m.damping_ratios[j]:>11.2f}  "
            f"{m.dominant_dofs[j]} ({100 * m.energy_shares[i, j]:.1f})"
        )
    if vehicle.n_dofs <= _SHAPE_TABLE_MAX_DOFS:
        yield ""
        yield "mode shapes (largest entry = +1; bounce and wheels in m, pitch in rad, positive down / front down):"
        width = max(len(n) for n in m.dof_names)
        yield f"{'':<{width}}  " + "  ".join(f"{j + 1:>8}" for j in range(len(m.frequencies_hz)))
        for i, name in enumerate(m.dof_names):
            yield f"{name:<{width}}  " + "  ".join(f"{(x if abs(x) >= 5e-4 else 0.0):>8.3f}" for x in m.shapes[i])


# ------------------------------------------------------------------------------------------------
# The 3D vehicle
# ------------------------------------------------------------------------------------------------


def _run_3d(args: argparse.Namespace) -> int:
    if not args.max_frequency > 0.0:
        raise ConfigError(f"--max-frequency must be > 0 Hz, got {args.max_frequency:g}")
    config = config_of(args)
    contact = section(config, "contact")
    preset = load_preset_3d(args.preset or BUILTIN_PRESETS_3D[0])
    car_no = preset.default_car if args.car is None else args.car
    car = preset.car(car_no)
    vehicle = build_ice3_3d(preset, car=car_no)
    c_h = contact.coefficient(vehicle.wheel_radius_m, vehicle.hertz_coefficient)
    m = modes3d(vehicle, c_h, support=args.support, body_cog_height_m=car.body_cog_height_m)
    listed = m.below(args.max_frequency)
    result = {
        "vehicle": VEHICLE_3D,
        "model": vehicle.name,
        "preset": vehicle.preset,
        "car": car_no,
        "car_name": car.name,
        "support": m.support,
        "hertz_coefficient_n_per_m1_5": m.hertz_coefficient,
        "hertz_coefficient_source": contact.source(vehicle.hertz_coefficient) if m.support == "rail" else None,
        "dof_names": list(m.dof_names),
        "static_wheel_loads_n": vehicle.static_wheel_loads_n,
        "wheel_rails": list(vehicle.wheel_rails),
        "wheel_offsets_m": vehicle.wheel_offsets_m,
        "contact_stiffness_n_per_m": m.contact_stiffness_n_per_m,
        "max_frequency_hz": args.max_frequency,
        "n_modes_total": len(m.frequencies_hz),
        "frequencies_hz": m.frequencies_hz[listed],
        "damping_ratios": m.damping_ratios[listed],
        "modes": [
            {
                "mode": int(j) + 1,
                "frequency_hz": m.frequencies_hz[j],
                "damping_ratio": m.damping_ratios[j],
                "description": m.descriptions[j],
                "roll_centre_height_m": m.roll_centre_heights_m[j],
                "dominant_dof": m.dof_names[int(np.argmax(m.energy_shares[:, j]))],
                "body_energy_share": {b: s[j] for b, s in m.body_energy_shares.items()},
                "shape": dict(zip(m.dof_names, m.shapes[:, j])),
                "energy_share": dict(zip(m.dof_names, m.energy_shares[:, j])),
            }
            for j in listed
        ],
    }
    emit(args, result, list(_lines_3d(vehicle, m, listed, result)))
    return 0


def _lines_3d(vehicle, m, listed, result):
    where = (
        "wheels on rigid rails through the linearised Hertz spring"
        if m.support == "rail"
        else "wheelsets fixed"
    )
    yield (
        f"vehicle {result['vehicle']} (preset {vehicle.preset}, car {result['car']} \"{result['car_name']}\"): "
        f"{vehicle.n_dofs} DOFs, {where}"
    )
    loads = vehicle.static_wheel_loads_n
    yield (
        f"static wheel loads {loads.min():.6g} .. {loads.max():.6g} N ({vehicle.n_contacts} contacts, "
        f"total {loads.sum():.6g} N)"
    )
    if m.support == "rail":
        k = m.contact_stiffness_n_per_m
        yield (
            f"C_H = {m.hertz_coefficient:.4g} N/m^1.5 ({result['hertz_coefficient_source']}); "
            f"linearised contact stiffness {k.min():.4g} N/m"
        )
    yield ""
    yield f"modes up to {result['max_frequency_hz']:g} Hz: {len(listed)} of {len(m.frequencies_hz)}"
    yield f"{'mode':>4}  {'freq (Hz)':>10}  {'damping (%)':>11}  description (dominant DOF, kinetic energy %)"
    for j in listed:
        i = int(np.argmax(m.energy_shares[:, j]))
        yield (
            f"{j + 1:>4}  {m.frequencies_hz[j]:>10.3f}  {100 * m.damping_ratios[j]:>11.2f}  "
            f"{m.descriptions[j]} ({m.dof_names[i]} {100 * m.energy_shares[i, j]:.1f})"
        )
