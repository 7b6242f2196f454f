#!/usr/bin/env python3
"""An independent check of `alscal sensitivity --per-point`: the exact displacement
P*(p + p_typ) - P of every parameter component, in east/north/up at P, from an implementation of
docs/model.md sections 3-5 written here (the equation as in scripts/independent_georef.py; geodesy by
PROJ through pyproj), on random trajectories and systems with every error non-zero, both trajectory
references, ranges 50 m - 6 km, scan angles +-75 deg, latitudes to 89 deg, with the seed's typical
values (docs/model.md section 4) or a random error budget.

Usage: python3 scripts/independent_sensitivity.py target/release/alscal
"""
import math, os, random, subprocess, sys, tempfile
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pyproj

exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/alscal"
rng = random.Random(11)
to_ecef = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)

from model_ref import Rx, Ry, Rz, rpy, mat_to_quat, quat_to_mat, slerp, ned_to_ecef

to_geod = pyproj.Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)

# docs/model.md section 4: typical values (seed Table 4 and the project's choices).
TYPICAL = {"range_bias": 0.02, "range_scale_ppm": 20.0, "scan_angle_offset": 0.033,
           "scan_angle_scale_ppm": 100.0, "scan_plane_tilt": 0.02, "boresight": [0.3] * 3,
           "ins_attitude": [0.01] * 3, "lever_arm_scanner": [0.03] * 3, "lever_arm_antenna": [0.03] * 3,
           "gnss_bias_ned": [0.10] * 3, "time_offset": 1.7e-4}
SCALARS = ["range_bias", "range_scale_ppm", "scan_angle_offset", "scan_angle_scale_ppm", "scan_plane_tilt"]
VECTORS = [("boresight", "roll pitch yaw"), ("ins_attitude", "n e d"), ("lever_arm_scanner", "x y z"),
           ("lever_arm_antenna", "x y z"), ("gnss_bias_ned", "n e d")]
COMPONENTS = [(k, None) for k in SCALARS] + [(k, i) for k, names in VECTORS for i in range(3)] + [("time_offset", None)]
def name(k, i):
    if i is None: return k
    return k + "." + dict(VECTORS)[k].split()[i]

def point(epochs, t0, dt, n_ep, t, rho, alpha, E, V, mount, aL, aG, ref):
    tq = t + E["time_offset"]
    k = min(int((tq - t0) // dt), n_ep - 2)
    a, b = epochs[k], epochs[k + 1]
    u = (tq - a[0]) / (b[0] - a[0])
    lat = a[1] + u * (b[1] - a[1])
    dl = (b[2] - a[2] + 180) % 360 - 180
    lon = a[2] + u * dl
    h = a[3] + u * (b[3] - a[3])
    q = slerp(mat_to_quat(rpy(a[4], a[5], a[6])), mat_to_quat(rpy(b[4], b[5], b[6])), u)
    R_NG = quat_to_mat(q)
    R_GW = ned_to_ecef(lat, lon)
    rs = rho * (1 + E["range_scale_ppm"] * 1e-6) + E["range_bias"]
    al = math.radians(alpha * (1 + E["scan_angle_scale_ppm"] * 1e-6) + E["scan_angle_offset"])
    dvec = Ry(math.radians(E["scan_plane_tilt"])) @ np.array([0, math.sin(al), math.cos(al)])
    R_LN = rpy(*V["boresight"]) @ rpy(*mount)
    dR_NG = rpy(*V["ins_attitude"])
    a_L = np.array(aL) + np.array(V["lever_arm_scanner"])
    a_G = (np.array(aG) if ref == "antenna" else np.zeros(3)) + np.array(V["lever_arm_antenna"])
    tW = np.array(to_ecef.transform(lon, lat, h))
    # Relative to tW, so that the differences below do not lose digits to 6.4e6 m coordinates.
    return tW, R_GW @ np.array(V["gnss_bias_ned"]) + R_GW @ dR_NG @ R_NG @ (R_LN @ dvec * rs + a_L - a_G)

def enu_rows(p):
    lon, lat, _ = to_geod.transform(*p)
    la, lo = math.radians(lat), math.radians(lon)
    return np.array([[-math.sin(lo), math.cos(lo), 0],
                     [-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)],
                     [math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)]])

d = tempfile.mkdtemp(prefix="alscal-indep-sens-")
worst = 0.0
rows_checked = 0
for case in range(25):
    lat0 = rng.uniform(0, 89) * rng.choice([1, -1])
    lon0 = rng.uniform(-180, 180)
    n_ep = 6
    dt = rng.uniform(0.05, 1.0)
    t0 = rng.uniform(1000, 500000)
    hd0 = rng.uniform(-8, 8)
    epochs = []
    for k in range(n_ep):
        hd = (hd0 + k * rng.uniform(-3, 3)) % 360
        epochs.append((t0 + k * dt, lat0 + k * rng.uniform(-2e-4, 2e-4), lon0 + k * rng.uniform(-2e-4, 2e-4),
                       rng.uniform(300, 6000), rng.uniform(-10, 10), rng.uniform(-8, 8), hd))
    with open(f"{d}/traj.csv", "w") as f:
        f.write("time,lat,lon,height,roll,pitch,heading\n")
        for e in epochs:
            f.write(",".join(repr(v) for v in e) + "\n")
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
    typ = {k: (list(v) if isinstance(v, list) else v) for k, v in TYPICAL.items()}
    extra = []
    if case % 2 == 1:  # a random budget, every key given
        for k in SCALARS: typ[k] = TYPICAL[k] * rng.uniform(0.1, 5)
        for k, _ in VECTORS: typ[k] = [TYPICAL[k][0] * rng.uniform(0.1, 5) for _ in range(3)]
        typ["time_offset"] = rng.uniform(1e-5, 2e-3) * min(dt, 0.5)
        with open(f"{d}/budget.toml", "w") as f:
            f.write("[typical]\n")
            for k, v in typ.items(): f.write(f"{k} = {v!r}\n")
        extra = ["--budget", f"{d}/budget.toml"]
    meas = []
    for i in range(30):
        t = t0 + dt * rng.uniform(0.01, n_ep - 1.1)
        meas.append((t, rng.uniform(50, 6000), rng.uniform(-75, 75)))
    with open(f"{d}/meas.csv", "w") as f:
        f.write("time,range,scan_angle\n")
        for m in meas: f.write(",".join(repr(v) for v in m) + "\n")
    subprocess.run([exe, "sensitivity", "--trajectory", f"{d}/traj.csv", "--measurements", f"{d}/meas.csv",
                    "--system", f"{d}/sys.toml", "--output", f"{d}/out", "--per-point", f"{d}/pp.csv",
                    "--quiet"] + extra, check=True)
    lines = open(f"{d}/pp.csv").read().splitlines()
    assert lines[0] == "time,parameter,de,dn,du", lines[0]
    rows = [l.split(",") for l in lines[1:]]
    assert len(rows) == len(meas) * len(COMPONENTS), len(rows)
    args = (mount, aL, aG, ref)
    for j, (t, rho, alpha) in enumerate(meas):
        tW, rel = point(epochs, t0, dt, n_ep, t, rho, alpha, E, V, *args)
        R = enu_rows(tW + rel)
        for c, (k, i) in enumerate(COMPONENTS):
            E2 = dict(E); V2 = {kk: list(vv) for kk, vv in V.items()}
            if i is None: E2[k] = E[k] + typ[k]
            else: V2[k][i] = V[k][i] + typ[k][i]
            tW2, rel2 = point(epochs, t0, dt, n_ep, t, rho, alpha, E2, V2, *args)
            expected = R @ ((tW2 - tW) + (rel2 - rel))
            row = rows[j * len(COMPONENTS) + c]
            assert row[1] == name(k, i), (row[1], name(k, i))
            assert abs(float(row[0]) - t) < 1e-9
            got = np.array([float(x) for x in row[2:5]])
            worst = max(worst, float(np.linalg.norm(got - expected)))
            rows_checked += 1
print(f"independent sensitivity from docs/model.md vs alscal --per-point: {rows_checked} rows, worst difference {worst * 1000:.6f} mm")
assert worst < 1e-4, worst
