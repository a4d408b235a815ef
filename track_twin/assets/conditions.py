"""Segment conditions, isolated defects and the maintenance proposal of a prediction.

A ``prediction.json`` (``track-twin predict`` / ``run``) holds, for every iteration, the
load cycles and the rail level on the model's grid (``records[i].level_m`` on ``grid_x_m``).
Each level is put on the line's chainage (:mod:`track_twin.assets.section`), in ascending
chainage whatever the section's direction — so the same track described chainage up or down
gives the same numbers at the same km — and judged by EN 13848 (:func:`track_twin.core.en13848.evaluate`)
on segments of ``quality.segment_length`` (200 m) aligned on the line's chainage (km 12.200 -
12.400, ...), the limits for the line speed.

Per segment and date: SD of D1 and of D2, D1 max and its km, the class (``ok`` below AL,
``alert`` AL reached or SD alert reached, ``intervention`` IL, ``immediate_action`` IAL: the
EN 13848-5 alert / intervention / immediate action limits).  The forecast columns (cycles and
dates to AL and IL at 5/50/95 %, probability of IL by a date) need a forecast with bands: a
prediction has none, so they stay empty.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..core.en13848 import CLASSES, Limits, QualityConfig, evaluate, limits_for, severity_of
from ..core.errors import InputError
from ..core.profile import Profile
from .section import SectionConfig, chainage_m

__all__ = ["ExportData", "LIMIT_NAMES", "SEGMENT_COLUMNS", "EXCEPTION_COLUMNS", "MAINTENANCE_COLUMNS",
           "LevelRecord", "MAX_GAP_M", "config_hash", "from_forecast", "from_levels", "from_prediction", "load_result",
           "maintenance_extents", "read_result", "recommend"]

#: The EN 13848-5 limit a class means.
LIMIT_NAMES = {"alert": "AL", "intervention": "IL", "immediate_action": "IAL"}

_FORECAST = [f"{q}_to_{lim}_p{p}" for lim in ("al", "il") for q in ("cycles", "date") for p in (5, 50, 95)]
#: Columns of segments.csv, in order.
SEGMENT_COLUMNS = (
    ["line_id", "track_id", "km_from", "km_to", "covered_km_from", "covered_km_to", "source", "date",
     "load_cycles", "sd_d1_mm", "sd_d2_mm", "d1_max_mm", "d1_max_km", "quality_class"]
    + _FORECAST + ["p_il_by", "by_date", "action", "twin_version", "config_hash", "source_id"]
)
#: Columns of exceptions.csv, in order.
EXCEPTION_COLUMNS = ["line_id", "track_id", "parameter", "km_start", "km_end", "peak_mm", "peak_km", "length_m",
                     "limit_class", "source", "date", "load_cycles", "source_id"]
#: Columns of maintenance.csv, in order.
MAINTENANCE_COLUMNS = ["line_id", "track_id", "km_from", "km_to", "date", "action", "reason"]


@dataclass
class ExportData:
    """What an export writes: rows keyed by their column, values in the columns' units (km, mm);
    ``section_from_m``/``section_to_m`` the chainage the section covers, m."""

    section: SectionConfig
    rows: list[dict[str, Any]] = field(default_factory=list)
    exceptions: list[dict[str, Any]] = field(default_factory=list)
    section_from_m: float = math.inf
    section_to_m: float = -math.inf
    #: a forecast's section-wide values (the IFC project's ``TrackTwin_Forecast``), or None
    forecast: dict[str, Any] | None = None

    def extend(self, other: "ExportData") -> None:
        self.rows += other.rows
        self.exceptions += other.exceptions
        self.section_from_m = min(self.section_from_m, other.section_from_m)
        self.section_to_m = max(self.section_to_m, other.section_to_m)
        if other.forecast is not None:
            if self.forecast is not None:
                raise InputError("more than one forecast among the results: export one forecast at a time")
            self.forecast = other.forecast


#: The file a result directory holds, per kind.
RESULT_FILES = {"prediction": "prediction.json", "forecast": "forecast.json", "replay": "replay.json"}


def read_result(path: str | Path) -> tuple[str, dict]:
    """Read a result (a JSON file, or a directory holding one of :data:`RESULT_FILES`) and say
    what it is: ``("prediction" | "forecast" | "replay", data)``.

    Raises
    ------
    InputError
        Not readable, not JSON, none of the three, or a prediction without rail levels.
    """
    p = Path(path)
    if p.is_dir():
        found = [p / n for n in RESULT_FILES.values() if (p / n).is_file()]
        if len(found) != 1:
            raise InputError(f"{p}: a directory with {'none' if not found else 'more than one'} of "
                             f"{', '.join(RESULT_FILES.values())}: name the file")
        p = found[0]
    data = _read_json(p)
    if "blocks" in data and "surveys" in data:
        return "replay", data
    if isinstance(data.get("segments"), list) and "horizon" in data and "reach" in data:
        return "forecast", data
    return "prediction", load_result(p, data)


def _read_json(p: Path) -> dict:
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not JSON ({exc.msg} at line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise InputError(f"{p}: not a result (a JSON object is expected)")
    return data


def load_result(path: str | Path, data: dict | None = None) -> dict:
    """Read a result JSON and check it is a prediction with rail levels.

    Raises
    ------
    InputError
        Not readable, not JSON, not a prediction (a replay report is named as such), or
        written without the rail levels (nothing to judge).
    """
    p = Path(path)
    if data is None:
        data = _read_json(p)
    if "blocks" in data and "surveys" in data:
        raise InputError(f"{p}: a replay report, not a prediction (export it with read_result)")
    if not isinstance(data.get("records"), list) or not isinstance(data.get("grid_x_m"), list):
        raise InputError(f"{p}: not a prediction.json of predict or run (no records and grid_x_m)")
    if not data["records"] or any(not isinstance(r, dict) or not isinstance(r.get("level_m"), list)
                                   for r in data["records"]):
        raise InputError(f"{p}: the prediction has no quality data (no rail level per iteration: "
                         f"written without levels)")
    return data


def config_hash(*mappings: Any) -> str:
    """First 12 hex digits of the SHA-256 of the canonical JSON of ``mappings`` (provenance)."""
    text = json.dumps(mappings, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def recommend(quality_class: str, il_date_p5: str | None = None, by_date: str | None = None) -> str:
    """Recommended action of a segment.

    ``intervene`` at IL or IAL; at AL ``plan tamping by DATE`` when a forecast gives the date
    IL is reached with 5 % probability, ``monitor`` otherwise; below AL ``none``, or
    ``monitor`` when the forecast's 5 % date to IL falls on or before ``by_date``.
    """
    if quality_class not in CLASSES:
        raise InputError(f"unknown quality class {quality_class!r}")
    if quality_class in ("intervention", "immediate_action"):
        return "intervene"
    if quality_class == "alert":
        return f"plan tamping by {il_date_p5}" if il_date_p5 else "monitor"
    if il_date_p5 and by_date and il_date_p5 <= by_date:
        return "monitor"
    return "none"


def _date_of(cycles: float, rate: float | None, start: str | None) -> str | None:
    if rate is None or start is None:
        return None
    return (dt.date.fromisoformat(start) + dt.timedelta(days=cycles / rate)).isoformat()


def _line_speed(result: Mapping[str, Any], speed_kmh: float | None) -> float:
    if speed_kmh is not None:
        return float(speed_kmh)
    speeds = [c.get("speed_kmh") for c in (result.get("config") or {}).get("traffic", []) if isinstance(c, dict)]
    speeds = [float(v) for v in speeds if isinstance(v, (int, float))]
    if not speeds:
        raise InputError("the prediction names no traffic speed: give the line speed")
    return max(speeds)


def from_prediction(
    result: Mapping[str, Any], section: SectionConfig, quality: QualityConfig | None = None, *,
    speed_kmh: float | None = None, provenance: Mapping[str, str] | None = None,
    by_date: str | None = None,
) -> ExportData:
    """Segment rows and isolated defects of every iteration of a prediction (see module docstring).

    Parameters
    ----------
    result : the parsed prediction.json (:func:`load_result`)
    section : line, track, chainage and direction of the model's x
    quality : EN 13848 settings (bands, segment length, limits); the defaults otherwise
    speed_kmh : line speed selecting the limits, km/h (default: the fastest traffic component)
    provenance : ``twin_version``, ``config_hash``, ``source_id`` copied into every row
    by_date : the date the probability of IL is asked for (ISO), copied into ``by_date``

    Raises
    ------
    InputError
        No line or track identity, a level that does not match the grid, or limits that differ
        from the ones the prediction was run with (another config).
    """
    if section.line_id is None or section.track_id is None:
        raise InputError("the config's `section` must name line_id and track_id to export")
    q = quality or QualityConfig()
    speed = _line_speed(result, speed_kmh)
    limits = limits_for(speed, q)
    for c in result.get("limit_crossings") or []:
        want = {"alert": limits.al_m, "intervention": limits.il_m}.get(c.get("level"))
        if want is not None and isinstance(c.get("limit_m"), (int, float)) and abs(c["limit_m"] - want) > 1e-9:
            raise InputError(f"the prediction was judged with {c['level']} limit {c['limit_m'] * 1e3:g} mm, this "
                             f"config gives {want * 1e3:g} mm at {speed:g} km/h: export with the config it was run with")
    x = np.asarray(result["grid_x_m"], dtype=float)
    ch = chainage_m(section, x)
    order = np.argsort(ch)
    ch = ch[order]
    cfg = result.get("config") or {}
    rate, start = cfg.get("traffic_rate"), cfg.get("start_date")
    prov = dict(provenance or {})
    out = ExportData(section, section_from_m=float(ch[0]), section_to_m=float(ch[-1]))
    for i, rec in enumerate(result["records"]):
        level = np.asarray(rec["level_m"], dtype=float)
        if level.shape != x.shape:
            raise InputError(f"record {i}: {level.size} levels on a grid of {x.size} points")
        cycles = float(rec.get("load_cycles", 0.0))
        _judge(out, ch, level[order], q, speed, limits, source="predicted", date=_date_of(cycles, rate, start),
               cycles=cycles, provenance=prov, by_date=by_date)
    return out


def _judge(out: ExportData, ch: np.ndarray, level: np.ndarray, q: QualityConfig, speed: float, limits: Limits, *,
           source: str, date: str | None, cycles: float, provenance: Mapping[str, str], by_date: str | None) -> None:
    """Judge one level (m, on ascending chainage ``ch``, m) and append its segment rows and defects."""
    section, prov = out.section, provenance
    rep = evaluate(Profile(ch, level), q, speed, segment_origin_m=0.0)
    seg_len = q.segment_length
    idx = np.floor(rep.x_m / seg_len + 1e-9).astype(int)
    for s, s2 in zip(rep.segments, rep.segments_d2):
        k = int(round(s.start_m / seg_len))
        sel = idx == k
        xs, d1 = rep.x_m[sel], np.abs(rep.d1_m[sel])
        j = int(np.argmax(d1))
        cls = severity_of(float(d1[j]), limits)
        if cls == "ok" and s.sd_m >= limits.sd_alert_m * (1 - 1e-9):
            cls = "alert"
        out.rows.append({
            "line_id": section.line_id, "track_id": section.track_id,
            "km_from": s.start_m / 1e3, "km_to": s.end_m / 1e3,
            "covered_km_from": float(max(s.start_m, ch[0])) / 1e3, "covered_km_to": float(min(s.end_m, ch[-1])) / 1e3,
            "source": source, "date": date, "load_cycles": cycles,
            "sd_d1_mm": s.sd_m * 1e3, "sd_d2_mm": s2.sd_m * 1e3, "d1_max_mm": float(d1[j]) * 1e3,
            "d1_max_km": float(xs[j]) / 1e3,
            "quality_class": cls, **{c: None for c in _FORECAST}, "p_il_by": None, "by_date": by_date,
            "action": recommend(cls, None, by_date),
            "twin_version": prov.get("twin_version"), "config_hash": prov.get("config_hash"),
            "source_id": prov.get("source_id"),
        })
    for d in rep.defects:
        out.exceptions.append({
            "line_id": section.line_id, "track_id": section.track_id, "parameter": "D1",
            "km_start": d.start_m / 1e3, "km_end": d.end_m / 1e3, "peak_mm": d.peak_m * 1e3, "peak_km": d.peak_x_m / 1e3,
            "length_m": d.length_m, "limit_class": LIMIT_NAMES[d.severity], "source": source,
            "date": date, "load_cycles": cycles, "source_id": prov.get("source_id"),
        })


@dataclass(frozen=True)
class LevelRecord:
    """One rail level on the line's chainage to judge (a survey, or a prediction at a survey date).

    ``chainage_m`` ascending and evenly spaced, m; ``level_m`` m, positive up, NaN where missing;
    ``source`` ``measured`` or ``predicted``; ``date`` ISO; ``cycles`` load cycles at that date;
    ``source_id`` the bag and survey it comes from."""

    source: str
    date: str | None
    cycles: float
    chainage_m: np.ndarray
    level_m: np.ndarray
    source_id: str


#: Longest run of missing samples interpolated in a level before judging it, m (the replay's
#: comparison interpolates the same; a longer gap would invent geometry).
MAX_GAP_M = 4.0


def from_levels(
    records: list[LevelRecord], section: SectionConfig, quality: QualityConfig | None = None, *,
    speed_kmh: float, provenance: Mapping[str, str] | None = None, by_date: str | None = None,
) -> ExportData:
    """Segment rows and isolated defects of levels already on the line's chainage (a replay's
    measured surveys and its predictions at the survey dates), judged as :func:`from_prediction`
    judges a prediction's; each row's ``source_id`` is its record's.

    Raises
    ------
    InputError
        No line or track identity, no record, a level off its chainage, or a gap of missing
        samples longer than :data:`MAX_GAP_M`.
    """
    if section.line_id is None or section.track_id is None:
        raise InputError("the config's `section` must name line_id and track_id to export")
    if not records:
        raise InputError("no level to judge")
    q = quality or QualityConfig()
    limits = limits_for(float(speed_kmh), q)
    out = ExportData(section)
    for rec in records:
        ch = np.asarray(rec.chainage_m, dtype=float)
        z = np.asarray(rec.level_m, dtype=float)
        if ch.shape != z.shape or ch.size < 2 or np.any(np.diff(ch) <= 0):
            raise InputError(f"{rec.source_id}: its level is not on an ascending chainage")
        bad = ~np.isfinite(z)
        if bad.all():
            raise InputError(f"{rec.source_id}: no level measured")
        if bad.any():
            # runs of missing samples: interpolate the short ones, refuse a long one
            edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
            for a, b in zip(edges[::2], edges[1::2]):
                span = ch[min(b, ch.size - 1)] - ch[max(a - 1, 0)]
                if span > MAX_GAP_M:
                    raise InputError(f"{rec.source_id}: {span:.2f} m of missing level from chainage {ch[a]:.3f} m "
                                     f"(more than {MAX_GAP_M:g} m)")
            z = np.interp(ch, ch[~bad], z[~bad])
        out.section_from_m = min(out.section_from_m, float(ch[0]))
        out.section_to_m = max(out.section_to_m, float(ch[-1]))
        _judge(out, ch, z, q, float(speed_kmh), limits, source=rec.source, date=rec.date, cycles=float(rec.cycles),
               provenance={**dict(provenance or {}), "source_id": rec.source_id}, by_date=by_date)
    return out


def maintenance_extents(data: ExportData) -> list[dict[str, Any]]:
    """Adjacent segments that need work, merged into work extents (chainage in km).

    The latest assessment of each segment counts (the row with most load cycles); segments
    whose action is ``intervene`` or ``plan tamping by DATE`` and that touch (one's covered
    end is the next one's covered start, within 1 mm) with the same action are one extent.
    ``date`` is the assessment date for ``intervene``, the planned date otherwise.
    """
    latest: dict[tuple, dict] = {}
    for r in data.rows:
        key = (r["line_id"], r["track_id"], round(r["km_from"], 6))
        if key not in latest or r["load_cycles"] >= latest[key]["load_cycles"]:
            latest[key] = r
    need = sorted((r for r in latest.values() if r["action"] == "intervene" or r["action"].startswith("plan tamping")),
                  key=lambda r: (r["line_id"], r["track_id"], r["covered_km_from"]))
    out: list[dict[str, Any]] = []
    for r in need:
        kind = "intervene" if r["action"] == "intervene" else "plan tamping"
        date = r["date"] if kind == "intervene" else r["action"].removeprefix("plan tamping by ")
        reason = (f"{r['quality_class']}: D1 max {r['d1_max_mm']:.2f} mm at km {r['d1_max_km']:.3f}, "
                  f"SD {r['sd_d1_mm']:.2f} mm")
        prev = out[-1] if out else None
        if (prev and prev["line_id"] == r["line_id"] and prev["track_id"] == r["track_id"]
                and prev["action"] == kind and abs(prev["km_to"] - r["covered_km_from"]) < 1e-6):
            prev["km_to"] = r["covered_km_to"]
            prev["date"] = min(d for d in (prev["date"], date) if d) if (prev["date"] or date) else None
            prev["reason"] += "; " + reason
            continue
        out.append({"line_id": r["line_id"], "track_id": r["track_id"], "km_from": r["covered_km_from"],
                    "km_to": r["covered_km_to"], "date": date, "action": kind, "reason": reason})
    return out


_Q = (("p05", "p5"), ("median", "p50"), ("p95", "p95"))


def _num(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"the forecast's {what} is not a number: {v!r}")
    return float(v)


def from_forecast(
    fc: Mapping[str, Any], section: SectionConfig, *, provenance: Mapping[str, str] | None = None,
    by_date: str | None = None,
) -> ExportData:
    """Segment rows (``source`` = ``forecast``) of a ``forecast.json`` of ``track-twin forecast``.

    One row per segment, at the last survey (``date``, ``load_cycles`` since the first survey):
    SD of D1 (median now), D1 max (median over the draws of the segment's max |D1| now) and
    where the posterior-mean |D1| is largest, the class they give with the forecast's limits,
    and the forecast's cycles and dates at which the segment's D1 max reaches AL and IL at
    5/50/95 %. ``p_il_by`` is the share of the forecast's draws that reach IL in the segment by
    ``by_date`` (default: the forecast's own ``by_date``; there it equals its ``p_reach_il_by_date``);
    the action follows (:func:`recommend`). SD of D2 is empty: the forecast models the D1 band.
    Positions: the forecast's chainage is the surveys', i.e. the line's.

    Raises
    ------
    InputError
        No line or track identity, a forecast without the per-segment limit dates (written by an
        older twin: re-run ``track-twin forecast``), a ``by_date`` not after the last survey, or
        a malformed value.
    """
    if section.line_id is None or section.track_id is None:
        raise InputError("the config's `section` must name line_id and track_id to export")
    try:
        sec, lim = fc["section"], fc["limits"]
        last, nk, cpd = sec["last_survey"], _num(sec["cycles_at_last_survey"], "cycles_at_last_survey"), \
            _num(sec["cycles_per_day"], "cycles_per_day")
        origin, length = _num(sec["origin_chainage_m"], "origin"), _num(sec["length_m"], "length")
        segs = fc["segments"]
        fc_by = fc.get("by_date")
    except (KeyError, TypeError):
        raise InputError("not a forecast.json of track-twin forecast (no section, limits or segments)") from None
    if not segs or any("reach" not in s or "il_reach_cycles" not in s or "d1_max_now_m" not in s for s in segs):
        raise InputError("the forecast has no per-segment limit dates (written by an older twin): "
                         "re-run track-twin forecast")
    last_d = dt.date.fromisoformat(last)
    by = by_date or fc_by
    if by is not None and dt.date.fromisoformat(by) <= last_d:
        raise InputError(f"--by {by} is not after the forecast's last survey ({last})")
    t_by = None if by is None else nk + (dt.date.fromisoformat(by) - last_d).days * cpd
    limits = Limits(speed_kmh=float(lim.get("line_speed_kmh") or 0.0), al_m=_num(lim["al_m"], "AL"),
                    il_m=_num(lim["il_m"], "IL"), ial_m=_num(lim["ial_m"], "IAL"),
                    sd_alert_m=_num(lim["sd_alert_m"], "SD alert limit"), row=str(lim.get("limit_row")),
                    above_table=False, position=0.0, source="forecast.json")
    prov = dict(provenance or {})
    out = ExportData(section, section_from_m=origin, section_to_m=origin + length)
    for s in segs:
        a, b = _num(s["start_chainage_m"], "segment start"), _num(s["end_chainage_m"], "segment end")
        sd_now = _num(s["sd_m"]["median"][0], "SD")
        d1_now = _num(s["d1_max_now_m"]["median"], "D1 max")
        cls = severity_of(d1_now, limits)
        if cls == "ok" and sd_now >= limits.sd_alert_m * (1 - 1e-9):
            cls = "alert"
        row = {"line_id": section.line_id, "track_id": section.track_id, "km_from": a / 1e3, "km_to": b / 1e3,
               "covered_km_from": max(a, origin) / 1e3, "covered_km_to": min(b, origin + length) / 1e3,
               "source": "forecast", "date": last, "load_cycles": nk, "sd_d1_mm": sd_now * 1e3, "sd_d2_mm": None,
               "d1_max_mm": d1_now * 1e3, "d1_max_km": _num(s["d1_max_now_chainage_m"], "D1 max chainage") / 1e3}
        for lim_name in ("al", "il"):
            r = s["reach"][lim_name]
            for key, p in _Q:
                row[f"cycles_to_{lim_name}_{p}"] = r["cycles"][key]
                row[f"date_to_{lim_name}_{p}"] = r["date"][key]
        p_il = None
        if by is not None:
            draws = s["il_reach_cycles"]
            p_il = sum(1 for c in draws if c is not None and c <= t_by) / len(draws)
        row.update({"quality_class": cls, "p_il_by": p_il, "by_date": by,
                    "action": recommend(cls, row["date_to_il_p5"], by),
                    "twin_version": prov.get("twin_version"), "config_hash": prov.get("config_hash"),
                    "source_id": prov.get("source_id")})
        out.rows.append(row)
    reach = fc["reach"]
    out.forecast = {"last_survey": last, "cycles_at_last_survey": nk, "cycles_per_day": cpd, "by_date": by,
                    "n_draws": fc.get("n_draws"), "converged": fc.get("converged")}
    for lim_name in ("al", "il", "ial"):
        r = reach[f"d1_max_{lim_name}"]
        for key, p in _Q:
            out.forecast[f"cycles_to_{lim_name}_{p}"] = r["cycles"][key]
            out.forecast[f"date_to_{lim_name}_{p}"] = r["date"][key]
    return out
