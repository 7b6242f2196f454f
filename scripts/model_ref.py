"""docs/model.md section 3 written out in numpy for the independent checks
(`independent_georef.py`, `independent_sensitivity.py`): the elementary rotations, the project's
Rz(yaw)·Ry(pitch)·Rx(roll) convention (degrees), quaternions and slerp for attitude interpolation,
and the NED -> ECEF rotation from its column definition. Nothing here comes from alscal's Rust code.
"""
import math
import numpy as np

def Rx(a):
    c, s = math.cos(a), math.sin(a); return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
def Ry(a):
    c, s = math.cos(a), math.sin(a); return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
def Rz(a):
    c, s = math.cos(a), math.sin(a); return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
def rpy(r, p, y):  # degrees
    return Rz(math.radians(y)) @ Ry(math.radians(p)) @ Rx(math.radians(r))

def mat_to_quat(m):
    w = math.sqrt(max(0.0, 1 + m[0, 0] + m[1, 1] + m[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + m[0, 0] - m[1, 1] - m[2, 2])) / 2, m[2, 1] - m[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - m[0, 0] + m[1, 1] - m[2, 2])) / 2, m[0, 2] - m[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - m[0, 0] - m[1, 1] + m[2, 2])) / 2, m[1, 0] - m[0, 1])
    q = np.array([w, x, y, z]); return q / np.linalg.norm(q)
def quat_to_mat(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
def slerp(q0, q1, u):
    d = float(np.dot(q0, q1))
    if d < 0: q1, d = -q1, -d
    if d > 1 - 1e-15: q = q0 + u * (q1 - q0); return q / np.linalg.norm(q)
    th = math.acos(d)
    return (math.sin((1 - u) * th) * q0 + math.sin(u * th) * q1) / math.sin(th)

def ned_to_ecef(lat, lon):
    la, lo = math.radians(lat), math.radians(lon)
    N = [-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)]
    E = [-math.sin(lo), math.cos(lo), 0.0]
    D = [-math.cos(la) * math.cos(lo), -math.cos(la) * math.sin(lo), -math.sin(la)]
    return np.array([N, E, D]).T

def system_from_toml(doc):
    """A system file (docs/formats.md) as parsed by tomllib -> the dict `point` takes."""
    e = dict(doc.get("errors", {}))
    zero3 = [0.0, 0.0, 0.0]
    m = doc.get("mounting", {})
    return {
        "ref": doc.get("trajectory", {}).get("reference", "imu"),
        "aL": doc.get("lever_arms", {}).get("scanner", zero3),
        "aG": doc.get("lever_arms", {}).get("antenna", zero3),
        "mount": [m.get("roll", 0.0), m.get("pitch", 0.0), m.get("yaw", 0.0)],
        "E": {k: e.get(k, 0.0) for k in ["range_bias", "range_scale_ppm", "scan_angle_offset",
                                          "scan_angle_scale_ppm", "scan_plane_tilt", "time_offset"]},
        "V": {k: e.get(k, zero3) for k in ["boresight", "ins_attitude", "lever_arm_scanner",
                                            "lever_arm_antenna", "gnss_bias_ned"]},
    }

def point(epochs, sysd, to_ecef, t, rho, alpha, beta=0.0, k=None):
    """docs/model.md section 4 for one pulse: `epochs` rows (time, lat, lon, h, roll, pitch, heading),
    degrees; `to_ecef` a geodetic -> ECEF transform (pyproj); range m, scan angle and along-track
    angle degrees (the beam Ry(tilt) Ry(beta) (0, sin a, cos a)). `k` the epoch index if known."""
    E, V = sysd["E"], sysd["V"]
    tq = t + E["time_offset"]
    if k is None:
        lo_, hi_ = 0, len(epochs) - 1
        while hi_ - lo_ > 1:
            mid = (lo_ + hi_) // 2
            if epochs[mid][0] <= tq: lo_ = mid
            else: hi_ = mid
        k = lo_
    a, b = epochs[k], epochs[k + 1]
    u = (tq - a[0]) / (b[0] - a[0])
    lat = a[1] + u * (b[1] - a[1])
    dl = (b[2] - a[2] + 180) % 360 - 180
    lon = a[2] + u * dl
    h = a[3] + u * (b[3] - a[3])
    R_NG = quat_to_mat(slerp(mat_to_quat(rpy(a[4], a[5], a[6])), mat_to_quat(rpy(b[4], b[5], b[6])), u))
    R_GW = ned_to_ecef(lat, lon)
    rs = rho * (1 + E["range_scale_ppm"] * 1e-6) + E["range_bias"]
    al = math.radians(alpha * (1 + E["scan_angle_scale_ppm"] * 1e-6) + E["scan_angle_offset"])
    dvec = Ry(math.radians(E["scan_plane_tilt"])) @ Ry(math.radians(beta)) @ np.array([0, math.sin(al), math.cos(al)])
    R_LN = rpy(*V["boresight"]) @ rpy(*sysd["mount"])
    dR_NG = rpy(*V["ins_attitude"])
    a_L = np.array(sysd["aL"]) + np.array(V["lever_arm_scanner"])
    a_G = (np.array(sysd["aG"]) if sysd["ref"] == "antenna" else np.zeros(3)) + np.array(V["lever_arm_antenna"])
    tW = np.array(to_ecef.transform(lon, lat, h))
    return tW + R_GW @ np.array(V["gnss_bias_ned"]) + R_GW @ dR_NG @ R_NG @ (R_LN @ dvec * rs + a_L - a_G)
