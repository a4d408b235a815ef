"""A track-geometry survey on the line's chainage, and the project's survey CSV.

A :class:`Survey` is one run of an inspection car or trolley over a stretch of line: the
longitudinal level of the left and right rail sampled along the chainage, with the survey's date,
the line and track it was taken on and its nominal sampling step.

Units and signs
---------------
* ``chainage_m``: position along the line, metres (km × 1000), strictly **ascending** —
  an export in descending chainage is sorted when it is imported.
* ``left_m``, ``right_m``: longitudinal level of each rail, metres, **positive up**;
  ``NaN`` marks a missing sample.  A rail that the survey did not measure is ``None``.
* ``step_m``: the survey's nominal sampling step, metres.

Survey CSV
----------
UTF-8 text; metadata lines ``# key: value`` first (``format: track_twin-survey/1`` and
``line_id``, ``track_id``, ``date`` (ISO 8601), ``step_m``, ``source``), then a header line
``chainage_m,left_m,right_m`` (a rail that was not measured is left out) and one row per
sample; a missing level is written ``nan``::

    # format: track_twin-survey/1
    # line_id: LAV-MAD-SEV
    # track_id: 1
    # date: 2026-03-02
    # step_m: 0.25
    # source: inspection car run 2026-03-02 08:14
    chainage_m,left_m,right_m
    98000.000,0.0012310,0.0009870
    98000.250,nan,0.0010020
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np

from ..core.errors import InputError
from ..core.profile import DEFAULT_MAX_GAP_M, GapReport, Profile, fill_gaps
from .text_csv import data_lines, read_data_text

__all__ = ["FORMAT_TAG", "RAILS", "Survey", "read_survey_csv", "write_survey_csv"]

#: The value of the ``format`` metadata line of a survey CSV.
FORMAT_TAG = "track_twin-survey/1"
#: Which level a 2D quantity is taken from: one rail, or the mean of both.
RAILS = ("left", "right", "mean")

_META_KEYS = ("format", "line_id", "track_id", "date", "step_m", "source")


def _level_array(values, n: int, what: str) -> np.ndarray | None:
    if values is None:
        return None
    try:
        a = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"survey {what} levels must be numbers") from None
    if a.shape != (n,):
        raise InputError(f"survey {what} levels have shape {a.shape}, expected ({n},) like chainage_m")
    bad = np.flatnonzero(np.isinf(a))
    if bad.size:
        raise InputError(f"survey {what} level at index {bad[0]} is infinite")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Survey:
    """One survey of longitudinal level on the line's chainage.

    Parameters
    ----------
    chainage_m : array_like, shape (n,)
        Chainage of each sample, m; finite, strictly ascending, ``n >= 2``.
    left_m, right_m : array_like, shape (n,), or None
        Level of the left / right rail, m, positive up; NaN where missing; ``None`` when that
        rail was not measured (at least one must be given).
    date : datetime.date, optional
        Day of the survey.
    line_id, track_id : str
        Identifiers of the line and of the track on it.
    step_m : float, optional
        Nominal sampling step, m; default: the median spacing of ``chainage_m``.
    source : str
        Free-text identification of the run (car, file, time), kept as provenance.

    Raises
    ------
    InputError
        Shapes differ, fewer than two samples, non-finite or non-ascending chainage (the message
        names the first offending index), no rail given, or a non-positive step.
    """

    chainage_m: np.ndarray
    left_m: np.ndarray | None = None
    right_m: np.ndarray | None = None
    date: dt.date | None = None
    line_id: str = ""
    track_id: str = ""
    step_m: float = field(default=math.nan)
    source: str = ""

    def __post_init__(self) -> None:
        try:
            c = np.array(self.chainage_m, dtype=float)
        except (TypeError, ValueError):
            raise InputError("survey chainage must be numbers") from None
        if c.ndim != 1 or c.size < 2:
            raise InputError(f"a survey needs a 1-D chainage of at least 2 samples, got shape {c.shape}")
        bad = np.flatnonzero(~np.isfinite(c))
        if bad.size:
            raise InputError(f"survey chainage at index {bad[0]} is not finite")
        steps = np.diff(c)
        bad = np.flatnonzero(steps <= 0.0)
        if bad.size:
            i = bad[0] + 1
            what = "repeated" if steps[bad[0]] == 0.0 else "not ascending"
            raise InputError(f"survey chainage at index {i} ({c[i]:.3f} m) is {what}")
        c.setflags(write=False)
        left = _level_array(self.left_m, c.size, "left")
        right = _level_array(self.right_m, c.size, "right")
        if left is None and right is None:
            raise InputError("a survey needs the level of at least one rail (left_m or right_m)")
        step = float(np.median(steps)) if math.isnan(self.step_m) else float(self.step_m)
        if not (step > 0.0 and math.isfinite(step)):
            raise InputError(f"survey step_m must be > 0 m, got {self.step_m!r}")
        if self.date is not None and not isinstance(self.date, dt.date):
            raise InputError(f"survey date must be a date, got {self.date!r}")
        object.__setattr__(self, "chainage_m", c)
        object.__setattr__(self, "left_m", left)
        object.__setattr__(self, "right_m", right)
        object.__setattr__(self, "step_m", step)
        object.__setattr__(self, "line_id", str(self.line_id))
        object.__setattr__(self, "track_id", str(self.track_id))
        object.__setattr__(self, "source", str(self.source))

    # -- geometry -------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.chainage_m.size)

    @property
    def start_m(self) -> float:
        """First chainage, m."""
        return float(self.chainage_m[0])

    @property
    def end_m(self) -> float:
        """Last chainage, m."""
        return float(self.chainage_m[-1])

    @property
    def rails(self) -> tuple[str, ...]:
        """The rails this survey measured (``"left"``, ``"right"``)."""
        return tuple(r for r, a in (("left", self.left_m), ("right", self.right_m)) if a is not None)

    def level(self, rail: str = "mean") -> np.ndarray:
        """Level of ``rail`` (``left``, ``right`` or ``mean`` of the two), m, positive up.

        ``mean`` of a survey with one rail is that rail; where one rail of two is missing the
        mean is missing (NaN) too, so a gap is never hidden by the other rail.
        """
        if rail not in RAILS:
            raise InputError(f"rail must be one of {', '.join(RAILS)}, got {rail!r}")
        if rail == "mean":
            present = [a for a in (self.left_m, self.right_m) if a is not None]
            return present[0].copy() if len(present) == 1 else 0.5 * (present[0] + present[1])
        a = self.left_m if rail == "left" else self.right_m
        if a is None:
            raise InputError(f"the survey has no {rail} rail level (it measured: {', '.join(self.rails)})")
        return a.copy()

    def window(self, from_m: float, to_m: float) -> "Survey":
        """The samples with ``from_m <= chainage <= to_m`` (m), metadata kept.

        Raises :class:`InputError` when the window is not inside the survey or holds fewer than
        two samples.
        """
        if not (math.isfinite(from_m) and math.isfinite(to_m) and to_m > from_m):
            raise InputError(f"a survey window needs from < to (m), got {from_m!r} to {to_m!r}")
        tol = 1e-6 * max(1.0, abs(to_m))
        if from_m < self.start_m - tol or to_m > self.end_m + tol:
            raise InputError(
                f"window km {from_m / 1000:.3f}–{to_m / 1000:.3f} is not inside the survey "
                f"(km {self.start_m / 1000:.3f}–{self.end_m / 1000:.3f})"
            )
        keep = (self.chainage_m >= from_m - tol) & (self.chainage_m <= to_m + tol)
        if int(keep.sum()) < 2:
            raise InputError(f"window km {from_m / 1000:.3f}–{to_m / 1000:.3f} holds fewer than 2 samples")
        return Survey(
            self.chainage_m[keep],
            None if self.left_m is None else self.left_m[keep],
            None if self.right_m is None else self.right_m[keep],
            date=self.date, line_id=self.line_id, track_id=self.track_id, step_m=self.step_m,
            source=self.source,
        )

    def to_profile(
        self, rail: str = "mean", *, origin_m: float | None = None, max_gap_m: float = DEFAULT_MAX_GAP_M
    ) -> tuple[Profile, GapReport]:
        """The level of ``rail`` as a model :class:`Profile`, x = chainage − ``origin_m``.

        ``origin_m`` defaults to the survey's first chainage (x starts at 0).  Gaps up to
        ``max_gap_m`` are interpolated and reported; longer ones are refused (see
        :func:`track_twin.core.profile.fill_gaps`).
        """
        origin = self.start_m if origin_m is None else float(origin_m)
        return fill_gaps(self.chainage_m - origin, self.level(rail), max_gap_m=max_gap_m)

    def shifted(self, offset_m: float) -> "Survey":
        """The same survey with ``offset_m`` added to every chainage (a registration result)."""
        if not math.isfinite(offset_m):
            raise InputError(f"a chainage offset must be finite, got {offset_m!r}")
        return Survey(self.chainage_m + offset_m, self.left_m, self.right_m, date=self.date,
                      line_id=self.line_id, track_id=self.track_id, step_m=self.step_m, source=self.source)

    def metadata(self) -> dict[str, str]:
        """The survey's metadata as the CSV header writes it (strings)."""
        return {
            "format": FORMAT_TAG,
            "line_id": self.line_id,
            "track_id": self.track_id,
            "date": "" if self.date is None else self.date.isoformat(),
            "step_m": repr(self.step_m),
            "source": self.source,
        }


def write_survey_csv(target: str | Path | IO[str], survey: Survey) -> None:
    """Write ``survey`` as a survey CSV (see the module docstring) to a path or text stream."""
    own = isinstance(target, (str, Path))
    f = open(target, "w", encoding="utf-8", newline="") if own else target
    try:
        for k, v in survey.metadata().items():
            f.write(f"# {k}: {' '.join(str(v).split())}\n")
        cols = [("chainage_m", survey.chainage_m)]
        cols += [(f"{r}_m", survey.left_m if r == "left" else survey.right_m) for r in survey.rails]
        f.write(",".join(name for name, _ in cols) + "\n")
        data = np.column_stack([a for _, a in cols])
        for row in data:
            f.write(f"{row[0]:.4f}," + ",".join("nan" if math.isnan(v) else f"{v:.7f}" for v in row[1:]) + "\n")
    finally:
        if own:
            f.close()


def _meta_value(key: str, text: str, path: str, line: int):
    if key == "date":
        if not text:
            return None
        try:
            return dt.date.fromisoformat(text)
        except ValueError:
            raise InputError(f"{path}:{line}: date {text!r} is not an ISO date (YYYY-MM-DD)") from None
    if key == "step_m":
        try:
            return float(text)
        except ValueError:
            raise InputError(f"{path}:{line}: step_m {text!r} is not a number") from None
    return text


def read_survey_csv(path: str | Path) -> Survey:
    """Read a survey CSV written by :func:`write_survey_csv` (or by ``track-twin survey import``).

    Raises
    ------
    InputError
        Not a survey CSV (missing or other ``format``), not UTF-8, an unknown column, a row
        that is not numbers, or chainage not ascending — each naming the file and line.
    """
    try:
        name, text = read_data_text(path, "survey")
    except InputError as e:
        if "not UTF-8" in str(e):  # an export in its own encoding: the importer reads it
            raise InputError(f"{e}; import other encodings with 'track-twin survey import'") from None
        raise
    meta_lines: dict[str, tuple[str, int]] = {}
    header: list[str] | None = None
    rows: list[list[float]] = []
    for ln, line in data_lines(text, meta_lines):
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header = cells
            allowed = {"chainage_m", "left_m", "right_m"}
            unknown = [c for c in header if c not in allowed]
            if unknown or header[:1] != ["chainage_m"] or len(set(header)) != len(header) or len(header) < 2:
                raise InputError(f"{name}:{ln}: survey header must be chainage_m then left_m and/or right_m, got {line[:80]!r}")
            continue
        if len(cells) != len(header):
            raise InputError(f"{name}:{ln}: expected {len(header)} values, got {len(cells)}")
        try:
            rows.append([float(c) if c else math.nan for c in cells])
        except ValueError:
            raise InputError(f"{name}:{ln}: not a number in {line[:80]!r}") from None
        if math.isnan(rows[-1][0]):
            raise InputError(f"{name}:{ln}: chainage is missing")
    meta = {k: _meta_value(k, v, name, ln) for k, (v, ln) in meta_lines.items() if k in _META_KEYS}
    if meta.get("format") != FORMAT_TAG:
        raise InputError(f"{name}: not a survey CSV (no '# format: {FORMAT_TAG}' line)")
    if header is None or len(rows) < 2:
        raise InputError(f"{name}: a survey needs a header and at least 2 rows")
    data = np.array(rows)
    cols = {h: data[:, i] for i, h in enumerate(header)}
    try:
        return Survey(
            cols["chainage_m"], cols.get("left_m"), cols.get("right_m"), date=meta.get("date"),
            line_id=meta.get("line_id", ""), track_id=meta.get("track_id", ""),
            step_m=meta.get("step_m") or math.nan, source=meta.get("source", ""),
        )
    except InputError as e:
        raise InputError(f"{name}: {e}") from None
