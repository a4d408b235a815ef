"""A WGS84 alignment polyline measured in chainage (no projection library).

Vertices are WGS84 geographic lon/lat (degrees, on the ellipsoid, h = 0), in increasing
chainage from ``start_m`` (m).  Each edge is taken as the straight chord between its vertices
in Earth-centred Earth-fixed (ECEF) coordinates: its length is the chord length and a point at
a chainage is interpolated linearly along the chord (the local tangent plane of the edge), then
converted back to lon/lat by the normal through it (Bowring's iteration, converged to 1e-12 rad).

Why this is exact enough: the difference between a chord and the arc it subtends is
``L³ / (24 R²)`` — 4e-6 m for a 1 km edge, 0.03 mm for 2 km, 0.5 mm for 5 km (R = 6.37e6 m) —
so with edges up to 2 km (a railway alignment is surveyed far more densely) chainage along the
polyline is right to well under the millimetre printed.  The point on the chord lies
``L²/(8R)`` below the ellipsoid at the edge's middle (2 cm for 1 km), which moves its
geodetic lon/lat by nothing measurable (the normal is used).  Edges longer than 5 km are refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import InputError

__all__ = ["A_M", "F", "Alignment", "ecef", "geodetic"]

#: WGS84 semi-major axis, m, and flattening (NIMA TR8350.2).
A_M = 6378137.0
F = 1.0 / 298.257223563
_E2 = F * (2.0 - F)
_B_M = A_M * (1.0 - F)
_EP2 = _E2 / (1.0 - _E2)

#: Longest edge accepted, m (see the module docstring).
MAX_EDGE_M = 5000.0


def ecef(lon_deg, lat_deg) -> np.ndarray:
    """ECEF coordinates (m, shape (..., 3)) of points on the WGS84 ellipsoid (h = 0)."""
    lon = np.radians(np.asarray(lon_deg, dtype=float))
    lat = np.radians(np.asarray(lat_deg, dtype=float))
    n = A_M / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    return np.stack([n * np.cos(lat) * np.cos(lon), n * np.cos(lat) * np.sin(lon),
                     n * (1.0 - _E2) * np.sin(lat)], axis=-1)


def geodetic(xyz) -> tuple[float, float]:
    """WGS84 lon, lat (degrees) of an ECEF point (m) near the ellipsoid."""
    x, y, z = (float(c) for c in xyz)
    p = math.hypot(x, y)
    lon = math.atan2(y, x)
    lat = math.atan2(z, p * (1.0 - _E2))
    for _ in range(10):
        n = A_M / math.sqrt(1.0 - _E2 * math.sin(lat) ** 2)
        h = p / math.cos(lat) - n if abs(lat) < math.pi / 4 else z / math.sin(lat) - n * (1.0 - _E2)
        new = math.atan2(z, p * (1.0 - _E2 * n / (n + h)))
        if abs(new - lat) < 1e-12:
            lat = new
            break
        lat = new
    return math.degrees(lon), math.degrees(lat)


@dataclass(frozen=True, eq=False)
class Alignment:
    """A polyline of WGS84 lon/lat vertices (degrees) starting at chainage ``start_m`` (m)."""

    lonlat: tuple[tuple[float, float], ...]
    start_m: float

    def __post_init__(self) -> None:
        if len(self.lonlat) < 2:
            raise InputError("an alignment needs at least two vertices")
        pts = ecef([p[0] for p in self.lonlat], [p[1] for p in self.lonlat])
        edges = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        for i, e in enumerate(edges):
            if not e > 0.0:
                raise InputError(f"alignment vertices {i} and {i + 1} coincide")
            if e > MAX_EDGE_M:
                raise InputError(f"alignment edge {i}-{i + 1} is {e:.0f} m long, more than {MAX_EDGE_M:.0f} m: "
                                 f"give vertices at most {MAX_EDGE_M / 1e3:g} km apart")
        object.__setattr__(self, "_xyz", pts)
        object.__setattr__(self, "_cum", np.concatenate([[0.0], np.cumsum(edges)]))

    @property
    def length_m(self) -> float:
        """Length of the polyline, m."""
        return float(self._cum[-1])

    @property
    def end_m(self) -> float:
        """Chainage of the last vertex, m."""
        return self.start_m + self.length_m

    def covers(self, from_m: float, to_m: float) -> bool:
        """Whether chainages ``from_m``..``to_m`` lie on the polyline (1 mm slack)."""
        return from_m >= self.start_m - 1e-3 and to_m <= self.end_m + 1e-3

    def point_at(self, chainage: float) -> tuple[float, float]:
        """WGS84 lon, lat (degrees) at chainage ``chainage`` (m)."""
        s = min(max(float(chainage) - self.start_m, 0.0), self.length_m)
        i = int(np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._cum) - 2))
        t = (s - self._cum[i]) / (self._cum[i + 1] - self._cum[i])
        return geodetic(self._xyz[i] + t * (self._xyz[i + 1] - self._xyz[i]))

    def line_between(self, from_m: float, to_m: float) -> list[tuple[float, float]]:
        """The polyline from chainage ``from_m`` to ``to_m`` (m): its ends and the vertices
        between them, lon/lat degrees."""
        pts = [self.point_at(from_m)]
        for k, c in enumerate(self._cum):
            if from_m - self.start_m < c < to_m - self.start_m:
                pts.append(tuple(self.lonlat[k]))
        pts.append(self.point_at(to_m))
        return pts

    def offset_m(self, lon: float, lat: float) -> float:
        """Distance (m) from a lon/lat point on the ellipsoid to the nearest chord of the
        polyline (how far off the alignment a coordinate is)."""
        p = ecef(lon, lat)
        best = math.inf
        for i in range(len(self._xyz) - 1):
            a, b = self._xyz[i], self._xyz[i + 1]
            ab = b - a
            t = float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0))
            best = min(best, float(np.linalg.norm(p - (a + t * ab))))
        return best
