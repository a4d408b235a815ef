"""``track-twin export``: a prediction's condition on the line's chainage, for asset management.

Reads one or more ``prediction.json`` (of ``predict`` or ``run``) and the config's ``section``
(line, track, chainage of x = 0, direction, optional WGS84 alignment) and ``quality``, and writes
into DIR ``segments.csv`` (one row per 200 m segment and date), ``exceptions.csv`` (isolated
defects), ``maintenance.csv`` (work extents), with an alignment ``segments.geojson`` and, with
ifcopenshell installed, ``section.ifc`` (IFC 4.3).
Every file is written to a temporary name and renamed when all are complete.
"""

from __future__ import annotations

import argparse
import datetime as dt
from pathlib import Path

from ... import __version__
from ...assets.conditions import config_hash, from_forecast, from_prediction, maintenance_extents, read_result
from ...assets.geodesy import Alignment
from ...assets.ifc import ifc_text, require_ifcopenshell
from ...assets.writers import exceptions_csv, geojson, geojson_text, maintenance_csv, segments_csv, write_files
from ...core.errors import InputError
from ..api import add_config, check_output_dir, config_of, section, speed_kmh

HELP = "export a prediction's segment conditions, defects and work extents on the line's chainage (CSV, GeoJSON, IFC 4.3)"
DESCRIPTION = __doc__.split("\n\n")[0]


def _iso_date(text: str) -> str:
    try:
        return dt.date.fromisoformat(text).isoformat()
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an ISO date YYYY-MM-DD: {text!r}") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("results", nargs="+", metavar="RESULT",
                        help="prediction.json of predict or run, forecast.json of forecast (or their directory)")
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


def run(args: argparse.Namespace) -> int:
    out = check_output_dir(args.out, flag="--out")
    config = config_of(args)
    if "section" not in config:
        raise InputError("the config has no `section` (line_id, track_id, km_at_x0, direction): "
                         "give it with --config")
    sec = section(config, "section")
    quality = section(config, "quality")
    want_geo = args.to in ("geojson", "all")
    want_ifc = args.to in ("ifc", "all")
    ifc_missing = None
    if want_ifc:
        try:
            require_ifcopenshell()
        except InputError as exc:
            if args.to == "ifc":
                raise
            ifc_missing, want_ifc = str(exc), False
    alignment = None
    if sec.alignment:
        alignment = Alignment(sec.alignment, sec.alignment_start_km * 1e3)
    elif args.to == "geojson":
        raise InputError("segments.geojson needs `section.alignment` (WGS84 lon/lat) in the config")
    data = None
    for path in args.results:
        kind, result = read_result(path)
        where = Path(path).resolve()
        prov = {"twin_version": __version__, "source_id": args.source_id or (where if where.is_dir() else where.parent).name}
        if kind == "prediction":
            prov["config_hash"] = config_hash(result.get("config"), result.get("law"), sec.to_dict(), quality.to_dict())
            part = from_prediction(result, sec, quality, speed_kmh=args.speed_kmh, provenance=prov, by_date=args.by)
        elif kind == "forecast":
            prov["config_hash"] = config_hash(result.get("section"), result.get("limits"), sec.to_dict())
            part = from_forecast(result, sec, provenance=prov, by_date=args.by)
        else:
            raise InputError(f"{path}: a replay report has no rail level per segment to judge; export the prediction "
                             f"(prediction.json of predict or run) instead")
        if data is None:
            data = part
        else:
            data.extend(part)
    if alignment is not None and not alignment.covers(data.section_from_m, data.section_to_m):
        raise InputError(f"the alignment covers km {alignment.start_m / 1e3:.3f}-{alignment.end_m / 1e3:.3f}, "
                         f"shorter than the section km {data.section_from_m / 1e3:.3f}-{data.section_to_m / 1e3:.3f}")
    files = {}
    if args.to in ("csv", "all"):
        files["segments.csv"] = segments_csv(data.rows)
        files["exceptions.csv"] = exceptions_csv(data.exceptions)
        files["maintenance.csv"] = maintenance_csv(maintenance_extents(data))
    if want_geo and alignment is not None:
        files["segments.geojson"] = geojson_text(geojson(data.rows, data.exceptions, alignment))
    if want_ifc:
        files["section.ifc"] = ifc_text(data, alignment, prov, data.forecast)
    written = write_files(out, files)
    print(f"exported {len(data.rows)} segment row(s), {len(data.exceptions)} exception(s) of line {sec.line_id} "
          f"track {sec.track_id}, km {data.section_from_m / 1e3:.3f}-{data.section_to_m / 1e3:.3f}:")
    for p in written:
        print(f"  {p}")
    if want_geo and alignment is None:
        print("  (no segments.geojson: the config's section has no alignment)")
    if ifc_missing:
        print(f"  (no {ifc_missing})")
    if not any(r["source"] == "forecast" for r in data.rows):
        print("  forecast columns empty: no forecast among the results (a prediction has no forecast bands)")
    return 0
