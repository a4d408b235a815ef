"""``track-twin export``: results' conditions on the line's chainage, for asset management.

Reads one or more results — ``prediction.json`` (of ``predict`` or ``run``), a replay's report
(``replay.json`` and its ``bag/``), a ``forecast.json`` — and the config's ``section`` (line,
track, chainage of x = 0, direction, optional alignment) and ``quality``, and writes
into DIR ``segments.csv`` (one row per 200 m segment and date), ``exceptions.csv`` (isolated
defects), ``maintenance.csv`` (work extents), with an alignment ``segments.geojson`` and, with
ifcopenshell installed, ``section.ifc`` (IFC 4.3).
Every file is written to a temporary name and renamed when all are complete.
"""

from __future__ import annotations

import argparse
import datetime as dt
from pathlib import Path

import numpy as np

from ... import __version__

from ...assets.conditions import (MAX_GAP_M, LevelRecord, config_hash, from_forecast, from_levels, from_prediction,
                                  maintenance_extents, read_result)
from ...assets.geodesy import Alignment
from ...assets.ifc import ifc_text, require_ifcopenshell
from ...assets.writers import exceptions_csv, geojson, geojson_text, maintenance_csv, segments_csv, write_files
from ...core.errors import InputError
from ..api import add_config, check_output_dir, config_of, section, speed_kmh

HELP = ("export a prediction's, replay's or forecast's segment conditions, defects and work extents on the "
        "line's chainage (CSV, GeoJSON, IFC 4.3)")
DESCRIPTION = __doc__.split("\n\n")[0]


def _iso_date(text: str) -> str:
    try:
        return dt.date.fromisoformat(text).isoformat()
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an ISO date YYYY-MM-DD: {text!r}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("results", nargs="+", metavar="RESULT",
                        help="prediction.json of predict or run, forecast.json of forecast, replay.json of replay "
                             "(or their directory)")
    parser.add_argument("--to", choices=("csv", "geojson", "ifc", "all"), default="all",
                        help="csv: the three tables; geojson: segments.geojson; ifc: section.ifc (IFC 4.3, needs "
                             "ifcopenshell); all: every one that can be written (GeoJSON when the config has an "
                             "alignment, IFC when ifcopenshell is installed)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (created)")
    parser.add_argument("--by", "--by-date", dest="by", type=_iso_date, metavar="DATE",
                        help="date of the probability of reaching IL (p_il_by: needs a forecast, empty otherwise; "
                             "default the forecast's own --by)")
    parser.add_argument("--speed-kmh", type=speed_kmh(), metavar="V",
                        help="line speed selecting the limits (default: the prediction's fastest traffic)")
    parser.add_argument("--source-id", metavar="ID",
                        help="bag or survey id in the provenance (default: the result's directory name)")
    add_config(parser)


def replay_records(path: Path, report: dict, sec, source_id: str | None = None):
    """The levels of a replay (``replay.json`` of ``track-twin replay`` and its ``bag/``): each
    measured survey (``/field/survey``, mean rail) registered as the replay registered it
    (``surveys[i].offset_m``) and the replay's predicted level at its date (``/replay/survey``),
    both on the grid of the replay's comparison; the load cycles at each date from the blocks.

    Returns the :class:`LevelRecord` list, the line speed (the fastest block's mean measured
    speed, km/h) and what identifies the replay for the provenance hash.
    """
    from ...bag.measured import read_measured_bag
    from ...bag.reader import BagReader

    report_file = path / "replay.json" if path.is_dir() else path
    bag = report_file.parent / "bag"
    if not bag.is_dir():
        raise InputError(f"{report_file}: no bag/ beside the replay report (the levels are in it)")
    if not report.get("complete", False):
        raise InputError(f"{report_file}: the replay did not complete (\"complete\": false): replay it again")
    measured_name = Path(str(report.get("measured_bag") or bag)).name
    prefix = source_id or measured_name
    surveys = read_measured_bag(bag, require=("/field/survey",)).surveys
    compared = {c["date"]: c for c in report.get("surveys") or []}
    blocks = report.get("blocks") or []
    if not blocks:
        raise InputError(f"{report_file}: the replay has no blocks of traffic")

    def cycles_at(date: str) -> float:
        # blocks start at the first train after a survey: the cycles before the first block on or after it
        after = [b["cycles_before"] for b in blocks if b["start"][:10] >= date]
        return float(min(after)) if after else float(report.get("cycles", blocks[-1]["cycles_before"] + blocks[-1]["cycles"]))

    with BagReader(bag) as r:
        if "/replay/survey" not in r.topics:
            raise InputError(f"{bag}: no /replay/survey (the replay's predicted levels)")
        predicted = {msg.date: (np.asarray(msg.chainage_m, dtype=float), np.asarray(msg.left_level_m, dtype=float))
                     for _, msg in r.decoded("/replay/survey")}
    records = []
    for k, s in enumerate(surveys, start=1):
        date = s.date.isoformat() if s.date else None
        if s.line_id and s.line_id != sec.line_id or s.track_id and s.track_id != sec.track_id:
            raise InputError(f"survey {k} is of line {s.line_id} track {s.track_id}; the config's section names line "
                             f"{sec.line_id} track {sec.track_id}")
        c = compared.get(date)
        if c is None or date not in predicted:
            raise InputError(f"{report_file}: survey {k} ({date}) has no comparison or prediction in the replay")
        # the replay's comparison grid: the registered survey (mean rail, gaps up to 4 m filled)
        # at its own step from the start of the window both cover, the prediction interpolated
        # on it; so the rows give back the replay's SD and D1 max
        w0, w1 = (float(v) for v in c["window_m"])
        shifted = s.shifted(float(c.get("offset_m") or 0.0))
        prof, _ = shifted.to_profile("mean", origin_m=w0, max_gap_m=MAX_GAP_M)
        x = np.arange(0.0, w1 - w0 + 1e-9, shifted.step_m)
        pc, pl = predicted[date]
        cycles = cycles_at(date)
        records.append(LevelRecord("measured", date, cycles, w0 + x, np.interp(x, prof.x_m, prof.level_m),
                                   f"{prefix}:survey {k}"))
        records.append(LevelRecord("predicted", date, cycles, w0 + x, np.interp(w0 + x, pc, pl),
                                   f"{prefix}:replay at survey {k}"))
    speed = max(float(b["speed_kmh"]) for b in blocks)
    return records, speed, {"model": report.get("model"), "assimilate": report.get("assimilate"),
                            "measured_bag": measured_name, "origin_m": report.get("origin_m")}


class Exporter:
    """An export checked against its config before any work (``track-twin export``, and ``track-twin
    run --export`` before the graph starts): the config's ``section`` and ``quality``, the
    alignment, and whether section.ifc can be written.

    Parameters
    ----------
    config : the scenario config (a mapping with ``section``)
    to : ``csv``, ``geojson``, ``ifc`` or ``all``

    Raises
    ------
    InputError
        No ``section``, ``geojson`` without an alignment, ``ifc`` without ifcopenshell.
    """

    def __init__(self, config, to: str = "all"):
        if "section" not in config:
            raise InputError("the config has no `section` (line_id, track_id, km_at_x0, direction): "
                             "give it with --config")
        self.to = to
        self.sec = section(config, "section")
        self.quality = section(config, "quality")
        self.want_geo = to in ("geojson", "all")
        self.want_ifc = to in ("ifc", "all")
        self.ifc_missing = None
        if self.want_ifc:
            try:
                require_ifcopenshell()
            except InputError as exc:
                if to == "ifc":
                    raise
                self.ifc_missing, self.want_ifc = str(exc), False
        self.written: list[Path] = []
        self.alignment = None
        if self.sec.alignment:
            self.alignment = Alignment(self.sec.alignment_lonlat, self.sec.alignment_start_km * 1e3)
        elif to == "geojson":
            raise InputError("segments.geojson needs `section.alignment` in the config")

    def write(self, results, out: Path, *, by: str | None = None, speed_kmh: float | None = None,
              source_id: str | None = None) -> list[str]:
        """Export ``results`` (paths) into ``out``, all files or none; the lines to print."""
        sec, quality, alignment = self.sec, self.quality, self.alignment
        data = None
        provs = []
        for path in results:
            kind, result = read_result(path)
            where = Path(path).resolve()
            prov = {"twin_version": __version__,
                    "source_id": source_id or (where if where.is_dir() else where.parent).name}
            if kind == "prediction":
                prov["config_hash"] = config_hash(result.get("config"), result.get("law"), sec.to_dict(),
                                                  quality.to_dict())
                part = from_prediction(result, sec, quality, speed_kmh=speed_kmh, provenance=prov, by_date=by)
            elif kind == "forecast":
                prov["config_hash"] = config_hash(result.get("section"), result.get("limits"), sec.to_dict())
                part = from_forecast(result, sec, provenance=prov, by_date=by)
            else:
                records, speed, replay_hash = replay_records(where, result, sec, source_id)
                prov["source_id"] = source_id or replay_hash["measured_bag"]
                prov["config_hash"] = config_hash(replay_hash, sec.to_dict(), quality.to_dict())
                part = from_levels(records, sec, quality, speed_kmh=speed_kmh or speed, provenance=prov, by_date=by)
            provs.append(prov)
            if data is None:
                data = part
            else:
                data.extend(part)
        # the file's provenance: every result's (rows carry their own)
        prov = {"twin_version": __version__,
                **{k: "; ".join(dict.fromkeys(p[k] for p in provs)) for k in ("config_hash", "source_id")}}
        if alignment is not None and not alignment.covers(data.section_from_m, data.section_to_m):
            raise InputError(f"the alignment covers km {alignment.start_m / 1e3:.3f}-{alignment.end_m / 1e3:.3f}, "
                             f"shorter than the section km {data.section_from_m / 1e3:.3f}-"
                             f"{data.section_to_m / 1e3:.3f}")
        files = {}
        if self.to in ("csv", "all"):
            files["segments.csv"] = segments_csv(data.rows)
            files["exceptions.csv"] = exceptions_csv(data.exceptions)
            files["maintenance.csv"] = maintenance_csv(maintenance_extents(data))
        if self.want_geo and alignment is not None:
            files["segments.geojson"] = geojson_text(geojson(data.rows, data.exceptions, alignment))
        if self.want_ifc:
            files["section.ifc"] = ifc_text(data, alignment, prov, data.forecast)
        written = self.written = write_files(out, files)
        lines = [f"exported {len(data.rows)} segment row(s), {len(data.exceptions)} exception(s) of line "
                 f"{sec.line_id} track {sec.track_id}, km {data.section_from_m / 1e3:.3f}-"
                 f"{data.section_to_m / 1e3:.3f}:"]
        lines += [f"  {p}" for p in written]
        if self.want_geo and alignment is None:
            lines.append("  (no segments.geojson: the config's section has no alignment)")
        if self.ifc_missing:
            lines.append(f"  (no {self.ifc_missing})")
        if not any(r["source"] == "forecast" for r in data.rows):
            lines.append("  forecast columns empty: no forecast among the results (a prediction has no forecast bands)")
        return lines


def run(args: argparse.Namespace) -> int:
    out = check_output_dir(args.out, flag="--out")
    exporter = Exporter(config_of(args), args.to)
    for line in exporter.write(args.results, out, by=args.by, speed_kmh=args.speed_kmh, source_id=args.source_id):
        print(line)
    return 0
