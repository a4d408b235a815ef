"""Vehicle presets: YAML data files under ``track_twin/data/vehicles``, read outside the core.

The core (:mod:`track_twin.core.vehicles`) takes plain mappings and validates them
(:meth:`~track_twin.core.vehicles.VehiclePreset.from_mapping`); this module only finds and
reads the files, so that ``core`` stays free of YAML.

Built-in presets (each file states its source in a comment):

``ice3``
    ICE3 / AVE S103, 8 cars (Goicolea 2014): builds every model.
``paper-quarter-bogie``
    The 1/4 bogie derived to reproduce the paper's 220.9 Hz and 3.82 Hz: builds the moving
    force, the moving mass and the 1/4 bogie.
``ice3-3d``
    One ICE3 car as a 3D multibody vehicle (:func:`load_vehicle_3d`).

A preset may also be given as the path of a YAML file with the same layout.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from .config import load_yaml_file

from ..core.errors import ConfigError
from ..core.vehicles.ice3_3d import BUILTIN_PRESETS_3D, Vehicle3DPreset, build_ice3_3d
from ..core.vehicles.model3d import Vehicle3DModel
from ..core.vehicles import (
    BUILTIN_PRESETS,
    VehicleConfig,
    VehicleModel,
    VehiclePreset,
    build_vehicle,
    vehicle_names,
)

__all__ = ["PRESET_DIR", "preset_names", "preset_path", "load_preset", "load_vehicle", "load_preset_3d", "load_vehicle_3d"]

#: Directory of the built-in vehicle presets.
PRESET_DIR = Path(__file__).resolve().parents[1] / "data" / "vehicles"


def preset_names() -> tuple[str, ...]:
    """Names of the built-in presets (the ``*.yaml`` files in :data:`PRESET_DIR`), sorted."""
    return tuple(sorted(p.stem for p in PRESET_DIR.glob("*.yaml")))


def preset_path(name_or_path: str | Path) -> Path:
    """The file of a built-in preset name, or ``name_or_path`` itself if it is a YAML file.

    Raises
    ------
    ConfigError
        Neither a built-in name nor an existing ``.yaml``/``.yml`` file (the message lists the
        built-in names).
    """
    text = str(name_or_path)
    if text in BUILTIN_PRESETS or text in BUILTIN_PRESETS_3D:
        return PRESET_DIR / f"{text}.yaml"
    p = Path(text)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p
    raise ConfigError(
        f"unknown vehicle preset `{text}` (choices: {', '.join(BUILTIN_PRESETS)}, or a preset .yaml file)"
    )


def load_preset(name_or_path: str | Path) -> dict[str, Any]:
    """Read a preset file into a plain mapping (not yet validated; the core validates it).

    Raises
    ------
    ConfigError
        Unknown preset, unreadable file or invalid YAML.
    """
    p = preset_path(name_or_path)
    data = load_yaml_file(p, "vehicle preset")
    if not isinstance(data, dict):
        raise ConfigError(f"vehicle preset {p} must be a mapping, got {type(data).__name__}")
    return data


def load_vehicle(
    name_or_config: str | VehicleConfig | Mapping[str, Any], preset: str | Path | None = None
) -> VehicleModel:
    """Build a vehicle model, reading the preset it needs.

    Parameters
    ----------
    name_or_config : str or VehicleConfig or mapping
        A vehicle name (:func:`track_twin.core.vehicles.vehicle_names`) or a ``vehicle``
        config (or its mapping).
    preset : str or Path, optional
        Preset name or file; overrides the config's ``preset``.

    Raises
    ------
    ConfigError
        Unknown vehicle or preset, or invalid data (one line).
    """
    if isinstance(name_or_config, VehicleConfig):
        cfg = name_or_config
    elif isinstance(name_or_config, str):
        cfg = VehicleConfig.from_mapping({}, model=_checked_name(name_or_config))
    else:
        cfg = VehicleConfig.from_mapping(name_or_config)
    if preset is not None:
        cfg = cfg.replace(preset=str(preset))
    data = load_preset(cfg.resolved_preset)
    return build_vehicle(cfg, VehiclePreset.from_mapping(data))


def _checked_name(name: str) -> str:
    if name not in vehicle_names():
        raise ConfigError(f"unknown vehicle `{name}` (choices: {', '.join(vehicle_names())})")
    return name


def load_preset_3d(name_or_path: str | Path = "ice3-3d") -> Vehicle3DPreset:
    """Read and validate a 3D vehicle preset: a shipped name (``ice3-3d``) or a YAML file.

    Raises
    ------
    ConfigError
        Unknown preset, unreadable file, invalid YAML or invalid data (one line).
    """
    text = str(name_or_path)
    if text in BUILTIN_PRESETS:
        raise ConfigError(f"`{text}` is a 2D vehicle preset; the 3D ones: {', '.join(BUILTIN_PRESETS_3D)}")
    if text not in BUILTIN_PRESETS_3D and not text.endswith((".yaml", ".yml")):
        raise ConfigError(
            f"unknown 3D vehicle preset `{text}` (choices: {', '.join(BUILTIN_PRESETS_3D)}, or a preset .yaml file)"
        )
    return Vehicle3DPreset.from_mapping(load_preset(text))


def load_vehicle_3d(name_or_path: str | Path = "ice3-3d", car: int | None = None) -> Vehicle3DModel:
    """Build the 3D ICE3 multibody vehicle from a shipped preset name or a preset file.

    Parameters
    ----------
    name_or_path : str or Path
        ``ice3-3d`` (the shipped preset) or the path of a YAML file of the same layout.
    car : int, optional
        Car of the consist (1-based); default: the preset's ``default_car``.

    Raises
    ------
    ConfigError
        Unknown preset or car, or invalid data (one line).
    """
    return build_ice3_3d(load_preset_3d(name_or_path), car=car)
