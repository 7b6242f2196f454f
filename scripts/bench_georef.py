#!/usr/bin/env python3
"""End-to-end georeferencing benchmark: generates N measurements (binary .alsm) and a 200 Hz
trajectory with numpy, runs `alscal georef` into LAS (and optionally CSV), and prints points
per second and peak memory (from the kernel's rusage of the child).

Usage: python3 scripts/bench_georef.py [--points 10000000] [--binary target/release/alscal] [--csv]
"""
import argparse, os, resource, subprocess, sys, tempfile, time
import numpy as np

ap = argparse.ArgumentParser()
ap.add_argument("--points", type=int, default=10_000_000)
ap.add_argument("--binary", default="target/release/alscal")
ap.add_argument("--csv", action="store_true", help="also time CSV output")
ap.add_argument("--keep", default=None, help="directory to keep the inputs in")
a = ap.parse_args()

d = a.keep or tempfile.mkdtemp(prefix="alscal-bench-")
os.makedirs(d, exist_ok=True)
rate = 500_000.0  # pulses per second of flight
dur = a.points / rate + 2.0
t = np.arange(0, dur, 1 / 200.0) + 300_000.0
s = 60.0 * (t - t[0])
traj = np.column_stack([
    t, 37.0 + s / 111_000.0, np.full_like(t, -119.0), 1000 + np.sin(t), 0.5 * np.sin(0.5 * t),
    0.3 * np.cos(0.3 * t), np.full_like(t, 0.0) + 0.5 * np.sin(0.1 * t)])
np.savetxt(os.path.join(d, "traj.csv"), traj, delimiter=",", header="time,lat,lon,height,roll,pitch,heading",
           comments="", fmt="%.10f")
dt = np.dtype([("time", "<f8"), ("range", "<f8"), ("scan_angle", "<f8"), ("intensity", "<u2"),
               ("return_number", "u1"), ("_r0", "u1"), ("strip", "<u2"), ("_r1", "<u2")])
m = np.zeros(a.points, dtype=dt)
m["time"] = t[0] + 1.0 + np.arange(a.points) / rate
m["scan_angle"] = 30 * np.sin(2 * np.pi * 50 * (m["time"] - t[0]))
m["range"] = 1000 / np.cos(np.radians(m["scan_angle"]))
m["intensity"] = np.arange(a.points) % 1000
m["return_number"] = 1
m["strip"] = 1
header = bytearray(64)
header[0:8] = b"ALSMEAS1"
header[8:12] = (1).to_bytes(4, "little"); header[12:16] = (64).to_bytes(4, "little")
header[16:20] = (32).to_bytes(4, "little"); header[20:24] = (7).to_bytes(4, "little")
header[24:32] = a.points.to_bytes(8, "little")
with open(os.path.join(d, "meas.alsm"), "wb") as f:
    f.write(header); m.tofile(f)
open(os.path.join(d, "system.toml"), "w").write("[errors]\nboresight = [0.3, 0.3, 0.3]\nrange_bias = 0.02\n")
# Free the generated arrays: the child's peak RSS as the kernel reports it includes what the
# forked Python image held before exec.
del m, traj, t, s
import gc; gc.collect()

def run(out):
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    subprocess.run([a.binary, "georef", "--trajectory", os.path.join(d, "traj.csv"), "--measurements",
                    os.path.join(d, "meas.alsm"), "--system", os.path.join(d, "system.toml"),
                    "--output", os.path.join(d, out), "--quiet"], check=True)
    el = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    print(f"{out}: {a.points} points in {el:.2f} s wall = {a.points / el / 1e6:.2f} M points/s; "
          f"peak RSS {peak / 1024:.0f} MB" + ("" if peak > before else " (max over children so far)")
          + f"; load average {os.getloadavg()[0]:.1f}")
    os.remove(os.path.join(d, out))

run("out.las")
if a.csv:
    run("out.csv")
