"""One builder per vehicle model: assembles M, C, K, the gravity load and the wheel DOFs from
a validated :class:`~.preset.VehiclePreset`."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import ConfigError
from .model import GRAVITY_M_S2, VehicleModel
from .preset import CarData, VehiclePreset
from .statics import static_state

__all__ = ["moving_force", "moving_mass", "quarter_bogie", "half_bogie", "half_vehicle", "train", "train_axle_positions"]


class _Assembler:
    """Collects DOFs (diagonal mass, constant load) and two-point spring–dampers."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.mass: list[float] = []
        self.load: list[float] = []
        self.springs: list[tuple[dict[int, float], dict[int, float], float, float]] = []

    def dof(self, name: str, mass: float, load: float) -> int:
        self.names.append(name)
        self.mass.append(mass)
        self.load.append(load)
        return len(self.names) - 1

    def spring(self, a: dict[int, float], b: dict[int, float], k: float, c: float) -> None:
        """Spring k and damper c between points a and b, each ``{dof: coefficient}``."""
        self.springs.append((a, b, k, c))

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        n = len(self.names)
        K = np.zeros((n, n))
        C = np.zeros((n, n))
        for a, b, k, c in self.springs:
            t = np.zeros(n)
            for i, v in b.items():
                t[i] += v
            for i, v in a.items():
                t[i] -= v
            K += k * np.outer(t, t)
            C += c * np.outer(t, t)
        return np.diag(self.mass), C, K, np.array(self.load)


def _point(bounce: int, pitch: int | None, xi: float) -> dict[int, float]:
    """Vertical displacement of a body point ξ m ahead of the centre: z + ξθ."""
    return {bounce: 1.0} if pitch is None or xi == 0.0 else {bounce: 1.0, pitch: xi}


def _finish(asm: _Assembler, name: str, preset: VehiclePreset, wheel_dofs, offsets) -> VehicleModel:
    M, C, K, g = asm.matrices()
    vm = VehicleModel(
        name=name,
        preset=preset.name,
        dof_names=tuple(asm.names),
        M=M,
        C=C,
        K=K,
        wheel_dofs=tuple(wheel_dofs),
        wheel_offsets_m=np.asarray(offsets, dtype=float),
        gravity_n=g,
        static_wheel_loads_n=np.zeros(len(wheel_dofs)),
        wheel_radius_m=preset.wheel_radius_m,
        hertz_coefficient=preset.hertz_coefficient,
    )
    loads = static_state(vm).contact_forces_n
    return dataclasses.replace(vm, static_wheel_loads_n=loads)


# ------------------------------------------------------------------------------------------------
# Builders
# ------------------------------------------------------------------------------------------------


def moving_force(preset: VehiclePreset, load_n: float | None = None, car: int = 1) -> VehicleModel:
    """Moving constant force: no DOF, one wheel load.

    Parameters
    ----------
    preset : VehiclePreset
        Data set; gives the load when ``load_n`` is None (:meth:`VehiclePreset.static_wheel_load_n`).
    load_n : float, optional
        Wheel load, N (> 0).
    car : int
        Car of the consist whose body share sets the default load (1-based).
    """
    F = preset.static_wheel_load_n(car) if load_n is None else float(load_n)
    return VehicleModel(
        name="moving-force",
        preset=preset.name,
        dof_names=(),
        M=np.zeros((0, 0)),
        C=np.zeros((0, 0)),
        K=np.zeros((0, 0)),
        wheel_dofs=(),
        wheel_offsets_m=np.zeros(1),
        gravity_n=np.zeros(0),
        static_wheel_loads_n=np.array([F]),
        wheel_radius_m=preset.wheel_radius_m,
        hertz_coefficient=preset.hertz_coefficient,
    )


def moving_mass(preset: VehiclePreset, load_n: float | None = None, car: int = 1) -> VehicleModel:
    r"""Moving mass (1/2 axle): the wheel mass :math:`m_w` carrying its static load.

    One DOF ``wheel_1``; K = C = 0; load :math:`m_w g + F_c` where :math:`F_c` is the load the
    wheel carries from the rest of the vehicle, chosen so that the static wheel load is
    ``load_n`` (default: the preset's static wheel load).

    Raises
    ------
    ConfigError
        If ``load_n`` is less than the wheel's own weight.
    """
    q = preset.quarter_bogie_data(car)
    F = preset.static_wheel_load_n(car) if load_n is None else float(load_n)
    own = q.wheel_mass_kg * GRAVITY_M_S2
    if F < own:
        raise ConfigError(
            f"`vehicle.static_wheel_load_n` must be >= the wheel's own weight {own:.6g} N for "
            f"the moving mass, got {F:g}"
        )
    asm = _Assembler()
    w = asm.dof("wheel_1", q.wheel_mass_kg, F)
    return _finish(asm, "moving-mass", preset, [w], [0.0])


def quarter_bogie(preset: VehiclePreset, car: int = 1) -> VehicleModel:
    r"""1/4 bogie: sprung mass :math:`m_s` on the primary suspension over the wheel :math:`m_w`.

    DOFs ``(sprung_bounce, wheel_1)``;

    .. math::

        M = \begin{bmatrix} m_s & 0\\ 0 & m_w\end{bmatrix},\quad
        K = k_1\begin{bmatrix} 1 & -1\\ -1 & 1\end{bmatrix},\quad
        C = c_1\begin{bmatrix} 1 & -1\\ -1 & 1\end{bmatrix},\quad
        g = \begin{bmatrix} m_s g + F_c\\ m_w g\end{bmatrix}.

    On a rigid rail through the linearised Hertz spring :math:`k_H`, the frequencies solve
    :math:`m_s m_w\omega^4 - (k_1 m_w + (k_1 + k_H) m_s)\omega^2 + k_1 k_H = 0`.
    """
    q = preset.quarter_bogie_data(car)
    asm = _Assembler()
    s = asm.dof("sprung_bounce", q.sprung_mass_kg, q.sprung_mass_kg * GRAVITY_M_S2 + q.carried_load_n)
    w = asm.dof("wheel_1", q.wheel_mass_kg, q.wheel_mass_kg * GRAVITY_M_S2)
    asm.spring({s: 1.0}, {w: 1.0}, q.primary_stiffness_n_per_m, q.primary_damping_ns_per_m)
    return _finish(asm, "quarter-bogie", preset, [w], [0.0])


def _add_bogie(
    asm: _Assembler, preset: VehiclePreset, prefix: str, wheel_start: int, carried_n: float, car: CarData
) -> tuple[int, int, list[int]]:
    """Half-bogie DOFs (bounce, pitch, 2 wheels) and its primary suspension; returns indices."""
    b = preset.bogie
    m_w = preset.wheelset_mass_kg / 2.0
    m_b = b.mass_kg / 2.0
    inertia = car.bogie_pitch_inertia_kg_m2 or b.pitch_inertia_kg_m2
    zb = asm.dof(f"{prefix}bounce", m_b, m_b * GRAVITY_M_S2 + carried_n)
    tb = asm.dof(f"{prefix}pitch", inertia / 2.0, 0.0)
    wheels = []
    for j, xi in enumerate((b.wheelbase_m / 2.0, -b.wheelbase_m / 2.0)):
        w = asm.dof(f"wheel_{wheel_start + j}", m_w, m_w * GRAVITY_M_S2)
        asm.spring(_point(zb, tb, xi), {w: 1.0}, b.primary_stiffness_n_per_m, b.primary_damping_ns_per_m)
        wheels.append(w)
    return zb, tb, wheels


def half_bogie(preset: VehiclePreset, car: int = 1) -> VehicleModel:
    r"""1/2 bogie: bogie bounce :math:`z_b` and pitch :math:`\theta_b` on two wheels.

    DOFs ``(bogie_bounce, bogie_pitch, wheel_1, wheel_2)``, wheel 1 leading at
    :math:`\xi = +a/2`.  Masses: bogie/2, pitch inertia/2, wheelset/2 per wheel; one axle box
    (k₁, c₁) per wheel.  The bogie carries a quarter of car ``car``'s body weight
    (body/2 per side, shared by two bogies) as a static load at its centre.  On fixed wheels
    bounce and pitch decouple: :math:`\omega_z^2 = 2k_1/(m_b/2)`,
    :math:`\omega_\theta^2 = 2k_1(a/2)^2/(I_b/2)`.
    """
    preset.require("half-bogie", "wheelset_mass_kg", "bogie", "cars")
    body = preset.car(car)
    asm = _Assembler()
    _, _, wheels = _add_bogie(asm, preset, "bogie_", 1, body.body_mass_kg / 4.0 * GRAVITY_M_S2, body)
    return _finish(asm, "half-bogie", preset, wheels, [0.0, -preset.bogie.wheelbase_m])


def _add_half_vehicle(asm: _Assembler, preset: VehiclePreset, car: CarData, prefix: str) -> list[int]:
    d = preset.bogie_centre_distance_m
    s = preset.secondary
    zc = asm.dof(f"{prefix}body_bounce", car.body_mass_kg / 2.0, car.body_mass_kg / 2.0 * GRAVITY_M_S2)
    tc = asm.dof(f"{prefix}body_pitch", car.body_pitch_inertia_kg_m2 / 2.0, 0.0)
    wheels: list[int] = []
    for j, xi in enumerate((d / 2.0, -d / 2.0)):
        zb, _, w = _add_bogie(asm, preset, f"{prefix}bogie_{j + 1}_", 2 * j + 1, 0.0, car)
        asm.spring(_point(zc, tc, xi), {zb: 1.0}, s.stiffness_n_per_m, s.damping_ns_per_m)
        wheels += w
    return wheels


def _half_vehicle_offsets(preset: VehiclePreset) -> np.ndarray:
    a, d = preset.bogie.wheelbase_m, preset.bogie_centre_distance_m
    return np.array([0.0, -a, -d, -d - a])


def half_vehicle(preset: VehiclePreset, car: int = 1) -> VehicleModel:
    r"""1/2 vehicle: car body bounce + pitch on two half bogies, four wheels (10 DOFs).

    DOFs ``(body_bounce, body_pitch, bogie_1_bounce, bogie_1_pitch, wheel_1, wheel_2,
    bogie_2_bounce, bogie_2_pitch, wheel_3, wheel_4)``; bogie 1 leads at :math:`\xi = +d/2`.
    Body mass and inertia /2 (car ``car``), one air spring (k₂, c₂) per bogie between the bogie
    centre and the body point above it.  Wheel offsets ``(0, -a, -d, -d-a)``.

    On fixed wheels, for a symmetric car, the symmetric bounce (body + both bogies in phase),
    the antisymmetric set (body pitch + bogies in antiphase) and the two bogie pitches decouple;
    quasi-statically the body bounce is :math:`\omega^2 \approx 2k_{eq}/(m_c/2)` with
    :math:`k_{eq} = k_2\,2k_1/(k_2 + 2k_1)` (secondary in series with two primaries).
    """
    preset.require("half-vehicle", "wheelset_mass_kg", "bogie", "secondary", "bogie_centre_distance_m", "cars")
    asm = _Assembler()
    wheels = _add_half_vehicle(asm, preset, preset.car(car), "")
    return _finish(asm, "half-vehicle", preset, wheels, _half_vehicle_offsets(preset))


def train_axle_positions(preset: VehiclePreset, n_cars: int | None = None) -> np.ndarray:
    """Axle positions behind the front of the consist, m (positive backwards), leading axle first.

    Cars are placed end to end at their lengths (coupling plane to coupling plane).  In each car
    the bogie centres are ``bogie_centre_distance_m`` apart; at a coupled end the overhang
    (car end to bogie centre) is ``inner_overhang_m``, at the nose end it is the rest,
    ``length - d - inner_overhang``; a car without nose is symmetric, overhang ``(length - d)/2``.
    Each bogie's axles are at ±wheelbase/2 about its centre.

    For the ICE3 (end car 25.835 m, intermediate 24.775 m, d = 17.375 m): inner overhang
    (24.775 − 17.375)/2 = 3.70 m, nose overhang 25.835 − 17.375 − 3.70 = 4.76 m; the leading
    axle is 4.76 − 1.25 = 3.51 m behind the front.
    """
    preset.require("train", "bogie", "bogie_centre_distance_m", "inner_overhang_m", "cars")
    cars = preset.cars if n_cars is None else preset.cars[:n_cars]
    d, a, inner = preset.bogie_centre_distance_m, preset.bogie.wheelbase_m, preset.inner_overhang_m
    out = []
    front = 0.0
    for i, car in enumerate(cars):
        if car.nose == "none":
            o_front = (car.length_m - d) / 2.0
        elif car.nose == "front":
            o_front = car.length_m - d - inner
        else:
            o_front = inner
        o_rear = car.length_m - d - o_front
        if o_front < a / 2.0 or o_rear < a / 2.0:
            raise ConfigError(
                f"vehicle preset `{preset.name}`: car {i + 1} ({car.name}) is too short for its "
                f"bogies (overhangs {o_front:g} m and {o_rear:g} m, wheelbase {a:g} m)"
            )
        for centre in (front + o_front, front + o_front + d):
            out += [centre - a / 2.0, centre + a / 2.0]
        front += car.length_m
    return np.array(out)


def train(preset: VehiclePreset, n_cars: int | None = None) -> VehicleModel:
    """Train consist: one uncoupled 1/2-vehicle model per car at the real axle positions.

    DOFs are the cars' 1/2-vehicle DOFs in order, prefixed ``car<i>_``; wheel offsets are
    ``p_1 - p`` with ``p`` from :func:`train_axle_positions`.  The 2D model of the paper has
    no coupling between cars, so M, C and K are block diagonal.

    Parameters
    ----------
    preset : VehiclePreset
        Data with ``cars``, ``bogie``, ``secondary``, ``bogie_centre_distance_m`` and
        ``inner_overhang_m``.
    n_cars : int, optional
        Use only the first ``n_cars`` cars (default: all).
    """
    preset.require("train", "wheelset_mass_kg", "bogie", "secondary", "bogie_centre_distance_m", "inner_overhang_m", "cars")
    if n_cars is not None and not 1 <= n_cars <= len(preset.cars):
        raise ConfigError(f"`vehicle.train_cars` must be in 1..{len(preset.cars)}, got {n_cars}")
    cars = preset.cars if n_cars is None else preset.cars[:n_cars]
    asm = _Assembler()
    wheels: list[int] = []
    for i, car in enumerate(cars):
        start = len(asm.names)
        wheels += _add_half_vehicle(asm, preset, car, f"car{i + 1}_")
        asm.names[start:] = [
            f"car{i + 1}_{n}" if n.startswith("wheel_") else n for n in asm.names[start:]
        ]
    p = train_axle_positions(preset, n_cars)
    return _finish(asm, "train", preset, wheels, p[0] - p)
