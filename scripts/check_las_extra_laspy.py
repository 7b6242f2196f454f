#!/usr/bin/env python3
"""Reads LAS/LAZ written by `alscal measurements` (with extra bytes) with laspy and checks it
against the input file and alscal's CSV output of the same run: coordinates, GPS time,
intensity, return number, point source id (flight line), scan angle, and the extra bytes
range / recovered_scan_angle / out_of_plane.
Usage: python3 scripts/check_las_extra_laspy.py target/release/alscal"""
import os, subprocess, sys, tempfile
import laspy, numpy as np

exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/alscal"
d = tempfile.mkdtemp(prefix="alscal-laspy-extra-")
lee = "tests/data/leeward"
base = ["measurements", "--las", f"{lee}/points.las", "--trajectory", f"{lee}/sbet.out",
        "--system", f"{lee}/system.toml", "--quiet"]
subprocess.run([exe, *base, "--output", f"{d}/m.csv"], check=True)
ref = np.genfromtxt(f"{d}/m.csv", delimiter=",", names=True)
src = laspy.read(f"{lee}/points.las")
for ext in ["las", "laz"]:
    subprocess.run([exe, *base, "--output", f"{d}/m.{ext}"], check=True)
    f = laspy.read(f"{d}/m.{ext}")
    assert (f.header.version.major, f.header.version.minor) == (1, 4), f.header.version
    assert f.header.point_format.id == 6
    assert len(f.points) == len(src.points) == len(ref)
    # Same CRS (WGS 84 / UTM 11N) at 0.1 mm scale: rounding leaves at most 0.05 mm.
    for a, b in [(f.x, src.x), (f.y, src.y), (f.z, src.z)]:
        err = np.max(np.abs(np.asarray(a) - np.asarray(b)))
        assert err <= 0.5e-4 + 1e-6, err
    assert np.array_equal(np.asarray(f.gps_time), np.asarray(src.gps_time))
    assert np.array_equal(np.asarray(f.gps_time), ref["time"])
    for dim in ["intensity", "return_number", "point_source_id"]:
        assert np.array_equal(np.asarray(getattr(f, dim)), np.asarray(getattr(src, dim))), dim
    # The input's whole-degree scan angle rank, stored in 0.006-degree steps.
    assert np.max(np.abs(np.asarray(f.scan_angle) * 0.006 - np.asarray(src.scan_angle_rank))) <= 0.003 + 1e-9
    extra = list(f.point_format.extra_dimension_names)
    assert extra == ["range", "recovered_scan_angle", "out_of_plane"], extra
    # f64 extra bytes are bit-identical to the CSV's shortest round-trip decimals.
    assert np.array_equal(np.asarray(f.range), ref["range"])
    assert np.array_equal(np.asarray(f.recovered_scan_angle), ref["scan_angle"])
    assert np.array_equal(np.asarray(f.out_of_plane), ref["out_of_plane"])
    assert f.header.parse_crs().to_epsg() == 32611
    print(f"laspy reads m.{ext}: {len(f.points)} points, coordinates within 0.05 mm of the input, "
          f"attributes and extra bytes {extra} identical to alscal's CSV")
