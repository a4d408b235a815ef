"""Section identity and linear referencing: where the model's x lies on the line.

``section:`` in a config names the line and the track, gives the chainage of the model's
x = 0 (``km_at_x0``, km) and the direction in which x runs along the line (``up``: chainage
increases with x; ``down``: it decreases), and optionally an alignment polyline to place the
section on a map (:mod:`track_twin.assets.geodesy`).

Chainages are handled in metres internally and printed in km with six decimals (to the
millimetre).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.errors import ConfigError
from ..core.params import Config, param
from ..core.limits import short_repr
from .projection import utm_to_lonlat, utm_zone

__all__ = ["SectionConfig", "SUPPORTED_CRS", "chainage_m", "format_km"]

#: The coordinate reference systems an alignment may be given in: WGS84 geographic lon/lat
#: (EPSG:4326, axis order lon, lat as in GeoJSON) and the WGS84 UTM zones (EPSG:32601-32660
#: north, EPSG:32701-32760 south; [easting, northing] in m), whose vertices are turned into
#: lon/lat by the transverse Mercator series (:mod:`track_twin.assets.projection`).  Other
#: projected systems are refused: their parameters or datum would need a projection library.
SUPPORTED_CRS = ("EPSG:4326", "EPSG:326zz", "EPSG:327zz")
_CRS_ALIASES = {"EPSG:4326": "EPSG:4326", "WGS84": "EPSG:4326", "OGC:CRS84": "EPSG:4326", "CRS84": "EPSG:4326"}


@dataclass(frozen=True)
class SectionConfig(Config):
    """Identity of the section on its line and its linear referencing (km, WGS84 degrees)."""

    SECTION = "section"

    line_id: str | None = param(None, unit="-", doc="line identifier (as the asset register spells it)")
    track_id: str | None = param(None, unit="-", doc="track identifier on the line")
    km_at_x0: float = param(0.0, unit="km", ge=-1e5, le=1e5, doc="chainage of the model's x = 0, km")
    direction: str = param("up", unit="-", choices=("up", "down"),
                           doc="chainage up (increases with x) or down (decreases with x)")
    alignment_crs: str = param("EPSG:4326", unit="-",
                               doc="CRS of the alignment: EPSG:4326 (WGS84 lon/lat) or a WGS84 UTM zone "
                                   "(EPSG:326zz north, EPSG:327zz south; [easting, northing] in m)")
    alignment_start_km: float | None = param(
        None, unit="km", ge=-1e5, le=1e5,
        doc="chainage of the alignment's first vertex, km (required with an alignment)")
    alignment: tuple = field(
        default=(),
        metadata={"unit": "deg", "doc": "polyline [[lon, lat], ...] (or UTM [[easting, northing], ...] m) in "
                                        "increasing chainage", "composite": True},
    )

    def validate(self) -> None:
        for name in ("line_id", "track_id"):
            v = getattr(self, name)
            if v is not None and (not v.strip() or any(c in v for c in "\r\n")):
                raise ConfigError(f"`section.{name}` must be a non-empty one-line string, got {v!r}")
        crs = _CRS_ALIASES.get(self.alignment_crs.strip().upper())
        utm = utm_zone(self.alignment_crs)
        if crs is None and utm is None:
            raise ConfigError(
                f"`section.alignment_crs` {self.alignment_crs!r} is not supported: give the alignment in WGS84 "
                f"lon/lat (EPSG:4326) or a WGS84 UTM zone (EPSG:326zz, EPSG:327zz); other projected CRSs are "
                f"refused (no projection library)")
        crs = crs or self.alignment_crs.strip().upper()
        object.__setattr__(self, "alignment_crs", crs)
        pts = self.alignment
        what = "[easting, northing] in m" if utm else "[lon, lat] in degrees"
        if isinstance(pts, (str, bytes)) or not isinstance(pts, (list, tuple)):
            raise ConfigError(f"`section.alignment` must be a list of {what} pairs, got {short_repr(pts)}")
        out = []
        for i, p in enumerate(pts):
            if (not isinstance(p, (list, tuple)) or len(p) != 2
                    or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in p)):
                raise ConfigError(f"`section.alignment[{i}]` must be {what}, got {short_repr(p)}")
            u, v = float(p[0]), float(p[1])
            if utm:
                # within a zone (+-3 degrees, and the customary overlap) a UTM easting lies within
                # 400 km of the 500 km false easting; a northing within its hemisphere
                if not (np.isfinite(u) and np.isfinite(v) and 1e5 < u < 9e5 and 0.0 <= v <= 1e7):
                    raise ConfigError(f"`section.alignment[{i}]` [{u:g}, {v:g}] is not a UTM coordinate of "
                                      f"{crs} (easting 100 000..900 000 m, northing 0..10 000 000 m)")
            elif not (np.isfinite(u) and np.isfinite(v) and -180.0 <= u <= 180.0 and -90.0 <= v <= 90.0):
                raise ConfigError(f"`section.alignment[{i}]` [{u:g}, {v:g}] is not a WGS84 lon/lat "
                                  f"(lon -180..180, lat -90..90 degrees)")
            out.append((u, v))
        if len(out) == 1:
            raise ConfigError("`section.alignment` needs at least two vertices")
        object.__setattr__(self, "alignment", tuple(out))
        if out and self.alignment_start_km is None:
            raise ConfigError("`section.alignment_start_km` (chainage of the alignment's first vertex, km) "
                              "is required with an alignment")

    @property
    def alignment_lonlat(self) -> tuple[tuple[float, float], ...]:
        """The alignment's vertices as WGS84 lon, lat (degrees), whatever CRS they were given in."""
        if self.alignment_crs == "EPSG:4326":
            return self.alignment
        return tuple(utm_to_lonlat(e, n, self.alignment_crs) for e, n in self.alignment)

    @property
    def sign(self) -> float:
        """+1 for chainage up, -1 for down."""
        return 1.0 if self.direction == "up" else -1.0

    def to_dict(self) -> dict:
        out = super().to_dict()
        out["alignment"] = [list(p) for p in self.alignment]
        return out


def chainage_m(section: SectionConfig, x_m) -> np.ndarray:
    """Chainage (m) of model positions ``x_m`` (m): ``1000·km_at_x0 ± x``."""
    return section.km_at_x0 * 1000.0 + section.sign * np.asarray(x_m, dtype=float)


def format_km(chainage_in_m: float) -> str:
    """A chainage in km to the millimetre (six decimals), e.g. ``12.345678``."""
    v = round(float(chainage_in_m) / 1000.0, 6)
    return f"{v + 0.0:.6f}"  # + 0.0: no "-0.000000"
