"""A measured profile as the input of a passage or a prediction: a window of a longer line.

The track model is a finite stretch (90 m by default) with the wheels running over its middle
(``passage.start_x_m`` to ``passage.end_x_m``, 10–80 m).  A measured profile — a survey CSV
or an ``x_m,level_m`` CSV on the line's chainage — is usually far longer.  Rather than run over
its first 90 m (or refuse it), the passage runs over a **window** of the line's chainage
``[from, to]`` chosen by the user:

* the wheels run exactly over the window: the last wheel starts at ``from`` and the leading
  wheel stops at ``to`` (as ``passage.start_x_m``/``end_x_m`` define it);
* the track model keeps the configured margins before and after the wheel run (by default
  10 m each), so its length is ``lead + (to − from) + tail`` rounded up to whole sleeper bays;
* the model's x is ``chainage − (from − lead)``; the profile is cut to the model.

A profile that does not fit the model and has no window is refused with the fix; a window not
inside the profile is refused.  Optionally the profile is band-passed first (``band_m``, the
project's zero-phase Butterworth over the whole profile, so the window is not distorted by the
filter's ends): a measured profile holds wavelengths outside the 3–25 m band of the paper's
synthetic profiles, and the outputs say which band the passage ran on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.en13848 import band_filter
from ..core.errors import ConfigError, InputError
from ..core.params import Config, param
from ..core.profile import Profile, read_profile_csv
from .survey import RAILS, FORMAT_TAG, read_survey_csv

__all__ = ["MeasuredConfig", "MeasuredSection", "is_survey_csv", "measured_section"]


@dataclass(frozen=True)
class MeasuredConfig(Config):
    """Measured input profile and the window of the line the passage runs over (config
    section ``measured``; the command line's ``--irregularity``, ``--rail``, ``--from-km``,
    ``--to-km``, ``--band-m`` override it)."""

    SECTION = "measured"

    file: str | None = param(None, unit="-", doc="survey CSV or x_m,level_m CSV on the line's chainage (m)")
    rail: str = param("mean", unit="-", choices=RAILS, doc="survey CSV: rail whose level is used")
    from_km: float | None = param(None, unit="km", doc="chainage where the wheel run starts, km")
    to_km: float | None = param(None, unit="km", doc="chainage where the wheel run ends, km")
    band_m: tuple[float, ...] = param((), unit="m", gt=0.0,
                                      doc="band-pass of the input profile [shortest, longest] wavelength, m (empty: none)")

    def validate(self) -> None:
        if (self.from_km is None) != (self.to_km is None):
            raise ConfigError("`measured.from_km` and `measured.to_km` go together")
        if self.from_km is not None and not self.to_km > self.from_km:
            raise ConfigError(f"`measured.to_km` ({self.to_km:g}) must be beyond `from_km` ({self.from_km:g})")
        if self.band_m and (len(self.band_m) != 2 or not self.band_m[0] < self.band_m[1]):
            raise ConfigError(f"`measured.band_m` must be [shortest, longest] wavelength in m, got {list(self.band_m)}")


@dataclass(frozen=True, eq=False)
class MeasuredSection:
    """What :func:`measured_section` did: the model profile and where it came from."""

    profile: Profile  # on the model's x (m)
    source: str
    band_m: tuple[float, ...]  # () when not filtered
    origin_m: float  # chainage of x = 0, m
    from_m: float | None  # window (chainage, m), None when the profile fits the model as it is
    to_m: float | None
    track_length_m: float | None  # the model length set for the window (None: unchanged)
    start_x_m: float | None  # wheel run in model x (None: unchanged)
    end_x_m: float | None
    notes: list[str] = field(default_factory=list)

    def band_text(self) -> str:
        if self.band_m:
            return f"band-passed to {self.band_m[0]:g}-{self.band_m[1]:g} m (Butterworth, zero phase)"
        return "unfiltered (every wavelength the measurement holds)"

    def to_dict(self) -> dict:
        return {
            "source": self.source, "band_m": list(self.band_m) or None, "origin_m": self.origin_m,
            "from_m": self.from_m, "to_m": self.to_m, "track_length_m": self.track_length_m,
            "wheel_run_x_m": None if self.start_x_m is None else [self.start_x_m, self.end_x_m],
            "notes": list(self.notes),
        }


def is_survey_csv(path: str | Path) -> bool:
    """True when ``path`` is a survey CSV (has the ``# format: track_twin-survey/1`` line)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = f.read(4096)
    except OSError:
        return False  # the profile reader names the problem
    return f"# format: {FORMAT_TAG}" in head


def _fits(path, c0: float, c1: float, track_length_m: float) -> None:
    if c0 < -1e-9 or c1 > track_length_m + 1e-9:
        raise InputError(
            f"{path} covers km {c0 / 1000:.3f}-{c1 / 1000:.3f} ({c1 - c0:.1f} m), beyond the "
            f"{track_length_m:g} m track model: choose the stretch the wheels run over with "
            "`measured.from_km`/`measured.to_km`; the track length and the wheel "
            "run are then set from it"
        )


def measured_section(
    cfg: MeasuredConfig,
    *,
    max_gap_m: float,
    track_length_m: float,
    start_x_m: float,
    end_x_m: float,
    sleeper_spacing_m: float,
) -> MeasuredSection:
    """Load ``cfg.file``, band-pass it if asked, and fit it to the model (see the module docstring).

    Parameters
    ----------
    cfg : MeasuredConfig
        File, rail, window and band.
    max_gap_m : float
        Longest run of missing samples interpolated, m.
    track_length_m, start_x_m, end_x_m : float
        The configured model length and wheel run, m: they give the margins kept around a window.
    sleeper_spacing_m : float
        The model length is a whole number of bays.

    Raises
    ------
    InputError
        A profile longer than the model without a window, a window not inside the profile, a
        band the sampling cannot resolve.
    """
    path = cfg.file
    if path is None:
        raise ConfigError("no measured profile given (`measured.file`)")
    notes: list[str] = []
    extent = None  # the whole file's chainage, m, when only part of it is read
    if is_survey_csv(path):
        survey = read_survey_csv(path)
        extent = (survey.start_m, survey.end_m)
        if cfg.from_km is None:
            _fits(path, *extent, track_length_m)
        else:
            # only the stretch the model needs (and the band-pass's context) must be free of long
            # gaps: a gap elsewhere on the line is no reason to refuse this window
            ctx = 3.0 * max(cfg.band_m) if cfg.band_m else 0.0
            a = max(survey.start_m, cfg.from_km * 1000.0 - start_x_m - ctx)
            b = min(survey.end_m, cfg.to_km * 1000.0 + max(track_length_m - end_x_m, 0.0) + sleeper_spacing_m + ctx)
            if b > a:
                try:
                    survey = survey.window(a, b)
                except InputError:
                    pass  # the window check below names the problem
        try:
            prof, gaps = survey.to_profile(cfg.rail, origin_m=0.0, max_gap_m=max_gap_m)
        except InputError as e:
            raise InputError(f"{path}: {e}") from None
        source = f"survey {path} ({cfg.rail} rail)"
    else:
        prof, gaps = read_profile_csv(path, max_gap_m=max_gap_m)
        source = f"measured profile {path}"
    notes.extend(f"{path}: {line}" for line in gaps.lines())
    band = tuple(float(b) for b in cfg.band_m)
    if band:
        if not prof.is_uniform:  # the filter needs a uniform grid
            prof = prof.resampled(prof.dx_m)
            notes.append(f"{path}: non-uniform spacing, resampled linearly at {prof.dx_m:g} m to band-pass it")
        prof = Profile(prof.x_m, band_filter(prof.level_m, prof.dx_m, band))
    c0, c1 = float(prof.x_m[0]), float(prof.x_m[-1])
    if cfg.from_km is None:
        _fits(path, c0, c1, track_length_m)
        return MeasuredSection(prof, source, band, 0.0, None, None, None, None, None, notes)
    e0, e1 = extent or (c0, c1)
    lo, hi = cfg.from_km * 1000.0, cfg.to_km * 1000.0
    tol = 1e-6 * max(1.0, abs(hi))
    if lo < c0 - tol or hi > c1 + tol:
        raise InputError(
            f"window km {cfg.from_km:.3f}-{cfg.to_km:.3f} is not inside {path} (km {e0 / 1000:.3f}-"
            f"{e1 / 1000:.3f}{', after the gaps at its ends were trimmed' if gaps.n_trimmed else ''})"
        )
    lead = float(start_x_m)
    tail = max(float(track_length_m) - float(end_x_m), 0.0)
    bays = int(math.ceil((lead + (hi - lo) + tail) / sleeper_spacing_m - 1e-9))
    length = max(bays, 2) * sleeper_spacing_m
    origin = lo - lead
    keep = (prof.x_m >= origin - 1e-9) & (prof.x_m <= origin + length + 1e-9)
    x = prof.x_m[keep] - origin
    if x.size < 2:  # pragma: no cover - the window is inside the profile
        raise InputError(f"window km {cfg.from_km:.3f}-{cfg.to_km:.3f} holds fewer than 2 samples of {path}")
    cut = Profile(x, prof.level_m[keep])
    covered = f"x = {x[0]:.1f}-{x[-1]:.1f} m"
    notes.append(
        f"section km {cfg.from_km:.3f}-{cfg.to_km:.3f} of {path} (km {e0 / 1000:.3f}-{e1 / 1000:.3f}): "
        f"track model {length:g} m, wheels run x = {lead:g}-{lead + hi - lo:g} m, x = chainage - "
        f"{origin:g} m, profile on {covered}"
    )
    return MeasuredSection(cut, source, band, origin, lo, hi, length, lead, lead + (hi - lo), notes)
