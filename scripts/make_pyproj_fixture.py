#!/usr/bin/env python3
"""Regenerates crates/alscal-model/tests/data/pyproj_geodesy.csv: WGS84 geodetic -> ECEF and
-> UTM computed by PROJ (through pyproj), the independent reference for alscal's geodesy.
Usage: python3 scripts/make_pyproj_fixture.py > crates/alscal-model/tests/data/pyproj_geodesy.csv"""
import random
import pyproj

rng = random.Random(20261213)
to_ecef = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
print(f"# PROJ {pyproj.proj_version_str}, pyproj {pyproj.__version__}")
print("lat,lon,height,x,y,z,zone,north,easting,northing")
rows = []
for i in range(400):
    if i < 8:
        lat = [90.0, -90.0, 0.0, 89.9999, -89.9999, 45.0, 1e-9, -0.5][i]
    else:
        lat = rng.uniform(-90, 90)
    lon = rng.uniform(-180, 180)
    h = rng.uniform(-1000, 30000)
    x, y, z = to_ecef.transform(lon, lat, h)
    # UTM in the point's own zone, only where UTM is defined (80S..84N)
    zone = int((lon + 180) // 6) % 60 + 1
    north = lat >= 0
    if -80 <= lat <= 84:
        code = (32600 if north else 32700) + zone
        t = pyproj.Transformer.from_crs("EPSG:4326", f"EPSG:{code}", always_xy=True)
        e, n = t.transform(lon, lat)
    else:
        e, n = float("nan"), float("nan")
    print(f"{lat!r},{lon!r},{h!r},{x!r},{y!r},{z!r},{zone},{int(north)},{e!r},{n!r}")
