#!/usr/bin/env python3
"""Makes crates/alscal-formats/tests/data/pyproj_crs.csv: points projected by PROJ (pyproj) in the
EPSG codes alscal reads from real LAS files (State Plane feet, NAD83(HARN), ETRS89 / UTM, WGS 84 /
UTM, Lambert conformal conic), with their latitude and longitude on the CRS's own geographic CRS
(so the check is the projection, not a datum shift).
Usage: python3 scripts/make_pyproj_crs_fixture.py (from the repository root)."""
import numpy as np
from pyproj import CRS, Transformer

# code, centre lat, lon of the area of use, half-extent (degrees)
cases = [
    (2255, 32.3, -90.4, 0.8),   # NAD83 / Mississippi West (ftUS), tmerc: mvk-thin.las
    (2903, 35.0, -106.3, 0.8),  # NAD83(HARN) / New Mexico Central (ftUS), tmerc: test1_4.las
    (25832, 51.0, 9.0, 2.5),    # ETRS89 / UTM 32N: 32-1-472-150-76.laz
    (32611, 37.76, -119.0, 2.5),  # WGS 84 / UTM 11N: leeward
    (32756, -33.9, 151.2, 2.5),  # WGS 84 / UTM 56S
    (2227, 37.8, -122.0, 0.8),  # NAD83 / California zone 3 (ftUS), Lambert conformal conic
    (26995, 32.3, -90.4, 0.8),  # NAD83 / Mississippi West (metres)
]
rng = np.random.default_rng(7)
rows = ["epsg,x,y,lat,lon"]
for code, lat0, lon0, half in cases:
    crs = CRS.from_epsg(code)
    geo = crs.geodetic_crs
    t = Transformer.from_crs(geo, crs, always_xy=True)
    lat = lat0 + rng.uniform(-half, half, 40)
    lon = lon0 + rng.uniform(-half, half, 40)
    x, y = t.transform(lon, lat)
    for a, b, c, d in zip(x, y, lat, lon):
        rows.append(f"{code},{float(a)!r},{float(b)!r},{float(c)!r},{float(d)!r}")
open("crates/alscal-formats/tests/data/pyproj_crs.csv", "w").write("\n".join(rows) + "\n")
print(f"{len(rows) - 1} points")
