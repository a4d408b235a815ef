"""Writers of the export: segments.csv, exceptions.csv, maintenance.csv, segments.geojson.

CSV: UTF-8, comma separated, a header row of the column names (units in the names: ``_km``
to six decimals = the millimetre, ``_mm`` to four decimals, ``load_cycles`` whole cycles,
``length_m`` to the millimetre), an empty cell where a value does not exist.  GeoJSON: an
RFC 7946 FeatureCollection in WGS84 lon/lat (nine decimals), a LineString per segment row
(its covered chainage on the alignment) and a Point per exception (at its peak), with the
rows' printed values as properties.

:func:`write_files` writes every file to a temporary name in the output directory and renames
them only when all are complete: an error leaves nothing half written.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from ..core.errors import InputError
from .conditions import EXCEPTION_COLUMNS, MAINTENANCE_COLUMNS, SEGMENT_COLUMNS
from .geodesy import Alignment

__all__ = ["exceptions_csv", "format_value", "geojson", "maintenance_csv", "segments_csv", "write_files",
           "write_segments_csv"]


def format_value(column: str, value: Any) -> str:
    """The printed form of a column's value ('' for none)."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if column.endswith("_km") or column.startswith("km_") or "_km_" in column:
        return f"{round(float(value), 6) + 0.0:.6f}"
    if column.endswith("_mm"):
        return f"{round(float(value), 4) + 0.0:.4f}"
    if column == "length_m":
        return f"{float(value):.3f}"
    if column.startswith("cycles_") or column == "load_cycles":
        return f"{float(value):.0f}"
    if column == "p_il_by":
        return f"{float(value):.3f}"
    return str(value)


def _csv(rows: Iterable[Mapping[str, Any]], columns: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([format_value(c, r.get(c)) for c in columns])
    return buf.getvalue()


def segments_csv(rows: Iterable[Mapping[str, Any]], extra: Sequence[str] = ()) -> str:
    """Text of segments.csv (columns :data:`~track_twin.assets.conditions.SEGMENT_COLUMNS`, then
    the ``extra`` columns a producer adds at the end, e.g. the line run's deterministic
    cycles to the limits)."""
    return _csv(rows, [*SEGMENT_COLUMNS, *extra])


def exceptions_csv(rows: Iterable[Mapping[str, Any]]) -> str:
    """Text of exceptions.csv (columns :data:`~track_twin.assets.conditions.EXCEPTION_COLUMNS`)."""
    return _csv(rows, EXCEPTION_COLUMNS)


def maintenance_csv(rows: Iterable[Mapping[str, Any]]) -> str:
    """Text of maintenance.csv (columns :data:`~track_twin.assets.conditions.MAINTENANCE_COLUMNS`)."""
    return _csv(rows, MAINTENANCE_COLUMNS)


def write_segments_csv(rows: Iterable[Mapping[str, Any]], path: str | Path, extra: Sequence[str] = ()) -> Path:
    """Write a segment condition table to ``path`` (complete or not at all).

    Parameters
    ----------
    rows
        Mappings keyed by the columns of :data:`~track_twin.assets.conditions.SEGMENT_COLUMNS`,
        values in the columns' units (km, mm; ``None`` for an empty cell), e.g. the rows of
        :func:`~track_twin.assets.conditions.from_prediction`.
    path
        The CSV file; its directory must exist.
    extra
        Further columns after the standard ones (their values in the rows).
    """
    p = Path(path)
    write_files(p.parent, {p.name: segments_csv(rows, extra)})
    return p


def _props(row: Mapping[str, Any], columns: list[str]) -> dict[str, Any]:
    out = {}
    for c in columns:
        v = row.get(c)
        if v is None or isinstance(v, str):
            out[c] = v
        else:
            out[c] = float(format_value(c, v))
    return out


def geojson(rows: list[Mapping[str, Any]], exceptions: list[Mapping[str, Any]], alignment: Alignment) -> dict:
    """RFC 7946 FeatureCollection of the segment rows (LineStrings) and exceptions (Points).

    Raises
    ------
    InputError
        A row or exception off the alignment.
    """
    feats = []
    for r in rows:
        a, b = r["covered_km_from"] * 1e3, r["covered_km_to"] * 1e3
        if not alignment.covers(a, b):
            raise InputError(f"segment km {a / 1e3:.3f}-{b / 1e3:.3f} is off the alignment")
        coords = [[round(lon, 9), round(lat, 9)] for lon, lat in alignment.line_between(a, b)]
        feats.append({"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords},
                      "properties": {"kind": "segment", **_props(r, SEGMENT_COLUMNS)}})
    for e in exceptions:
        lon, lat = alignment.point_at(e["peak_km"] * 1e3)
        feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [round(lon, 9), round(lat, 9)]},
                      "properties": {"kind": "exception", **_props(e, EXCEPTION_COLUMNS)}})
    return {"type": "FeatureCollection", "features": feats}


def write_files(out_dir: str | Path, files: Mapping[str, str]) -> list[Path]:
    """Write ``files`` (name -> UTF-8 text) into ``out_dir``, all or nothing.

    Each is written to a temporary name in ``out_dir`` and flushed; only when every one is
    complete are they renamed to their names (a rename within a directory is atomic).  On an
    error the temporary files are removed and the error raised as :class:`InputError`.
    """
    d = Path(out_dir)
    tmps: list[tuple[str, Path]] = []
    try:
        d.mkdir(parents=True, exist_ok=True)
        for name, text in files.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".part", dir=d)
            tmps.append((name, Path(tmp)))
            with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
        done = []
        for name, tmp in tmps:
            os.replace(tmp, d / name)
            done.append(d / name)
        return done
    except OSError as exc:
        for _, tmp in tmps:
            try:
                tmp.unlink()
            except OSError:
                pass
        raise InputError(f"{d}: cannot write: {exc.strerror or exc}") from None


def geojson_text(collection: Mapping[str, Any]) -> str:
    """JSON text of a FeatureCollection (no NaN)."""
    return json.dumps(collection, indent=1, allow_nan=False) + "\n"
