#!/usr/bin/env python3
"""Reads alscal's LAS/LAZ output with laspy and checks coordinates and attributes against
alscal's own CSV output of the same run (UTM, ellipsoidal heights).
Usage: python3 scripts/check_las_laspy.py target/release/alscal"""
import os, subprocess, sys, tempfile
import laspy, numpy as np

exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/alscal"
d = tempfile.mkdtemp(prefix="alscal-laspy-")
# Inputs made here: a 12 s strip at 1000 m heading north-east, 100 000 pulses of a ±30° sinusoidal
# scan with varied intensity, return number and strip, and a system with typical errors.
t = 400_000.0 + np.arange(0, 12.0, 1 / 200.0)
s = 60.0 * (t - t[0])
traj = np.column_stack([t, 37.0 + s * 0.7 / 111_000, -119.0 + s * 0.7 / 88_800, 1000 + np.sin(t),
                        0.5 * np.sin(0.5 * t), 0.3 * np.cos(0.3 * t), 45 + 0.5 * np.sin(0.1 * t)])
np.savetxt(f"{d}/trajectory.csv", traj, delimiter=",", header="time,lat,lon,height,roll,pitch,heading",
           comments="", fmt="%.10f")
n = 100_000
dt = np.dtype([("time", "<f8"), ("range", "<f8"), ("scan_angle", "<f8"), ("intensity", "<u2"),
               ("return_number", "u1"), ("_r0", "u1"), ("strip", "<u2"), ("_r1", "<u2")])
m = np.zeros(n, dtype=dt)
m["time"] = t[0] + 1.0 + np.arange(n) * 1e-4
m["scan_angle"] = 30 * np.sin(2 * np.pi * 50 * (m["time"] - t[0]))
m["range"] = 1000 / np.cos(np.radians(m["scan_angle"])) + 5 * np.sin(np.arange(n))
m["intensity"] = np.arange(n) % 4096
m["return_number"] = 1 + np.arange(n) % 3
m["strip"] = 3 + (np.arange(n) >= n // 2)
header = bytearray(64)
header[0:8] = b"ALSMEAS1"
header[8:12] = (1).to_bytes(4, "little"); header[12:16] = (64).to_bytes(4, "little")
header[16:20] = (32).to_bytes(4, "little"); header[20:24] = (7).to_bytes(4, "little")
header[24:32] = n.to_bytes(8, "little")
with open(f"{d}/measurements.alsm", "wb") as f:
    f.write(header); m.tofile(f)
open(f"{d}/system.toml", "w").write(
    "[lever_arms]\nscanner = [0.12, -0.05, 0.25]\n[errors]\nboresight = [0.3, 0.3, 0.3]\nrange_bias = 0.02\n"
    "scan_angle_offset = 0.033\nlever_arm_scanner = [0.03, 0.03, 0.03]\n")
base = ["--trajectory", f"{d}/trajectory.csv", "--measurements", f"{d}/measurements.alsm",
        "--system", f"{d}/system.toml", "--quiet"]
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
    meas = m
    # LAS 1.4 stores the scan angle in steps of 0.006 degrees: half a step is 0.003.
    assert np.max(np.abs(np.asarray(f.scan_angle) * 0.006 - meas["scan_angle"])) <= 0.003 + 1e-9
    # Georeferenced points are not classified: ASPRS class 0 (created, never classified).
    assert np.all(np.asarray(f.classification) == 0)
    crs = f.header.parse_crs()
    assert crs is not None and crs.to_epsg() == 32611, crs
    print(f"laspy reads p.{ext}: {len(f.points)} points, coordinates within 0.05 mm of the CSV, "
          f"attributes identical, CRS EPSG:{crs.to_epsg()}")

# The simulator's truth.las and observed.las carry ASPRS classes: 2 ground, 6 building (roofs and
# walls), counted as summary.json counts the hits (the reduced scenario of crates/alscal/tests/cli_simulate.rs).
import json
open(f"{d}/sim.toml", "w").write("""[flight]
height = 250.0
run_in = 100.0
[flight.area]
length = 100.0
width = 400.0
cross_height = 350.0
[buildings]
count = 20
area = [300.0, 300.0]
[scanner]
pulse_rate = 10000.0
""")
sim = subprocess.run([exe, "simulate", "--scenario", f"{d}/sim.toml", "--output", f"{d}/sim", "--quiet"])
if sim.returncode == 0:
    summary = json.load(open(f"{d}/sim/summary.json"))
    t = laspy.read(f"{d}/sim/truth.las")
    c = np.asarray(t.classification)
    assert np.count_nonzero(c == 2) == summary["terrain_hits"], (np.count_nonzero(c == 2), summary)
    assert np.count_nonzero(c == 6) == summary["roof_hits"] + summary["wall_hits"]
    assert len(c) == summary["hits"]
    o = laspy.read(f"{d}/sim/observed.las")
    assert np.array_equal(np.asarray(o.classification), c)
    print(f"laspy reads truth.las: classes 2 ({np.count_nonzero(c == 2)}) and 6 ({np.count_nonzero(c == 6)}) "
          f"as summary.json counts terrain and roof + wall hits")
else:
    sys.exit("alscal simulate failed on the small scenario")
