"""MODEL.md section 3 written out in numpy for the independent checks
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
