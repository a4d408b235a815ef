"""The ``vehicle:`` section (which model, which preset, which overrides) and
:func:`build_vehicle`, the one entry point of the CLI, the nodes and the solver."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

from ..errors import ConfigError
from ..params import Config, param
from .builders import half_bogie, half_vehicle, moving_force, moving_mass, quarter_bogie, train
from .model import BUILTIN_PRESETS, MODEL_NAMES, SHORTHANDS, VehicleModel, vehicle_names
from .preset import VehiclePreset

__all__ = ["VehicleConfig", "build_vehicle"]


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
