"""EN 13848 processing of a vertical profile: D1/D2 longitudinal level, SD per 200 m, defects.

What is computed
----------------
* **D1 / D2 longitudinal level**: the rail-top level band-pass filtered to wavelengths
  3-25 m (D1) and 25-70 m (D2) (EN 13848-1 wavelength ranges).
* **Mean-to-peak** value: the band-pass has zero gain at zero wavenumber, so the filtered
  signal is centred on its mean line by construction and the mean-to-peak value at a position
  is ``|D1(x)|``.  ``d1_max_m`` is the largest one over the section.
* **Standard deviation** of D1 over consecutive 200 m segments (the EN 13848-5/-6 track
  quality index); a trailing remainder shorter than 200 m is its own, *partial*, segment (so a
  section shorter than 200 m still gets one SD, flagged partial).
* **Isolated defects**: runs where ``|D1|`` reaches the alert limit AL, with the positions
  where it crosses AL (linear interpolation between samples), their length, the peak (signed,
  m, positive up) and its position, and the severity reached: ``alert`` (>= AL),
  ``intervention`` (>= IL) or ``immediate_action`` (>= IAL).  "Reaching" a limit means
  ``|D1| >= limit·(1 - 1e-9)``, so a profile scaled to exactly IL is at intervention level
  regardless of rounding.
* **Class and verdict**: the worst of the defects' severities and of the SD check (SD >= SD
  alert limit gives ``alert``; the quoted table has no SD intervention limit), and a one-line
  verdict.

The filter, and why
-------------------
A digital Butterworth band-pass with its -3 dB points at the band limits, applied forward and
backward, N = ``filter_order`` (default 4).  It is the textbook digital Butterworth (the design
of ``scipy.signal.butter(N, [1/λ_max, 1/λ_min], "bandpass")``, computed here with numpy by
:mod:`track_twin.core._butterworth` so that no process has to import ``scipy.signal``): the
analog order-N low-pass prototype poles, band edges pre-warped, the low-pass → band-pass
transform (2N poles) and the bilinear transform; each of the N second-order sections has its
zeros at z = +1 and z = -1 and one conjugate pole pair.  Zero phase is a forward then a
backward pass, each started from the steady state of a step at the first sample it sees (as
``scipy.signal.sosfiltfilt`` with ``padtype=None`` does).

* **Zero phase**: the forward-backward pass cancels the phase, so defects keep their position
  and shape (a causal filter would shift and skew them; EN 13848 compares positions between
  runs and between recording cars).
* **Maximally flat pass band** (Butterworth) and steep skirts: the forward-backward gain
  ``|H|²`` is 0.5 (-6 dB) at 3 m and 25 m, 0.998 at 5 m, 1 - 3e-8 at 10 m and 0.0018 at 50 m
  (D1, N = 4 at 0.1 m spacing; :func:`band_gain` gives it at any wavelength), while D2
  (25-70 m) passes 50 m with gain 0.9998.  So a 10 m wave keeps its amplitude and a 50 m wave
  is removed from D1.
* Second-order sections for numerical robustness at the low normalised cut-off (25 m at
  0.1 m spacing is 0.008 of Nyquist).
* Ends: the signal is extended by odd reflection about its end values over six of the longest
  band wavelengths before filtering (repeated reflection for a short section), so the filter's
  start-up transient has died out before the data.  What remains at the ends is the
  assumption the reflection makes about the unknown track beyond them: values within about
  one longest wavelength of either end are less reliable than the interior.

The profile must be uniformly sampled (a non-uniform one is resampled linearly at its mean
spacing, and the report says so) with a spacing fine enough for the band
(``dx < λ_min / 2``).

Limits
------
AL, IL, IAL and the SD alert limit come from the editable table
``track_twin/data/en13848_5_longitudinal_level.csv`` (EN 13848-5:2008+A1:2010 *as commonly
quoted*, unconfirmed).  Ranges are resolved by ``QualityConfig.limit_position`` (0 = lower
end, 1 = upper end); explicit values in the config override the table.  A speed above the
table's last row uses that row and the report says so.  All limits are in metres here.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _butterworth
from .errors import ConfigError, InputError
from .params import Config, param
from .profile import DEFAULT_MAX_GAP_M, Profile


__all__ = [
    "CLASSES",
    "DEFAULT_LIMIT_TABLE",
    "Defect",
    "LimitRow",
    "LimitTable",
    "Limits",
    "QualityConfig",
    "QualityReport",
    "Segment",
    "band_filter",
    "band_gain",
    "evaluate",
    "isolated_defects",
    "limits_for",
    "load_limit_table",
    "segment_sd",
]

#: Quality classes, from best to worst.
CLASSES = ("ok", "alert", "intervention", "immediate_action")

#: The limit table shipped with the package.
DEFAULT_LIMIT_TABLE = Path(__file__).resolve().parent.parent / "data" / "en13848_5_longitudinal_level.csv"

#: Length of the odd-reflection padding before filtering, in longest band wavelengths.
_PAD_WAVELENGTHS = 6.0

#: Relative slack when deciding that a limit is reached (see module docstring).
_REACH_RTOL = 1e-9


# -- configuration ----------------------------------------------------------------------------
@dataclass(frozen=True)
class QualityConfig(Config):
    """EN 13848 processing and limit selection (SI units; limits in m)."""

    SECTION = "quality"

    limit_position: float = param(
        0.5, unit="-", ge=0.0, le=1.0,
        doc="where AL, IL and the SD alert limit sit inside the table's ranges (0 lower end, 1 upper end)",
    )
    # limits of a few mm to a few cm: above 0.1 m they were written in mm
    al: float | None = param(None, unit="m", gt=0.0, le=1.0, warn_above=0.1,
                             doc="alert limit AL, overrides the table")
    il: float | None = param(None, unit="m", gt=0.0, le=1.0, warn_above=0.1,
                             doc="intervention limit IL, overrides the table")
    ial: float | None = param(None, unit="m", gt=0.0, le=1.0, warn_above=0.1,
                              doc="immediate action limit IAL, overrides the table")
    sd_alert: float | None = param(
        None, unit="m", gt=0.0, le=1.0, warn_above=0.1,
        doc="alert limit of the SD over a segment, overrides the table"
    )
    limit_table: str | None = param(
        None, unit="-", doc="path of the limit table CSV (default: the EN 13848-5 table shipped)"
    )
    segment_length: float = param(200.0, unit="m", gt=0.0, doc="segment length of the SD")
    d1_band: tuple[float, ...] = param((3.0, 25.0), unit="m", gt=0.0, doc="D1 wavelength band")
    d2_band: tuple[float, ...] = param((25.0, 70.0), unit="m", gt=0.0, doc="D2 wavelength band")
    filter_order: int = param(4, unit="-", ge=1, le=8, doc="Butterworth order per band edge")
    max_gap: float = param(
        DEFAULT_MAX_GAP_M, unit="m", ge=0.0, doc="longest gap interpolated in a measured profile"
    )

    def validate(self) -> None:
        for name in ("d1_band", "d2_band"):
            band = getattr(self, name)
            if len(band) != 2 or not band[0] < band[1]:
                raise ConfigError(
                    f"`quality.{name}` must be [shortest, longest] wavelength in m, got {list(band)}"
                )


# -- limit table ------------------------------------------------------------------------------
@dataclass(frozen=True)
class LimitRow:
    """One speed class of the table: ``v_min_kmh < V <= v_max_kmh``; limits in m."""

    v_min_kmh: float
    v_max_kmh: float
    al_range_m: tuple[float, float]
    il_range_m: tuple[float, float]
    ial_m: float
    sd_alert_range_m: tuple[float, float]

    @property
    def label(self) -> str:
        if self.v_min_kmh <= 0.0:
            return f"V <= {self.v_max_kmh:g} km/h"
        return f"{self.v_min_kmh:g} < V <= {self.v_max_kmh:g} km/h"


@dataclass(frozen=True)
class LimitTable:
    """The isolated-defect and SD limits per speed class, with where they come from."""

    rows: tuple[LimitRow, ...]
    source: str
    path: str

    def row_for(self, speed_kmh: float) -> tuple[LimitRow, bool]:
        """The row for ``speed_kmh`` (km/h) and whether the speed is above the last row."""
        if not (math.isfinite(speed_kmh) and speed_kmh > 0.0):
            raise InputError(f"line speed must be > 0 km/h, got {speed_kmh!r}")
        for row in self.rows:
            if speed_kmh <= row.v_max_kmh:
                return row, False
        return self.rows[-1], True


def _interp(rng: tuple[float, float], position: float) -> float:
    return (1.0 - position) * rng[0] + position * rng[1]  # exact at both ends


def load_limit_table(path: str | Path | None = None) -> LimitTable:
    """Read a limit table CSV (default: :data:`DEFAULT_LIMIT_TABLE`).

    Parameters
    ----------
    path : str or Path, optional
        CSV with ``#`` comment lines (one of them ``# source: ...``) and the columns
        ``v_min_kmh,v_max_kmh,al_min_mm,al_max_mm,il_min_mm,il_max_mm,ial_mm,sd_al_min_mm,
        sd_al_max_mm``; speeds in km/h, limits in mm.

    Raises
    ------
    InputError
        Unreadable file, missing columns, a cell that is not a number, speed classes not
        contiguous and increasing, a range with its ends reversed, or limits not ordered
        (AL < IL <= IAL at both range ends).
    """
    p = Path(path) if path is not None else DEFAULT_LIMIT_TABLE
    try:
        text = p.read_text()
    except OSError as exc:
        raise InputError(f"cannot read limit table {p}: {exc.strerror or exc}") from None
    source = ""
    body = []
    for number, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if s.startswith("#"):
            if s[1:].strip().lower().startswith("source:") and not source:
                source = s[1:].strip()[len("source:"):].strip()
            continue
        if s:
            body.append((number, raw))
    if not source:
        raise InputError(f"limit table {p} must state its source in a '# source: ...' line")
    if not body:
        raise InputError(f"limit table {p} has no rows")
    cols = ["v_min_kmh", "v_max_kmh", "al_min_mm", "al_max_mm", "il_min_mm", "il_max_mm",
            "ial_mm", "sd_al_min_mm", "sd_al_max_mm"]
    header = [c.strip() for c in next(csv.reader(io.StringIO(body[0][1])))]
    if header != cols:
        raise InputError(f"limit table {p}: line {body[0][0]}: header must be {','.join(cols)}")
    rows: list[LimitRow] = []
    for number, raw in body[1:]:
        cells = [c.strip() for c in next(csv.reader(io.StringIO(raw)))]
        if len(cells) != len(cols):
            raise InputError(f"limit table {p}: line {number}: expected {len(cols)} columns")
        try:
            v = [float(c) for c in cells]
        except ValueError:
            raise InputError(f"limit table {p}: line {number}: every cell must be a number") from None
        if not all(math.isfinite(a) for a in v):
            raise InputError(f"limit table {p}: line {number}: every cell must be finite")
        m = [c / 1000.0 for c in v]  # mm -> m (division keeps 9 mm -> 0.009 exact)
        row = LimitRow(v[0], v[1], (m[2], m[3]), (m[4], m[5]), m[6], (m[7], m[8]))
        bad = (
            not row.v_min_kmh < row.v_max_kmh
            or (rows and row.v_min_kmh != rows[-1].v_max_kmh)
            or any(r[0] > r[1] or r[0] <= 0 for r in (row.al_range_m, row.il_range_m, row.sd_alert_range_m))
            or not (row.al_range_m[0] < row.il_range_m[0] and row.al_range_m[1] < row.il_range_m[1])
            or not row.il_range_m[1] <= row.ial_m
        )
        if bad:
            raise InputError(
                f"limit table {p}: line {number}: speed classes must be contiguous and increasing, "
                "ranges min <= max, and AL < IL <= IAL"
            )
        rows.append(row)
    if not rows:
        raise InputError(f"limit table {p} has no rows")
    return LimitTable(tuple(rows), source, str(p))


@dataclass(frozen=True)
class Limits:
    """The limits applied at one line speed (m) and where they come from."""

    speed_kmh: float
    al_m: float
    il_m: float
    ial_m: float
    sd_alert_m: float
    row: str  # the table row used, e.g. "230 < V <= 300 km/h"
    above_table: bool  # the speed is above the table's last row, which was used
    position: float
    source: str
    overridden: tuple[str, ...] = ()

    @property
    def note(self) -> str:
        """Sentence naming the row used when the speed is above the table ('' otherwise)."""
        if not self.above_table:
            return ""
        return (f"{self.speed_kmh:g} km/h is above the limit table's last row; "
                f"used the {self.row} row")

    def to_dict(self) -> dict:
        return {
            "speed_kmh": self.speed_kmh,
            "al_m": self.al_m,
            "il_m": self.il_m,
            "ial_m": self.ial_m,
            "sd_alert_m": self.sd_alert_m,
            "row": self.row,
            "above_table": self.above_table,
            "note": self.note,
            "limit_position": self.position,
            "source": self.source,
            "overridden": list(self.overridden),
        }


def limits_for(
    speed_kmh: float, config: QualityConfig | None = None, table: LimitTable | None = None
) -> Limits:
    """Limits for a line speed.

    Parameters
    ----------
    speed_kmh : float
        Line speed, km/h, > 0.
    config : QualityConfig, optional
        ``limit_position`` picks the value inside ranges; ``al``/``il``/``ial``/``sd_alert``
        (m) override the table; ``limit_table`` names another table file.
    table : LimitTable, optional
        An already loaded table (wins over ``config.limit_table``).

    Raises
    ------
    InputError
        Bad speed or table; limits not ordered AL < IL <= IAL after overrides.
    """
    cfg = config or QualityConfig()
    tab = table or load_limit_table(cfg.limit_table)
    row, above = tab.row_for(float(speed_kmh))
    pos = cfg.limit_position
    values = {
        "al": _interp(row.al_range_m, pos),
        "il": _interp(row.il_range_m, pos),
        "ial": row.ial_m,
        "sd_alert": _interp(row.sd_alert_range_m, pos),
    }
    overridden = []
    for key in values:
        v = getattr(cfg, key)
        if v is not None:
            values[key] = v
            overridden.append(key)
    if not values["al"] < values["il"] <= values["ial"]:
        raise InputError(
            f"limits must satisfy AL < IL <= IAL, got AL {values['al'] * 1e3:g} mm, "
            f"IL {values['il'] * 1e3:g} mm, IAL {values['ial'] * 1e3:g} mm"
        )
    return Limits(float(speed_kmh), values["al"], values["il"], values["ial"], values["sd_alert"],
                  row.label, above, pos, tab.source, tuple(overridden))


# -- filtering --------------------------------------------------------------------------------
def _uniform(profile: Profile) -> tuple[Profile, str]:
    if profile.is_uniform:
        return profile, ""
    out = profile.resampled(profile.dx_m)
    return out, f"non-uniform spacing: resampled linearly at {profile.dx_m:g} m"


def band_filter(level_m, dx_m: float, band_m, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth band-pass of a uniformly sampled profile (see module docstring).

    Parameters
    ----------
    level_m : array_like, shape (n,)
        Levels, m (any sign convention; the output keeps it).
    dx_m : float
        Sample spacing, m.
    band_m : (float, float)
        Shortest and longest wavelength passed, m (the -3 dB points of each pass, -6 dB of the
        forward-backward filter).
    order : int
        Butterworth order per band edge.

    Returns
    -------
    numpy.ndarray, shape (n,)
        The band-passed levels, m.

    Raises
    ------
    InputError
        Spacing too coarse for the band (``dx >= λ_min / 2``) or too few samples.
    """
    z = np.asarray(level_m, dtype=float)
    lam_lo, lam_hi = float(band_m[0]), float(band_m[1])
    if not (0 < lam_lo < lam_hi):
        raise InputError(f"band must be 0 < shortest < longest wavelength, got {list(band_m)} m")
    if not dx_m < lam_lo / 2:
        raise InputError(
            f"sample spacing {dx_m:g} m is too coarse for wavelengths down to {lam_lo:g} m "
            f"(needs < {lam_lo / 2:g} m)"
        )
    if z.size < 8:
        raise InputError(f"a profile needs at least 8 samples to be filtered, got {z.size}")
    sos = _sos(dx_m, (lam_lo, lam_hi), order)  # wavenumbers in cycles per metre
    # odd reflection about the end values over six longest wavelengths (repeated reflection
    # when the profile is shorter): the slowest pole of the order-4 high-pass edge decays by
    # e^-1 every ~λ_max/2.4, so the start-up transient has died out (< 1e-6) at the data
    pad = int(math.ceil(_PAD_WAVELENGTHS * lam_hi / dx_m))
    zp = np.pad(z, pad, mode="reflect", reflect_type="odd")
    return _butterworth.sosfiltfilt(sos, zp)[pad:pad + z.size]


def _sos(dx_m: float, band_m, order: int) -> np.ndarray:
    """Second-order sections of the Butterworth band-pass (wavenumbers in cycles per metre);
    ValueError as ``scipy.signal.butter`` for a band not inside (0, Nyquist) or a bad order."""
    return _butterworth.bandpass_sos(order, 1.0 / band_m[1], 1.0 / band_m[0], 1.0 / dx_m)


def band_gain(wavelength_m, dx_m: float, band_m, order: int = 4) -> np.ndarray:
    """Amplitude gain of :func:`band_filter` at ``wavelength_m`` (m) for spacing ``dx_m`` (m):
    the forward-backward magnitude ``|H|²`` of the digital filter (dimensionless)."""
    lam = np.atleast_1d(np.asarray(wavelength_m, dtype=float))
    h = _butterworth.sos_response(_sos(dx_m, band_m, order), 1.0 / lam, 1.0 / dx_m)
    return np.abs(h) ** 2


# -- SD per segment ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Segment:
    """SD of D1 over one segment ``[start_m, end_m)`` (m); ``complete`` is False for a trailing
    remainder shorter than the segment length."""

    start_m: float
    end_m: float
    sd_m: float
    n_samples: int
    complete: bool


def segment_sd(x_m, d1_m, segment_m: float = 200.0, origin_m: float | None = None) -> tuple[Segment, ...]:
    """Standard deviation (population, about the segment mean) per consecutive segment.

    Parameters
    ----------
    x_m : array_like, shape (n,)
        Positions, m, increasing.
    d1_m : array_like, shape (n,)
        Band-filtered level, m.
    segment_m : float
        Segment length, m.
    origin_m : float, optional
        Where the segment grid starts, m: segments are ``[origin + k·segment_m, origin +
        (k+1)·segment_m)``, so surveys of one line over different stretches share their
        segments (e.g. km 98.000-98.200 on the line's chainage).  A segment is ``complete``
        when the data cover it to within one sample at both ends; its bounds are always the
        nominal ones.  Default: segments start at ``x_m[0]`` and a trailing remainder ends
        one spacing after its last sample.
    """
    x = np.asarray(x_m, dtype=float)
    d = np.asarray(d1_m, dtype=float)
    x0, x1 = x[0], x[-1]
    dx = (x1 - x0) / max(x.size - 1, 1)
    out = []
    if origin_m is not None:
        o = float(origin_m)
        idx = np.floor((x - o) / segment_m + 1e-9).astype(int)
        for k in range(int(idx.min()), int(idx.max()) + 1):
            sel = idx == k
            if sel.sum() < 2:
                continue
            start = o + k * segment_m
            end = start + segment_m
            complete = bool(x0 <= start + dx * (1 + 1e-9) and x1 >= end - dx * (1 + 1e-9))
            out.append(Segment(float(start), float(end), float(np.std(d[sel])), int(sel.sum()), complete))
        return tuple(out)
    n_full = int(math.floor((x1 - x0 + dx) / segment_m + 1e-9))
    idx = np.floor((x - x0) / segment_m + 1e-9).astype(int)
    for k in range(int(idx.max()) + 1):
        sel = idx == k
        if sel.sum() < 2:
            continue
        start = x0 + k * segment_m
        complete = k < n_full
        end = start + segment_m if complete else float(x[sel][-1] + dx)
        out.append(Segment(float(start), float(end), float(np.std(d[sel])), int(sel.sum()), complete))
    return tuple(out)


# -- isolated defects -------------------------------------------------------------------------
@dataclass(frozen=True)
class Defect:
    """An isolated defect: a run where |D1| reaches the alert limit.

    Positions and lengths in m; ``peak_m`` is the signed D1 value at the peak (m, positive up:
    a negative peak is a dip); ``severity`` is one of ``alert``, ``intervention``,
    ``immediate_action``.
    """

    start_m: float
    end_m: float
    length_m: float
    peak_x_m: float
    peak_m: float
    severity: str


def _reached(value: float, limit: float) -> bool:
    return value >= limit * (1.0 - _REACH_RTOL)


def severity_of(value_m: float, limits: Limits) -> str:
    """Class reached by a mean-to-peak value ``value_m`` (m, absolute)."""
    if _reached(value_m, limits.ial_m):
        return "immediate_action"
    if _reached(value_m, limits.il_m):
        return "intervention"
    if _reached(value_m, limits.al_m):
        return "alert"
    return "ok"


def isolated_defects(x_m, d1_m, limits: Limits) -> tuple[Defect, ...]:
    """Runs of ``|d1_m| >= AL`` with their extent, peak and severity.

    Parameters
    ----------
    x_m : array_like, shape (n,)
        Positions, m.
    d1_m : array_like, shape (n,)
        D1 longitudinal level, m, positive up.
    limits : Limits
        AL, IL, IAL in m.
    """
    x = np.asarray(x_m, dtype=float)
    d = np.asarray(d1_m, dtype=float)
    a = np.abs(d)
    thr = limits.al_m * (1.0 - _REACH_RTOL)
    over = a >= thr
    m = np.concatenate([[False], over, [False]]).astype(np.int8)
    starts = np.flatnonzero(np.diff(m) == 1)
    ends = np.flatnonzero(np.diff(m) == -1) - 1
    out = []
    for i0, i1 in zip(starts, ends):
        # crossing positions by linear interpolation of |d1| between the bracketing samples
        if i0 > 0:
            xs = x[i0 - 1] + (thr - a[i0 - 1]) / (a[i0] - a[i0 - 1]) * (x[i0] - x[i0 - 1])
        else:
            xs = x[i0]
        if i1 < x.size - 1:
            xe = x[i1] + (a[i1] - thr) / (a[i1] - a[i1 + 1]) * (x[i1 + 1] - x[i1])
        else:
            xe = x[i1]
        k = i0 + int(np.argmax(a[i0:i1 + 1]))
        out.append(Defect(float(xs), float(xe), float(xe - xs), float(x[k]), float(d[k]),
                          severity_of(float(a[k]), limits)))
    return tuple(out)


# -- the report -------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class QualityReport:
    """EN 13848 quality of one profile at one line speed (all lengths and levels in m).

    The scalars the settlement loop tracks are ``d1_max_m`` and ``sd_max_m``, to compare with
    ``limits.al_m`` / ``limits.il_m`` / ``limits.sd_alert_m``.
    """

    speed_kmh: float
    limits: Limits
    d1_max_m: float  # largest |D1| (mean to peak), m
    d1_max_x_m: float  # its position, m
    d2_max_m: float  # largest |D2|, m (no limit applied: the quoted table is D1 only)
    sd_max_m: float  # worst SD of D1 over the segments, m
    segments: tuple[Segment, ...]
    defects: tuple[Defect, ...]
    quality_class: str  # one of CLASSES
    verdict: str
    notes: tuple[str, ...]
    filter: str
    x_m: np.ndarray = field(repr=False)
    d1_m: np.ndarray = field(repr=False)
    d2_m: np.ndarray = field(repr=False)
    segments_d2: tuple[Segment, ...] = ()  # SD of D2 on the same segments as ``segments``

    @property
    def sd_per_segment_m(self) -> np.ndarray:
        """SD of D1 per segment, m."""
        return np.array([s.sd_m for s in self.segments])

    def to_dict(self, *, signals: bool = False) -> dict:
        """Plain mapping for JSON; ``signals=True`` adds the x, D1 and D2 arrays."""
        out = {
            "speed_kmh": self.speed_kmh,
            "quality_class": self.quality_class,
            "verdict": self.verdict,
            "limits": self.limits.to_dict(),
            "d1_max_m": self.d1_max_m,
            "d1_max_x_m": self.d1_max_x_m,
            "d2_max_m": self.d2_max_m,
            "sd_max_m": self.sd_max_m,
            "segments": [s.__dict__.copy() for s in self.segments],
            "segments_d2": [s.__dict__.copy() for s in self.segments_d2],
            "defects": [d.__dict__.copy() for d in self.defects],
            "notes": list(self.notes),
            "filter": self.filter,
        }
        if signals:
            out.update(x_m=self.x_m.tolist(), d1_m=self.d1_m.tolist(), d2_m=self.d2_m.tolist())
        return out


def _mm(v: float) -> str:
    return f"{v * 1e3:.2f} mm"


def evaluate(
    profile: Profile,
    config: QualityConfig | None = None,
    speed_kmh: float = 300.0,
    *,
    table: LimitTable | None = None,
    segment_origin_m: float | None = None,
) -> QualityReport:
    """EN 13848 quality of ``profile`` at line speed ``speed_kmh``.

    Parameters
    ----------
    profile : Profile
        Rail-top level, m, positive up (non-uniform sampling is resampled at the mean spacing).
    config : QualityConfig, optional
        Bands, filter order, segment length and limit selection.
    speed_kmh : float
        Line speed, km/h: selects the row of the limit table.
    table : LimitTable, optional
        An already loaded limit table.
    segment_origin_m : float, optional
        Start of the segment grid of the SD, m, in the profile's x (see :func:`segment_sd`);
        default: the first sample.

    Returns
    -------
    QualityReport

    Raises
    ------
    InputError
        Spacing too coarse for the D1 band, a bad speed or a bad limit table.
    """
    cfg = config or QualityConfig()
    limits = limits_for(speed_kmh, cfg, table)
    prof, note = _uniform(profile)
    notes = [n for n in (note, limits.note) if n]
    dx = prof.dx_m
    d1 = band_filter(prof.level_m, dx, cfg.d1_band, cfg.filter_order)
    if cfg.d2_band[0] / 2 > dx and prof.length_m > 0:
        d2 = band_filter(prof.level_m, dx, cfg.d2_band, cfg.filter_order)
    else:  # pragma: no cover - D2 is always coarser than D1 with the defaults
        d2 = np.zeros_like(d1)
    if prof.length_m < cfg.d1_band[1]:
        notes.append(f"section ({prof.length_m:g} m) shorter than the longest D1 wavelength")
    a = np.abs(d1)
    k = int(np.argmax(a))
    segments = segment_sd(prof.x_m, d1, cfg.segment_length, segment_origin_m)
    segments_d2 = segment_sd(prof.x_m, d2, cfg.segment_length, segment_origin_m)
    sd_max = max(s.sd_m for s in segments)
    if not all(s.complete for s in segments):
        notes.append(f"SD of a partial segment (shorter than {cfg.segment_length:g} m) included")
    defects = isolated_defects(prof.x_m, d1, limits)
    cls = severity_of(float(a[k]), limits)
    sd_hit = _reached(sd_max, limits.sd_alert_m)
    if sd_hit and cls == "ok":
        cls = "alert"
    worst_seg = max(segments, key=lambda s: s.sd_m)
    sd_txt = (f"worst SD {_mm(sd_max)} at {worst_seg.start_m:g}-{worst_seg.end_m:g} m "
              f"(SD alert {_mm(limits.sd_alert_m)})")
    verdict = (
        f"{cls.upper().replace('_', ' ')}: D1 max {_mm(float(a[k]))} at x = {prof.x_m[k]:.1f} m "
        f"(AL {_mm(limits.al_m)}, IL {_mm(limits.il_m)}, IAL {_mm(limits.ial_m)} for "
        f"{limits.row}{', above the table' if limits.above_table else ''}), {sd_txt}, "
        f"{len(defects)} isolated defect(s)"
    )
    filt = (f"Butterworth band-pass order {cfg.filter_order} per edge, forward-backward (zero phase), "
            f"D1 {cfg.d1_band[0]:g}-{cfg.d1_band[1]:g} m, D2 {cfg.d2_band[0]:g}-{cfg.d2_band[1]:g} m")
    return QualityReport(
        speed_kmh=float(speed_kmh),
        limits=limits,
        d1_max_m=float(a[k]),
        d1_max_x_m=float(prof.x_m[k]),
        d2_max_m=float(np.max(np.abs(d2))),
        sd_max_m=float(sd_max),
        segments=segments,
        defects=defects,
        quality_class=cls,
        verdict=verdict,
        notes=tuple(notes),
        filter=filt,
        x_m=prof.x_m,
        d1_m=d1,
        d2_m=d2,
        segments_d2=segments_d2,
    )
