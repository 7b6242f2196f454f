#!/usr/bin/env python3
"""Peak memory of a large LAS conversion: generates a LAS 1.2 file (point format 1, WGS 84 /
UTM 11N) of N points (default 50 million, 1.4 GB) with laspy in 1-million-point chunks, and a
200 Hz trajectory covering it, then runs `alscal measurements` (LAS -> .alsm, and with --las-out
also LAS -> LAS 1.4 with extra bytes) under /usr/bin/time -v and prints the peak resident set size
of the alscal process alone (not of this Python process) and points per second.
Exits non-zero if the peak exceeds --limit-mb (default 500).

Usage: python3 scripts/bench_las_memory.py [--points 50000000] [--binary target/release/alscal]
                                            [--las-out] [--keep DIR]
"""
import argparse, os, re, shutil, subprocess, sys, tempfile, time
import laspy, numpy as np
from pyproj import CRS

ap = argparse.ArgumentParser()
ap.add_argument("--points", type=int, default=50_000_000)
ap.add_argument("--binary", default="target/release/alscal")
ap.add_argument("--las-out", action="store_true", help="also convert LAS -> LAS with extra bytes")
ap.add_argument("--limit-mb", type=float, default=500.0)
ap.add_argument("--keep", default=None, help="directory to keep the files in")
a = ap.parse_args()

d = a.keep or tempfile.mkdtemp(prefix="alscal-lasmem-")
os.makedirs(d, exist_ok=True)
rate = 500_000.0  # points per second of flight
t0 = 400_000.0
dur = a.points / rate + 2.0
# Trajectory: due north at 60 m/s, 1000 m above the ellipsoid, level (UTM 11N near 37.5°N, -117°E).
t = np.arange(0, dur, 1 / 200.0) + t0
traj = np.column_stack([t, 37.5 + 60.0 * (t - t0) / 111_000.0, np.full_like(t, -117.0), np.full_like(t, 1000.0),
                        np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)])
np.savetxt(os.path.join(d, "traj.csv"), traj, delimiter=",", header="time,lat,lon,height,roll,pitch,heading",
           comments="", fmt="%.10f")
open(os.path.join(d, "system.toml"), "w").write("[mounting]\nroll = 0.0\n")
las_path = os.path.join(d, "big.las")
if not os.path.exists(las_path) or laspy.open(las_path).header.point_count != a.points:
    h = laspy.LasHeader(point_format=1, version="1.2")
    h.scales = np.array([0.01, 0.01, 0.01])
    h.offsets = np.array([500000.0, 4150000.0, 0.0])
    h.add_crs(CRS.from_epsg(32611))
    start = time.time()
    with laspy.open(las_path, mode="w", header=h) as w:
        chunk = 1_000_000
        for i in range(0, a.points, chunk):
            n = min(chunk, a.points - i)
            k = np.arange(i, i + n)
            tt = t0 + 1.0 + k / rate
            ang = np.radians(30 * np.sin(2 * np.pi * 50 * (tt - t0)))
            p = laspy.ScaleAwarePointRecord.zeros(n, header=h)
            # Along-track: the aircraft's northing; across: 1000 m · tan(angle) east of the track.
            p.x = 500000.0 + 1000.0 * np.tan(ang)  # -117° is zone 11N's central meridian: easting 500 km
            p.y = 4150000.0 + 60.0 * (tt - t0)
            p.z = np.zeros(n)
            p.gps_time = tt
            p.intensity = (k % 1000).astype(np.uint16)
            p.return_number = np.ones(n, dtype=np.uint8)
            p.number_of_returns = np.ones(n, dtype=np.uint8)
            p.scan_angle_rank = np.degrees(ang).round().astype(np.int8)
            p.point_source_id = (1 + k // 10_000_000).astype(np.uint16)
            w.write_points(p)
    print(f"wrote {a.points} points ({os.path.getsize(las_path) / 1e9:.2f} GB) in {time.time() - start:.0f} s")

def run(out):
    cmd = ["/usr/bin/time", "-v", a.binary, "measurements", "--las", las_path, "--trajectory",
           os.path.join(d, "traj.csv"), "--system", os.path.join(d, "system.toml"), "--output", out, "--quiet"]
    start = time.time()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.time() - start
    if r.returncode != 0:
        sys.exit(f"alscal failed:\n{r.stderr}")
    kb = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", r.stderr).group(1))
    mb = kb / 1024.0
    print(f"{os.path.basename(out)}: {a.points} points in {wall:.1f} s ({a.points / wall / 1e6:.2f} M points/s), "
          f"peak RSS of alscal {mb:.0f} MB (limit {a.limit_mb:.0f} MB), output {os.path.getsize(out) / 1e9:.2f} GB")
    os.remove(out)
    return mb

peaks = [run(os.path.join(d, "m.alsm"))]
if a.las_out:
    peaks.append(run(os.path.join(d, "m.las")))
if not a.keep:
    shutil.rmtree(d)
if max(peaks) > a.limit_mb:
    sys.exit(f"peak memory {max(peaks):.0f} MB exceeds {a.limit_mb:.0f} MB")
