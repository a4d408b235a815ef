r"""The ICE3 / AVE S103 car as a 3D multibody system: :func:`build_ice3_3d` gives a
:class:`~.model3d.Vehicle3DModel` (carbody, two bogies, four wheelsets) from the preset
``track_twin/data/vehicles/ice3-3d.yaml`` (or any preset of the same layout).

Degrees of freedom (23)
-----------------------
=====================  =========================================  ============================
body                   DOFs                                       why
=====================  =========================================  ============================
carbody                lateral, bounce, roll, pitch, yaw          the five modes of the
                                                                  paper's Table 2
bogie 1, bogie 2       lateral, bounce, roll, pitch, yaw          they carry the carbody's
                                                                  lateral and roll motion
wheelset 1 … 4         bounce, roll                               the vertical displacement
                                                                  of the two contacts
=====================  =========================================  ============================

Left out, with what that changes:

* **Longitudinal DOFs** (surge of every body, wheelset spin): the model has no traction nor
  braking and the contact is vertical only.  The longitudinal springs still act, through the
  yaw of the bodies they join (their left/right opposite deflection :math:`-\eta\psi`); their
  deflection from pitch at the height of the attachment point (:math:`h\theta`) belongs to the
  dropped surge motion and is not modelled.  That is also what makes the vertical-plane part
  exactly the 2D half-vehicle (the tests hold it to 1e-9).
* **Wheelset lateral and yaw**: held by the rails.  The model has no creep forces (no
  wheel–rail tangential contact), so nothing else could hold them; the wheelsets follow the
  track centre line exactly.  This removes the kinematic (hunting) modes and every lateral
  input from the track (alignment, gauge): the lateral and yaw modes of the carbody and bogies
  are those of the suspension on wheelsets guided rigidly — a stiffer lateral support than
  creep forces give at low speed, so the bogie lateral and yaw modes come out somewhat higher
  than in a model with creep.
* **Wheelset pitch** (spin): it does not enter the vertical contact.
* **Gravitational (geometric) stiffness**: the spring preloads are not turned into a stiffness
  as the bodies roll or pitch (the 2D family does not either); for the carbody roll this is
  :math:`-m g (h_c - h_2)` ≈ −0.33 MN·m/rad against 6.7 MN·m/rad of suspension roll
  stiffness (about −2.5 % on a roll frequency).
* **Yaw dampers** (Maxwell elements, they need an extra internal DOF): left out; the
  secondary longitudinal damping is 0 in the preset.

Conventions
-----------
* Axes: x forward (direction of travel), y to the **right**, z **down** — a right-handed frame;
  heights :math:`h` are measured **up** from the top of the rail.
* Translations at a body's centre of gravity (m): lateral positive to the right, bounce positive
  down.  Rotations (rad): roll positive **right side down** (right-handed about x), pitch
  positive **front end down** (the 2D convention, left-handed about y), yaw positive **nose to
  the right** (right-handed about z).
* A point of a body at :math:`(\xi, \eta, h)` — ξ ahead of and η to the right of the centre of
  gravity, at height h above rail — moves (small rotations)

  .. math::

      w = z + \xi\theta + \eta\phi, \qquad
      v = y + (h - h_{cg})\phi + \xi\psi, \qquad
      u = -\eta\psi,

  with w vertical (down), v lateral (right) and u longitudinal (forward, surge dropped).
* Every suspension element is a linear spring–damper in one direction (x, y or z) between the
  same point in space on two bodies; its stiffness adds :math:`k\,t\,t^T` to K with
  :math:`t = \partial\delta/\partial q` the derivative of its deflection — so the roll–lateral
  coupling through the spring heights comes out of the attachment geometry.  The anti-roll bar
  is a rotational spring on the relative roll of carbody and bogie.
* Primary: per axle box (two per axle, at :math:`\pm b_1`, height :math:`h_1`).  Secondary: per
  air spring (two per bogie, at :math:`\pm b_2`, height :math:`h_2`).  Bogie 1 leads
  (:math:`\xi = +d/2`); axle 1 leads in bogie 1 (:math:`\xi = +a/2`).
* Contacts: two per wheelset, left (rail 0) at :math:`\eta = -s/2` and right (rail 1) at
  :math:`+s/2`, :math:`s` = :data:`~.model3d.CONTACT_SPACING_M`; the wheel's vertical
  displacement there is :math:`w = z_w \mp (s/2)\phi_w`.  Order: axle 1 left, axle 1 right,
  axle 2 left, …; offsets :math:`(0, 0, -a, -a, -d, -d, -d-a, -d-a)`.

Reading presets
---------------
The core reads no files: :func:`track_twin.scenario.presets.load_vehicle_3d` reads a shipped name
or a YAML file with the project's YAML reader, and :meth:`Vehicle3DPreset.from_mapping`
validates the mapping.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..errors import ConfigError
from ..params import Config, param
from .model import GRAVITY_M_S2
from .preset import read_block
from .model3d import CONTACT_SPACING_M, LEFT_RAIL, RIGHT_RAIL, Vehicle3DModel

__all__ = [
    "BUILTIN_PRESETS_3D",
    "MOTIONS",
    "Vehicle3DPreset",
    "build_ice3_3d",
    "static_state_3d",
    "StaticState3D",
]

_NAN = float("nan")

#: 3D presets shipped in ``track_twin/data/vehicles/<name>.yaml``.
BUILTIN_PRESETS_3D: tuple[str, ...] = ("ice3-3d",)


#: Motion names, in DOF order within a body (a wheelset has only bounce and roll).
MOTIONS: tuple[str, ...] = ("lateral", "bounce", "roll", "pitch", "yaw")


_ROT = "N m/rad"
_ROT_MAX = 1e10  # rotational stiffness bound: the unit has no default range


# ------------------------------------------------------------------------------------------------
# The preset schema
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class WheelsetData3D(Config):
    """A wheelset (preset block ``wheelset``)."""

    SECTION = "wheelset"

    mass_kg: float = param(_NAN, unit="kg", doc="wheelset mass (two wheels)", gt=0.0)
    roll_inertia_kg_m2: float = param(_NAN, unit="kg m^2", doc="roll inertia about the axle centre", gt=0.0)


@dataclass(frozen=True)
class BogieData3D(Config):
    """A bogie frame (preset block ``bogie``)."""

    SECTION = "bogie"

    mass_kg: float = param(_NAN, unit="kg", doc="bogie frame mass", gt=0.0)
    pitch_inertia_kg_m2: float = param(_NAN, unit="kg m^2", doc="bogie pitch inertia", gt=0.0)
    roll_inertia_kg_m2: float = param(_NAN, unit="kg m^2", doc="bogie roll inertia", gt=0.0)
    yaw_inertia_kg_m2: float = param(_NAN, unit="kg m^2", doc="bogie yaw inertia", gt=0.0)
    wheelbase_m: float = param(_NAN, unit="m", doc="distance between the bogie's two axles", gt=0.0)
    cog_height_m: float = param(_NAN, unit="m", doc="centre of gravity above the rail", gt=0.0, le=10.0)


@dataclass(frozen=True)
class _SuspensionData3D(Config):
    """One suspension stage: per element (axle box or air spring), three directions."""

    vertical_stiffness_n_per_m: float = param(_NAN, unit="N/m", doc="vertical stiffness per element", gt=0.0)
    vertical_damping_ns_per_m: float = param(_NAN, unit="N s/m", doc="vertical damping per element", ge=0.0)
    lateral_stiffness_n_per_m: float = param(_NAN, unit="N/m", doc="lateral stiffness per element", gt=0.0)
    lateral_damping_ns_per_m: float = param(_NAN, unit="N s/m", doc="lateral damping per element", ge=0.0)
    longitudinal_stiffness_n_per_m: float = param(
        _NAN, unit="N/m", doc="longitudinal stiffness per element", gt=0.0
    )
    longitudinal_damping_ns_per_m: float = param(
        _NAN, unit="N s/m", doc="longitudinal damping per element", ge=0.0
    )
    lateral_semi_spacing_m: float = param(
        _NAN, unit="m", doc="lateral distance of each element from the centre line", gt=0.0, le=5.0
    )
    height_m: float = param(_NAN, unit="m", doc="height of the elements above the rail", gt=0.0, le=10.0)


@dataclass(frozen=True)
class PrimaryData3D(_SuspensionData3D):
    """The primary suspension, per axle box (preset block ``primary``)."""

    SECTION = "primary"


@dataclass(frozen=True)
class SecondaryData3D(_SuspensionData3D):
    """The secondary suspension, per air spring (preset block ``secondary``)."""

    SECTION = "secondary"


@dataclass(frozen=True)
class CarData3D(Config):
    """One car body (preset list ``cars``)."""

    SECTION = "cars[]"

    name: str = param("", unit="-", doc="label of the car")
    length_m: float = param(_NAN, unit="m", doc="car length (coupling plane to coupling plane)", gt=0.0)
    body_mass_kg: float = param(_NAN, unit="kg", doc="car body mass", gt=0.0)
    body_pitch_inertia_kg_m2: float = param(_NAN, unit="kg m^2", doc="car body pitch inertia", gt=0.0)
    body_roll_inertia_kg_m2: float = param(_NAN, unit="kg m^2", doc="car body roll inertia", gt=0.0)
    body_yaw_inertia_kg_m2: float = param(_NAN, unit="kg m^2", doc="car body yaw inertia", gt=0.0)
    body_cog_height_m: float = param(
        _NAN, unit="m", doc="car body centre of gravity above the rail", gt=0.0, le=10.0
    )


@dataclass(frozen=True)
class _Header3D(Config):
    SECTION = "preset"

    name: str = param("", unit="-", doc="preset name")
    source: str = param("", unit="-", doc="where the numbers come from")
    wheel_radius_m: float = param(_NAN, unit="m", doc="wheel rolling radius", gt=0.0)
    hertz_coefficient_n_per_m1_5: float | None = param(
        None, unit="N/m^1.5", doc="the preset's Hertz constant, if it states one", gt=0.0
    )
    bogie_centre_distance_m: float = param(_NAN, unit="m", doc="distance between the bogie centres", gt=0.0)
    anti_roll_bar_stiffness_n_m_per_rad: float = param(
        _NAN, unit=_ROT, doc="anti-roll bar per bogie (carbody roll relative to bogie roll)", ge=0.0, le=_ROT_MAX
    )
    default_car: int = param(1, unit="-", doc="car built when none is named (1-based)", ge=1)


_BLOCKS_3D = {"wheelset": WheelsetData3D, "bogie": BogieData3D, "primary": PrimaryData3D, "secondary": SecondaryData3D}


def _required(cls) -> tuple[str, ...]:
    if cls is _Header3D:
        return ("name", "wheel_radius_m", "bogie_centre_distance_m", "anti_roll_bar_stiffness_n_m_per_rad")
    if cls is CarData3D:
        return tuple(f.name for f in dataclasses.fields(cls) if f.name != "name")
    return tuple(f.name for f in dataclasses.fields(cls))


def _block(cls, mapping: Any, where: str):
    return read_block(cls, mapping, where, _required(cls))


@dataclass(frozen=True)
class Vehicle3DPreset:
    """Validated data of a 3D vehicle preset (full-width bodies, per-element suspension).

    Build it with :meth:`from_mapping`; every block is required.
    """

    name: str
    source: str
    wheel_radius_m: float
    hertz_coefficient: float | None
    bogie_centre_distance_m: float
    anti_roll_bar_stiffness_n_m_per_rad: float
    default_car: int
    wheelset: WheelsetData3D
    bogie: BogieData3D
    primary: PrimaryData3D
    secondary: SecondaryData3D
    cars: tuple[CarData3D, ...]

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> "Vehicle3DPreset":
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
            head_keys = {f.name for f in dataclasses.fields(_Header3D)}
            known = head_keys | set(_BLOCKS_3D) | {"cars"}
            for key in data:
                if key not in known:
                    raise ConfigError(f"unknown preset key `{key}` (known keys: {', '.join(sorted(known))})")
            head = _block(_Header3D, {k: v for k, v in data.items() if k in head_keys}, "preset")
            blocks = {}
            for key, c in _BLOCKS_3D.items():
                if data.get(key) is None:
                    raise ConfigError(f"`{key}` is required")
                blocks[key] = _block(c, data[key], key)
            cars_raw = data.get("cars")
            if not isinstance(cars_raw, (list, tuple)) or not cars_raw:
                raise ConfigError("`cars` must be a non-empty list of cars")
            cars = tuple(_block(CarData3D, c, f"cars[{i}]") for i, c in enumerate(cars_raw))
            if head.default_car > len(cars):
                raise ConfigError(f"`default_car` must be in 1..{len(cars)}, got {head.default_car}")
            b = blocks["bogie"]
            if b.wheelbase_m >= head.bogie_centre_distance_m:
                raise ConfigError(
                    f"`bogie.wheelbase_m` ({b.wheelbase_m:g} m) must be < `bogie_centre_distance_m` "
                    f"({head.bogie_centre_distance_m:g} m)"
                )
        except ConfigError as exc:
            raise ConfigError(f"vehicle preset `{label}`: {exc}") from None
        return cls(
            name=head.name,
            source=head.source,
            wheel_radius_m=head.wheel_radius_m,
            hertz_coefficient=head.hertz_coefficient_n_per_m1_5,
            bogie_centre_distance_m=head.bogie_centre_distance_m,
            anti_roll_bar_stiffness_n_m_per_rad=head.anti_roll_bar_stiffness_n_m_per_rad,
            default_car=head.default_car,
            wheelset=blocks["wheelset"],
            bogie=blocks["bogie"],
            primary=blocks["primary"],
            secondary=blocks["secondary"],
            cars=cars,
        )

    def car(self, index: int) -> CarData3D:
        """Car ``index`` (1-based)."""
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 1 <= index <= len(self.cars):
            raise ConfigError(f"`car` must be in 1..{len(self.cars)} for preset `{self.name}`, got {index!r}")
        return self.cars[int(index) - 1]


def _resolve_preset(preset: Mapping[str, Any] | Vehicle3DPreset) -> Vehicle3DPreset:
    if isinstance(preset, Vehicle3DPreset):
        return preset
    if isinstance(preset, Mapping):
        return Vehicle3DPreset.from_mapping(preset)
    # names and files are read outside the core (track_twin.scenario.presets.load_vehicle_3d)
    raise ConfigError(
        f"a 3D vehicle preset must be a mapping or Vehicle3DPreset, got {type(preset).__name__}"
    )


# ------------------------------------------------------------------------------------------------
# Assembly
# ------------------------------------------------------------------------------------------------


@dataclass
class _Body:
    """A rigid body: its DOF indices by motion, its centre of gravity (x along the car, height)."""

    name: str
    dofs: dict[str, int]
    x_m: float
    cog_height_m: float

    def point(self, direction: str, x_m: float, eta_m: float, h_m: float) -> dict[int, float]:
        """Displacement of the body point at (x, η, h) in ``direction`` (x, y or z), per DOF."""
        xi, dh = x_m - self.x_m, h_m - self.cog_height_m
        if direction == "z":
            terms = (("bounce", 1.0), ("pitch", xi), ("roll", eta_m))
        elif direction == "y":
            terms = (("lateral", 1.0), ("roll", dh), ("yaw", xi))
        else:  # "x": surge dropped, the yaw part only (module docstring)
            terms = (("yaw", -eta_m),)
        return {self.dofs[m]: c for m, c in terms if m in self.dofs and c != 0.0}


class _Assembler3D:
    def __init__(self) -> None:
        self.names: list[str] = []
        self.mass: list[float] = []
        self.load: list[float] = []
        self.elements: list[tuple[dict[int, float], float, float]] = []

    def body(self, name: str, x_m: float, h_m: float, inertia: dict[str, float], mass_kg: float) -> _Body:
        dofs = {}
        for motion in MOTIONS:
            if motion in inertia:
                dofs[motion] = len(self.names)
                self.names.append(f"{name}_{motion}")
                self.mass.append(inertia[motion])
                self.load.append(mass_kg * GRAVITY_M_S2 if motion == "bounce" else 0.0)
        return _Body(name, dofs, x_m, h_m)

    def link(self, a: _Body, b: _Body, direction: str, x_m: float, eta_m: float, h_m: float, k: float, c: float) -> None:
        """Spring k and damper c in ``direction`` between the point (x, η, h) of a and of b."""
        t: dict[int, float] = {}
        for i, v in b.point(direction, x_m, eta_m, h_m).items():
            t[i] = t.get(i, 0.0) + v
        for i, v in a.point(direction, x_m, eta_m, h_m).items():
            t[i] = t.get(i, 0.0) - v
        self.elements.append((t, k, c))

    def rotational(self, a: _Body, b: _Body, motion: str, k: float, c: float) -> None:
        """Rotational spring on the relative ``motion`` (b minus a)."""
        self.elements.append(({b.dofs[motion]: 1.0, a.dofs[motion]: -1.0}, k, c))

    def matrices(self):
        n = len(self.names)
        K, C = np.zeros((n, n)), np.zeros((n, n))
        for t, k, c in self.elements:
            v = np.zeros(n)
            for i, x in t.items():
                v[i] = x
            K += k * np.outer(v, v)
            C += c * np.outer(v, v)
        return np.diag(self.mass), C, K, np.array(self.load)


def _suspension(asm: _Assembler3D, a: _Body, b: _Body, x_m: float, s: _SuspensionData3D) -> None:
    """Two elements (left, right) of a suspension stage at x, each in three directions."""
    for eta in (-s.lateral_semi_spacing_m, s.lateral_semi_spacing_m):
        asm.link(a, b, "z", x_m, eta, s.height_m, s.vertical_stiffness_n_per_m, s.vertical_damping_ns_per_m)
        asm.link(a, b, "y", x_m, eta, s.height_m, s.lateral_stiffness_n_per_m, s.lateral_damping_ns_per_m)
        asm.link(a, b, "x", x_m, eta, s.height_m, s.longitudinal_stiffness_n_per_m, s.longitudinal_damping_ns_per_m)


def build_ice3_3d(
    preset: Mapping[str, Any] | Vehicle3DPreset, car: int | None = None
) -> Vehicle3DModel:
    r"""One ICE3 / AVE S103 car as a 3D multibody vehicle (23 DOFs, 8 contacts).

    Parameters
    ----------
    preset : mapping or Vehicle3DPreset
        The preset's data: a mapping read from its YAML file
        (:func:`track_twin.scenario.presets.load_preset`) or validated data.
        :func:`track_twin.scenario.presets.load_vehicle_3d` reads a shipped name or a file.
    car : int, optional
        Car of the consist (1-based); default: the preset's ``default_car`` (car 2, an
        intermediate car, for ``ice3-3d``).

    Returns
    -------
    Vehicle3DModel
        Name ``ice3-3d``; DOFs ``body_{lateral,bounce,roll,pitch,yaw}``,
        ``bogie_{1,2}_{lateral,…,yaw}``, ``wheelset_{1..4}_{bounce,roll}``; the static wheel
        loads from :func:`static_state_3d` on level rigid rails.

    Raises
    ------
    ConfigError
        Unknown preset or car, or invalid preset data (one line).
    """
    p = _resolve_preset(preset)
    body = p.car(p.default_car if car is None else car)
    d, a = p.bogie_centre_distance_m, p.bogie.wheelbase_m
    bg, ws = p.bogie, p.wheelset
    asm = _Assembler3D()
    carbody = asm.body(
        "body",
        0.0,
        body.body_cog_height_m,
        {
            "lateral": body.body_mass_kg,
            "bounce": body.body_mass_kg,
            "roll": body.body_roll_inertia_kg_m2,
            "pitch": body.body_pitch_inertia_kg_m2,
            "yaw": body.body_yaw_inertia_kg_m2,
        },
        body.body_mass_kg,
    )
    bogies, wheelsets = [], []
    for j, xb in enumerate((d / 2.0, -d / 2.0)):
        bogies.append(
            asm.body(
                f"bogie_{j + 1}",
                xb,
                bg.cog_height_m,
                {
                    "lateral": bg.mass_kg,
                    "bounce": bg.mass_kg,
                    "roll": bg.roll_inertia_kg_m2,
                    "pitch": bg.pitch_inertia_kg_m2,
                    "yaw": bg.yaw_inertia_kg_m2,
                },
                bg.mass_kg,
            )
        )
    for j, bogie in enumerate(bogies):
        for k, xi in enumerate((a / 2.0, -a / 2.0)):
            wheelsets.append(
                asm.body(
                    f"wheelset_{2 * j + k + 1}",
                    bogie.x_m + xi,
                    p.wheel_radius_m,
                    {"bounce": ws.mass_kg, "roll": ws.roll_inertia_kg_m2},
                    ws.mass_kg,
                )
            )
    for j, bogie in enumerate(bogies):
        _suspension(asm, carbody, bogie, bogie.x_m, p.secondary)
        asm.rotational(bogie, carbody, "roll", p.anti_roll_bar_stiffness_n_m_per_rad, 0.0)
        for w in wheelsets[2 * j : 2 * j + 2]:
            _suspension(asm, bogie, w, w.x_m, p.primary)
    M, C, K, g = asm.matrices()
    n = len(asm.names)
    half = CONTACT_SPACING_M / 2.0
    rows, offsets, rails = [], [], []
    x_lead = wheelsets[0].x_m
    for w in wheelsets:
        for rail, eta in ((LEFT_RAIL, -half), (RIGHT_RAIL, half)):
            row = np.zeros(n)
            for i, v in w.point("z", w.x_m, eta, 0.0).items():
                row[i] = v
            rows.append(row)
            offsets.append(w.x_m - x_lead)
            rails.append(rail)
    vm = Vehicle3DModel(
        name="ice3-3d",
        preset=p.name,
        dof_names=tuple(asm.names),
        M=M,
        C=C,
        K=K,
        contact_map=np.array(rows),
        wheel_offsets_m=np.array(offsets),
        wheel_rails=tuple(rails),
        gravity_n=g,
        static_wheel_loads_n=np.zeros(len(rows)),
        wheel_radius_m=p.wheel_radius_m,
        hertz_coefficient=p.hertz_coefficient,
    )
    loads = static_state_3d(vm).contact_forces_n
    return dataclasses.replace(vm, static_wheel_loads_n=loads)


# ------------------------------------------------------------------------------------------------
# Statics
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StaticState3D:
    """Static equilibrium of a 3D vehicle with its contacts held at given displacements.

    Attributes
    ----------
    u : ndarray, shape (n,)
        DOF values (m, rad; conventions of the builder).
    contact_forces_n : ndarray, shape (n_contacts,)
        Contact force at each wheel, N (compression positive).
    """

    u: np.ndarray
    contact_forces_n: np.ndarray


def static_state_3d(vehicle: Vehicle3DModel, contact_displacements_m=None) -> StaticState3D:
    r"""Static equilibrium with the wheel displacement at every contact prescribed.

    Solves, with :math:`A` = ``contact_map`` and the contact forces :math:`F` as Lagrange
    multipliers (acting on the vehicle as :math:`-A^T F`),

    .. math::

        \begin{bmatrix} K & A^T \\ A & 0 \end{bmatrix}
        \begin{bmatrix} u \\ F \end{bmatrix} = \begin{bmatrix} g \\ w \end{bmatrix}.

    Parameters
    ----------
    vehicle : Vehicle3DModel
    contact_displacements_m : array_like, shape (n_contacts,), optional
        Vertical wheel displacement at each contact, m (positive down); default 0 (rigid,
        level rails).  A cross-level (one rail lower) or a twist (a wheelset's cross-level
        differing from another's) is given here.

    Raises
    ------
    ConfigError
        If the contacts do not hold the vehicle (singular system) or the shape is wrong.
    """
    K = np.asarray(vehicle.K, dtype=float)
    A = np.asarray(vehicle.contact_map, dtype=float)
    n, m = K.shape[0], A.shape[0]
    w = np.zeros(m) if contact_displacements_m is None else np.asarray(contact_displacements_m, dtype=float)
    if w.shape != (m,):
        raise ConfigError(f"contact displacements must have {m} entries, got shape {w.shape}")
    S = np.zeros((n + m, n + m))
    S[:n, :n], S[:n, n:], S[n:, :n] = K, A.T, A
    rhs = np.concatenate([np.asarray(vehicle.gravity_n, dtype=float), w])
    try:
        sol = np.linalg.solve(S, rhs)
    except np.linalg.LinAlgError:
        raise ConfigError("the contacts do not hold the vehicle: its static system is singular") from None
    return StaticState3D(sol[:n], sol[n:])
