#!/usr/bin/env python3
"""An independent implementation of docs/model.md sections 3-4, run against `alscal georef` through
its files (CSV in, CSV out), as the project's external checks do: random trajectories with
headings crossing north, random systems with every error non-zero, both trajectory references,
ranges 50 m - 6 km, scan angles +-75 deg, latitudes equator to 89 deg.

Geodetic -> ECEF by PROJ (pyproj), rotations written out from docs/model.md, attitude interpolation
by quaternion slerp written here. Usage: python3 scripts/independent_georef.py target/release/alscal
"""
import math, os, random, subprocess, sys, tempfile
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pyproj

exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/alscal"
rng = random.Random(7)
to_ecef = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)

from model_ref import point

d = tempfile.mkdtemp(prefix="alscal-indep-")
worst = 0.0
cases = 0
for case in range(40):
    lat0 = rng.uniform(0, 89) * rng.choice([1, -1])
    lon0 = rng.uniform(-180, 180)
    n_ep = 6
    dt = rng.uniform(0.005, 1.0)
    t0 = rng.uniform(1000, 500000)
    hd0 = rng.uniform(-8, 8)
    epochs = []
    for k in range(n_ep):
        hd = (hd0 + k * rng.uniform(-3, 3)) % 360  # crosses north in most cases
        epochs.append((t0 + k * dt, lat0 + k * rng.uniform(-2e-4, 2e-4), lon0 + k * rng.uniform(-2e-4, 2e-4),
                       rng.uniform(300, 6000), rng.uniform(-10, 10), rng.uniform(-8, 8), hd))
    with open(f"{d}/traj.csv", "w") as f:
        f.write("time,lat,lon,height,roll,pitch,heading,ignored\n")
        for e in epochs:
            f.write(",".join(repr(v) for v in e) + ",0\n")
    E = {"range_bias": rng.uniform(-0.1, 0.1), "range_scale_ppm": rng.uniform(-50, 50),
         "scan_angle_offset": rng.uniform(-0.1, 0.1), "scan_angle_scale_ppm": rng.uniform(-300, 300),
         "scan_plane_tilt": rng.uniform(-0.1, 0.1), "time_offset": rng.uniform(-1e-3, 1e-3) * min(dt, 0.5)}
    V = {k: [rng.uniform(-s, s) for _ in range(3)] for k, s in
         [("boresight", 0.5), ("ins_attitude", 0.05), ("lever_arm_scanner", 0.1), ("lever_arm_antenna", 0.1),
          ("gnss_bias_ned", 0.3)]}
    mount = [rng.uniform(-5, 5) for _ in range(3)]
    aL = [rng.uniform(-2, 2) for _ in range(3)]
    aG = [rng.uniform(-2, 2) for _ in range(3)]
    ref = rng.choice(["imu", "antenna"])
    with open(f"{d}/sys.toml", "w") as f:
        f.write(f'[trajectory]\nreference = "{ref}"\n[lever_arms]\nscanner = {aL!r}\nantenna = {aG!r}\n')
        f.write(f"[mounting]\nroll = {mount[0]!r}\npitch = {mount[1]!r}\nyaw = {mount[2]!r}\n[errors]\n")
        for k, v in E.items(): f.write(f"{k} = {v!r}\n")
        for k, v in V.items(): f.write(f"{k} = {v!r}\n")
    meas = []
    # Every other case is a conical (Palmer) scanner: each pulse has an along-track angle beta
    # (degrees, the beam rotated about the scanner y axis), written as the along_angle column.
    conical = case % 2 == 1
    for i in range(50):
        t = t0 + dt * rng.uniform(0.01, n_ep - 1.01)
        meas.append((t, rng.uniform(50, 6000), rng.uniform(-75, 75), rng.uniform(-25, 25) if conical else 0.0))
    with open(f"{d}/meas.csv", "w") as f:
        if conical:
            f.write("time,range,scan_angle,along_angle\n")
            for m in meas: f.write(",".join(repr(v) for v in m) + "\n")
        else:
            f.write("time,range,scan_angle\n")
            for m in meas: f.write(",".join(repr(v) for v in m[:3]) + "\n")
    subprocess.run([exe, "georef", "--trajectory", f"{d}/traj.csv", "--measurements", f"{d}/meas.csv",
                    "--system", f"{d}/sys.toml", "--output", f"{d}/out.csv", "--quiet"], check=True)
    out = np.genfromtxt(f"{d}/out.csv", delimiter=",", names=True)
    sysd = {"ref": ref, "aL": aL, "aG": aG, "mount": mount, "E": E, "V": V}
    for (t, rho, alpha, beta), row in zip(meas, out):
        # docs/model.md section 4 in numpy (model_ref.point); the tilt and the pulse's along-track
        # angle enter as two rotations about y.
        P = point(epochs, sysd, to_ecef, t, rho, alpha, beta)
        got = np.array([row["x"], row["y"], row["z"]])
        worst = max(worst, float(np.linalg.norm(got - P)))
        cases += 1
print(f"independent implementation of docs/model.md vs alscal georef: {cases} points, worst difference {worst * 1000:.6f} mm")
assert worst < 1e-3, worst
