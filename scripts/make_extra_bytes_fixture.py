#!/usr/bin/env python3
"""Makes tests/data/las/formats/extra_scaled.las with laspy (an independent LAS implementation):
20 points of LAS 1.4 point format 6 with extra bytes whose descriptors carry scale and/or offset
(LAS 1.4 R15 Table 24, options bits 3 and 4), an unscaled f64 and a 3-element array (deprecated
type, skipped by alscal but sized), and tests/data/las/formats/extra_scaled.csv: laspy's decoded
values (raw * scale + offset), the reference for alscal's reader.
Usage: python3 scripts/make_extra_bytes_fixture.py (from the repository root)."""
import laspy, numpy as np
from pyproj import CRS

out = "tests/data/las/formats/extra_scaled"
rng = np.random.default_rng(17)
n = 20
h = laspy.LasHeader(point_format=6, version="1.4")
h.scales = np.array([0.001, 0.001, 0.001])
h.offsets = np.array([320000.0, 4181000.0, 0.0])
h.add_crs(CRS.from_epsg(32611))
fields = [
    # name, type, scale, offset
    ("sigma_u16", np.uint16, 0.01, 100.0),  # scale and offset
    ("depth_i32", np.int32, 1e-3, 0.0),  # scale only (offset bit cleared below)
    ("flag_u8", np.uint8, 1.0, -5.0),  # offset only (scale bit cleared below)
    ("vec3", "3f8", None, None),  # an array: sized, not decoded
    ("range_f64", np.float64, None, None),  # unscaled
    ("angle_i16", np.int16, 0.006, 0.5),  # signed with scale and offset
]
for name, t, sc, off in fields:
    h.add_extra_dim(laspy.ExtraBytesParams(
        name=name, type=t, description=name,
        scales=None if sc is None else np.array([sc]),
        offsets=None if off is None else np.array([off])))
las = laspy.LasData(h)
las.x = 320000 + rng.uniform(0, 500, n)
las.y = 4181000 + rng.uniform(0, 500, n)
las.z = rng.uniform(2000, 3000, n)
las.gps_time = 400825.0 + np.sort(rng.uniform(0, 1, n))
las.sigma_u16 = 100.0 + rng.integers(0, 65535, n) * 0.01
las.depth_i32 = rng.integers(-2**31, 2**31 - 1, n) * 1e-3
las.flag_u8 = -5.0 + rng.integers(0, 255, n)
las.vec3 = rng.uniform(-1, 1, (n, 3))
las.range_f64 = rng.uniform(500, 5000, n)
las.angle_i16 = 0.5 + rng.integers(-32768, 32767, n) * 0.006
las.write(f"{out}.las")

# laspy writes scale and offset together; clear one bit in two descriptors (the spec allows either
# alone) and put a wrong value in the unused slot, which a reader must ignore.
b = bytearray(open(f"{out}.las", "rb").read())
for name, bit, slot in [(b"depth_i32", 0x10, 136), (b"flag_u8", 0x08, 112)]:
    d = b.index(name + b"\0") - 4  # descriptor start: reserved[2], data_type, options, name[32]
    assert b[d + 3] & bit
    b[d + 3] &= ~bit & 0xFF
    b[d + slot:d + slot + 8] = np.float64(777.0).tobytes()
open(f"{out}.las", "wb").write(bytes(b))

f = laspy.read(f"{out}.las")
structs = [s for v in f.header.vlrs if hasattr(v, "extra_bytes_structs") for s in v.extra_bytes_structs]
assert [(s.scale is None, s.offset is None) for s in structs][1:3] == [(False, True), (True, False)]
names = ["sigma_u16", "depth_i32", "flag_u8", "range_f64", "angle_i16"]
rows = [",".join(["index"] + names)]
for i in range(n):
    rows.append(",".join([str(i)] + [repr(float(np.asarray(getattr(f, k))[i])) for k in names]))
open(f"{out}.csv", "w").write("\n".join(rows) + "\n")
print(f"wrote {out}.las and {out}.csv ({n} points, fields {list(f.point_format.extra_dimension_names)})")
