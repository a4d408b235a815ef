"""Import a delimited text export of a track-geometry survey into the project's survey CSV.

Inspection cars and trolleys export their runs as text tables in many layouts: any encoding,
comma / semicolon / tab / blank-separated, one or more header lines in the operator's
language, chainage in km or metres or split into a km and a metre column, levels in mm or m,
positive up or down, in ascending or descending chainage.  A small YAML *format file* says
which layout a file has (see ``config/survey_format.example.yaml`` and ``docs/field.md``);
:func:`import_survey` reads the file with it into a :class:`~track_twin.field.survey.Survey`.

Format file keys
----------------
``encoding``
    Python codec of the file (``utf-8``, ``gbk``, ``latin-1``, ``cp1252``, ...); default utf-8.
``delimiter``
    One character (``","``, ``";"``, ``"\\t"``, ``"|"``) or ``whitespace`` (runs of blanks
    and tabs); default ``","``.
``header_rows``
    Number of lines before the first data row (skipped); default 0.
``names_row``
    1-based line number, among the header lines, holding the column names; needed when a
    column is named rather than indexed.
``comment``
    Lines starting with this string are skipped anywhere (default: none).
``chainage``
    ``{m: COLUMN}``, ``{km: COLUMN}`` or ``{km: COLUMN, m: COLUMN}`` (chainage = 1000·km + m).
``levels``
    ``{left: COLUMN, right: COLUMN}``; either may be left out (that rail was not measured).
``level_unit``
    ``mm`` or ``m``.  ``level_sign``: ``up`` (positive up, the project's convention) or ``down``.
``missing``
    Cell texts that mean "no sample" besides the empty cell and ``nan`` (e.g. ``["-", "9999"]``).
``step_m``
    Nominal sampling step, m; default: the median spacing of the file.
``max_gap_m``
    Longest chainage jump filled with missing (NaN) samples, m; default 1.0.
``metadata``
    ``{line_id, track_id, date, source}``; each may be overridden on the command line.

A COLUMN is a 0-based index or a header name (exact text of the ``names_row`` cell, stripped).

What is checked, never repaired silently
----------------------------------------
* Descending chainage is sorted ascending (and said so); a chainage that turns back part-way
  is an error naming the line.
* A repeated chainage is an error naming both lines.
* A jump of more than 1.5 steps means rows are missing: up to ``max_gap_m`` the missing rows
  are written as NaN samples and listed with their line numbers; a longer jump is an error.
  (NaN samples are *missing*: the EN 13848 processing interpolates short runs of them and
  refuses long ones, so no level is ever invented over a long stretch.)
* A level beyond ±0.1 m is implausible for longitudinal level (it is almost surely mm read as
  m): an error naming the first such line and how many there are.
* A cell that is not a number, a row with too few cells, a column named in the format that is
  not in the header: errors naming the line and the column.
"""

from __future__ import annotations

import codecs
import datetime as dt
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..core.errors import ConfigError, InputError
from .survey import Survey

__all__ = ["FORMAT_KEYS", "ImportReport", "SurveyFormat", "import_survey", "parse_format"]

#: Largest absolute longitudinal level accepted, m: D1 limits are a few mm, IAL about 2 cm;
#: 0.1 m of level is 100 mm, so larger values mean a unit error (mm read as m).
PLAUSIBLE_LEVEL_M = 0.1

#: A chainage jump above this multiple of the step means that rows are missing.
_GAP_STEPS = 1.5

FORMAT_KEYS = (
    "encoding", "delimiter", "header_rows", "names_row", "comment", "chainage", "levels",
    "level_unit", "level_sign", "missing", "step_m", "max_gap_m", "metadata",
)
_META = ("line_id", "track_id", "date", "source")
_DECIMAL_COMMA = re.compile(r"[-+]?\d*,\d+")
_MISSING = {"", "nan", "na", "n/a", "null", "none"}



@dataclass(frozen=True)
class SurveyFormat:
    """A validated survey format file (see the module docstring for every key)."""

    encoding: str = "utf-8"
    delimiter: str = ","
    header_rows: int = 0
    names_row: int | None = None
    comment: str | None = None
    chainage: tuple[tuple[str, Any], ...] = ()
    levels: tuple[tuple[str, Any], ...] = ()
    level_unit: str = "m"
    level_sign: str = "up"
    missing: tuple[str, ...] = ()
    step_m: float | None = None
    max_gap_m: float = 1.0
    metadata: tuple[tuple[str, str], ...] = ()

    @property
    def level_factor(self) -> float:
        """File level → m, positive up."""
        return (1e-3 if self.level_unit == "mm" else 1.0) * (-1.0 if self.level_sign == "down" else 1.0)


def _column(value: Any, what: str) -> int | str:
    if isinstance(value, bool) or value is None:
        raise ConfigError(f"survey format `{what}` must be a 0-based column index or a header name, got {value!r}")
    if isinstance(value, int):
        if value < 0:
            raise ConfigError(f"survey format `{what}` must be a 0-based column index >= 0, got {value}")
        return value
    if isinstance(value, str) and value.strip():
        return value.strip()
    raise ConfigError(f"survey format `{what}` must be a 0-based column index or a header name, got {value!r}")


def _mapping(value: Any, what: str, allowed: tuple[str, ...]) -> dict:
    if not isinstance(value, Mapping):
        raise ConfigError(f"survey format `{what}` must be a mapping ({', '.join(allowed)}), got {value!r}")
    unknown = [str(k) for k in value if k not in allowed]
    if unknown:
        raise ConfigError(f"survey format `{what}` has unknown key(s) {', '.join(unknown)} (known: {', '.join(allowed)})")
    return dict(value)


def _int(value: Any, what: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo:
        raise ConfigError(f"survey format `{what}` must be an integer >= {lo}, got {value!r}")
    return value


def _positive(value: Any, what: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ConfigError(f"survey format `{what}` must be a number > 0 {unit}, got {value!r}")
    return float(value)


def parse_format(data: Any, name: str = "survey format") -> SurveyFormat:
    """Validate a format mapping (already parsed from YAML) into a :class:`SurveyFormat`.

    Raises
    ------
    ConfigError
        An unknown key, a missing ``chainage``, an unknown codec, a bad delimiter, unit or
        sign, or a named column without ``names_row`` — naming the key.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{name}: must be a mapping of keys ({', '.join(FORMAT_KEYS)})")
    unknown = [str(k) for k in data if k not in FORMAT_KEYS]
    if unknown:
        raise ConfigError(f"{name}: unknown key(s) {', '.join(unknown)} (known: {', '.join(FORMAT_KEYS)})")
    out: dict[str, Any] = {}
    enc = data.get("encoding", "utf-8")
    try:
        codecs.lookup(str(enc))
    except LookupError:
        raise ConfigError(f"{name}: `encoding` {enc!r} is not a Python codec (e.g. utf-8, gbk, latin-1)") from None
    out["encoding"] = str(enc)
    delim = data.get("delimiter", ",")
    if not isinstance(delim, str) or not (delim == "whitespace" or len(delim) == 1):
        raise ConfigError(f"{name}: `delimiter` must be one character or `whitespace`, got {delim!r}")
    if delim != "whitespace" and (delim.isalnum() or delim in ".-+"):
        raise ConfigError(f"{name}: `delimiter` {delim!r} would split numbers")
    out["delimiter"] = delim
    out["header_rows"] = _int(data.get("header_rows", 0), "header_rows", 0)
    if data.get("names_row") is not None:
        nr = _int(data["names_row"], "names_row", 1)
        if nr > out["header_rows"]:
            raise ConfigError(f"{name}: `names_row` ({nr}) must be one of the {out['header_rows']} header line(s)")
        out["names_row"] = nr
    if data.get("comment") is not None:
        if not isinstance(data["comment"], str) or not data["comment"]:
            raise ConfigError(f"{name}: `comment` must be a non-empty string, got {data['comment']!r}")
        out["comment"] = data["comment"]
    if "chainage" not in data:
        raise ConfigError(f"{name}: `chainage` is required ({{m: COLUMN}}, {{km: COLUMN}} or {{km: COLUMN, m: COLUMN}})")
    ch = _mapping(data["chainage"], "chainage", ("km", "m"))
    if not ch:
        raise ConfigError(f"{name}: `chainage` needs `m`, `km` or both")
    out["chainage"] = tuple((k, _column(v, f"chainage.{k}")) for k, v in sorted(ch.items()))
    lv = _mapping(data.get("levels", {}), "levels", ("left", "right"))
    if not lv:
        raise ConfigError(f"{name}: `levels` needs `left`, `right` or both")
    out["levels"] = tuple((k, _column(v, f"levels.{k}")) for k, v in sorted(lv.items()))
    unit = data.get("level_unit", "m")
    if unit not in ("mm", "m"):
        raise ConfigError(f"{name}: `level_unit` must be mm or m, got {unit!r}")
    out["level_unit"] = unit
    sign = data.get("level_sign", "up")
    if sign not in ("up", "down"):
        raise ConfigError(f"{name}: `level_sign` must be up or down, got {sign!r}")
    out["level_sign"] = sign
    miss = data.get("missing", [])
    if isinstance(miss, (str, int, float)):
        miss = [miss]
    if not isinstance(miss, (list, tuple)):
        raise ConfigError(f"{name}: `missing` must be a list of cell texts, got {miss!r}")
    out["missing"] = tuple(str(m).strip() for m in miss)
    if data.get("step_m") is not None:
        out["step_m"] = _positive(data["step_m"], "step_m", "m")
    if "max_gap_m" in data:
        g = data["max_gap_m"]
        if isinstance(g, bool) or not isinstance(g, (int, float)) or not (math.isfinite(g) and g >= 0):
            raise ConfigError(f"{name}: `max_gap_m` must be a number >= 0 m, got {g!r}")
        out["max_gap_m"] = float(g)
    meta = _mapping(data.get("metadata", {}) or {}, "metadata", _META)
    for k, v in meta.items():
        if k == "date":
            if isinstance(v, dt.date):
                v = v.isoformat()
            try:
                dt.date.fromisoformat(str(v))
            except ValueError:
                raise ConfigError(f"{name}: `metadata.date` {v!r} is not an ISO date (YYYY-MM-DD)") from None
    out["metadata"] = tuple((k, str(v.isoformat() if isinstance(v, dt.date) else v)) for k, v in sorted(meta.items()))
    named = [c for _, c in out["chainage"] + out["levels"] if isinstance(c, str)]
    if named and "names_row" not in out:
        raise ConfigError(f"{name}: column {named[0]!r} is named, so `names_row` (the header line with the names) is needed")
    return SurveyFormat(**out)


@dataclass
class ImportReport:
    """What :func:`import_survey` did, in words and numbers (for the CLI and ``--json``)."""

    file: str
    rows: int = 0
    sorted_descending: bool = False
    missing_samples: dict[str, int] = field(default_factory=dict)
    filled_gaps: list[dict] = field(default_factory=list)

    def lines(self) -> list[str]:
        out = []
        if self.sorted_descending:
            out.append("chainage was descending in the file: sorted ascending")
        for r, n in self.missing_samples.items():
            if n:
                out.append(f"{r} rail: {n} missing sample(s) (empty or NaN cells, and missing rows)")
        for g in self.filled_gaps:
            out.append(
                f"rows missing between lines {min(g['line_before'], g['line_after'])} and "
                f"{max(g['line_before'], g['line_after'])}: chainage jumps "
                f"{g['jump_m']:g} m at km {g['from_m'] / 1000:.4f}; {g['n_inserted']} sample(s) written as NaN"
            )
        return out

    def to_dict(self) -> dict:
        return {
            "file": self.file,
            "rows": self.rows,
            "sorted_descending": self.sorted_descending,
            "missing_samples": dict(self.missing_samples),
            "filled_gaps": list(self.filled_gaps),
        }


def _split(line: str, delim: str) -> list[str]:
    cells = line.split() if delim == "whitespace" else line.split(delim)
    return [c.strip().strip('"').strip() for c in cells]


def _resolve(col, names: list[str] | None, what: str, where: str) -> int:
    if isinstance(col, int):
        return col
    assert names is not None  # parse_format requires names_row for named columns
    if col not in names:
        shown = ", ".join(repr(n) for n in names[:12])
        raise InputError(f"{where}: column {col!r} ({what}) is not in the header (columns: {shown})")
    return names.index(col)


def import_survey(
    path: str | Path,
    fmt: SurveyFormat,
    *,
    metadata: Mapping[str, str | None] | None = None,
) -> tuple[Survey, ImportReport]:
    """Read a delimited text export into a :class:`Survey` (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The export file.
    fmt : SurveyFormat
        Its layout (:func:`parse_format`; from a file: :func:`track_twin.scenario.survey_format.load_format`).
    metadata : mapping, optional
        ``line_id``, ``track_id``, ``date`` (ISO), ``source`` overriding the format file's;
        ``None`` values are ignored.  ``source`` defaults to the file name.

    Returns
    -------
    (Survey, ImportReport)

    Raises
    ------
    InputError
        Unreadable or undecodable file, a missing column, a cell that is not a number, a
        repeated or back-turning chainage, a jump longer than ``max_gap_m``, or an implausible
        level — naming the line.
    """
    p = Path(path)
    where = str(p)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read {where}: {e.strerror}") from None
    try:
        text = raw.decode(fmt.encoding)
    except UnicodeDecodeError as e:
        raise InputError(f"{where}: not {fmt.encoding} text (byte {e.start}); set `encoding` in the format file") from None
    if text.startswith("\ufeff"):
        text = text[1:]
    lines = text.splitlines()
    if len(lines) < fmt.header_rows:
        raise InputError(f"{where}: {len(lines)} line(s), fewer than header_rows = {fmt.header_rows}")
    names = None
    if fmt.names_row is not None:
        names = _split(lines[fmt.names_row - 1], fmt.delimiter)
    where_h = f"{where}:{fmt.names_row}" if fmt.names_row else where
    ch_cols = {k: _resolve(c, names, f"chainage {k}", where_h) for k, c in fmt.chainage}
    lv_cols = {k: _resolve(c, names, f"{k} level", where_h) for k, c in fmt.levels}
    need = max(list(ch_cols.values()) + list(lv_cols.values())) + 1
    missing_tokens = _MISSING | {m.lower() for m in fmt.missing}
    chain: list[float] = []
    levels: dict[str, list[float]] = {k: [] for k in lv_cols}
    line_no: list[int] = []
    for ln in range(fmt.header_rows + 1, len(lines) + 1):
        s = lines[ln - 1]
        if not s.strip() or (fmt.comment and s.lstrip().startswith(fmt.comment)):
            continue
        cells = _split(s, fmt.delimiter)  # not stripped first: a trailing empty cell is a cell
        if len(cells) < need:
            raise InputError(f"{where}:{ln}: {len(cells)} cell(s), the format needs column {need - 1} (0-based)")

        def num(i: int, what: str, allow_missing: bool) -> float:
            t = cells[i]
            if t.lower() in missing_tokens:
                if allow_missing:
                    return math.nan
                raise InputError(f"{where}:{ln}: {what} (column {i}) is missing")
            try:
                # a decimal comma (European exports) when the comma is not the delimiter
                v = float(t.replace(",", ".") if _DECIMAL_COMMA.fullmatch(t) else t)
            except ValueError:
                raise InputError(f"{where}:{ln}: {what} (column {i}) {t!r} is not a number") from None
            if math.isinf(v) or (math.isnan(v) and not allow_missing):
                raise InputError(f"{where}:{ln}: {what} (column {i}) {t!r} is not finite")
            return v

        c = 0.0
        if "km" in ch_cols:
            c += 1000.0 * num(ch_cols["km"], "chainage km", False)
        if "m" in ch_cols:
            c += num(ch_cols["m"], "chainage m", False)
        chain.append(c)
        for k, i in lv_cols.items():
            levels[k].append(num(i, f"{k} level", True))
        line_no.append(ln)
    if len(chain) < 2:
        raise InputError(f"{where}: {len(chain)} data row(s); a survey needs at least 2")
    c = np.array(chain)
    lno = np.array(line_no)
    lv = {k: np.array(v) * fmt.level_factor for k, v in levels.items()}
    report = ImportReport(file=where, rows=int(c.size))
    d = np.diff(c)
    if c[-1] < c[0]:
        report.sorted_descending = True
        c, lno = c[::-1].copy(), lno[::-1].copy()
        lv = {k: v[::-1].copy() for k, v in lv.items()}
        d = np.diff(c)
    rep = np.flatnonzero(d == 0.0)
    if rep.size:
        i = rep[0]
        raise InputError(f"{where}:{lno[i + 1]}: chainage {c[i]:.3f} m repeats line {lno[i]}")
    back = np.flatnonzero(d < 0.0)
    if back.size:
        i = back[0]
        raise InputError(
            f"{where}:{lno[i + 1]}: chainage {c[i + 1]:.3f} m turns back from {c[i]:.3f} m "
            f"(line {lno[i]}); the file must be in one direction"
        )
    for k, v in lv.items():
        bad = np.flatnonzero(np.abs(v) > PLAUSIBLE_LEVEL_M)
        if bad.size:
            i = bad[0]
            raise InputError(
                f"{where}:{lno[i]}: {k} level {v[i]:g} m is beyond ±{PLAUSIBLE_LEVEL_M:g} m ({bad.size} such "
                f"row(s)); is level_unit ({fmt.level_unit}) right?"
            )
    step = fmt.step_m if fmt.step_m is not None else float(np.median(d))
    jumps = np.flatnonzero(d > _GAP_STEPS * step)
    pieces_c, pieces_l = [c[:1]], {k: [v[:1]] for k, v in lv.items()}
    prev = 0
    for i in jumps:
        if d[i] > fmt.max_gap_m * (1 + 1e-9):
            raise InputError(
                f"{where}:{lno[i + 1]}: chainage jumps {d[i]:g} m from {c[i]:.3f} m (line {lno[i]}) to "
                f"{c[i + 1]:.3f} m: rows missing over more than max_gap_m = {fmt.max_gap_m:g} m"
            )
        pieces_c.append(c[prev + 1:i + 1])
        for k, v in lv.items():
            pieces_l[k].append(v[prev + 1:i + 1])
        n_ins = int(round(d[i] / step)) - 1
        if n_ins > 0:
            pieces_c.append(c[i] + d[i] * np.arange(1, n_ins + 1) / (n_ins + 1))
            for k in lv:
                pieces_l[k].append(np.full(n_ins, np.nan))
        report.filled_gaps.append({"line_before": int(lno[i]), "line_after": int(lno[i + 1]), "from_m": float(c[i]),
                                   "to_m": float(c[i + 1]), "jump_m": float(d[i]), "n_inserted": max(n_ins, 0)})
        prev = i
    pieces_c.append(c[prev + 1:])
    for k, v in lv.items():
        pieces_l[k].append(v[prev + 1:])
    c = np.concatenate(pieces_c)
    lv = {k: np.concatenate(v) for k, v in pieces_l.items()}
    report.missing_samples = {k: int(np.isnan(v).sum()) for k, v in lv.items()}
    meta = dict(fmt.metadata)
    meta.setdefault("source", p.name)
    for k, v in (metadata or {}).items():
        if v is not None:
            meta[k] = str(v)
    date = None
    if meta.get("date"):
        try:
            date = dt.date.fromisoformat(meta["date"])
        except ValueError:
            raise InputError(f"date {meta['date']!r} is not an ISO date (YYYY-MM-DD)") from None
    survey = Survey(c, lv.get("left"), lv.get("right"), date=date, line_id=meta.get("line_id", ""),
                    track_id=meta.get("track_id", ""), step_m=step, source=meta.get("source", ""))
    return survey, report
