"""Vertical track profiles: rail-top level along the track, and their CSV form.

A :class:`Profile` is the rail-top *level* ``z(x)`` of one rail (or of the track centre line)
sampled at positions ``x`` along the track.

Units and signs
---------------
* ``x_m``: position along the track, metres, strictly increasing.
* ``level_m``: rail-top level, metres, **positive up** (as recording cars measure it).  This is
  the one quantity in :mod:`track_twin.core` that is positive up; a model that needs the
  irregularity as a downward displacement uses ``-profile.level_m``.

CSV format
----------
Two comma-separated columns ``x_m,level_m``, one sample per line; a header line
(``x_m,level_m``) is optional, blank lines and lines starting with ``#`` are ignored.  A
measured profile may have gaps: a level written as ``nan`` (or left empty) is missing.
Short interior gaps (no longer than ``max_gap_m``, measured between the valid samples on either
side) are filled by linear interpolation and listed in the :class:`GapReport`; longer gaps are
refused with :class:`~track_twin.core.errors.InputError`, because interpolating across them
would invent wavelengths inside the EN 13848 D1 band (3-25 m).  Rows left out of the file
(a jump in x longer than 1.5 times the usual spacing) are a gap too, judged by the same rule:
refused beyond ``max_gap_m``, else reported (the profile keeps its two bracketing samples and
is bridged linearly where it is resampled).  Levels above 0.1 m raise a plausibility
warning (millimetres written as metres).  Missing levels at the start or
end cannot be interpolated; they are trimmed (the profile gets shorter) and reported.  Unsorted
or duplicated positions and rows that are not two numbers are errors naming the line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError
from .limits import MAX_DATA_FILE_BYTES, read_text_limited, warn_implausible

__all__ = [
    "DEFAULT_MAX_GAP_M",
    "Gap",
    "GapReport",
    "Profile",
    "fill_gaps",
    "read_profile_csv",
    "write_profile_csv",
]

#: Longest gap (m) that :func:`read_profile_csv` interpolates by default: a third of the
#: shortest D1 wavelength (3 m), so a straight line across it cannot hide or create a D1 defect.
DEFAULT_MAX_GAP_M = 1.0

#: A level beyond this (m) is legal but almost surely mm read as m: track irregularities are
#: millimetres to a few centimetres.
LEVEL_WARN_M = 0.1

#: A step in x longer than this multiple of the profile's usual (median) spacing is missing rows:
#: a gap, treated like a run of NaN levels of the same span.
MISSING_ROWS_FACTOR = 1.5

#: Relative tolerance on the sample spacing for a profile to count as uniformly sampled.
_UNIFORM_RTOL = 1e-6


@dataclass(frozen=True, eq=False)
class Profile:
    """Rail-top level along the track.

    Parameters
    ----------
    x_m : array_like, shape (n,)
        Positions along the track, m; finite, strictly increasing, ``n >= 2``.
    level_m : array_like, shape (n,)
        Rail-top level at ``x_m``, m, positive **up**; finite.

    Raises
    ------
    InputError
        Shapes differ, fewer than two samples, non-finite values, or positions not strictly
        increasing (the message names the first offending index).
    """

    x_m: np.ndarray
    level_m: np.ndarray

    def __post_init__(self) -> None:
        try:
            x = np.array(self.x_m, dtype=float)
            z = np.array(self.level_m, dtype=float)
        except (TypeError, ValueError):
            raise InputError("profile positions and levels must be numbers") from None
        if x.ndim != 1 or z.ndim != 1 or x.shape != z.shape:
            raise InputError(
                f"profile x_m and level_m must be 1-D arrays of the same length, "
                f"got shapes {x.shape} and {z.shape}"
            )
        if x.size < 2:
            raise InputError(f"a profile needs at least 2 samples, got {x.size}")
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise InputError(f"profile position at index {bad[0]} is not finite ({x[bad[0]]})")
        bad = np.flatnonzero(~np.isfinite(z))
        if bad.size:
            raise InputError(
                f"profile level at index {bad[0]} (x = {x[bad[0]]:g} m) is not finite; "
                "fill gaps first (read_profile_csv / fill_gaps)"
            )
        step = np.diff(x)
        bad = np.flatnonzero(step <= 0.0)
        if bad.size:
            i = bad[0] + 1
            what = "duplicated" if step[bad[0]] == 0.0 else "not increasing"
            raise InputError(f"profile position at index {i} ({x[i]:g} m) is {what}")
        x.setflags(write=False)
        z.setflags(write=False)
        object.__setattr__(self, "x_m", x)
        object.__setattr__(self, "level_m", z)

    # -- geometry -------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.x_m.size)

    @property
    def length_m(self) -> float:
        """Length covered, ``x[-1] - x[0]``, m."""
        return float(self.x_m[-1] - self.x_m[0])

    @property
    def is_uniform(self) -> bool:
        """True when the spacing is constant (relative tolerance 1e-6)."""
        step = np.diff(self.x_m)
        return bool(np.all(np.abs(step - step.mean()) <= _UNIFORM_RTOL * step.mean()))

    @property
    def dx_m(self) -> float:
        """Sample spacing, m (the mean spacing; see :attr:`is_uniform`)."""
        return self.length_m / (self.n - 1)

    def at(self, x_m) -> np.ndarray | float:
        """Level at positions ``x_m`` by linear interpolation.

        Parameters
        ----------
        x_m : float or array_like
            Positions along the track, m, inside ``[x_m[0], x_m[-1]]``.

        Returns
        -------
        float or numpy.ndarray
            Rail-top level, m, positive up (same shape as ``x_m``).

        Raises
        ------
        InputError
            A position lies outside the profile (no extrapolation).
        """
        q = np.asarray(x_m, dtype=float)
        lo, hi = self.x_m[0], self.x_m[-1]
        slack = 1e-9 * max(1.0, abs(lo), abs(hi))
        if np.any(q < lo - slack) or np.any(q > hi + slack) or not np.all(np.isfinite(q)):
            outside = q[(q < lo - slack) | (q > hi + slack) | ~np.isfinite(q)]
            raise InputError(
                f"position {float(outside.flat[0]):g} m is outside the profile "
                f"[{lo:g}, {hi:g}] m"
            )
        out = np.interp(q, self.x_m, self.level_m)
        return float(out) if out.ndim == 0 else out

    def scaled(self, factor: float) -> "Profile":
        """Levels multiplied by ``factor`` (dimensionless)."""
        return Profile(self.x_m, self.level_m * float(factor))

    def resampled(self, dx_m: float) -> "Profile":
        """Linear resampling onto a uniform grid ``x[0] + k·dx_m`` inside the profile.

        Parameters
        ----------
        dx_m : float
            New spacing, m, > 0.
        """
        if not (dx_m > 0.0 and math.isfinite(dx_m)):
            raise InputError(f"resampling spacing must be > 0 m, got {dx_m!r}")
        n = int(math.floor(self.length_m / dx_m + 1e-9)) + 1
        x = self.x_m[0] + dx_m * np.arange(n)
        return Profile(x, np.interp(x, self.x_m, self.level_m))


# -- gaps -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Gap:
    """One run of missing levels in a measured profile.

    ``start_m``/``end_m`` are the positions of the first and last *missing* samples (m);
    ``length_m`` is the distance between the valid samples on either side (m), i.e. the span a
    straight line has to bridge (for a gap at an end, the span of the trimmed samples).
    ``first_line``/``last_line`` are 1-based line numbers in the source file (0 if unknown).
    """

    start_m: float
    end_m: float
    length_m: float
    n_samples: int
    action: str  # "interpolated", "trimmed" or "rows missing" (start/end: the rows around it)
    first_line: int = 0
    last_line: int = 0

    def describe(self) -> str:
        lines = f" (lines {self.first_line}-{self.last_line})" if self.first_line else ""
        if self.action == "rows missing":
            return (
                f"rows missing between x = {self.start_m:g} and {self.end_m:g} m (about "
                f"{self.n_samples} sample(s)), gap {self.length_m:g} m bridged linearly{lines}"
            )
        return (
            f"{self.action} {self.n_samples} missing sample(s) at x = {self.start_m:g}-"
            f"{self.end_m:g} m, gap {self.length_m:g} m{lines}"
        )


@dataclass(frozen=True)
class GapReport:
    """What :func:`fill_gaps` did: the gaps found, and the limit used (m)."""

    gaps: tuple[Gap, ...] = field(default_factory=tuple)
    max_gap_m: float = DEFAULT_MAX_GAP_M

    @property
    def n_interpolated(self) -> int:
        """Number of samples filled by interpolation."""
        return sum(g.n_samples for g in self.gaps if g.action == "interpolated")

    @property
    def n_trimmed(self) -> int:
        """Number of samples dropped at the ends."""
        return sum(g.n_samples for g in self.gaps if g.action == "trimmed")

    def lines(self) -> list[str]:
        """One human-readable line per gap."""
        return [g.describe() for g in self.gaps]

    def to_dict(self) -> dict:
        return {
            "max_gap_m": self.max_gap_m,
            "n_interpolated": self.n_interpolated,
            "n_trimmed": self.n_trimmed,
            "gaps": [g.__dict__.copy() for g in self.gaps],
        }


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) index pairs of the runs of True in ``mask``."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def _missing_rows(x: np.ndarray, missing: np.ndarray, max_gap_m: float, ln: list[int]) -> list[Gap]:
    """Gaps made by rows left out (a jump in x), between two valid levels.

    A step longer than :data:`MISSING_ROWS_FACTOR` times the median spacing spans rows that are
    not in the file; a later resampling would draw a straight line across it exactly as across
    NaN levels, so it is judged by the same rule: refused beyond ``max_gap_m``, else reported.
    """
    if x.size < 3:
        return []
    step = np.diff(x)
    usual = float(np.median(step))
    out = []
    for i in np.flatnonzero(step > MISSING_ROWS_FACTOR * usual).tolist():
        if missing[i] or missing[i + 1]:
            continue  # next to NaN levels: that gap's span already includes this step
        span = float(step[i])
        n = max(int(round(span / usual)) - 1, 1)
        where = f" (between lines {ln[i]} and {ln[i + 1]})" if ln[i] else ""
        if span > max_gap_m * (1 + 1e-12):
            raise InputError(
                f"gap of {span:g} m with no rows at x = {x[i]:g}-{x[i + 1]:g} m{where} (the usual "
                f"spacing is {usual:g} m) is longer than max_gap_m = {max_gap_m:g} m; refusing "
                "to interpolate"
            )
        out.append(Gap(float(x[i]), float(x[i + 1]), span, n, "rows missing", ln[i], ln[i + 1]))
    return out


def fill_gaps(
    x_m, level_m, *, max_gap_m: float = DEFAULT_MAX_GAP_M, lines=None
) -> tuple[Profile, GapReport]:
    """Fill short NaN gaps by linear interpolation; refuse long ones.

    Parameters
    ----------
    x_m : array_like, shape (n,)
        Positions, m, finite and strictly increasing.
    level_m : array_like, shape (n,)
        Levels, m, positive up; NaN marks a missing sample.
    max_gap_m : float
        Longest interior gap to interpolate, m: the distance between the valid samples that
        bracket the gap.
    lines : sequence of int, optional
        Source line number of each sample, used in messages.

    Returns
    -------
    (Profile, GapReport)

    Raises
    ------
    InputError
        A gap longer than ``max_gap_m``, or fewer than two valid samples.
    """
    x = np.asarray(x_m, dtype=float)
    z = np.array(level_m, dtype=float)
    if not (max_gap_m >= 0.0 and math.isfinite(max_gap_m)):
        raise InputError(f"max_gap_m must be >= 0 m, got {max_gap_m!r}")
    ln = list(lines) if lines is not None else [0] * x.size
    missing = np.isnan(z)
    valid = np.flatnonzero(~missing)
    if valid.size < 2:
        raise InputError(f"profile has {valid.size} valid level(s); at least 2 are needed")
    gaps: list[Gap] = []
    first, last = valid[0], valid[-1]
    gaps += _missing_rows(x, missing, max_gap_m, ln)
    for i0, i1 in _runs(missing):
        at_end = i0 < first or i1 > last
        if at_end:
            # the span lost: from the first sample to the first valid one (or last valid to end)
            span = float(x[first] - x[i0]) if i0 < first else float(x[i1] - x[last])
            gaps.append(Gap(float(x[i0]), float(x[i1]), span, i1 - i0 + 1, "trimmed", ln[i0], ln[i1]))
            continue
        span = float(x[i1 + 1] - x[i0 - 1])
        if span > max_gap_m * (1 + 1e-12):
            where = f" (lines {ln[i0]}-{ln[i1]})" if ln[i0] else ""
            raise InputError(
                f"gap of {span:g} m in the levels at x = {x[i0]:g}-{x[i1]:g} m{where} is longer "
                f"than max_gap_m = {max_gap_m:g} m; refusing to interpolate"
            )
        gaps.append(Gap(float(x[i0]), float(x[i1]), span, i1 - i0 + 1, "interpolated", ln[i0], ln[i1]))
    gaps.sort(key=lambda g: g.start_m)
    inner = slice(first, last + 1)
    xs, zs = x[inner], z[inner]
    holes = np.isnan(zs)
    if holes.any():
        zs = zs.copy()
        zs[holes] = np.interp(xs[holes], xs[~holes], zs[~holes])
    return Profile(xs, zs), GapReport(tuple(gaps), float(max_gap_m))


# -- CSV --------------------------------------------------------------------------------------
_MISSING = {"", "nan", "na", "null"}


def _number(text: str, what: str, line: int, path: Path, allow_missing: bool) -> float:
    t = text.strip()
    if t.lower() in _MISSING:
        if allow_missing:
            return math.nan
        raise InputError(f"{path}: line {line}: {what} is missing")
    try:
        v = float(t)
    except ValueError:
        raise InputError(f"{path}: line {line}: {what} {t!r} is not a number") from None
    if math.isnan(v) and not allow_missing:
        raise InputError(f"{path}: line {line}: {what} is missing")
    if math.isinf(v):
        raise InputError(f"{path}: line {line}: {what} {t!r} is not finite")
    return v


def read_profile_csv(
    path: str | Path, *, max_gap_m: float = DEFAULT_MAX_GAP_M
) -> tuple[Profile, GapReport]:
    """Read a profile from a CSV file ``x_m,level_m`` (header optional).

    Parameters
    ----------
    path : str or Path
        CSV file: positions in m, rail-top levels in m positive up; ``nan`` or an empty level
        marks a missing sample.
    max_gap_m : float
        Longest interior gap interpolated, m (see :func:`fill_gaps`).

    Returns
    -------
    (Profile, GapReport)

    Raises
    ------
    InputError
        Unreadable file, a row that is not two numbers, a missing or non-finite position,
        positions unsorted or duplicated, or a gap longer than ``max_gap_m``; the message
        names the line.
    """
    p = Path(path)
    text = read_text_limited(p, what="profile", max_bytes=MAX_DATA_FILE_BYTES)
    xs: list[float] = []
    zs: list[float] = []
    lines: list[int] = []
    header_seen = False
    for number, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if not xs and not header_seen and [c.lower() for c in cells] == ["x_m", "level_m"]:
            header_seen = True
            continue
        if len(cells) != 2:
            raise InputError(
                f"{p}: line {number}: expected 2 columns x_m,level_m, got {len(cells)}"
            )
        x = _number(cells[0], "position", number, p, allow_missing=False)
        z = _number(cells[1], "level", number, p, allow_missing=True)
        if xs and x <= xs[-1]:
            what = "duplicates" if x == xs[-1] else "is smaller than"
            raise InputError(
                f"{p}: line {number}: position {x:g} m {what} the previous one "
                f"({xs[-1]:g} m, line {lines[-1]}); positions must be strictly increasing"
            )
        xs.append(x)
        zs.append(z)
        lines.append(number)
    if len(xs) < 2:
        raise InputError(f"{p}: needs at least 2 samples, got {len(xs)}")
    try:
        profile, report = fill_gaps(np.array(xs), np.array(zs), max_gap_m=max_gap_m, lines=lines)
    except InputError as exc:
        raise InputError(f"{p}: {exc}") from None
    peak = float(np.max(np.abs(profile.level_m)))
    if peak > LEVEL_WARN_M:
        warn_implausible(
            f"profile {p}: levels up to {peak:g} m (above {LEVEL_WARN_M:g} m): were they written "
            "in mm? levels are in m"
        )
    return profile, report


def write_profile_csv(path: str | Path, profile: Profile, *, header: bool = True) -> None:
    """Write ``profile`` as CSV ``x_m,level_m`` (m; level positive up), full precision.

    Parameters
    ----------
    path : str or Path
        Output file (parent directories are created).
    profile : Profile
        The profile to write.
    header : bool
        Write the ``x_m,level_m`` header line.
    """
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        with p.open("w") as fh:
            if header:
                fh.write("x_m,level_m\n")
            for x, z in zip(profile.x_m.tolist(), profile.level_m.tolist()):
                fh.write(f"{x!r},{z!r}\n")
    except OSError as exc:
        raise InputError(f"cannot write profile {p}: {exc.strerror or exc}") from None
