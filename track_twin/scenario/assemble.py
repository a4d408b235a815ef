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
from ..core.irregularity import IrregularityConfig, generate, line_speed_kmh as resolve_line_speed_kmh
from ..core.passage import PassageConfig, PassageResult, run_passage
from ..core.profile import Profile
from ..core.track import Track, TrackConfig
from .presets import load_vehicle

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
    section: Any = None  # track_twin.field.section.MeasuredSection of a measured profile
    #: speed selecting the EN 13848-5 limit row (km/h): of the profile's scaling and of every
    #: quality judgement (:func:`track_twin.core.irregularity.line_speed_kmh`)
    line_speed_kmh: float | None = None
    #: the generated profile's settings, defaults applied (None for a measured or no profile)
    irregularity: IrregularityConfig | None = None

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
            "measured_section": None if self.section is None else self.section.to_dict(),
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
    rail: str | None = None,
    from_km: float | None = None,
    to_km: float | None = None,
    band_m=None,
    line_speed_kmh: float | None = None,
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
        Measured or generated profile: an ``x_m,level_m`` CSV (m, level positive up) or a
        survey CSV (``track-twin survey import``); the config's ``measured.file`` otherwise.
    rail, from_km, to_km, band_m
        Measured profile: the survey's rail, the window of chainage the wheels run over (km;
        the track length and the wheel run are set from it) and a band-pass of the input
        [shortest, longest] wavelength (m); the ``measured`` section otherwise (see
        :mod:`track_twin.field.section`).
    max_gap_m : float
        Longest gap of missing levels (NaN) in the CSV that is interpolated (m); by default
        none is: a passage over guessed rail is refused unless asked for.
    smooth : bool
        No irregularity at all (ignore the ``irregularity`` section).
    line_speed_kmh : float, optional
        Line speed selecting the EN 13848-5 limits (km/h); the config's
        ``irregularity.line_speed_kmh`` otherwise, else the vehicle speed.
    """
    config = config or {}
    track_cfg = section(config, "track", elements_per_bay=elements_per_bay)
    speed = None if speed_kmh is None else speed_kmh / 3.6
    if speed is not None and not speed > 0:
        raise ConfigError(f"the speed must be > 0 km/h, got {speed_kmh:g}")
    passage = section(config, "passage", speed_m_s=speed)
    integration = section(config, "integration", dt_s=dt_s)
    quality = section(config, "quality")
    model, CH = vehicle_with_contact(config, vehicle=vehicle, preset=preset)
    notes: list[str] = []
    profile, source, measured = None, "smooth", None
    meas = section(config, "measured", file=irregularity_csv, rail=rail, from_km=from_km, to_km=to_km,
                   band_m=None if band_m is None else tuple(band_m))
    if meas.file is None and (meas.from_km is not None or meas.band_m):
        raise ConfigError("a chainage window (from_km/to_km) and a band (band_m) apply to a measured profile only "
                          "(a survey or profile file)")
    if meas.file is not None:  # a measured profile (command line or config) wins over `smooth`
        from ..field.section import measured_section

        measured = measured_section(
            meas, max_gap_m=max_gap_m, track_length_m=track_cfg.length_m, start_x_m=passage.start_x_m,
            end_x_m=passage.end_x_m, sleeper_spacing_m=track_cfg.sleeper_spacing_m,
        )
        profile = measured.profile
        source = f"{measured.source}, {measured.band_text()}"
        if measured.track_length_m is not None:
            # the window sets the model length and the wheel run together
            track_cfg = track_cfg.replace(length_m=measured.track_length_m)
            passage = passage.replace(start_x_m=measured.start_x_m, end_x_m=measured.end_x_m)
            inside = tuple(x for x in passage.monitor_x_m if x <= measured.track_length_m)
            if inside != passage.monitor_x_m:
                mid = round(0.5 * (measured.start_x_m + measured.end_x_m), 3)
                passage = passage.replace(monitor_x_m=inside or (mid,))
                notes.append(f"monitored sleeper(s) beyond the {measured.track_length_m:g} m model moved: "
                             f"now x = {', '.join(f'{x:g}' for x in passage.monitor_x_m)} m")
        notes[:0] = measured.notes
    track = Track(track_cfg)
    line_speed = resolve_line_speed_kmh(config.get("irregularity"), passage.speed_m_s * 3.6, line_speed_kmh)
    irr = None
    if measured is None and not smooth:
        irr = IrregularityConfig.for_scenario(config.get("irregularity"), length_m=track_cfg.length_m,
                                              line_speed_kmh=line_speed)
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
        notes=notes, section=measured, line_speed_kmh=line_speed, irregularity=irr,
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
