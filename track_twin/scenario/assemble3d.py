"""A 3D scenario: the two-rail track, a 3D vehicle and a left and a right rail profile, built
from the same config as the 2D scenario (:mod:`.assemble`).

:func:`vehicle_3d` is the one place a 3D vehicle name is resolved: ``ice3-3d`` is the 3D ICE3
multibody preset (:mod:`track_twin.core.vehicles.ice3_3d`), any 2D model name is that model
extruded (:func:`track_twin.core.vehicles.extruded.extrude`).

Rail profiles: a survey CSV gives its two rails (left and right levels); a plain
``x_m,level_m`` profile gives one line for both rails; a generated profile draws the left rail
with the config's seed and the right rail with an independent seed (:data:`RIGHT_SEED_OFFSET`
further on), each scaled like the 2D profile — or the same draw on both with ``same_rails``.
The 2D scenario built on the way (:attr:`Scenario3D.scenario_2d`) carries the 2D model's input
for a comparison: the mean of the two rails, which is what a 2D model (one rail side of the
symmetric motion) sees of them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..core.errors import ConfigError
from ..core.irregularity import generate
from ..core.passage3d import Passage3DResult, run_passage_3d
from ..core.profile import Profile
from ..core.track3d import Track3D
from ..core.vehicles import vehicle_names
from ..core.vehicles.extruded import extrude
from ..core.vehicles.model3d import Vehicle3DModel
from .assemble import Scenario, build_scenario, vehicle_with_contact
from .config import section
from .presets import load_vehicle_3d

__all__ = ["ICE3_3D", "RIGHT_SEED_OFFSET", "Scenario3D", "vehicle_3d", "vehicle_3d_names", "build_scenario_3d",
           "vehicle_2d_of"]

#: Name of the 3D ICE3 multibody preset.
ICE3_3D = "ice3-3d"

#: The right rail's generated profile uses seed + this (an independent draw, reproducible).
RIGHT_SEED_OFFSET = 1_000_003


def vehicle_3d_names() -> tuple[str, ...]:
    """Every name :func:`vehicle_3d` accepts."""
    return (ICE3_3D,) + tuple(n for n in vehicle_names() if n != "moving-force")


def vehicle_3d(config: Mapping[str, Any] | None, name: str | None = None,
               preset: str | None = None) -> tuple[Vehicle3DModel, float]:
    """The 3D vehicle of ``name`` and the Hertz constant C_H (N/m^1.5) of its wheels.

    ``ice3-3d`` (the default) builds the 3D ICE3 preset; a 2D model name builds that model
    (with ``preset`` and the config's ``vehicle`` section) and extrudes it.
    """
    config = config or {}
    name = name or ICE3_3D
    if name == ICE3_3D:
        if preset is not None:
            raise ConfigError("a vehicle preset applies to the 2D models; the 3D ICE3 has its own preset")
        model = load_vehicle_3d(ICE3_3D)
    elif name in vehicle_names():
        v2, _ = vehicle_with_contact(config, vehicle=name, preset=preset)
        model = extrude(v2)
    else:
        raise ConfigError(f"unknown 3D vehicle `{name}` (choices: {', '.join(vehicle_3d_names())})")
    CH = section(config, "contact").coefficient(model.wheel_radius_m, model.hertz_coefficient)
    return model, CH


def vehicle_2d_of(name: str | None) -> tuple[str, str | None]:
    """The 2D model (name, preset) a 3D vehicle is compared with: the ICE3 half-vehicle for
    ``ice3-3d``, the model itself for an extruded one."""
    if name in (None, ICE3_3D):
        return "half-vehicle", "ice3"
    return name, None


@dataclass
class Scenario3D:
    """A two-rail track, a 3D vehicle and the settings of a passage over two rail profiles."""

    track: Track3D
    vehicle: Vehicle3DModel
    hertz_coefficient: float
    scenario_2d: Scenario  # the same config's 2D scenario; its profile is the rails' mean
    profiles: tuple[Profile | None, Profile | None]
    profile_source: str
    notes: list[str] = field(default_factory=list)

    @property
    def passage(self):
        return self.scenario_2d.passage

    @property
    def integration(self):
        return self.scenario_2d.integration

    @property
    def speed_kmh(self) -> float:
        return self.passage.speed_m_s * 3.6

    def run(self) -> Passage3DResult:
        """One 3D passage over the two profiles."""
        return run_passage_3d(self.track, self.vehicle, passage=self.passage, integration=self.integration,
                              hertz_coefficient=self.hertz_coefficient, irregularity=self.profiles)

    def describe(self) -> dict[str, Any]:
        cfg = self.track.config
        return {
            "model": "3d",
            "vehicle": self.vehicle.name,
            "speed_kmh": self.speed_kmh,
            "track_length_m": cfg.length_m,
            "elements_per_bay": cfg.elements_per_bay,
            "dt_s": self.integration.dt_s,
            "alpha": self.integration.alpha,
            "hertz_coefficient_n_per_m1_5": self.hertz_coefficient,
            "rail_spacing_m": self.track.rail_spacing_m,
            "sleeper_mass_kg": self.track.sleeper_mass_kg,
            "sleeper_roll_inertia_kg_m2": self.track.sleeper_roll_inertia_kg_m2,
            "irregularity": self.profile_source,
            "notes": list(self.notes),
        }


def _mean(a: Profile | None, b: Profile | None) -> Profile | None:
    if a is None or b is None:
        return a or b
    if a.x_m.shape == b.x_m.shape and np.array_equal(a.x_m, b.x_m):
        return Profile(a.x_m, 0.5 * (a.level_m + b.level_m))
    return Profile(a.x_m, 0.5 * (a.level_m + np.interp(a.x_m, b.x_m, b.level_m)))


def build_scenario_3d(
    config: Mapping[str, Any] | None = None,
    *,
    vehicle: str | None = None,
    preset: str | None = None,
    speed_kmh: float | None = None,
    dt_s: float | None = None,
    elements_per_bay: int | None = None,
    irregularity_csv: str | None = None,
    max_gap_m: float = 0.0,
    smooth: bool = False,
    same_rails: bool = False,
    from_km: float | None = None,
    to_km: float | None = None,
    band_m=None,
    line_speed_kmh: float | None = None,
    seed: int | None = None,
) -> Scenario3D:
    """Build a 3D scenario (see the module docstring); the arguments are
    :func:`.assemble.build_scenario`'s, plus ``same_rails`` (the left profile on both rails)
    and ``seed`` (of the generated left rail, overriding the config's)."""
    config = dict(config or {})
    if seed is not None:
        config["irregularity"] = {**dict(config.get("irregularity") or {}), "seed": int(seed)}
    model, CH = vehicle_3d(config, vehicle, preset)
    name2d, preset2d = vehicle_2d_of(vehicle)
    if preset is not None:
        preset2d = preset
    common = dict(vehicle=name2d, preset=preset2d, speed_kmh=speed_kmh, dt_s=dt_s,
                  elements_per_bay=elements_per_bay, irregularity_csv=irregularity_csv,
                  max_gap_m=max_gap_m, smooth=smooth, from_km=from_km, to_km=to_km, band_m=band_m,
                  line_speed_kmh=line_speed_kmh)
    notes: list[str] = []
    source_csv = irregularity_csv or (config.get("measured") or {}).get("file")
    if source_csv is not None:
        from ..field.section import is_survey_csv
        from ..field.survey import read_survey_csv

        if is_survey_csv(source_csv):
            rails = read_survey_csv(source_csv).rails
            if len(rails) == 2 and not same_rails:
                left = build_scenario(config, rail="left", **common)
                right = build_scenario(config, rail="right", **common)
                profiles = (left.profile, right.profile)
                source = f"survey left and right rails ({left.profile_source})"
                base = left
            else:
                base = build_scenario(config, rail=rails[0], **common)
                profiles = (base.profile, base.profile)
                source = f"survey {rails[0]} rail on both rails ({base.profile_source})"
                if len(rails) == 1:
                    notes.append(f"the survey measured the {rails[0]} rail only: it is used for both")
        else:
            base = build_scenario(config, **common)
            profiles = (base.profile, base.profile)
            source = f"{base.profile_source} (one line: both rails)"
            notes.append("a one-line profile gives both rails the same level (no cross-level)")
        notes = base.notes + notes
    else:
        base = build_scenario(config, **common)
        notes = list(base.notes)
        if base.profile is None:
            profiles, source = (None, None), "smooth"
        elif same_rails:
            profiles, source = (base.profile, base.profile), f"{base.profile_source}, both rails"
        else:
            irr = base.irregularity.replace(seed=base.irregularity.seed + RIGHT_SEED_OFFSET)
            right = generate(irr, base.quality).profile
            profiles = (base.profile, right)
            source = (f"{base.profile_source} (left); independent draw, seed "
                      f"{irr.seed} (right)")
    mean = _mean(*profiles)
    base = dataclasses.replace(base, profile=mean,
                               profile_source=(base.profile_source if profiles[0] is profiles[1]
                                               else f"mean of the two rails: {source}"))
    track = Track3D(base.track.config)
    return Scenario3D(track=track, vehicle=model, hertz_coefficient=CH, scenario_2d=base,
                      profiles=profiles, profile_source=source, notes=notes)
