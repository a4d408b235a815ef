"""IFC 4.3 (IfcRail) export of the segment conditions: ``section.ifc``, written with ifcopenshell.

ifcopenshell is an optional extra (``pip install '.[ifc]'``); it is imported only here and only
when a file is built, so the rest of the export works without it (:func:`require_ifcopenshell`
names the extra in one line).

What the file holds (schema ``IFC4X3_ADD2``, SI units, metres):

* ``IfcProject`` > ``IfcSite`` (with the alignment's first vertex as ``RefLatitude`` /
  ``RefLongitude`` when an alignment is known);
* one ``IfcAlignment`` (aggregated to the project): its horizontal layout is the config's
  alignment polyline — each edge a ``LINE`` segment of the edge's chord length (the chainage
  the export measures, :mod:`track_twin.assets.geodesy`), its bearing the chord's in the local
  east-north plane of the edge's first vertex, placed end to end from (0, 0) at the first
  vertex — or, without an alignment, one straight line along the chainage the section covers.
  Its stationing is ``IfcReferent`` (``STATION``) nested in the alignment: the start (distance
  along 0, ``Station`` = the start's chainage, ``HasIncreasingStation`` true: the line's
  chainage increases along the alignment whatever the model's direction) and one at every
  covered segment bound (``Station`` = that chainage, m).  ``IncomingStation`` belongs to a
  station equation (a jump in chainage); a section's chainage is continuous, so none is written;
* per 200 m segment the ballast bed as an ``IfcCourse`` (``BALLASTBED``) contained in the site
  and positioned (``IfcRelPositions``) by the referent at its covered start, with
  ``Pset_Condition`` (``AssessmentDate``, ``AssessmentCondition``, ``AssessmentDescription``,
  ``NextAssessmentDate`` where a forecast gives one), ``Pset_MaintenanceTriggerCondition`` and
  ``TrackTwin_SegmentCondition`` (every column of the segment's row of segments.csv, same name,
  its printed value);
* on the project ``TrackTwin_Provenance`` and, with a forecast, ``TrackTwin_Forecast``
  (:data:`FORECAST_PROPERTIES`).

The condition scale is the enumeration of ``Pset_MaintenanceTriggerCondition``
(``VERYHIGH`` … ``VERYLOW``): a segment below AL is ``HIGH``, at AL ``MODERATE``, at IL
``LOW``, at IAL ``VERYLOW`` (:data:`CONDITION_OF_CLASS`); the triggers say that tamping
restores ``HIGH`` (target), IL triggers maintenance (``LOW``) and IAL replacement-grade work
(``VERYLOW``).
"""

from __future__ import annotations

import math
import uuid
from typing import Any, Mapping, Sequence

import numpy as np

from ..core.errors import InputError
from .conditions import SEGMENT_COLUMNS, ExportData
from .geodesy import Alignment, ecef
from .writers import format_value

__all__ = ["CONDITION_OF_CLASS", "FORECAST_PROPERTIES", "IFC_MISSING", "IFC_SCHEMA", "assessed_rows",
           "ifc_text", "require_ifcopenshell"]

IFC_SCHEMA = "IFC4X3_ADD2"
#: The one line printed when ifcopenshell is not installed.
IFC_MISSING = "section.ifc needs ifcopenshell, which is not installed: pip install '.[ifc]'"

#: Pset_Condition.AssessmentCondition of each quality class (the scale of Pset_MaintenanceTriggerCondition).
CONDITION_OF_CLASS = {"ok": "HIGH", "alert": "MODERATE", "intervention": "LOW", "immediate_action": "VERYLOW"}
_TRIGGERS = {"ConditionTargetPerformance": "HIGH", "ConditionMaintenanceLevel": "LOW",
             "ConditionReplacementLevel": "VERYLOW"}

#: Properties of the project's ``TrackTwin_Forecast`` (name: meaning), from forecast.json.
FORECAST_PROPERTIES = {
    "last_survey": "date of the last survey the forecast starts from (ISO)",
    "cycles_at_last_survey": "load cycles (axle passages) at the last survey since the first",
    "cycles_per_day": "mean traffic of the calibrated period, cycles/day",
    "by_date": "date of the segments' probability of reaching IL (ISO)",
    "n_draws": "posterior draws of the forecast",
    "converged": "whether the calibration converged",
    **{f"{q}_to_{lim}_p{p}": (f"{'load cycles' if q == 'cycles' else 'date'} at which D1 max over the whole "
                               f"section reaches {lim.upper()}, {p} % quantile (empty: beyond the horizon)")
       for lim in ("al", "il", "ial") for q in ("cycles", "date") for p in (5, 50, 95)},
}


def require_ifcopenshell():
    """The ifcopenshell module, or :class:`InputError` naming the extra to install."""
    try:
        import ifcopenshell
        import ifcopenshell.api.aggregate  # noqa: F401  (the api modules this writer uses)
        import ifcopenshell.api.alignment  # noqa: F401
        import ifcopenshell.api.context  # noqa: F401
        import ifcopenshell.guid  # noqa: F401
        import ifcopenshell.api.project  # noqa: F401
        import ifcopenshell.api.pset  # noqa: F401
        import ifcopenshell.api.root  # noqa: F401
        import ifcopenshell.api.spatial  # noqa: F401
        import ifcopenshell.api.unit  # noqa: F401
    except ImportError:
        raise InputError(IFC_MISSING) from None
    return ifcopenshell


def assessed_rows(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per segment (line, track, km_from) the row its ballast bed's condition is taken from.

    The latest measured row if there is one (a survey is the ground truth), else the latest
    predicted, else the forecast row; the forecast columns are filled from the segment's
    forecast row when one exists. Sorted by chainage.
    """
    rank = {"measured": 0, "predicted": 1, "forecast": 2}
    best: dict[tuple, dict] = {}
    fc: dict[tuple, Mapping] = {}
    for r in rows:
        key = (r["line_id"], r["track_id"], round(r["km_from"], 6))
        if r["source"] == "forecast":
            fc[key] = r
        cur = best.get(key)
        order = (-rank.get(r["source"], 3), r.get("date") or "", r["load_cycles"])
        if cur is None or order > (-rank.get(cur["source"], 3), cur.get("date") or "", cur["load_cycles"]):
            best[key] = r
    out = []
    for key in sorted(best):
        r = dict(best[key])
        if key in fc:
            for c in SEGMENT_COLUMNS:
                if c.startswith(("cycles_to_", "date_to_")) or c in ("p_il_by", "by_date"):
                    r[c] = fc[key].get(c)
        out.append(r)
    return out


def _local_polyline(alignment: Alignment) -> list[tuple[float, float]]:
    """The alignment in a local east/north plane (m): each edge its chord length, its bearing the
    chord's in the tangent plane at its first vertex, vertices placed end to end from (0, 0)."""
    xyz = ecef([p[0] for p in alignment.lonlat], [p[1] for p in alignment.lonlat])
    pts = [(0.0, 0.0)]
    for i in range(len(xyz) - 1):
        lon, lat = (math.radians(v) for v in alignment.lonlat[i])
        east = np.array([-math.sin(lon), math.cos(lon), 0.0])
        north = np.array([-math.sin(lat) * math.cos(lon), -math.sin(lat) * math.sin(lon), math.cos(lat)])
        chord = xyz[i + 1] - xyz[i]
        bearing = math.atan2(float(chord @ north), float(chord @ east))
        length = float(np.linalg.norm(chord))
        x0, y0 = pts[-1]
        pts.append((x0 + length * math.cos(bearing), y0 + length * math.sin(bearing)))
    return pts


def _value(column: str, value: Any) -> Any:
    """A row's value as the CSV prints it (numbers as floats of the printed text)."""
    if value is None or isinstance(value, (str, bool)):
        return value
    return float(format_value(column, value))


def ifc_text(data: ExportData, alignment: Alignment | None, provenance: Mapping[str, Any],
             forecast: Mapping[str, Any] | None = None) -> str:
    """The STEP text of ``section.ifc`` (module docstring).

    Parameters
    ----------
    data : the export's rows (the segments' conditions)
    alignment : the config's alignment, or None for a straight one along the chainage
    provenance : ``twin_version``, ``config_hash``, ``source_id`` (the project's ``TrackTwin_Provenance``)
    forecast : the section-wide forecast values of :data:`FORECAST_PROPERTIES`, or None

    Raises
    ------
    InputError
        ifcopenshell missing, no segment rows, or a segment off the alignment.
    """
    ifcopenshell = require_ifcopenshell()
    api = ifcopenshell.api
    assessed = assessed_rows(data.rows)
    if not assessed:
        raise InputError("nothing to write in section.ifc: no segment rows")
    sec = data.section
    f = api.project.create_file(version=IFC_SCHEMA)
    project = api.root.create_entity(f, ifc_class="IfcProject", name=f"line {sec.line_id} track {sec.track_id}")
    api.unit.assign_unit(f)  # metre, square metre, ..., radian
    model = api.context.add_context(f, context_type="Model")
    api.context.add_context(f, context_type="Model", context_identifier="Axis", target_view="MODEL_VIEW",
                            parent=model)
    site = api.root.create_entity(f, ifc_class="IfcSite", name=f"line {sec.line_id}")
    api.aggregate.assign_object(f, relating_object=project, products=[site])

    if alignment is not None:
        pts = _local_polyline(alignment)
        start_m = alignment.start_m
        lon0, lat0 = alignment.lonlat[0]
        site.RefLatitude, site.RefLongitude = _dms(lat0), _dms(lon0)
        lo, hi = start_m, alignment.end_m
    else:
        start_m = data.section_from_m
        pts = [(0.0, 0.0), (data.section_to_m - data.section_from_m, 0.0)]
        lo, hi = data.section_from_m, data.section_to_m
    for r in assessed:
        if r["covered_km_from"] * 1e3 < lo - 1e-3 or r["covered_km_to"] * 1e3 > hi + 1e-3:
            raise InputError(f"segment km {r['covered_km_from']:.3f}-{r['covered_km_to']:.3f} is off the alignment")
    al = api.alignment.create_by_pi_method(f, f"line {sec.line_id} track {sec.track_id}", pts, [0.0] * (len(pts) - 2))
    first = api.alignment.add_stationing_referent(f, f"km {format_value('km_', start_m / 1e3)}", al, 0.0, start_m,
                                                  has_increasing_station=True)
    bounds = sorted({round(r[c] * 1e3, 3) for r in assessed for c in ("covered_km_from", "covered_km_to")})
    referent_at = {}
    for b in bounds:
        if abs(b - start_m) < 5e-4:
            referent_at[b] = first
            continue
        referent_at[b] = api.alignment.add_stationing_referent(
            f, f"km {format_value('km_', b / 1e3)}", al, b - start_m, b)

    # stable GlobalIds for what an asset register keys on (the project, site, alignment, each
    # referent and ballast bed, by line, track and chainage): a re-export updates the same
    # objects instead of adding new ones
    key = f"track_twin/{sec.line_id}/{sec.track_id}"
    for ent, what in ((project, "project"), (site, "site"), (al, "alignment")):
        ent.GlobalId = _stable_guid(ifcopenshell, f"{key}/{what}")
    for b, ref in referent_at.items():
        ref.GlobalId = _stable_guid(ifcopenshell, f"{key}/referent/{b:.3f}")
    if start_m not in referent_at:
        first.GlobalId = _stable_guid(ifcopenshell, f"{key}/referent/{start_m:.3f}")
    courses = []
    for r in assessed:
        name = f"ballast bed km {format_value('km_', r['km_from'])}-{format_value('km_', r['km_to'])}"
        course = api.root.create_entity(f, ifc_class="IfcCourse", name=name, predefined_type="BALLASTBED")
        course.GlobalId = _stable_guid(ifcopenshell, f"{key}/ballast_bed/{format_value('km_', r['km_from'])}")
        courses.append(course)
        cond = {"AssessmentCondition": CONDITION_OF_CLASS[r["quality_class"]],
                "AssessmentDescription": (f"{r['source']} {r['quality_class']} (EN 13848-5): D1 max "
                                          f"{format_value('_mm', r['d1_max_mm'])} mm at km "
                                          f"{format_value('_km', r['d1_max_km'])}, SD D1 "
                                          f"{format_value('_mm', r['sd_d1_mm'])} mm; action: {r['action']}"),
                "AssessmentType": r["source"]}
        if r.get("date"):
            cond["AssessmentDate"] = r["date"]
        nxt = _next_assessment(r)
        if nxt:
            cond["NextAssessmentDate"] = nxt
        for pset_name, props in (("Pset_Condition", cond), ("Pset_MaintenanceTriggerCondition", _TRIGGERS),
                                 ("TrackTwin_SegmentCondition",
                                  {c: _value(c, r.get(c)) for c in SEGMENT_COLUMNS if r.get(c) is not None})):
            pset = api.pset.add_pset(f, product=course, name=pset_name)
            api.pset.edit_pset(f, pset=pset, properties=dict(props))
        f.create_entity("IfcRelPositions", GlobalId=ifcopenshell.guid.new(),
                        RelatingPositioningElement=referent_at[round(r["covered_km_from"] * 1e3, 3)],
                        RelatedProducts=[course])
    api.spatial.assign_container(f, relating_structure=site, products=courses)

    prov = {"line_id": sec.line_id, "track_id": sec.track_id,
            "section_from_km": float(format_value("_km", data.section_from_m / 1e3)),
            "section_to_km": float(format_value("_km", data.section_to_m / 1e3)),
            **{k: provenance.get(k) for k in ("twin_version", "config_hash", "source_id") if provenance.get(k)}}
    pset = api.pset.add_pset(f, product=project, name="TrackTwin_Provenance")
    api.pset.edit_pset(f, pset=pset, properties=prov)
    if forecast:
        unknown = set(forecast) - set(FORECAST_PROPERTIES)
        if unknown:
            raise InputError(f"unknown forecast properties {sorted(unknown)}")
        props = {k: _value(k, v) for k, v in forecast.items() if v is not None}
        pset = api.pset.add_pset(f, product=project, name="TrackTwin_Forecast")
        api.pset.edit_pset(f, pset=pset, properties=props)
    return f.to_string()


def _stable_guid(ifcopenshell, name: str) -> str:
    """The IFC GlobalId (22 characters) of the name-based UUID (version 5) of ``name``."""
    return ifcopenshell.guid.compress(uuid.uuid5(uuid.NAMESPACE_URL, name).hex)


def _dms(deg: float) -> tuple[int, int, int, int]:
    """IfcCompoundPlaneAngleMeasure of an angle in degrees: degrees, minutes, seconds, millionths of
    a second, all with the angle's sign (as IFC defines it)."""
    sign = -1 if deg < 0 else 1
    micro = round(abs(deg) * 3600e6)
    d, rem = divmod(micro, 3600 * 10**6)
    m, rem = divmod(rem, 60 * 10**6)
    s, u = divmod(rem, 10**6)
    return sign * d, sign * m, sign * s, sign * u


def _next_assessment(row: Mapping[str, Any]) -> str | None:
    """The forecast's 5 % date of the next limit the segment has not reached (AL below it, IL
    at AL), or None (no forecast, or the limit is beyond the horizon)."""
    if row["quality_class"] == "ok":
        return row.get("date_to_al_p5")
    if row["quality_class"] == "alert":
        return row.get("date_to_il_p5")
    return None
