//! The scene: terrain plus buildings, and the first hit of a laser pulse with it.
//!
//! Buildings are polyhedra (walls and flat, gabled or hipped roofs) built in each building's own
//! local east/north/up frame, so their walls are truly vertical and their roofs are exact planes,
//! then expressed in the scene's local frame ([`LocalFrame`]: east/north/up at the scene
//! origin, a rigid transform of ECEF, so planes stay planes). Their triangles sit in a bounding
//! volume hierarchy ([`Bvh`]).
//!
//! **Why our own BVH.** The ray tests must be `f64` (1 mm at kilometres of range is 10⁻⁷ relative,
//! beyond `f32`'s 6·10⁻⁸ once coordinates reach kilometres), the scene is small (about 14
//! triangles per building, 14 000 for 1 000 buildings) and static, and the traversal is 60 lines
//! that the tests check against brute force. The `bvh` crate works in `f32` by default through
//! nalgebra/glam versions other than the workspace's; nothing it would add is needed here.
//!
//! The first hit is the nearer of the buildings' hit and the terrain's ([`crate::terrain`]);
//! buildings are tested first, and the terrain search stops at the building's distance.

use crate::scenario::{BuildingSpec, RoofKind};
use crate::terrain::Terrain;
use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, geodetic_to_ecef, r_ecef_enu, Geodetic};
use nalgebra::{Matrix3, Vector3};

/// A local east/north/up Cartesian frame at a point on the ellipsoid (a rigid transform of ECEF).
#[derive(Copy, Clone, Debug)]
pub struct LocalFrame {
    /// ECEF of the origin.
    pub origin: Vector3<f64>,
    /// ECEF → ENU rotation.
    pub r: Matrix3<f64>,
    /// Latitude of the origin, radians.
    pub lat: f64,
    /// Longitude of the origin, radians.
    pub lon: f64,
}

impl LocalFrame {
    /// The frame at geodetic `(lat, lon)` (radians), height 0.
    pub fn new(lat: f64, lon: f64) -> Self {
        Self {
            origin: geodetic_to_ecef(&Geodetic::new(lat, lon, 0.0)).v,
            r: r_ecef_enu(lat, lon).m,
            lat,
            lon,
        }
    }
    /// ECEF → local.
    #[inline]
    pub fn to_local(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.r * (p - self.origin)
    }
    /// Local → ECEF.
    #[inline]
    pub fn to_ecef(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.r.transpose() * p + self.origin
    }
    /// Geodetic latitude and longitude (radians) of the point `(east, north)` of the tangent
    /// plane, projected along the ellipsoid normal: how plan coordinates in metres become positions.
    pub fn en_to_latlon(&self, e: f64, n: f64) -> (f64, f64) {
        let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(self.to_ecef(&Vector3::new(e, n, 0.0))));
        (g.lat, g.lon)
    }
    /// Tangent-plane `(east, north)` of geodetic `(lat, lon)` (radians): the inverse of
    /// [`LocalFrame::en_to_latlon`] to second order (used only to place things, never for truth).
    pub fn latlon_to_en(&self, lat: f64, lon: f64) -> (f64, f64) {
        let p = self.to_local(&geodetic_to_ecef(&Geodetic::new(lat, lon, 0.0)).v);
        (p.x, p.y)
    }
}

/// What a face of a building is.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum FaceKind {
    /// A roof plane.
    Roof,
    /// A wall.
    Wall,
}

/// One planar face of a building, in the scene frame: `normal · x = offset`.
#[derive(Clone, Debug)]
pub struct Face {
    /// Index of the building.
    pub building: u32,
    /// Roof or wall.
    pub kind: FaceKind,
    /// Unit normal, scene frame (its sign follows the vertex order).
    pub normal: Vector3<f64>,
    /// Plane offset.
    pub offset: f64,
    /// The convex polygon, scene frame.
    pub vertices: Vec<Vector3<f64>>,
}

/// A triangle of a face, scene frame.
#[derive(Copy, Clone, Debug)]
struct Triangle {
    v0: Vector3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    face: u32,
}

#[derive(Copy, Clone, Debug)]
struct Node {
    min: [f64; 3],
    max: [f64; 3],
    /// Leaf: first triangle; inner: right child (the left child follows the node).
    index: u32,
    /// Number of triangles (0 for inner nodes).
    count: u32,
}

/// A bounding volume hierarchy over triangles (median split on the longest axis, leaves of at
/// most 4 triangles, depth-first layout).
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<Triangle>,
}

impl Bvh {
    fn build(mut tris: Vec<Triangle>) -> Self {
        let mut nodes = Vec::with_capacity(2 * tris.len() / 2 + 1);
        if !tris.is_empty() {
            let n = tris.len();
            build_node(&mut tris, 0, n, &mut nodes);
        }
        Self { nodes, tris }
    }

    /// Nearest hit with `t` in `(t_min, t_max)`: `(t, face)`.
    #[inline]
    fn intersect(&self, o: &Vector3<f64>, d: &Vector3<f64>, t_min: f64, t_max: f64) -> Option<(f64, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv = [1.0 / d.x, 1.0 / d.y, 1.0 / d.z];
        let oa = [o.x, o.y, o.z];
        let mut best = t_max;
        let mut face = None;
        let mut stack = [0u32; 64];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            if !slab(&node.min, &node.max, &oa, &inv, t_min, best) {
                continue;
            }
            if node.count > 0 {
                let first = node.index as usize;
                for tri in &self.tris[first..first + node.count as usize] {
                    if let Some(t) = triangle_hit(tri, o, d) {
                        if t > t_min && t < best {
                            best = t;
                            face = Some(tri.face);
                        }
                    }
                }
            } else {
                let idx = stack[sp] + 1; // left child follows
                stack[sp] = node.index;
                stack[sp + 1] = idx;
                sp += 2;
            }
        }
        face.map(|f| (best, f))
    }
}

fn bounds(tris: &[Triangle]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for t in tris {
        for v in [t.v0, t.v0 + t.e1, t.v0 + t.e2] {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
    }
    // Pad by 1 µm so flat boxes (a horizontal roof) are hit robustly.
    for k in 0..3 {
        lo[k] -= 1e-6;
        hi[k] += 1e-6;
    }
    (lo, hi)
}

fn build_node(tris: &mut [Triangle], start: usize, end: usize, nodes: &mut Vec<Node>) -> usize {
    let (min, max) = bounds(&tris[start..end]);
    let me = nodes.len();
    nodes.push(Node {
        min,
        max,
        index: start as u32,
        count: (end - start) as u32,
    });
    if end - start <= 4 {
        return me;
    }
    let axis = (0..3)
        .max_by(|a, b| (max[*a] - min[*a]).total_cmp(&(max[*b] - min[*b])))
        .unwrap_or(0);
    let centroid = |t: &Triangle| t.v0[axis] + (t.e1[axis] + t.e2[axis]) / 3.0;
    let mid = (start + end) / 2;
    tris[start..end].select_nth_unstable_by(mid - start, |a, b| centroid(a).total_cmp(&centroid(b)));
    build_node(tris, start, mid, nodes);
    let right = build_node(tris, mid, end, nodes);
    nodes[me].count = 0;
    nodes[me].index = right as u32;
    me
}

#[inline]
fn slab(min: &[f64; 3], max: &[f64; 3], o: &[f64; 3], inv: &[f64; 3], t_min: f64, t_max: f64) -> bool {
    let (mut t0, mut t1) = (t_min, t_max);
    for k in 0..3 {
        let a = (min[k] - o[k]) * inv[k];
        let b = (max[k] - o[k]) * inv[k];
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        // NaN (0 · ∞ on a slab plane) leaves the interval unchanged.
        if lo > t0 {
            t0 = lo;
        }
        if hi < t1 {
            t1 = hi;
        }
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Möller–Trumbore ray/triangle intersection (f64), the distance along `d` (unit) if any.
#[inline]
fn triangle_hit(tri: &Triangle, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<f64> {
    let p = d.cross(&tri.e2);
    let det = tri.e1.dot(&p);
    if det.abs() < 1e-14 {
        return None;
    }
    let inv = 1.0 / det;
    let tv = o - tri.v0;
    let u = tv.dot(&p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = tv.cross(&tri.e1);
    let v = d.dot(&q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(tri.e2.dot(&q) * inv)
}

/// A placed building: its specification and the heights it was built at.
#[derive(Clone, Debug)]
pub struct Building {
    /// The specification (centre in scene metres, sizes, roof).
    pub spec: BuildingSpec,
    /// Ellipsoidal height of the wall bottoms (below the lowest ground under the footprint), metres.
    pub base: f64,
    /// Ellipsoidal height of the eaves, metres.
    pub eaves: f64,
}

/// What a pulse hit.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Surface {
    /// The terrain.
    Terrain,
    /// A roof plane of building `building` (face index `face`).
    Roof {
        /// Building index.
        building: u32,
        /// Face index in [`Scene::faces`].
        face: u32,
    },
    /// A wall.
    Wall {
        /// Building index.
        building: u32,
        /// Face index.
        face: u32,
    },
}

/// The first hit of a pulse.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Hit {
    /// Distance from the scanner along the beam, metres.
    pub range: f64,
    /// The surface hit.
    pub surface: Surface,
}

/// Terrain, buildings and the acceleration structure.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The scene frame: east/north/up at the origin.
    pub frame: LocalFrame,
    /// The terrain.
    pub terrain: Terrain,
    /// The buildings.
    pub buildings: Vec<Building>,
    /// Every building face.
    pub faces: Vec<Face>,
    bvh: Bvh,
}

impl Scene {
    /// Builds the scene; buildings stand on the terrain (walls from 1 m below the lowest ground
    /// under the footprint, eaves `wall_height` above the highest).
    pub fn new(frame: LocalFrame, terrain: Terrain, specs: &[BuildingSpec]) -> Result<Self, String> {
        Self::with_optional(frame, terrain, specs, &[]).map(|(s, _)| s)
    }

    /// As [`Scene::new`], with `optional` buildings that are left out (and counted) where they
    /// would stand outside the DEM or on nodata; the `required` ones are an error there.
    pub fn with_optional(
        frame: LocalFrame,
        terrain: Terrain,
        required: &[BuildingSpec],
        optional: &[BuildingSpec],
    ) -> Result<(Self, usize), String> {
        let mut buildings = Vec::new();
        let mut faces = Vec::new();
        let mut tris = Vec::new();
        let mut skipped = 0;
        for (k, spec) in required.iter().chain(optional).enumerate() {
            match build(&frame, &terrain, spec, buildings.len() as u32, &mut faces, &mut tris) {
                Ok(b) => buildings.push(b),
                Err(_) if k >= required.len() => skipped += 1,
                Err(e) => return Err(e),
            }
        }
        Ok((
            Self {
                frame,
                terrain,
                buildings,
                faces,
                bvh: Bvh::build(tris),
            },
            skipped,
        ))
    }

    /// The first hit of the pulse leaving `o` along the unit vector `u` (both ECEF) within `max_range`.
    #[inline]
    pub fn cast(&self, o: &Vector3<f64>, u: &Vector3<f64>, max_range: f64) -> Option<Hit> {
        let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(*o));
        self.cast_near(o, u, max_range, &g, 0.0)
    }

    /// As [`Scene::cast`], given the geodetic position `near` of a point within `distance` metres
    /// of `o` (see [`Terrain::intersect_from`]).
    #[inline]
    pub fn cast_near(
        &self,
        o: &Vector3<f64>,
        u: &Vector3<f64>,
        max_range: f64,
        near: &Geodetic,
        distance: f64,
    ) -> Option<Hit> {
        let ol = self.frame.to_local(o);
        let ul = self.frame.r * u;
        let building = self.bvh.intersect(&ol, &ul, 0.0, max_range);
        let limit = building.map_or(max_range, |(t, _)| t);
        if let Some(th) = self.terrain.intersect_from(o, u, 0.0, limit, near, distance) {
            return Some(Hit {
                range: th.s,
                surface: Surface::Terrain,
            });
        }
        building.map(|(t, f)| {
            let face = &self.faces[f as usize];
            Hit {
                range: t,
                surface: match face.kind {
                    FaceKind::Roof => Surface::Roof {
                        building: face.building,
                        face: f,
                    },
                    FaceKind::Wall => Surface::Wall {
                        building: face.building,
                        face: f,
                    },
                },
            }
        })
    }

    /// Brute-force building hit over every triangle (for tests of the BVH).
    pub fn cast_buildings_brute_force(&self, o: &Vector3<f64>, u: &Vector3<f64>, max_range: f64) -> Option<(f64, u32)> {
        let ol = self.frame.to_local(o);
        let ul = self.frame.r * u;
        let mut best: Option<(f64, u32)> = None;
        for tri in &self.bvh.tris {
            if let Some(t) = triangle_hit(tri, &ol, &ul) {
                if t > 0.0 && t < max_range && best.is_none_or(|(b, _)| t < b) {
                    best = Some((t, tri.face));
                }
            }
        }
        best
    }

    /// Number of building triangles.
    pub fn triangle_count(&self) -> usize {
        self.bvh.tris.len()
    }
}

/// Builds one building's faces and triangles.
fn build(
    scene: &LocalFrame,
    terrain: &Terrain,
    spec: &BuildingSpec,
    index: u32,
    faces: &mut Vec<Face>,
    tris: &mut Vec<Triangle>,
) -> Result<Building, String> {
    let [ce, cn] = spec.centre;
    let (lat, lon) = scene.en_to_latlon(ce, cn);
    let local = LocalFrame::new(lat, lon);
    let az = spec.azimuth.to_radians();
    let a = Vector3::new(az.sin(), az.cos(), 0.0); // along the length (ridge)
    let c = Vector3::new(az.cos(), -az.sin(), 0.0); // across
    let (hl, hw) = (0.5 * spec.length, 0.5 * spec.width);
    // Ground under the footprint: corners, edge midpoints and centre.
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (x, y) in [
        (-1.0, -1.0),
        (-1.0, 1.0),
        (1.0, -1.0),
        (1.0, 1.0),
        (0.0, 0.0),
        (1.0, 0.0),
        (-1.0, 0.0),
        (0.0, 1.0),
        (0.0, -1.0),
    ] {
        let p = a * (x * hl) + c * (y * hw);
        let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(local.to_ecef(&p)));
        let h = terrain
            .height(g.lat, g.lon)
            .ok_or_else(|| format!("building {index} at ({ce:.1}, {cn:.1}) m stands outside the DEM or on nodata"))?;
        lo = lo.min(h);
        hi = hi.max(h);
    }
    let base = lo - 1.0;
    let eaves = hi + spec.wall_height;
    let ridge = eaves
        + match spec.roof {
            RoofKind::Flat => 0.0,
            _ => spec.roof_height,
        };
    // Heights in the building's local frame: ellipsoidal height minus the frame's ~0 offset (the
    // local up axis departs from the ellipsoid normal by d/R within the footprint: < 0.1 mm here).
    let pt = |x: f64, y: f64, z: f64| -> Vector3<f64> {
        scene.to_local(&local.to_ecef(&(a * x + c * y + Vector3::new(0.0, 0.0, z))))
    };
    let corner = |sx: f64, sy: f64, z: f64| pt(sx * hl, sy * hw, z);
    let add_face = |kind: FaceKind, poly: &[Vector3<f64>], faces: &mut Vec<Face>, tris: &mut Vec<Triangle>| {
        // Fan triangulation of a convex polygon; the plane from its first three vertices.
        let n = (poly[1] - poly[0]).cross(&(poly[2] - poly[0]));
        let normal = if n.norm() > 0.0 { n.normalize() } else { Vector3::z() };
        let f = faces.len() as u32;
        faces.push(Face {
            building: index,
            kind,
            normal,
            offset: normal.dot(&poly[0]),
            vertices: poly.to_vec(),
        });
        for k in 1..poly.len() - 1 {
            let e1 = poly[k] - poly[0];
            let e2 = poly[k + 1] - poly[0];
            if e1.cross(&e2).norm() > 1e-9 {
                tris.push(Triangle {
                    v0: poly[0],
                    e1,
                    e2,
                    face: f,
                });
            }
        }
    };
    // Long walls (±c sides) are rectangles up to the eaves.
    for sy in [-1.0, 1.0] {
        add_face(
            FaceKind::Wall,
            &[
                corner(-1.0, sy, base),
                corner(1.0, sy, base),
                corner(1.0, sy, eaves),
                corner(-1.0, sy, eaves),
            ],
            faces,
            tris,
        );
    }
    // End walls (±a): with a gable for gabled roofs.
    for sx in [-1.0, 1.0] {
        let mut poly = vec![corner(sx, -1.0, base), corner(sx, 1.0, base), corner(sx, 1.0, eaves)];
        if spec.roof == RoofKind::Gabled {
            poly.push(pt(sx * hl, 0.0, ridge));
        }
        poly.push(corner(sx, -1.0, eaves));
        add_face(FaceKind::Wall, &poly, faces, tris);
    }
    match spec.roof {
        RoofKind::Flat => add_face(
            FaceKind::Roof,
            &[
                corner(-1.0, -1.0, eaves),
                corner(1.0, -1.0, eaves),
                corner(1.0, 1.0, eaves),
                corner(-1.0, 1.0, eaves),
            ],
            faces,
            tris,
        ),
        RoofKind::Gabled | RoofKind::Hipped => {
            let half_ridge = if spec.roof == RoofKind::Gabled {
                hl
            } else {
                (hl - hw).max(0.0)
            };
            let r0 = pt(-half_ridge, 0.0, ridge);
            let r1 = pt(half_ridge, 0.0, ridge);
            for sy in [-1.0, 1.0] {
                let mut poly = vec![corner(-1.0, sy, eaves), corner(1.0, sy, eaves), r1];
                if half_ridge > 0.0 {
                    poly.push(r0);
                }
                add_face(FaceKind::Roof, &poly, faces, tris);
            }
            if spec.roof == RoofKind::Hipped {
                add_face(
                    FaceKind::Roof,
                    &[corner(-1.0, 1.0, eaves), corner(-1.0, -1.0, eaves), r0],
                    faces,
                    tris,
                );
                add_face(
                    FaceKind::Roof,
                    &[corner(1.0, -1.0, eaves), corner(1.0, 1.0, eaves), r1],
                    faces,
                    tris,
                );
            }
        }
    }
    Ok(Building {
        spec: spec.clone(),
        base,
        eaves,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use alscal_dem::generate::{generate, TerrainSpec};
    use rand::{Rng, SeedableRng};

    fn scene(n: usize) -> Scene {
        let spec = TerrainSpec::Hills {
            height: 100.0,
            amplitude: 10.0,
            wavelength: 500.0,
        };
        let terrain = Terrain::new(generate(&spec, 30.0, 120.0, [2000.0, 2000.0], 5.0).unwrap()).unwrap();
        let frame = LocalFrame::new(30f64.to_radians(), 120f64.to_radians());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let roofs = [RoofKind::Flat, RoofKind::Gabled, RoofKind::Hipped];
        let specs: Vec<BuildingSpec> = (0..n)
            .map(|i| BuildingSpec {
                centre: [rng.random_range(-600.0..600.0), rng.random_range(-600.0..600.0)],
                length: rng.random_range(12.0..40.0),
                width: rng.random_range(8.0..16.0),
                azimuth: rng.random_range(0.0..180.0),
                wall_height: rng.random_range(4.0..12.0),
                roof: roofs[i % 3],
                roof_height: rng.random_range(2.0..6.0),
            })
            .collect();
        Scene::new(frame, terrain, &specs).unwrap()
    }

    fn ray_down(s: &Scene, e: f64, n: f64, h: f64, tilt_e: f64, tilt_n: f64) -> (Vector3<f64>, Vector3<f64>) {
        let o = s.frame.to_ecef(&Vector3::new(e, n, h));
        let d = s.frame.r.transpose() * Vector3::new(tilt_e, tilt_n, -1.0).normalize();
        (o, d)
    }

    #[test]
    fn bvh_agrees_with_brute_force() {
        let s = scene(300);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut hits = 0;
        for _ in 0..3000 {
            let (o, d) = ray_down(
                &s,
                rng.random_range(-650.0..650.0),
                rng.random_range(-650.0..650.0),
                900.0,
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.6..0.6),
            );
            let ol = s.frame.to_local(&o);
            let ul = s.frame.r * d;
            let a = s.bvh.intersect(&ol, &ul, 0.0, 3000.0);
            let b = s.cast_buildings_brute_force(&o, &d, 3000.0);
            match (a, b) {
                (Some((ta, fa)), Some((tb, fb))) => {
                    hits += 1;
                    // Same triangle test, so the same distance to rounding; a shared edge may
                    // name either face at the same distance.
                    assert!((ta - tb).abs() < 1e-9, "{ta} {tb}");
                    assert!(fa == fb || (ta - tb).abs() < 1e-9);
                }
                (None, None) => {}
                other => panic!("{other:?}"),
            }
        }
        assert!(hits > 50, "{hits}");
    }

    #[test]
    fn roof_hits_lie_on_their_roof_planes_and_inside_the_footprint() {
        let s = scene(30);
        let mut roof_hits = 0;
        let mut worst: f64 = 0.0;
        for (bi, b) in s.buildings.iter().enumerate() {
            for k in 0..25 {
                let fx = (k % 5) as f64 / 5.0 - 0.4;
                let fy = (k / 5) as f64 / 5.0 - 0.4;
                let az = b.spec.azimuth.to_radians();
                let e = b.spec.centre[0] + fx * b.spec.length * az.sin() + fy * b.spec.width * az.cos();
                let n = b.spec.centre[1] + fx * b.spec.length * az.cos() - fy * b.spec.width * az.sin();
                // A slightly slanted ray aimed at this footprint point at eaves height.
                let d_local = Vector3::new(0.05, -0.03, -1.0).normalize();
                let target = Vector3::new(e, n, b.eaves);
                let o = s.frame.to_ecef(&(target - d_local * 700.0));
                let d = s.frame.r.transpose() * d_local;
                let Some(hit) = s.cast(&o, &d, 3000.0) else {
                    panic!("no hit over building {bi}")
                };
                if let Surface::Roof { building, face } = hit.surface {
                    roof_hits += 1;
                    let f = &s.faces[face as usize];
                    let p = s.frame.to_local(&(o + d * hit.range));
                    worst = worst.max((f.normal.dot(&p) - f.offset).abs());
                    // The point is between the eaves and the ridge of the building hit (random
                    // buildings may overlap, so it need not be building `bi`).
                    let hb = &s.buildings[building as usize];
                    let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(o + d * hit.range));
                    assert!(
                        g.height >= hb.eaves - 1e-3 && g.height <= hb.eaves + hb.spec.roof_height + 1e-3,
                        "{} not within {}..{}",
                        g.height,
                        hb.eaves,
                        hb.eaves + hb.spec.roof_height
                    );
                }
            }
        }
        assert!(roof_hits > 500, "{roof_hits}");
        // Ray/plane intersection in f64 at < 2 km: the point lies on the plane to rounding.
        assert!(worst < 1e-6, "worst distance from the roof plane {worst} m");
    }

    #[test]
    fn buildings_hide_the_terrain_and_terrain_hits_lie_on_the_dem() {
        let s = scene(30);
        let b = &s.buildings[0];
        let (o, d) = ray_down(&s, b.spec.centre[0], b.spec.centre[1], 800.0, 0.0, 0.0);
        let hit = s.cast(&o, &d, 3000.0).unwrap();
        assert!(matches!(hit.surface, Surface::Roof { building: 0, .. }), "{hit:?}");
        let (o, d) = ray_down(&s, 900.0, 900.0, 800.0, 0.1, 0.0);
        let hit = s.cast(&o, &d, 3000.0).unwrap();
        assert_eq!(hit.surface, Surface::Terrain);
        let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(o + d * hit.range));
        assert!((g.height - s.terrain.height(g.lat, g.lon).unwrap()).abs() < 1e-3);
    }
}
