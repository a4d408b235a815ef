r"""Vehicle models of the paper's 2D family: linear multibody systems in the vertical plane.

Every builder returns one frozen :class:`VehicleModel` (M, C, K, gravity load, wheel DOFs and
positions) that the coupled passage solver consumes, and :func:`modes` gives its
eigenfrequencies and mode shapes.

Models (the paper's Fig. 3 family)
----------------------------------
``moving-force``
    No DOF: a constant wheel load travelling along the rail.
``moving-mass`` (1/2 axle)
    One DOF, the wheel (half a wheelset), loaded by its weight plus the static load it carries.
``quarter-bogie`` (1/4 bogie)
    Wheel + sprung mass on the primary suspension (k₁, c₁); the sprung mass may carry a further
    static load (e.g. its share of the car body, without inertia).
``half-bogie`` (1/2 bogie)
    Bogie bounce and pitch on two wheels through two primary suspensions; carries its share of
    the car body as a static load at the bogie centre.
``half-vehicle`` (1/2 vehicle)
    Car body bounce + pitch on two bogies (bounce + pitch each) through the secondary
    suspension, four wheels through the primary suspension: 10 DOFs.
``train``
    A consist of uncoupled 1/2-vehicle models (the 2D model has no inter-car coupling) at the
    real axle positions of the ICE3/AVE S103 (8 cars): 80 DOFs, 32 wheels.

Conventions
-----------
* Vertical displacements and forces are **positive down**; the x axis points in the direction
  of travel ("front" = +x).
* Pitch :math:`\theta` (rad) is positive **front end down**: a point of a body at longitudinal
  distance :math:`\xi` ahead of the body's centre moves down by :math:`z + \xi\theta`.
* A wheel's vertical DOF is its own displacement; the primary spring of wheel *i* joins it to
  the bogie point above its axle, :math:`z_b + \xi_i\theta_b`, :math:`\xi_i = \pm a/2`
  (a = wheelbase).  The secondary spring of bogie *j* joins the bogie centre to the body point
  :math:`z_c + \xi_j\theta_c`, :math:`\xi_j = \pm d/2` (d = bogie centre distance).
* **"1/2" = one rail side.**  Every mass and pitch inertia of a full-width body is halved
  (wheel = wheelset/2, bogie = bogie/2, body = body/2); the per-side suspension is one axle box
  per wheel (k₁, c₁ per axle box, *not* halved) and one air spring per bogie (k₂, c₂ per air
  spring, *not* halved) — equivalently, the full-width suspension stiffness of an axle (two
  boxes) or of a bogie (two air springs) is halved.  The 1/4 bogie is one wheel's share:
  wheel = wheelset/2, sprung mass = bogie/4, carried load = body weight/8 (REFERENCE.md).
* Gravity :math:`g` = :data:`GRAVITY_M_S2` = 9.81 m/s² (the paper's 83.4 kN = 8 500 kg × 9.81).

Statics
-------
With the wheel displacements :math:`u_w` prescribed, the other DOFs :math:`u_f` solve
:math:`K_{ff}u_f = g_f - K_{fw}u_w` and the contact forces (upward on the wheels, positive in
compression) are :math:`P = g_w - K_{wf}u_f - K_{ww}u_w`.  Every model is statically determinate
on its wheels (a body on two supports), so :math:`P` equals ``static_wheel_loads_n`` whatever
:math:`u_w` is; :func:`static_state` computes it and the tests hold it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import scipy.linalg

from .contact import linearised_stiffness
from .errors import ConfigError
from .params import Config, param

__all__ = [
    "GRAVITY_M_S2",
    "MODEL_NAMES",
    "BUILTIN_PRESETS",
    "VehicleModel",
    "VehicleConfig",
    "VehiclePreset",
    "QuarterBogieData",
    "BogieData",
    "SecondaryData",
    "CarData",
    "StaticState",
    "Modes",
    "vehicle_names",
    "build_vehicle",
    "moving_force",
    "moving_mass",
    "quarter_bogie",
    "half_bogie",
    "half_vehicle",
    "train",
    "train_axle_positions",
    "static_state",
    "modes",
]

#: Gravitational acceleration used for weights, m/s².
GRAVITY_M_S2 = 9.81

#: The six vehicle models.
MODEL_NAMES: tuple[str, ...] = (
    "moving-force",
    "moving-mass",
    "quarter-bogie",
    "half-bogie",
    "half-vehicle",
    "train",
)

#: CLI shorthands: name -> (model, preset).
SHORTHANDS: dict[str, tuple[str, str]] = {"paper-quarter-bogie": ("quarter-bogie", "paper-quarter-bogie")}

#: Presets shipped in ``track_twin/data/vehicles/<name>.yaml``.
BUILTIN_PRESETS: tuple[str, ...] = ("ice3", "paper-quarter-bogie")

_NAN = float("nan")


def vehicle_names() -> tuple[str, ...]:
    """Every name :func:`build_vehicle` accepts: the six models, then the shorthands."""
    return MODEL_NAMES + tuple(SHORTHANDS)


# ------------------------------------------------------------------------------------------------
# The product
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VehicleModel:
    """A linear vehicle model in the vertical plane (SI units, positive down).

    Attributes
    ----------
    name : str
        Model name (``quarter-bogie``, ...).
    preset : str
        Name of the preset the data came from.
    dof_names : tuple of str
        One name per DOF, e.g. ``("body_bounce", "body_pitch", ..., "wheel_4")``; bounce and
        wheel DOFs in m (positive down), pitch DOFs in rad (positive front end down).
    M, C, K : ndarray, shape (n, n)
        Mass (kg, kg·m²), damping (N·s/m, N·m·s/rad, ...) and stiffness (N/m, N·m/rad, ...)
        matrices of the vehicle alone (no contact spring).  M is diagonal.
    wheel_dofs : tuple of int
        Index of each wheel's vertical DOF, leading wheel first (empty for the moving force).
    wheel_offsets_m : ndarray, shape (n_wheels,)
        Position of each wheel along the track relative to the leading wheel, m: 0 for the
        first, negative behind it (non-increasing).
    gravity_n : ndarray, shape (n,)
        Constant external load on the DOFs, N (positive down): weights :math:`m g` on bounce
        and wheel DOFs plus any carried static load; 0 on pitch DOFs (centres of gravity at the
        body centres).
    static_wheel_loads_n : ndarray, shape (n_wheels,)
        Contact force of each wheel at static equilibrium on a rigid rail, N (compression
        positive); for the moving force, the applied load.
    wheel_radius_m : float
        Wheel rolling radius, m.
    hertz_coefficient : float or None
        The preset's Hertz constant C_H, N/m^1.5, when it states one (see
        :meth:`track_twin.core.contact.ContactConfig.coefficient`).
    """

    name: str
    preset: str
    dof_names: tuple[str, ...]
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    wheel_dofs: tuple[int, ...]
    wheel_offsets_m: np.ndarray
    gravity_n: np.ndarray
    static_wheel_loads_n: np.ndarray
    wheel_radius_m: float
    hertz_coefficient: float | None = None

    def __post_init__(self) -> None:
        for name in ("M", "C", "K", "wheel_offsets_m", "gravity_n", "static_wheel_loads_n"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n_dofs(self) -> int:
        """Number of DOFs n."""
        return len(self.dof_names)

    @property
    def n_wheels(self) -> int:
        """Number of wheels (contact points)."""
        return len(self.wheel_offsets_m)

    @property
    def total_load_n(self) -> float:
        """Total vertical load the vehicle puts on the rail, N (= sum of static wheel loads)."""
        return float(self.static_wheel_loads_n.sum()) if self.n_dofs == 0 else float(self.gravity_n.sum())

    @property
    def free_dofs(self) -> tuple[int, ...]:
        """Indices of the DOFs that are not wheel DOFs."""
        w = set(self.wheel_dofs)
        return tuple(i for i in range(self.n_dofs) if i not in w)


# ------------------------------------------------------------------------------------------------
# Preset data (validated; read from YAML by track_twin.scenario.presets, outside the core)
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class QuarterBogieData(Config):
    """One wheel's share of a vehicle: the 1/4 bogie (preset block ``quarter_bogie``)."""

    SECTION = "quarter_bogie"

    wheel_mass_kg: float = param(_NAN, unit="kg", doc="wheel mass (half a wheelset)", gt=0.0)
    sprung_mass_kg: float = param(_NAN, unit="kg", doc="sprung mass on the primary suspension", gt=0.0)
    primary_stiffness_n_per_m: float = param(_NAN, unit="N/m", doc="primary stiffness k1", gt=0.0)
    primary_damping_ns_per_m: float = param(_NAN, unit="N s/m", doc="primary damping c1", ge=0.0)
    carried_load_n: float = param(
        0.0, unit="N", doc="static load carried by the sprung mass without inertia", ge=0.0
    )


@dataclass(frozen=True)
class BogieData(Config):
    """A full-width bogie and its primary suspension (preset block ``bogie``)."""

    SECTION = "bogie"

    mass_kg: float = param(_NAN, unit="kg", doc="bogie frame mass (full width)", gt=0.0)
    pitch_inertia_kg_m2: float = param(_NAN, unit="kg m^2", doc="bogie pitch inertia (full width)", gt=0.0)
    wheelbase_m: float = param(_NAN, unit="m", doc="distance between the bogie's two axles", gt=0.0)
    primary_stiffness_n_per_m: float = param(_NAN, unit="N/m", doc="primary stiffness per axle box", gt=0.0)
    primary_damping_ns_per_m: float = param(_NAN, unit="N s/m", doc="primary damping per axle box", ge=0.0)


@dataclass(frozen=True)
class SecondaryData(Config):
    """The secondary suspension (preset block ``secondary``)."""

    SECTION = "secondary"

    stiffness_n_per_m: float = param(_NAN, unit="N/m", doc="vertical stiffness per air spring", gt=0.0)
    damping_ns_per_m: float = param(_NAN, unit="N s/m", doc="vertical damping per air spring", ge=0.0)


@dataclass(frozen=True)
class CarData(Config):
    """One car of a consist (preset list ``cars``)."""

    SECTION = "cars[]"

    name: str = param("", unit="-", doc="label of the car")
    length_m: float = param(_NAN, unit="m", doc="car length (coupling plane to coupling plane)", gt=0.0)
    body_mass_kg: float = param(_NAN, unit="kg", doc="car body mass (full width)", gt=0.0)
    body_pitch_inertia_kg_m2: float = param(_NAN, unit="kg m^2", doc="car body pitch inertia", gt=0.0)
    bogie_pitch_inertia_kg_m2: float | None = param(
        None, unit="kg m^2", doc="this car's bogie pitch inertia; null: the bogie block's", gt=0.0
    )
    nose: str = param(
        "none", unit="-", doc="end of the car that carries the nose", choices=("front", "rear", "none")
    )


@dataclass(frozen=True)
class _PresetHeader(Config):
    SECTION = "preset"

    name: str = param("", unit="-", doc="preset name")
    source: str = param("", unit="-", doc="where the numbers come from")
    wheel_radius_m: float = param(_NAN, unit="m", doc="wheel rolling radius", gt=0.0)
    hertz_coefficient_n_per_m1_5: float | None = param(
        None, unit="N/m^1.5", doc="the preset's Hertz constant, if it states one", gt=0.0
    )
    wheelset_mass_kg: float | None = param(None, unit="kg", doc="wheelset mass (two wheels)", gt=0.0)
    bogie_centre_distance_m: float | None = param(
        None, unit="m", doc="distance between a car's bogie centres", gt=0.0
    )
    inner_overhang_m: float | None = param(
        None, unit="m", doc="car end to nearest bogie centre at a coupled (non-nose) end", ge=0.0
    )
    train_length_m: float | None = param(None, unit="m", doc="quoted length of the consist", gt=0.0)


_BLOCKS = {"quarter_bogie": QuarterBogieData, "bogie": BogieData, "secondary": SecondaryData}
_REQUIRED = {
    QuarterBogieData: ("wheel_mass_kg", "sprung_mass_kg", "primary_stiffness_n_per_m", "primary_damping_ns_per_m"),
    BogieData: tuple(f.name for f in dataclasses.fields(BogieData)),
    SecondaryData: tuple(f.name for f in dataclasses.fields(SecondaryData)),
    CarData: ("length_m", "body_mass_kg", "body_pitch_inertia_kg_m2"),
    _PresetHeader: ("name", "wheel_radius_m"),
}


def _block(cls, mapping: Any, where: str):
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"`{where}` must be a mapping, got {type(mapping).__name__}")
    for key in _REQUIRED[cls]:
        if key not in mapping:
            raise ConfigError(f"`{where}.{key}` is required")
    return cls.from_mapping(mapping)


@dataclass(frozen=True)
class VehiclePreset:
    """Validated vehicle data set, as read from a preset file (one rail side derived from it).

    Build it with :meth:`from_mapping` from the plain mapping that
    :func:`track_twin.scenario.presets.load_preset` reads from YAML.  Blocks a preset does not define
    are ``None``; a model that needs one raises :class:`ConfigError` naming it.
    """

    name: str
    source: str
    wheel_radius_m: float
    hertz_coefficient: float | None = None
    wheelset_mass_kg: float | None = None
    bogie: BogieData | None = None
    secondary: SecondaryData | None = None
    bogie_centre_distance_m: float | None = None
    inner_overhang_m: float | None = None
    train_length_m: float | None = None
    cars: tuple[CarData, ...] = ()
    quarter_bogie: QuarterBogieData | None = None

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "VehiclePreset":
        """Validate a preset mapping; unknown keys, missing values and bad numbers raise.

        Raises
        ------
        ConfigError
            One line, prefixed with the preset name, naming the offending key.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"a vehicle preset must be a mapping, got {type(data).__name__}")
        label = str(data.get("name", "?"))
        try:
            head_keys = {f.name for f in dataclasses.fields(_PresetHeader)}
            known = head_keys | set(_BLOCKS) | {"cars"}
            for key in data:
                if key not in known:
                    raise ConfigError(f"unknown preset key `{key}` (known keys: {', '.join(sorted(known))})")
            head = _block(_PresetHeader, {k: v for k, v in data.items() if k in head_keys}, "preset")
            blocks = {k: _block(c, data[k], k) for k, c in _BLOCKS.items() if data.get(k) is not None}
            cars_raw = data.get("cars") or []
            if not isinstance(cars_raw, (list, tuple)):
                raise ConfigError("`cars` must be a list of cars")
            cars = tuple(_block(CarData, c, f"cars[{i}]") for i, c in enumerate(cars_raw))
        except ConfigError as exc:
            raise ConfigError(f"vehicle preset `{label}`: {exc}") from None
        return cls(
            name=head.name,
            source=head.source,
            wheel_radius_m=head.wheel_radius_m,
            hertz_coefficient=head.hertz_coefficient_n_per_m1_5,
            wheelset_mass_kg=head.wheelset_mass_kg,
            bogie=blocks.get("bogie"),
            secondary=blocks.get("secondary"),
            bogie_centre_distance_m=head.bogie_centre_distance_m,
            inner_overhang_m=head.inner_overhang_m,
            train_length_m=head.train_length_m,
            cars=cars,
            quarter_bogie=blocks.get("quarter_bogie"),
        )

    def require(self, model: str, *fields: str) -> None:
        """Raise :class:`ConfigError` when a field ``model`` needs is missing."""
        missing = [f for f in fields if getattr(self, f) in (None, ())]
        if missing:
            raise ConfigError(
                f"vehicle preset `{self.name}` has no {', '.join(missing)}: it cannot build the "
                f"{model} model (it builds: {', '.join(self.models())})"
            )

    def models(self) -> tuple[str, ...]:
        """The models this preset has the data for."""
        full = (
            self.wheelset_mass_kg is not None
            and self.bogie is not None
            and bool(self.cars)
        )
        out = ["moving-force", "moving-mass", "quarter-bogie"] if (full or self.quarter_bogie) else []
        if full:
            out.append("half-bogie")
            if self.secondary is not None and self.bogie_centre_distance_m is not None:
                out.append("half-vehicle")
                if self.inner_overhang_m is not None:
                    out.append("train")
        return tuple(out)

    def quarter_bogie_data(self, car: int = 1) -> QuarterBogieData:
        """The 1/4-bogie data: the preset's own block, else derived from the full vehicle.

        Derived (REFERENCE.md): wheel = wheelset/2, sprung mass = bogie/4, k₁ and c₁ of one axle
        box, carried load = (car body mass/8)·g of car ``car`` (1-based).
        """
        if self.quarter_bogie is not None:
            return self.quarter_bogie
        self.require("quarter-bogie", "wheelset_mass_kg", "bogie", "cars")
        body = self.car(car)
        return QuarterBogieData(
            wheel_mass_kg=self.wheelset_mass_kg / 2.0,
            sprung_mass_kg=self.bogie.mass_kg / 4.0,
            primary_stiffness_n_per_m=self.bogie.primary_stiffness_n_per_m,
            primary_damping_ns_per_m=self.bogie.primary_damping_ns_per_m,
            carried_load_n=body.body_mass_kg / 8.0 * GRAVITY_M_S2,
        )

    def car(self, index: int) -> CarData:
        """Car ``index`` (1-based) of the consist."""
        if not 1 <= index <= len(self.cars):
            raise ConfigError(
                f"`vehicle.car` must be in 1..{len(self.cars)} for preset `{self.name}`, got {index}"
            )
        return self.cars[index - 1]

    def static_wheel_load_n(self, car: int = 1) -> float:
        """Static load of one wheel, N: (wheel + sprung mass)·g + carried load of the 1/4 bogie."""
        q = self.quarter_bogie_data(car)
        return (q.wheel_mass_kg + q.sprung_mass_kg) * GRAVITY_M_S2 + q.carried_load_n


# ------------------------------------------------------------------------------------------------
# Assembly
# ------------------------------------------------------------------------------------------------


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


# ------------------------------------------------------------------------------------------------
# Configuration and the one entry point
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VehicleConfig(Config):
    """Which vehicle model, from which preset, with which overrides (section ``vehicle:``).

    Overrides replace the preset's values (per suspension element, one rail side); one that
    does not apply to the chosen model is an error rather than silently ignored.
    """

    SECTION = "vehicle"

    model: str = param(
        "paper-quarter-bogie",
        unit="-",
        doc="vehicle model (or the shorthand paper-quarter-bogie)",
        choices=MODEL_NAMES + tuple(SHORTHANDS),
    )
    preset: str | None = param(
        None,
        unit="-",
        doc="data preset: ice3, paper-quarter-bogie or a preset YAML file; null: ice3 "
        "(paper-quarter-bogie for the shorthand)",
    )
    car: int = param(1, unit="-", doc="car of the consist used by the single-car models (1-based)", ge=1)
    train_cars: int = param(0, unit="-", doc="train: use only the first N cars (0: all)", ge=0)
    static_wheel_load_n: float | None = param(
        None, unit="N", doc="moving force / moving mass: static wheel load (null: the preset's)", gt=0.0
    )
    primary_stiffness_n_per_m: float | None = param(
        None, unit="N/m", doc="override of the primary stiffness per axle box", gt=0.0
    )
    primary_damping_ns_per_m: float | None = param(
        None, unit="N s/m", doc="override of the primary damping per axle box", ge=0.0
    )
    secondary_stiffness_n_per_m: float | None = param(
        None, unit="N/m", doc="override of the secondary stiffness per air spring", gt=0.0
    )
    secondary_damping_ns_per_m: float | None = param(
        None, unit="N s/m", doc="override of the secondary damping per air spring", ge=0.0
    )

    def validate(self) -> None:
        if self.preset is not None and self.preset not in BUILTIN_PRESETS and not self.preset.endswith(
            (".yaml", ".yml")
        ):
            raise ConfigError(
                f"`vehicle.preset` must be one of {', '.join(BUILTIN_PRESETS)} or a .yaml file, "
                f"got {self.preset!r}"
            )
        if self.model in SHORTHANDS and self.preset not in (None, SHORTHANDS[self.model][1]):
            raise ConfigError(
                f"`vehicle.model` {self.model} implies preset {SHORTHANDS[self.model][1]}, "
                f"got preset {self.preset!r}"
            )
        applies = {
            "static_wheel_load_n": ("moving-force", "moving-mass"),
            "primary_stiffness_n_per_m": ("quarter-bogie", "half-bogie", "half-vehicle", "train"),
            "primary_damping_ns_per_m": ("quarter-bogie", "half-bogie", "half-vehicle", "train"),
            "secondary_stiffness_n_per_m": ("half-vehicle", "train"),
            "secondary_damping_ns_per_m": ("half-vehicle", "train"),
        }
        if self.train_cars and self.resolved_model != "train":
            raise ConfigError(f"`vehicle.train_cars` applies to train only, not to {self.resolved_model}")
        for key, models in applies.items():
            if getattr(self, key) is not None and self.resolved_model not in models:
                raise ConfigError(
                    f"`vehicle.{key}` applies to {', '.join(models)} only, not to {self.resolved_model}"
                )

    @property
    def resolved_model(self) -> str:
        """The model name, shorthands resolved (``paper-quarter-bogie`` → ``quarter-bogie``)."""
        return SHORTHANDS[self.model][0] if self.model in SHORTHANDS else self.model

    @property
    def resolved_preset(self) -> str:
        """The preset name or file, defaults resolved."""
        if self.preset is not None:
            return self.preset
        return SHORTHANDS[self.model][1] if self.model in SHORTHANDS else "ice3"


def _as_config(name_or_config: str | VehicleConfig | Mapping[str, Any]) -> VehicleConfig:
    if isinstance(name_or_config, VehicleConfig):
        return name_or_config
    if isinstance(name_or_config, str):
        if name_or_config not in vehicle_names():
            raise ConfigError(
                f"unknown vehicle `{name_or_config}` (choices: {', '.join(vehicle_names())})"
            )
        return VehicleConfig(model=name_or_config)
    if isinstance(name_or_config, Mapping):
        return VehicleConfig.from_mapping(name_or_config)
    raise ConfigError(f"a vehicle must be a name or a `vehicle` config, got {type(name_or_config).__name__}")


def _apply_overrides(preset: VehiclePreset, cfg: VehicleConfig) -> VehiclePreset:
    changes: dict[str, Any] = {}
    prim = {
        k: v
        for k, v in (
            ("primary_stiffness_n_per_m", cfg.primary_stiffness_n_per_m),
            ("primary_damping_ns_per_m", cfg.primary_damping_ns_per_m),
        )
        if v is not None
    }
    if prim:
        if preset.bogie is not None:
            changes["bogie"] = preset.bogie.replace(**prim)
        if preset.quarter_bogie is not None:
            changes["quarter_bogie"] = preset.quarter_bogie.replace(**prim)
    sec = {
        k: v
        for k, v in (
            ("stiffness_n_per_m", cfg.secondary_stiffness_n_per_m),
            ("damping_ns_per_m", cfg.secondary_damping_ns_per_m),
        )
        if v is not None
    }
    if sec and preset.secondary is not None:
        changes["secondary"] = preset.secondary.replace(**sec)
    return dataclasses.replace(preset, **changes) if changes else preset


def build_vehicle(
    name_or_config: str | VehicleConfig | Mapping[str, Any],
    preset_data: VehiclePreset | Mapping[str, Any],
) -> VehicleModel:
    """Build a vehicle model: the one entry point of the CLI, the nodes and the solver.

    Parameters
    ----------
    name_or_config : str or VehicleConfig or mapping
        A name from :func:`vehicle_names` (``moving-force``, ``moving-mass``, ``quarter-bogie``,
        ``half-bogie``, ``half-vehicle``, ``train``, or the shorthand ``paper-quarter-bogie`` =
        ``quarter-bogie`` with that preset), or a :class:`VehicleConfig` (or its mapping).
    preset_data : VehiclePreset or mapping
        The preset's data, as read by :func:`track_twin.scenario.presets.load_preset` (plain mapping) or
        already validated.  When the config names a built-in preset (``preset``, or the
        shorthand ``paper-quarter-bogie``), the data must be that preset's.

    Returns
    -------
    VehicleModel

    Raises
    ------
    ConfigError
        Unknown name (the message lists the choices), invalid preset data or override, a
        preset that lacks the data the model needs, or a preset other than the one named.
    """
    cfg = _as_config(name_or_config)
    preset = preset_data if isinstance(preset_data, VehiclePreset) else VehiclePreset.from_mapping(preset_data)
    wanted = cfg.resolved_preset
    named = cfg.preset is not None or cfg.model in SHORTHANDS
    if named and wanted in BUILTIN_PRESETS and preset.name != wanted:
        raise ConfigError(f"vehicle `{cfg.model}` needs preset `{wanted}`, got data of preset `{preset.name}`")
    preset = _apply_overrides(preset, cfg)
    model = cfg.resolved_model
    if model == "moving-force":
        return moving_force(preset, cfg.static_wheel_load_n, cfg.car)
    if model == "moving-mass":
        return moving_mass(preset, cfg.static_wheel_load_n, cfg.car)
    if model == "quarter-bogie":
        return quarter_bogie(preset, cfg.car)
    if model == "half-bogie":
        return half_bogie(preset, cfg.car)
    if model == "half-vehicle":
        return half_vehicle(preset, cfg.car)
    return train(preset, cfg.train_cars or None)


# ------------------------------------------------------------------------------------------------
# Statics and modes
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StaticState:
    """Static equilibrium of a vehicle with its wheels held at given displacements.

    Attributes
    ----------
    u_m : ndarray, shape (n,)
        Static displacements (m or rad, positive down / front end down).
    contact_forces_n : ndarray, shape (n_wheels,)
        Upward force each wheel needs (= contact force, compression positive), N.
    """

    u_m: np.ndarray
    contact_forces_n: np.ndarray


def static_state(vehicle: VehicleModel, wheel_displacements_m=None) -> StaticState:
    r"""Static equilibrium with the wheel DOFs prescribed.

    .. math::

        K_{ff} u_f = g_f - K_{fw} u_w, \qquad P = g_w - K_{wf} u_f - K_{ww} u_w

    Parameters
    ----------
    vehicle : VehicleModel
    wheel_displacements_m : array_like, shape (n_wheels,), optional
        Wheel displacements, m (positive down); default 0 (rigid, level rail).  A passage
        starts from this state with the wheels at rail level + Hertz compression.

    Returns
    -------
    StaticState
        For the moving force, ``u_m`` is empty and the contact force is the applied load.
    """
    if vehicle.n_dofs == 0:
        return StaticState(np.zeros(0), vehicle.static_wheel_loads_n.copy())
    w = np.asarray(vehicle.wheel_dofs)
    f = np.asarray(vehicle.free_dofs, dtype=int)
    uw = np.zeros(len(w)) if wheel_displacements_m is None else np.asarray(wheel_displacements_m, float)
    K, g = vehicle.K, vehicle.gravity_n
    u = np.zeros(vehicle.n_dofs)
    u[w] = uw
    if len(f):
        u[f] = np.linalg.solve(K[np.ix_(f, f)], g[f] - K[np.ix_(f, w)] @ uw)
    P = g[w] - K[w] @ u
    return StaticState(u, P)


@dataclass(frozen=True)
class Modes:
    """Natural modes of a vehicle model.

    Attributes
    ----------
    vehicle : str
        Model name.
    support : str
        ``"rail"`` (wheels on a rigid rail through the Hertz spring linearised at the static
        wheel load) or ``"fixed"`` (wheel DOFs held at zero).
    dof_names : tuple of str
        The model's DOF names (rows of ``shapes``).
    frequencies_hz : ndarray, shape (m,)
        Undamped natural frequencies, Hz, ascending.
    damping_ratios : ndarray, shape (m,)
        Modal damping ratios :math:`\\zeta_i = \\phi_i^T C \\phi_i / (2\\omega_i \\phi_i^T M \\phi_i)`
        (exact for classically damped systems, the usual first-order estimate otherwise).
    shapes : ndarray, shape (n, m)
        Mode shapes (m and rad per DOF), each column scaled so its largest-magnitude entry is
        +1; wheel rows are 0 for ``support="fixed"``.
    energy_shares : ndarray, shape (n, m)
        Share of each DOF in the mode's kinetic energy, :math:`\\phi_{ij}^2 M_{ii} / \\phi_j^T M \\phi_j`.
    dominant_dofs : tuple of str
        The DOF with the largest energy share, per mode.
    hertz_coefficient : float or None
        C_H used, N/m^1.5 (None for ``fixed``).
    contact_stiffness_n_per_m : ndarray, shape (n_wheels,)
        Linearised Hertz stiffness at each wheel (empty for ``fixed``), N/m.
    """

    vehicle: str
    support: str
    dof_names: tuple[str, ...]
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    energy_shares: np.ndarray
    dominant_dofs: tuple[str, ...]
    hertz_coefficient: float | None
    contact_stiffness_n_per_m: np.ndarray


def modes(vehicle: VehicleModel, C_H: float | None = None, support: str = "rail") -> Modes:
    r"""Eigenfrequencies and mode shapes of a vehicle model.

    Solves :math:`(K_s - \omega^2 M)\phi = 0` with

    * ``support="rail"``: :math:`K_s = K + \mathrm{diag}_w(k_H)`, the wheels on a rigid rail
      through the Hertz spring linearised at each static wheel load,
      :math:`k_H = \tfrac32 C_H^{2/3} P_0^{1/3}` (how the paper's 220.9 Hz arises);
    * ``support="fixed"``: the wheel DOFs held at zero (only the suspended DOFs move).

    Parameters
    ----------
    vehicle : VehicleModel
    C_H : float, optional
        Hertz constant, N/m^1.5; required for ``support="rail"``.
    support : {"rail", "fixed"}

    Returns
    -------
    Modes
        Empty arrays for a model without DOFs (moving force) and, on fixed wheels, for the
        moving mass.
    """
    if support not in ("rail", "fixed"):
        raise ConfigError(f"`support` must be one of rail, fixed, got {support!r}")
    n = vehicle.n_dofs
    K = vehicle.K.copy()
    k_h = np.zeros(0)
    if support == "rail":
        if C_H is None:
            raise ConfigError("a Hertz constant C_H is needed for modes on the rail")
        if n:
            k_h = np.atleast_1d(linearised_stiffness(vehicle.static_wheel_loads_n, C_H))
            wd = np.asarray(vehicle.wheel_dofs, dtype=int)
            K[wd, wd] += k_h
        active = np.arange(n)
    else:
        active = np.asarray(vehicle.free_dofs, dtype=int)
    m = len(active)
    shapes = np.zeros((n, m))
    freqs = np.zeros(m)
    zeta = np.zeros(m)
    if m:
        Ma = vehicle.M[np.ix_(active, active)]
        lam, phi = scipy.linalg.eigh(K[np.ix_(active, active)], Ma)
        omega = np.sqrt(np.clip(lam, 0.0, None))
        freqs = omega / (2.0 * math.pi)
        shapes[active] = phi
        Ca = vehicle.C[np.ix_(active, active)]
        modal_m = np.einsum("ij,ik,kj->j", phi, Ma, phi)
        modal_c = np.einsum("ij,ik,kj->j", phi, Ca, phi)
        with np.errstate(divide="ignore", invalid="ignore"):
            zeta = np.where(omega > 0.0, modal_c / (2.0 * omega * modal_m), np.inf)
        idx = np.argmax(np.abs(shapes), axis=0)
        shapes = shapes / shapes[idx, np.arange(m)]
    mass_diag = np.diag(vehicle.M)
    energy = shapes**2 * mass_diag[:, None]
    tot = energy.sum(axis=0)
    energy = energy / np.where(tot > 0, tot, 1.0)
    dominant = tuple(vehicle.dof_names[i] for i in np.argmax(energy, axis=0)) if m else ()
    return Modes(
        vehicle=vehicle.name,
        support=support,
        dof_names=vehicle.dof_names,
        frequencies_hz=freqs,
        damping_ratios=zeta,
        shapes=shapes,
        energy_shares=energy,
        dominant_dofs=dominant,
        hertz_coefficient=float(C_H) if support == "rail" and C_H is not None else None,
        contact_stiffness_n_per_m=k_h,
    )
