#!/usr/bin/env python3
"""Reads alscal's LAS/LAZ output with laspy and checks coordinates and attributes against
alscal's own CSV output of the same run (UTM, ellipsoidal heights).
Usage: python3 scripts/check_las_laspy.py target/release/alscal"""
import os, subprocess, sys, tempfile
import laspy, numpy as np

exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/alscal"
d = tempfile.mkdtemp(prefix="alscal-laspy-")
subprocess.run([exe, "demo", "--output", d, "--quiet"], check=True, stdout=subprocess.DEVNULL)
base = ["--trajectory", f"{d}/trajectory.csv", "--measurements", f"{d}/measurements.alsm",
        "--system", f"{d}/system-typical-errors.toml", "--quiet"]
subprocess.run([exe, "georef", *base, "--output", f"{d}/p.csv", "--crs", "utm"], check=True)
ref = np.genfromtxt(f"{d}/p.csv", delimiter=",", names=True)
for ext in ["las", "laz"]:
    subprocess.run([exe, "georef", *base, "--output", f"{d}/p.{ext}"], check=True)
    f = laspy.read(f"{d}/p.{ext}")
    assert f.header.version.major == 1 and f.header.version.minor == 4, f.header.version
    assert f.header.point_format.id == 6
    assert len(f.points) == len(ref), (len(f.points), len(ref))
    # 0.1 mm scale: rounding leaves at most half a step, 0.05 mm.
    for las_axis, col in [(f.x, "easting"), (f.y, "northing"), (f.z, "height")]:
        err = np.max(np.abs(np.asarray(las_axis) - ref[col]))
        assert err <= 0.5e-4 + 1e-9, (col, err)
    assert np.array_equal(np.asarray(f.gps_time), ref["time"])
    assert np.array_equal(np.asarray(f.intensity), ref["intensity"].astype(int))
    assert np.array_equal(np.asarray(f.return_number), ref["return_number"].astype(int))
    assert np.array_equal(np.asarray(f.point_source_id), ref["strip"].astype(int))
    dt = np.dtype([("time", "<f8"), ("range", "<f8"), ("scan_angle", "<f8"), ("intensity", "<u2"),
                   ("return_number", "u1"), ("_r0", "u1"), ("strip", "<u2"), ("_r1", "<u2")])
    meas = np.fromfile(f"{d}/measurements.alsm", dtype=dt, offset=64)
    # LAS 1.4 stores the scan angle in steps of 0.006 degrees: half a step is 0.003.
    assert np.max(np.abs(np.asarray(f.scan_angle) * 0.006 - meas["scan_angle"])) <= 0.003 + 1e-9
    crs = f.header.parse_crs()
    assert crs is not None and crs.to_epsg() == 32611, crs
    print(f"laspy reads p.{ext}: {len(f.points)} points, coordinates within 0.05 mm of the CSV, "
          f"attributes identical, CRS EPSG:{crs.to_epsg()}")
