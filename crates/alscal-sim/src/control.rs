//! Surveyed control from the true scene: what a field crew measures on a calibration site, written
//! as the control points and control planes a calibration reads from a file.
//!
//! - **Ground control points** on open ground: random positions inside the overlap of at least
//!   two parallel strips' swaths, at least `control.clearance` from any building, at the true
//!   (bilinear DEM) height.
//! - **Control planes**: sloped roof faces (four or more corners, tilted by more than 5°) of
//!   buildings under at least two swaths, one row per corner. A sloped plane fixes the horizontal
//!   position across its strike as well as the height.
//!
//! Every coordinate gets independent survey noise of σ `control.sigma` (the `sigma` column). The
//! rows are written as `id,x,y,z,sigma` in WGS 84 / UTM of the scene origin (easting, northing,
//! ellipsoidal height): the `alscal calibrate --control` format (`--control-crs utm:<zone>`).

use crate::scene::FaceKind;
use crate::simulate::Simulation;
use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, geodetic_to_ecef, Geodetic};
use alscal_model::utm::{to_utm, UtmZone};
use nalgebra::Vector3;
use rand::Rng;
use rand_distr::StandardNormal;

/// One row of `control.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlRow {
    /// Target id (`gcpN` for a ground point; `roofB_F` for each corner of roof face F of building B).
    pub id: String,
    /// The surveyed position (with survey noise), ECEF metres.
    pub ecef: Vector3<f64>,
    /// The true position, ECEF metres.
    pub truth: Vector3<f64>,
    /// Survey σ, metres.
    pub sigma: f64,
}

/// The UTM zone `control.csv` is written in: the scene origin's.
pub fn control_zone(sim: &Simulation) -> UtmZone {
    let [lat, lon] = sim.scenario.terrain.origin.unwrap_or([0.0, 0.0]);
    UtmZone::from_lon_lat(lon, lat)
}

/// The control `alscal simulate` writes to `control.csv`: [`control_rows`] drawn from the
/// scenario seed's control stream.
pub fn surveyed_control(sim: &Simulation) -> Vec<ControlRow> {
    control_rows(
        sim,
        &mut crate::simulate::rng(sim.scenario.seed, crate::simulate::STREAM_CONTROL),
    )
}

/// How many parallel strips' swaths (90 % of their half-width) contain the point `(e, n)`.
fn swaths_over(sim: &Simulation, e: f64, n: f64) -> usize {
    let half_fov = 0.5 * sim.scenario.scanner.fov.to_radians();
    let ground = sim.scene.terrain.height_range();
    let ground = 0.5 * (ground.0 + ground.1);
    sim.flight
        .strips
        .iter()
        .filter(|s| !s.strip.cross)
        .filter(|s| {
            let st = &s.strip;
            let (dx, dy) = (st.end[0] - st.start[0], st.end[1] - st.start[1]);
            let len = dx.hypot(dy);
            let (ux, uy) = (dx / len, dy / len);
            let (px, py) = (e - st.start[0], n - st.start[1]);
            let along = px * ux + py * uy;
            let across = (px * uy - py * ux).abs();
            let half_swath = 0.9 * (st.height - ground).max(1.0) * half_fov.tan();
            along >= 0.0 && along <= len && across <= half_swath
        })
        .count()
}

/// The surveyed control of the scenario's `[control]` table, drawn with `rng`.
pub fn control_rows(sim: &Simulation, rng: &mut impl Rng) -> Vec<ControlRow> {
    let c = &sim.scenario.control;
    let frame = &sim.scene.frame;
    let noisy = |truth: &Vector3<f64>, rng: &mut dyn rand::RngCore| -> Vector3<f64> {
        let w = Vector3::new(
            rng.sample::<f64, _>(StandardNormal),
            rng.sample::<f64, _>(StandardNormal),
            rng.sample::<f64, _>(StandardNormal),
        );
        truth + c.sigma * w
    };
    let mut rows = Vec::new();
    // The area to draw from: the parallel strips' bounding box.
    let parallel: Vec<_> = sim.flight.strips.iter().filter(|s| !s.strip.cross).collect();
    if parallel.is_empty() {
        return rows;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for s in &parallel {
        for p in [s.strip.start, s.strip.end] {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k] - 600.0);
                hi[k] = hi[k].max(p[k] + 600.0);
            }
        }
    }
    let mut tries = 0;
    let mut k = 0;
    while k < c.ground_points && tries < 200 * c.ground_points.max(1) {
        tries += 1;
        let e = lo[0] + (hi[0] - lo[0]) * rng.random::<f64>();
        let n = lo[1] + (hi[1] - lo[1]) * rng.random::<f64>();
        if swaths_over(sim, e, n) < 2 {
            continue;
        }
        let clear = sim.scene.buildings.iter().all(|b| {
            let half_diagonal = 0.5 * b.spec.length.hypot(b.spec.width);
            (e - b.spec.centre[0]).hypot(n - b.spec.centre[1]) - half_diagonal >= c.clearance
        });
        if !clear {
            continue;
        }
        let (lat, lon) = frame.en_to_latlon(e, n);
        let Some(h) = sim.scene.terrain.height(lat, lon) else {
            continue;
        };
        let truth = geodetic_to_ecef(&Geodetic::new(lat, lon, h)).v;
        k += 1;
        rows.push(ControlRow {
            id: format!("gcp{k}"),
            ecef: noisy(&truth, rng),
            truth,
            sigma: c.sigma,
        });
    }
    // Sloped roof faces with four or more corners, of buildings under two swaths or more; one
    // face per building, drawn at random.
    let mut faces: Vec<usize> = Vec::new();
    let mut used = std::collections::BTreeSet::new();
    for (i, f) in sim.scene.faces.iter().enumerate() {
        let b = &sim.scene.buildings[f.building as usize];
        if f.kind == FaceKind::Roof
            && f.vertices.len() >= 4
            && f.normal.z.abs() < 5f64.to_radians().cos()
            && swaths_over(sim, b.spec.centre[0], b.spec.centre[1]) >= 2
        {
            faces.push(i);
        }
    }
    // A Fisher–Yates shuffle, then the first faces of distinct buildings.
    for i in (1..faces.len()).rev() {
        let j = rng.random_range(0..=i);
        faces.swap(i, j);
    }
    for i in faces {
        if used.len() >= c.roof_planes {
            break;
        }
        let f = &sim.scene.faces[i];
        if !used.insert(f.building) {
            continue;
        }
        for v in &f.vertices {
            let truth = frame.to_ecef(v);
            rows.push(ControlRow {
                id: format!("roof{}_{}", f.building, i),
                ecef: noisy(&truth, rng),
                truth,
                sigma: c.sigma,
            });
        }
    }
    rows
}

/// `control.csv` text: `id,x,y,z,sigma` with x, y the UTM easting and northing of `zone` and z the
/// ellipsoidal height, metres (0.1 mm).
pub fn control_csv(rows: &[ControlRow], zone: UtmZone) -> String {
    let mut out = String::from("id,x,y,z,sigma\n");
    for r in rows {
        let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(r.ecef));
        let (e, n) = to_utm(g.lat, g.lon, zone);
        out.push_str(&format!("{},{:.4},{:.4},{:.4},{}\n", r.id, e, n, g.height, r.sigma));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;
    use alscal_model::utm::from_utm;
    use rand::SeedableRng;

    #[test]
    fn control_lies_on_the_true_scene_within_its_survey_noise() {
        let s = Scenario::default();
        let sim = Simulation::prepare(&s).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let rows = control_rows(&sim, &mut rng);
        let gcps: Vec<_> = rows.iter().filter(|r| r.id.starts_with("gcp")).collect();
        assert_eq!(gcps.len(), s.control.ground_points);
        let planes: std::collections::BTreeSet<&str> = rows
            .iter()
            .filter(|r| r.id.starts_with("roof"))
            .map(|r| r.id.as_str())
            .collect();
        assert_eq!(planes.len(), s.control.roof_planes);
        let frame = &sim.scene.frame;
        for r in &rows {
            // The truth is on the scene: ground points on the DEM surface (to 1 mm) and roof
            // corners on their roof plane (rounding only).
            let local = frame.to_local(&r.truth);
            if r.id.starts_with("gcp") {
                let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(r.truth));
                let h = sim.scene.terrain.height(g.lat, g.lon).unwrap();
                assert!((g.height - h).abs() < 1e-3);
            } else {
                let face: usize = r.id.rsplit('_').next().unwrap().parse().unwrap();
                let f = &sim.scene.faces[face];
                assert!((f.normal.dot(&local) - f.offset).abs() < 1e-6);
            }
            // Survey noise of σ 1 cm per coordinate: 5σ is 5 cm.
            assert!((r.ecef - r.truth).norm() < 5.0 * r.sigma * 3f64.sqrt());
        }
        // The CSV round-trips through UTM to 1 mm (0.1 mm rounding, sub-mm UTM series).
        let zone = control_zone(&sim);
        let text = control_csv(&rows, zone);
        for (line, r) in text.lines().skip(1).zip(&rows) {
            let f: Vec<&str> = line.split(',').collect();
            let (e, n, h): (f64, f64, f64) = (f[1].parse().unwrap(), f[2].parse().unwrap(), f[3].parse().unwrap());
            let (lat, lon) = from_utm(e, n, zone);
            let p = geodetic_to_ecef(&Geodetic::new(lat, lon, h)).v;
            assert!((p - r.ecef).norm() < 1e-3, "{line}");
        }
    }
}
