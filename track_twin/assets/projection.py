r"""WGS84 UTM grid coordinates (EPSG:326zz north, EPSG:327zz south) to and from lon/lat.

The transverse Mercator projection by Krüger's series in the third flattening
:math:`n = f/(2-f)`, to order :math:`n^6` (the method and coefficients of C. F. F. Karney,
"Transverse Mercator with an accuracy of a few nanometers", J. Geodesy 85 (2011) 475-485,
eqs. (7)-(11), (35)-(36)): conformal latitude by :math:`\tau' = \tau\sqrt{1+\sigma^2} -
\sigma\sqrt{1+\tau^2}`, the Gauss-Schreiber spherical transverse Mercator, then the series
:math:`\zeta = \zeta' + \sum_j \alpha_j \sin 2j\zeta'`; the inverse by the :math:`\beta_j` series
and Newton's method on :math:`\tau`.  Within 4000 km of the central meridian (far beyond a
UTM zone) the truncation error is below 5 nm; tested against Karney's published exact test set
(TMcoords.dat) to 1e-6 m.

UTM: WGS84 ellipsoid, central meridian :math:`-183° + 6°\,\mathrm{zone}`, scale 0.9996, false
easting 500 000 m, false northing 0 (north) or 10 000 000 m (south).  Only these codes are
accepted: other projected CRSs (national grids, ETRS89 / UTM on GRS80, ...) have other
parameters or another datum, and the twin carries no projection library to look them up.
"""

from __future__ import annotations

import math
import re

from ..core.errors import ConfigError
from .geodesy import A_M, F

__all__ = ["UTM_K0", "lonlat_to_utm", "tm_forward", "tm_inverse", "utm_to_lonlat", "utm_zone"]

UTM_K0 = 0.9996
_FALSE_EASTING_M = 500000.0
_FALSE_NORTHING_SOUTH_M = 10000000.0


def _coefficients(f: float) -> tuple[float, list[float], list[float]]:
    """Rectifying radius over a (A/a) and Krüger's alpha_j, beta_j (j = 1..6), to order n^6."""
    n = f / (2.0 - f)
    n2, n3, n4, n5, n6 = n ** 2, n ** 3, n ** 4, n ** 5, n ** 6
    a_over = (1.0 + n2 / 4.0 + n4 / 64.0 + n6 / 256.0) / (1.0 + n)
    alpha = [n / 2 - 2 * n2 / 3 + 5 * n3 / 16 + 41 * n4 / 180 - 127 * n5 / 288 + 7891 * n6 / 37800,
             13 * n2 / 48 - 3 * n3 / 5 + 557 * n4 / 1440 + 281 * n5 / 630 - 1983433 * n6 / 1935360,
             61 * n3 / 240 - 103 * n4 / 140 + 15061 * n5 / 26880 + 167603 * n6 / 181440,
             49561 * n4 / 161280 - 179 * n5 / 168 + 6601661 * n6 / 7257600,
             34729 * n5 / 80640 - 3418889 * n6 / 1995840,
             212378941 * n6 / 319334400]
    beta = [n / 2 - 2 * n2 / 3 + 37 * n3 / 96 - n4 / 360 - 81 * n5 / 512 + 96199 * n6 / 604800,
            n2 / 48 + n3 / 15 - 437 * n4 / 1440 + 46 * n5 / 105 - 1118711 * n6 / 3870720,
            17 * n3 / 480 - 37 * n4 / 840 - 209 * n5 / 4480 + 5569 * n6 / 90720,
            4397 * n4 / 161280 - 11 * n5 / 504 - 830251 * n6 / 7257600,
            4583 * n5 / 161280 - 108847 * n6 / 3991680,
            20648693 * n6 / 638668800]
    return a_over, alpha, beta


_A_OVER, _ALPHA, _BETA = _coefficients(F)
_E2 = F * (2.0 - F)
_E = math.sqrt(_E2)


def _taup(tau: float) -> float:
    """tan of the conformal latitude of a geodetic latitude with tan ``tau``."""
    sig = math.sinh(_E * math.atanh(_E * tau / math.hypot(1.0, tau)))
    return tau * math.hypot(1.0, sig) - sig * math.hypot(1.0, tau)


def tm_forward(lat_deg: float, dlon_deg: float, k0: float = UTM_K0) -> tuple[float, float]:
    """Transverse Mercator x (east), y (north) in m of a WGS84 point, ``dlon_deg`` its longitude
    from the central meridian (no false easting or northing)."""
    lam = math.radians(dlon_deg)
    taup = _taup(math.tan(math.radians(lat_deg)))
    xip = math.atan2(taup, math.cos(lam))
    etap = math.asinh(math.sin(lam) / math.hypot(taup, math.cos(lam)))
    xi, eta = xip, etap
    for j, a in enumerate(_ALPHA, start=1):
        xi += a * math.sin(2 * j * xip) * math.cosh(2 * j * etap)
        eta += a * math.cos(2 * j * xip) * math.sinh(2 * j * etap)
    scale = k0 * A_M * _A_OVER
    return scale * eta, scale * xi


def tm_inverse(x_m: float, y_m: float, k0: float = UTM_K0) -> tuple[float, float]:
    """WGS84 latitude and longitude from the central meridian (degrees) of transverse Mercator
    x, y (m, no false easting or northing)."""
    scale = k0 * A_M * _A_OVER
    xi, eta = y_m / scale, x_m / scale
    xip, etap = xi, eta
    for j, b in enumerate(_BETA, start=1):
        xip -= b * math.sin(2 * j * xi) * math.cosh(2 * j * eta)
        etap -= b * math.cos(2 * j * xi) * math.sinh(2 * j * eta)
    taup = math.sin(xip) / math.hypot(math.sinh(etap), math.cos(xip))
    lam = math.atan2(math.sinh(etap), math.cos(xip))
    tau = taup
    for _ in range(20):  # Newton on tau' (tau) - taup; converges in 2-3 steps
        ti = _taup(tau)
        step = (taup - ti) / math.hypot(1.0, ti) * (1.0 + (1.0 - _E2) * tau * tau) / ((1.0 - _E2) * math.hypot(1.0, tau))
        tau += step
        if abs(step) < 1e-15 * max(1.0, abs(tau)):
            break
    return math.degrees(math.atan(tau)), math.degrees(lam)


def utm_zone(crs: str) -> tuple[int, bool] | None:
    """``(zone, south)`` of ``EPSG:326zz`` / ``EPSG:327zz`` (zone 1-60), else None."""
    m = re.fullmatch(r"EPSG:32([67])(\d\d)", crs.strip().upper())
    if not m or not 1 <= int(m.group(2)) <= 60:
        return None
    return int(m.group(2)), m.group(1) == "7"


def _central_meridian(zone: int) -> float:
    return -183.0 + 6.0 * zone


def utm_to_lonlat(easting_m: float, northing_m: float, crs: str) -> tuple[float, float]:
    """WGS84 lon, lat (degrees) of UTM ``easting_m``, ``northing_m`` in ``crs`` (EPSG:326zz/327zz)."""
    z = utm_zone(crs)
    if z is None:
        raise ConfigError(f"{crs!r} is not a WGS84 UTM zone (EPSG:32601-32660, EPSG:32701-32760)")
    zone, south = z
    lat, dlon = tm_inverse(easting_m - _FALSE_EASTING_M, northing_m - (_FALSE_NORTHING_SOUTH_M if south else 0.0))
    lon = (_central_meridian(zone) + dlon + 180.0) % 360.0 - 180.0
    return lon, lat


def lonlat_to_utm(lon_deg: float, lat_deg: float, crs: str) -> tuple[float, float]:
    """UTM easting, northing (m) in ``crs`` (EPSG:326zz/327zz) of a WGS84 lon, lat (degrees)."""
    z = utm_zone(crs)
    if z is None:
        raise ConfigError(f"{crs!r} is not a WGS84 UTM zone (EPSG:32601-32660, EPSG:32701-32760)")
    zone, south = z
    dlon = (lon_deg - _central_meridian(zone) + 180.0) % 360.0 - 180.0
    x, y = tm_forward(lat_deg, dlon)
    return x + _FALSE_EASTING_M, y + (_FALSE_NORTHING_SOUTH_M if south else 0.0)
