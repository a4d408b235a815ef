"""WGS84 UTM alignments (EPSG:326zz / 327zz): the transverse Mercator series against published
exact coordinates, the zones' false origins, and an export from a UTM alignment equal to the
same alignment in lon/lat."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from track_twin.assets.geodesy import ecef
from track_twin.assets.projection import lonlat_to_utm, tm_forward, tm_inverse, utm_to_lonlat, utm_zone
from track_twin.assets.section import SectionConfig
from track_twin.cli import main
from track_twin.core.errors import ConfigError
from track_twin.scenario.config import section

# C. F. F. Karney, "Test data for the transverse Mercator projection" (2009, TMcoords.dat):
# WGS84, central meridian 0, k0 = 0.9996, no false origin; lat, lon (exact), easting,
# northing (exact to 0.1 pm). Lines within 9 degrees of the central meridian (beyond any UTM zone).
KARNEY = """
40.552052236608 3.10605643618 263004.7709889716198 4493669.7624508701848
20.166741997072 3.143947731274 328652.2771294843991 2233043.9588736710395
9.916090592983 2.895277339837 317518.4555464869534 1097517.5837454216348
19.376879758731 .344604702538 36187.3424147238117 2142565.3248023055831
33.028801664026 .765842683855 71519.4504575306802 3654740.4448518867014
84.986930137199 2.067177857261 20163.0752214330146 9438635.9888499043815
38.617487254111 4.099838486616 356983.618539634654 4282309.0489941972154
43.977935890852 5.672541129169 454986.2188972515956 4885087.8878842827264
42.701376407719 7.572738186139 620365.9050898417601 4755542.0265620241836
57.367533447896 8.260865981663 496148.2537306291007 6388503.3650426645438
"""
POINTS = [tuple(map(float, line.split())) for line in KARNEY.strip().splitlines()]


def _ground_m(lon1, lat1, lon2, lat2) -> float:
    return float(np.linalg.norm(ecef(lon1, lat1) - ecef(lon2, lat2)))


@pytest.mark.parametrize("lat, lon, e, n", POINTS)
def test_series_against_the_exact_transverse_mercator(lat, lon, e, n):
    x, y = tm_forward(lat, lon)
    # Krüger's series to n^6 is within 5 nm of the exact projection here; 1 µm allows for the
    # float64 rounding of 6e6 m (1e-9 m per operation)
    assert abs(x - e) < 1e-6 and abs(y - n) < 1e-6
    la, lo = tm_inverse(e, n)
    assert _ground_m(lo, la, lon, lat) < 1e-6


@pytest.mark.parametrize("lat, lon, e, n", POINTS[:5])
def test_utm_zones_false_origins_and_hemispheres(lat, lon, e, n):
    # zone 32 (central meridian 9 E) north, and zone 33 (15 E) south by the equator's symmetry
    assert lonlat_to_utm(lon + 9.0, lat, "EPSG:32632") == pytest.approx((500000.0 + e, n), abs=1e-6)
    assert lonlat_to_utm(15.0 - lon, -lat, "EPSG:32733") == pytest.approx((500000.0 - e, 1e7 - n), abs=1e-6)
    lo, la = utm_to_lonlat(500000.0 + e, n, "EPSG:32632")
    assert _ground_m(lo, la, lon + 9.0, lat) < 1e-6
    lo, la = utm_to_lonlat(500000.0 - e, 1e7 - n, "EPSG:32733")
    assert _ground_m(lo, la, 15.0 - lon, -lat) < 1e-6


def test_geographiclib_example_and_zone_codes():
    # GeoConvert's documented example: 33.3 N 44.4 E is 38n 444140.54 3684706.36 (printed to the cm)
    e, n = lonlat_to_utm(44.4, 33.3, "EPSG:32638")
    assert abs(e - 444140.54) < 0.005 and abs(n - 3684706.36) < 0.005
    assert utm_zone("EPSG:32601") == (1, False) and utm_zone("epsg:32760") == (60, True)
    assert utm_zone("EPSG:32661") is None and utm_zone("EPSG:25832") is None and utm_zone("EPSG:4326") is None
    # across the antimeridian: zone 1 (177 W) and zone 60 (177 E)
    lo, la = utm_to_lonlat(*lonlat_to_utm(179.9, 10.0, "EPSG:32601"), "EPSG:32601")
    assert lo == pytest.approx(179.9, abs=1e-10) and la == pytest.approx(10.0, abs=1e-10)


ALIGN = [[9.98, 53.55], [9.9812, 53.5505], [9.9830, 53.5511]]
SAMPLE = Path(__file__).resolve().parents[2] / "bags" / "sample_prediction_report" / "prediction.json"


def test_export_from_a_utm_alignment_equals_the_lonlat_one(tmp_path):
    utm = [list(lonlat_to_utm(lon, lat, "EPSG:32632")) for lon, lat in ALIGN]
    for name, crs, pts in (("ll", "EPSG:4326", ALIGN), ("utm", "EPSG:32632", utm)):
        cfg = tmp_path / f"{name}.yaml"
        cfg.write_text(json.dumps({"section": {"line_id": "4080", "track_id": "1", "km_at_x0": 12.345,
                                               "alignment_crs": crs, "alignment_start_km": 12.3, "alignment": pts}}))
        assert main(["export", str(SAMPLE), "--config", str(cfg), "--to", "all", "--out", str(tmp_path / name),
                     "--source-id", "s"]) == 0
    a = json.loads((tmp_path / "ll" / "segments.geojson").read_text())
    b = json.loads((tmp_path / "utm" / "segments.geojson").read_text())
    for fa, fb in zip(a["features"], b["features"]):
        pa, pb = dict(fa["properties"]), dict(fb["properties"])
        if pa["kind"] == "segment":  # the hash records the section as given (its CRS differs)
            assert pa.pop("config_hash") != pb.pop("config_hash")
        assert pa == pb
        ca = np.asarray(fa["geometry"]["coordinates"], dtype=float).reshape(-1, 2)
        cb = np.asarray(fb["geometry"]["coordinates"], dtype=float).reshape(-1, 2)
        assert max(_ground_m(*p, *q) for p, q in zip(ca, cb)) < 1e-3  # the same places, to the millimetre
    # the grid distance is not the chainage: 0.9996 at the central meridian, ~1.0001 at 10 E
    sec = SectionConfig(alignment_crs="EPSG:32632", alignment_start_km=0.0, alignment=tuple(map(tuple, utm)))
    grid = math.hypot(utm[1][0] - utm[0][0], utm[1][1] - utm[0][1])
    ground = _ground_m(*sec.alignment_lonlat[0], *sec.alignment_lonlat[1])
    assert ground == pytest.approx(_ground_m(*ALIGN[0], *ALIGN[1]), abs=1e-6) and abs(grid - ground) > 1e-3


@pytest.mark.parametrize("body, words", [
    ({"alignment_crs": "EPSG:32661"}, "not supported"),
    ({"alignment_crs": "EPSG:32632", "alignment": [[9.98, 53.55], [9.99, 53.56]], "alignment_start_km": 1.0},
     "not a UTM coordinate"),
])
def test_bad_utm_config(body, words):
    with pytest.raises(ConfigError, match=words):
        section({"section": body}, "section")
