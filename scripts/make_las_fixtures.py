#!/usr/bin/env python3
"""Makes the LAS test fixtures with laspy (an independent LAS implementation):
- tests/data/las/formats/pf{N}.las (N = 0..10, LAS 1.4; 1.2 for N <= 3) and pf{N}.laz for N in 1, 3, 6, 8:
  25 points each with known attributes, in WGS 84 / UTM 11N (GeoTIFF keys for 1.2, WKT for 1.4);
- tests/data/las/formats/nocrs.las: two points and no CRS;
- tests/data/las/laspy_points.csv: for every LAS/LAZ in tests/data/las and tests/data/leeward, points
  0, 1 and the last, as laspy reads them (the reference the Rust reader is checked against).
Usage: python3 scripts/make_las_fixtures.py (from the repository root)."""
import glob, os
import laspy, numpy as np

root = "tests/data/las"
os.makedirs(f"{root}/formats", exist_ok=True)
rng = np.random.default_rng(5)
n = 25
for pf in range(11):
    version = "1.2" if pf <= 3 else "1.4"
    h = laspy.LasHeader(point_format=pf, version=version)
    h.scales = np.array([0.001, 0.001, 0.001])
    h.offsets = np.array([320000.0, 4181000.0, 0.0])
    if version == "1.4":
        from pyproj import CRS
        h.add_crs(CRS.from_epsg(32611))
    else:
        h.add_crs(__import__("pyproj").CRS.from_epsg(32611))
    las = laspy.LasData(h)
    las.x = 320000 + rng.uniform(0, 500, n)
    las.y = 4181000 + rng.uniform(0, 500, n)
    las.z = rng.uniform(2000, 3000, n)
    las.intensity = rng.integers(0, 65535, n)
    las.return_number = rng.integers(1, 5, n)
    las.number_of_returns = np.maximum(las.return_number, rng.integers(1, 5, n))
    las.classification = rng.integers(0, 20, n)
    las.point_source_id = rng.integers(1, 9, n)
    las.user_data = rng.integers(0, 255, n)
    if pf >= 6:
        las.scan_angle = rng.integers(-5000, 5000, n)  # 0.006 degree steps
    else:
        las.scan_angle_rank = rng.integers(-30, 30, n)
    if "gps_time" in las.point_format.dimension_names:
        las.gps_time = 400825.0 + np.sort(rng.uniform(0, 1, n))
    las.write(f"{root}/formats/pf{pf}.las")
    if pf in (1, 3, 6, 8):
        las.write(f"{root}/formats/pf{pf}.laz")

# A file without any CRS VLR (readers must say so rather than guess).
h = laspy.LasHeader(point_format=1, version="1.2")
h.scales = np.array([0.01, 0.01, 0.01])
las = laspy.LasData(h)
las.x = np.array([320000.0, 320001.0]); las.y = np.array([4181000.0, 4181001.0]); las.z = np.array([2600.0, 2601.0])
las.gps_time = np.array([400825.5, 400825.6])
las.write(f"{root}/formats/nocrs.las")

rows = ["file,index,x,y,z,gps_time,intensity,return_number,number_of_returns,classification,scan_angle_deg,point_source_id"]
files = sorted(glob.glob(f"{root}/*.la[sz]") + glob.glob(f"{root}/formats/*.la[sz]") + glob.glob("tests/data/leeward/*.las"))
for p in files:
    f = laspy.read(p)
    m = len(f.points)
    for i in sorted({0, 1, m - 1}):
        t = f.gps_time[i] if "gps_time" in f.point_format.dimension_names else float("nan")
        sa = f.scan_angle[i] * 0.006 if f.point_format.id >= 6 else f.scan_angle_rank[i]
        rows.append(f"{p},{i},{float(f.x[i])!r},{float(f.y[i])!r},{float(f.z[i])!r},{float(t)!r},{f.intensity[i]},{f.return_number[i]},"
                    f"{f.number_of_returns[i]},{f.classification[i]},{float(sa)!r},{f.point_source_id[i]}")
    rows.append(f"{p},count,{m},,,,,,,,,")
open(f"{root}/laspy_points.csv", "w").write("\n".join(rows) + "\n")
print(f"wrote {len(files)} files' reference points to {root}/laspy_points.csv")
