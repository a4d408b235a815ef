"""The preset schema: the vehicle data a preset YAML holds (per wheel, bogie, suspension and
car), validated at construction.  The YAML files are read by :mod:`track_twin.scenario.presets`,
outside the core."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

from ..errors import ConfigError
from ..params import Config, param
from .model import GRAVITY_M_S2

_NAN = float("nan")  # "not given" for optional preset numbers

__all__ = ["QuarterBogieData", "BogieData", "SecondaryData", "CarData", "VehiclePreset"]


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


def read_block(cls, mapping: Any, where: str, required: tuple[str, ...]):
    """``cls.from_mapping(mapping)`` after checking that ``mapping`` is a mapping holding every
    key of ``required`` (one-line :class:`ConfigError` naming ``where`` otherwise); shared by
    the 2D and 3D presets."""
    if not isinstance(mapping, Mapping):
        raise ConfigError(f"`{where}` must be a mapping, got {type(mapping).__name__}")
    for key in required:
        if key not in mapping:
            raise ConfigError(f"`{where}.{key}` is required")
    return cls.from_mapping(mapping)


def _block(cls, mapping: Any, where: str):
    return read_block(cls, mapping, where, _REQUIRED[cls])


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

        Derived from Goicolea (2014): wheel = wheelset/2, sprung mass = bogie/4, k₁ and c₁ of one axle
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
