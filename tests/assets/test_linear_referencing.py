"""Section identity, linear referencing and the WGS84 alignment (track_twin/assets)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from track_twin.assets.geodesy import A_M, F, Alignment, ecef, geodetic
from track_twin.assets.section import SectionConfig, chainage_m, format_km
from track_twin.core.errors import ConfigError, InputError
from track_twin.scenario.config import section


def _meridian_arc_m(lat1_deg: float, lat2_deg: float) -> float:
    """Meridian arc length by Simpson's rule on M(φ) = a(1-e²)/(1-e² sin²φ)^1.5 (a reference
    independent of the ECEF chord; 200 intervals over < 0.1° converge to far below 1e-9 m)."""
    e2 = F * (2 - F)
    phi = np.radians(np.linspace(lat1_deg, lat2_deg, 201))
    m = A_M * (1 - e2) / (1 - e2 * np.sin(phi) ** 2) ** 1.5
    h = phi[1] - phi[0]
    return float(h / 3 * (m[0] + m[-1] + 4 * m[1:-1:2].sum() + 2 * m[2:-1:2].sum()))


def test_section_registered_and_defaults():
    s = section({"section": {"line_id": "L4120", "track_id": "1", "km_at_x0": 98.0, "direction": "down"}}, "section")
    assert isinstance(s, SectionConfig) and s.sign == -1.0
    assert chainage_m(s, [0.0, 90.0]).tolist() == [98000.0, 97910.0]
    assert format_km(97910.0004) == "97.910000" and format_km(97910.0006) == "97.910001"
    assert format_km(-0.0001) == "0.000000"  # no negative zero


@pytest.mark.parametrize("body, words", [
    ({"alignment_crs": "EPSG:25832"}, "not supported"),
    ({"alignment_crs": "EPSG:99999"}, "not supported"),
    ({"direction": "sideways"}, "one of up, down"),
    ({"alignment": [[10.0, 50.0]], "alignment_start_km": 1.0}, "at least two"),
    ({"alignment": [[10.0, 50.0], [10.0, 95.0]], "alignment_start_km": 1.0}, "not a WGS84"),
    ({"alignment": [[10.0, 50.0], [10.001, 50.0]]}, "alignment_start_km"),
    ({"line_id": " "}, "non-empty"),
])
def test_bad_section_is_one_line(body, words):
    with pytest.raises(ConfigError) as e:
        SectionConfig.from_mapping(body)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_chord_length_against_meridian_arc():
    # 0.009° of latitude (~1 km) at 48°N: chord and arc differ by L³/(24R²) ≈ 4e-6 m
    a = Alignment(((7.0, 48.0), (7.0, 48.009)), start_m=0.0)
    arc = _meridian_arc_m(48.0, 48.009)
    assert abs(a.length_m - arc) < 1e-5, (a.length_m, arc)
    assert 990 < arc < 1010


def test_chord_length_along_a_parallel():
    # along the parallel at 45°: arc N cosφ Δλ, a 2 km edge differs by ≤ L³/(24R²) ≈ 1e-5 m
    lat, dlon = 45.0, 0.025
    e2 = F * (2 - F)
    n = A_M / math.sqrt(1 - e2 * math.sin(math.radians(lat)) ** 2)
    arc = n * math.cos(math.radians(lat)) * math.radians(dlon)
    a = Alignment(((2.0, lat), (2.0 + dlon, lat)), start_m=1000.0)
    assert abs(a.length_m - arc) < 5e-5
    assert a.end_m == pytest.approx(1000.0 + a.length_m)


def test_geodetic_inverts_ecef_and_points_lie_on_the_polyline():
    for lon, lat in ((0.0, 0.0), (7.5, 48.1), (-120.0, -33.3), (179.9, 89.0)):
        assert np.allclose(geodetic(ecef(lon, lat)), (lon, lat), atol=1e-11)
    a = Alignment(((7.0, 48.0), (7.004, 48.003), (7.006, 48.007)), start_m=12_000.0)
    for c in np.linspace(a.start_m, a.end_m, 37):
        lon, lat = a.point_at(c)
        # on the chord to within its sagitta below the ellipsoid (≤ L²/(8R) ≈ 5 mm here)
        assert a.offset_m(lon, lat) < 6e-3
    # the chainage of an interpolated point is recovered: distance from the first vertex
    lon, lat = a.point_at(12_100.0)
    assert np.linalg.norm(ecef(lon, lat) - ecef(7.0, 48.0)) == pytest.approx(100.0, abs=1e-3)
    line = a.line_between(12_100.0, a.end_m - 1.0)
    assert line[1] == (7.004, 48.003) and len(line) == 3


def test_long_edges_and_repeated_vertices_refused():
    with pytest.raises(InputError, match="more than 5000 m"):
        Alignment(((7.0, 48.0), (7.0, 48.1)), start_m=0.0)
    with pytest.raises(InputError, match="coincide"):
        Alignment(((7.0, 48.0), (7.0, 48.0)), start_m=0.0)
