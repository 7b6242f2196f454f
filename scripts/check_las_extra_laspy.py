#!/usr/bin/env python3
"""Reads LAS/LAZ written by `alscal measurements` (with extra bytes) with laspy and checks it
against the input file and alscal's CSV output of the same run: coordinates, GPS time,
intensity, return number, point source id (flight line), scan angle, and the extra bytes
range / recovered_scan_angle / out_of_plane / along_angle. Then the CRS is kept: mvk-thin.las (GeoTIFF keys,
EPSG:26995 in US survey feet) and test1_4.las (WKT, EPSG:2903 + NAVD88) through `alscal
measurements` to LAS, read by laspy and pyproj: same integers, same classes, and pyproj places the
output's coordinates where the input's CRS (its own definition, in feet) places them.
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
    # Same CRS (WGS 84 / UTM 11N), scale and offsets: the same coordinates.
    for a, b in [(f.X, src.X), (f.Y, src.Y), (f.Z, src.Z)]:
        assert np.array_equal(np.asarray(a), np.asarray(b))
    assert np.array_equal(np.asarray(f.gps_time), np.asarray(src.gps_time))
    assert np.array_equal(np.asarray(f.gps_time), ref["time"])
    for dim in ["intensity", "return_number", "point_source_id"]:
        assert np.array_equal(np.asarray(getattr(f, dim)), np.asarray(getattr(src, dim))), dim
    # The input's whole-degree scan angle rank, stored in 0.006-degree steps.
    assert np.max(np.abs(np.asarray(f.scan_angle) * 0.006 - np.asarray(src.scan_angle_rank))) <= 0.003 + 1e-9
    extra = list(f.point_format.extra_dimension_names)
    assert extra == ["range", "recovered_scan_angle", "out_of_plane", "along_angle"], extra
    # f64 extra bytes are bit-identical to the CSV's shortest round-trip decimals.
    assert np.array_equal(np.asarray(f.range), ref["range"])
    assert np.array_equal(np.asarray(f.recovered_scan_angle), ref["scan_angle"])
    assert np.array_equal(np.asarray(f.out_of_plane), ref["out_of_plane"])
    assert np.array_equal(np.asarray(f.along_angle), ref["along_angle"])
    assert f.header.parse_crs().to_epsg() == 32611
    print(f"laspy reads m.{ext}: {len(f.points)} points, coordinates identical to the input, "
          f"attributes and extra bytes {extra} identical to alscal's CSV")

# The output LAS keeps the input CRS.
from pyproj import CRS, Transformer
FT = 1200 / 3937
sysfile = f"{lee}/system.toml"
for name, crs_in, unit in [("mvk-thin.las", CRS.from_epsg(26995), FT), ("test1_4.las", None, FT)]:
    src = laspy.read(f"tests/data/las/{name}")
    crs_in = crs_in or src.header.parse_crs()
    # A 1 Hz trajectory 3 km above the points (any geometry inverts; the residuals are then large).
    lon, lat = Transformer.from_crs(crs_in, 4326, always_xy=True).transform(
        np.mean(src.x) * unit / crs_in.axis_info[0].unit_conversion_factor,
        np.mean(src.y) * unit / crs_in.axis_info[0].unit_conversion_factor)
    t0, t1 = float(np.min(src.gps_time)), float(np.max(src.gps_time))
    n = int(np.ceil(t1 - t0)) + 2
    rows = ["time,lat,lon,height,roll,pitch,heading"] + [
        f"{t0 + i - 1.0!r},{lat + (i - 1) * 1e-6!r},{lon + (i - 1) * 1e-6!r},4000,1,-0.5,45" for i in range(n + 1)]
    open(f"{d}/over.csv", "w").write("\n".join(rows) + "\n")
    subprocess.run([exe, "measurements", "--las", f"tests/data/las/{name}", "--trajectory", f"{d}/over.csv",
                    "--system", sysfile, "--quiet", "--output", f"{d}/k.las"], check=True)
    f = laspy.read(f"{d}/k.las")
    for dim in ["X", "Y", "Z", "gps_time", "classification", "intensity", "point_source_id"]:
        assert np.array_equal(np.asarray(getattr(f, dim)), np.asarray(getattr(src, dim))), (name, dim)
    assert np.array_equal(f.header.scales, src.header.scales) and np.array_equal(f.header.offsets, src.header.offsets)
    out_crs = f.header.parse_crs()
    if name == "test1_4.las":
        assert out_crs == src.header.parse_crs(), out_crs  # the WKT VLR, verbatim
    else:
        # EPSG:26995's definition with the unit changed to feet (PROJ no longer equates it with
        # EPSG:26995, which is in metres: the AUTHORITY is what the file's GeoTIFF keys said).
        # The GeoTIFF VerticalCitationGeoKey's words name the vertical part (feet too).
        assert out_crs.is_compound and out_crs.name == "NAD83 / Mississippi West + NAVD88 - Geoid03 (Feet)", out_crs
        out_crs = out_crs.sub_crs_list[0]
        assert out_crs.name == "NAD83 / Mississippi West", out_crs
        assert [a.unit_name for a in f.header.parse_crs().axis_info] == ["US survey foot"] * 3
    # pyproj places the output's (x, y) with the output's CRS where EPSG:26995 (or the input's
    # WKT) places the input's coordinates converted to metres: within 1e-9 degree (0.1 mm).
    x, y = np.asarray(f.x), np.asarray(f.y)
    a = Transformer.from_crs(out_crs, 4326, always_xy=True).transform(x, y)
    m = crs_in.axis_info[0].unit_conversion_factor
    b = Transformer.from_crs(crs_in, 4326, always_xy=True).transform(
        np.asarray(src.x) * unit / m, np.asarray(src.y) * unit / m)
    err = max(np.max(np.abs(a[0] - b[0])), np.max(np.abs(a[1] - b[1])))
    assert err < 1e-9, (name, err)
    print(f"laspy reads {name} -> k.las: {len(f.points)} points, integers, classes and CRS kept "
          f"({out_crs.name}; pyproj agrees within {err:.1e} degree)")
