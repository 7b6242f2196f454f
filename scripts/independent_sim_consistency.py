#!/usr/bin/env python3
"""The simulator's consistency, checked from outside: `alscal simulate` on small noise-free scenarios
(a sawtooth and a Palmer scanner, each trajectory reference), then docs/model.md section 4 in numpy
(`model_ref.point`, PROJ for geodetic -> ECEF) applied to the simulator's recorded measurements
(`measurements.csv`), its truth-rate navigation trajectory (`trajectory_truth.csv`) and the
injected errors (`truth.toml`) must give back the true hit points (`truth.csv`) to 1 mm.

Usage: python3 scripts/independent_sim_consistency.py target/release/alscal
"""
import csv, os, subprocess, sys, tempfile, tomllib
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pyproj
from model_ref import point, system_from_toml

exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/alscal"
to_ecef = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)

SCENARIO = """
seed = {seed}
[flight]
speed = 100.0
height = 250.0
run_in = 100.0
[flight.area]
length = 100.0
width = 80.0
cross_height = 350.0
[buildings]
count = 12
area = [160.0, 160.0]
[scanner]
pulse_rate = 10000.0
pattern = "{pattern}"
fov = {fov}
[system]
reference = "{reference}"
[noise]
[output]
csv_max_pulses = 10000000
"""

def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))

d = tempfile.mkdtemp(prefix="alscal-simcheck-")
overall = 0.0
for seed, pattern, fov, reference in [(1, "sawtooth", 60.0, "imu"), (2, "palmer", 40.0, "antenna"),
                                      (3, "palmer", 40.0, "imu"), (4, "polygon", 60.0, "antenna")]:
    out = os.path.join(d, f"{pattern}-{reference}")
    scen = os.path.join(d, f"{pattern}-{reference}.toml")
    with open(scen, "w") as f:
        f.write(SCENARIO.format(seed=seed, pattern=pattern, fov=fov, reference=reference))
    subprocess.run([exe, "simulate", "--scenario", scen, "--output", out, "--quiet"], check=True)
    with open(os.path.join(out, "truth.toml"), "rb") as f:
        sysd = system_from_toml(tomllib.load(f))
    epochs = [tuple(float(r[k]) for k in ["time", "lat", "lon", "height", "roll", "pitch", "heading"])
              for r in rows(os.path.join(out, "trajectory_truth.csv"))]
    meas = rows(os.path.join(out, "measurements.csv"))
    truth = rows(os.path.join(out, "truth.csv"))
    assert len(meas) == len(truth) > 1000, (len(meas), len(truth))
    has_beta = "along_angle" in meas[0]
    assert has_beta == (pattern == "palmer"), "only a conical scanner records the along-track angle"
    worst = 0.0
    k = 0
    tq0 = sysd["E"]["time_offset"]
    for m, t in zip(meas, truth):
        tq = float(m["time"]) + tq0
        # The truth trajectory is sampled at a regular rate: walk the epoch index forward.
        while k + 2 < len(epochs) and epochs[k + 1][0] <= tq:
            k += 1
        while k > 0 and epochs[k][0] > tq:
            k -= 1
        beta = float(m["along_angle"]) if has_beta else 0.0
        p = point(epochs, sysd, to_ecef, float(m["time"]), float(m["range"]), float(m["scan_angle"]), beta, k)
        worst = max(worst, float(np.linalg.norm(p - np.array([float(t["x"]), float(t["y"]), float(t["z"])]))))
    print(f"{pattern:9s} {reference:8s}: {len(meas)} returns, worst |independent - truth| {worst * 1000:.6f} mm")
    overall = max(overall, worst)
# The simulator's contract is 1 mm (docs/simulator.md, *Consistency*); double-precision rounding of
# ECEF at 6400 km is ~1e-9 m.
assert overall < 1e-3, overall
print(f"independent implementation of docs/model.md vs the simulator's truth: worst {overall * 1000:.6f} mm")
