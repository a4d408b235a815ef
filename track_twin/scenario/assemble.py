"""A scenario: everything one passage or one prediction needs, built from one config.

The CLI verbs and the ROS nodes both build their work through this module, so the offline run
and the ROS graph compute the same numbers from the same config.  Sections used: ``track``,
``integration``, ``passage``, ``vehicle``, ``contact``, ``irregularity``, ``quality``,
``settlement``, ``prediction`` (see :mod:`track_twin.scenario.config`).

Defaults reproduce the paper's case: Table 3 track (90 m), the 1/4 bogie that gives 220.9 Hz
and 3.82 Hz (``paper-quarter-bogie``), 360 km/h, and a German-low PSD profile in the 3–25 m band
scaled to the EN 13848-5 intervention limit (the table's last row, 230–300 km/h, is used for
360 km/h and the outputs say so).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from .config import section
from ..core.en13848 import QualityConfig
from ..core.errors import ConfigError
from ..core.integrator import IntegrationConfig
from ..core.irregularity import IrregularityConfig, generate
from ..core.passage import PassageConfig, PassageResult, run_passage
from ..core.profile import Profile, read_profile_csv
from ..core.track import Track, TrackConfig
from .presets import load_vehicle

#: The paper's irregularity: German low PSD, 3–25 m, scaled to the intervention limit.
PAPER_IRREGULARITY = {"psd": "german_low", "scale_to": "il"}


@dataclass
class Scenario:
    """A track, a vehicle and the settings of a passage over a rail-level profile."""

    track: Track
    vehicle: Any
    hertz_coefficient: float | None
    passage: PassageConfig
    integration: IntegrationConfig
    quality: QualityConfig
    profile: Profile | None
    profile_source: str
    notes: list[str] = field(default_factory=list)

    @property
    def speed_kmh(self) -> float:
        return self.passage.speed_m_s * 3.6

    def run(self, level_m: np.ndarray | None = None, *, backend: str = "auto",
            void_m: np.ndarray | None = None) -> PassageResult:
        """One passage, over ``level_m`` (on the scenario profile's grid) if given, with the
        voids ``void_m`` (m, one per sleeper) under hanging sleepers if given."""
        prof = self.profile
        if level_m is not None:
            if prof is None:
                raise ConfigError("a level needs the scenario's profile grid")
            prof = Profile(prof.x_m, np.asarray(level_m, dtype=float))
        return run_passage(
            self.track, self.vehicle, passage=self.passage, integration=self.integration,
            hertz_coefficient=self.hertz_coefficient, irregularity=prof, backend=backend,
            void_m=void_m,
        )

    def describe(self) -> dict[str, Any]:
        cfg = self.track.config
        return {
            "vehicle": self.vehicle.name,
            "speed_kmh": self.speed_kmh,
            "track_length_m": cfg.length_m,
            "elements_per_bay": cfg.elements_per_bay,
            "dt_s": self.integration.dt_s,
            "alpha": self.integration.alpha,
            "hertz_coefficient_n_per_m1_5": self.hertz_coefficient,
            "irregularity": self.profile_source,
            "notes": list(self.notes),
        }


def build_scenario(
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
) -> Scenario:
    """Build a scenario from a loaded config, command-line overrides winning.

    Parameters
    ----------
    config : mapping
        Loaded YAML config (:func:`track_twin.scenario.config.load_config`), sections optional.
    vehicle, preset : str
        Vehicle model name and preset (``track-twin modes`` lists them).
    speed_kmh : float
        Vehicle speed (km/h); the config's ``passage.speed_m_s`` otherwise.
    dt_s, elements_per_bay
        Time step (s) and rail elements per sleeper bay.
    irregularity_csv : str
        Measured or generated profile (``x_m,level_m``, m, level positive up).
    max_gap_m : float
        Longest gap of missing levels (NaN) in the CSV that is interpolated (m); by default
        none is: a passage over guessed rail is refused unless asked for.
    smooth : bool
        No irregularity at all (ignore the ``irregularity`` section).
    """
    config = config or {}
    track_cfg = section(config, "track", elements_per_bay=elements_per_bay)
    speed = None if speed_kmh is None else speed_kmh / 3.6
    if speed is not None and not speed > 0:
        raise ConfigError(f"`--speed-kmh` must be > 0 km/h, got {speed_kmh:g}")
    passage = section(config, "passage", speed_m_s=speed)
    integration = section(config, "integration", dt_s=dt_s)
    quality = section(config, "quality")
    model, CH = vehicle_with_contact(config, vehicle=vehicle, preset=preset)
    track = Track(track_cfg)
    notes: list[str] = []
    profile, source = None, "smooth"
    if irregularity_csv is not None:
        profile, gaps = read_profile_csv(irregularity_csv, max_gap_m=max_gap_m)
        source = f"measured profile {irregularity_csv}"
        notes.extend(f"{irregularity_csv}: {line}" for line in gaps.lines())
    elif not smooth:
        irr_map = dict(PAPER_IRREGULARITY)
        irr_map["length"] = track_cfg.length_m
        irr_map["line_speed_kmh"] = passage.speed_m_s * 3.6
        irr_map.update(config.get("irregularity") or {})
        irr = IrregularityConfig.from_mapping(irr_map)
        gen = generate(irr, quality)
        profile = gen.profile
        source = f"{irr.psd} PSD, seed {irr.seed}, {irr.band[0]:g}-{irr.band[1]:g} m"
        if gen.scaling is not None:
            source += f", D1 scaled to {gen.scaling.target_m * 1e3:.2f} mm"
            lim = getattr(gen.scaling, "limits", None)
            note = getattr(lim, "note", None) if lim is not None else None
            if note:
                notes.append(note)
    return Scenario(
        track=track, vehicle=model, hertz_coefficient=CH, passage=passage,
        integration=integration, quality=quality, profile=profile, profile_source=source,
        notes=notes,
    )


def vehicle_with_contact(
    config: Mapping[str, Any], *, vehicle: str | None = None, preset: str | None = None
) -> tuple[Any, float | None]:
    """The vehicle of the config (``vehicle``/``preset`` overriding its section) and the Hertz
    constant C_H (N/m^1.5) of its wheels on the rail (None for the moving force)."""
    vcfg = dict(config.get("vehicle") or {})
    if vehicle is not None:
        vcfg["model"] = vehicle
    if preset is not None:
        vcfg["preset"] = preset
    model = load_vehicle(vcfg)
    if not np.asarray(model.M).shape[0]:
        return model, None
    CH = section(config, "contact").coefficient(
        getattr(model, "wheel_radius_m", None), getattr(model, "hertz_coefficient", None)
    )
    return model, CH
