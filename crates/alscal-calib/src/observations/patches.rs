//! Planar patches in the overlaps of strips, found automatically (Skaloud and Lichti 2006:
//! plane-based self-calibration; the correspondences of Glira et al. 2015).
//!
//! # Procedure
//!
//! 1. One k-d tree per strip ([`kiddo`], points in the local east/north/up frame).
//! 2. Seeds on a horizontal grid of cell `3 r` (`r` the patch radius, chosen from the point density
//!    so that a patch holds about 30 points of a strip, or given): in each cell, a point of each
//!    strip, tried in strip order.
//! 3. **Planarity test in one strip**: the seed strip's points within `r` of the seed are fitted by
//!    a plane (principal components); the patch is accepted if the RMS distance to the plane is at
//!    most `planarity` (default 0.1 m) and the points spread in two dimensions (second eigenvalue
//!    at least `0.05 r²`; this rejects ridge lines and edges).
//! 4. **Points of the other strips**: those within `r` of the centre along the plane and within
//!    the current `gate` of it across (a cylinder). The gate starts wide (metres of misalignment
//!    before calibration) and narrows as the solution moves; the patches are found again in each
//!    outer iteration, with the points georeferenced at the current estimates (the ICP-like loop of
//!    rigorous strip adjustment).
//! 5. A patch seen by at least two strips is kept, with at most `points_per_strip` points of each
//!    strip, spread evenly: those points are the observations, the plane's parameters unknowns.

use super::control::{add_controls, ControlTarget};
use super::Estimates;
use crate::settings::Settings;
use crate::survey::Survey;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::num::NonZero;

/// Settings of the patch search.
#[derive(Copy, Clone, Debug, PartialEq, serde::Serialize)]
pub struct PatchSettings {
    /// Patch radius, metres (`None`: from the point density, about 30 points per strip and patch).
    pub radius: Option<f64>,
    /// Largest RMS distance of the seed strip's points from their plane, metres.
    pub planarity: f64,
    /// Fewest points of a strip on a patch.
    pub min_points: usize,
    /// Most observations per strip and patch.
    pub points_per_strip: usize,
}

impl Default for PatchSettings {
    fn default() -> Self {
        Self {
            radius: None,
            planarity: 0.10,
            min_points: 8,
            points_per_strip: 24,
        }
    }
}

/// A least-squares plane through points: centroid, unit normal (upward: `n_z ≥ 0`), eigenvalues
/// of the scatter matrix over the point count (ascending: across, then the two in-plane spreads).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PlaneFit {
    /// Centroid.
    pub centre: Vector3<f64>,
    /// Unit normal.
    pub normal: Vector3<f64>,
    /// Variances along the principal axes, ascending (m²).
    pub variances: [f64; 3],
    /// Number of points.
    pub count: usize,
}

impl PlaneFit {
    /// RMS distance of the points from the plane, with the 3 fitted degrees of freedom removed.
    pub fn rms(&self) -> f64 {
        let n = self.count as f64;
        if n <= 3.0 {
            return f64::NAN;
        }
        (self.variances[0].max(0.0) * n / (n - 3.0)).sqrt()
    }
}

/// Fits a plane to `points` (principal components); `None` below three points.
pub fn fit_plane(points: impl Iterator<Item = Vector3<f64>> + Clone) -> Option<PlaneFit> {
    let mut n = 0usize;
    let mut sum = Vector3::zeros();
    for p in points.clone() {
        if p.x.is_finite() {
            sum += p;
            n += 1;
        }
    }
    if n < 3 {
        return None;
    }
    let c = sum / n as f64;
    let mut m = Matrix3::zeros();
    for p in points {
        if p.x.is_finite() {
            let d = p - c;
            m += d * d.transpose();
        }
    }
    m /= n as f64;
    let eig = m.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut normal: Vector3<f64> = eig.eigenvectors.column(idx[0]).into_owned();
    if normal.z < 0.0 {
        normal = -normal;
    }
    Some(PlaneFit {
        centre: c,
        normal,
        variances: [
            eig.eigenvalues[idx[0]],
            eig.eigenvalues[idx[1]],
            eig.eigenvalues[idx[2]],
        ],
        count: n,
    })
}

/// A planar patch and its observations (a range of [`PatchSet::obs`]).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Patch {
    /// Centre, local frame.
    pub centre: Vector3<f64>,
    /// Unit normal from the seed strip's fit.
    pub normal: Vector3<f64>,
    /// The strip whose points passed the planarity test.
    pub seed_strip: u16,
    /// First observation.
    pub start: u32,
    /// One past the last observation.
    pub end: u32,
    /// Number of strips with observations on it.
    pub strips: u16,
    /// RMS of the seed strip's fit (dof-corrected), metres.
    pub fit_rms: f64,
    /// Index of the control point or plane it stands for, if any.
    pub control: Option<u32>,
}

/// The patches of one outer iteration.
#[derive(Clone, Debug, Default)]
pub struct PatchSet {
    /// The patches.
    pub patches: Vec<Patch>,
    /// Measurement indices of the observations, grouped by patch, within a patch by strip.
    pub obs: Vec<u32>,
    /// The radius used, metres.
    pub radius: f64,
    /// The gate used, metres.
    pub gate: f64,
    /// Median dof-corrected RMS of the seed fits: the noise of one point across a plane, metres.
    pub noise: f64,
}

/// One k-d tree per strip over the local points.
pub struct StripTrees {
    /// Strip ids, ascending.
    pub ids: Vec<u16>,
    /// Global measurement indices of each strip's points.
    pub members: Vec<Vec<u32>>,
    trees: Vec<ImmutableKdTree<f32, 3>>,
}

impl StripTrees {
    /// Builds the trees (in parallel over strips). Non-finite points are left out.
    pub fn build(points: &[[f64; 3]], strips: &[u16], ids: &[u16]) -> Self {
        let mut slot = vec![usize::MAX; 65536];
        for (k, s) in ids.iter().enumerate() {
            slot[*s as usize] = k;
        }
        let mut members: Vec<Vec<u32>> = vec![Vec::new(); ids.len()];
        for (i, (p, s)) in points.iter().zip(strips).enumerate() {
            if p[0].is_finite() && slot[*s as usize] != usize::MAX {
                members[slot[*s as usize]].push(i as u32);
            }
        }
        let trees = members
            .par_iter()
            .map(|m| {
                let pts: Vec<[f32; 3]> = m
                    .iter()
                    .map(|&i| {
                        let p = points[i as usize];
                        [p[0] as f32, p[1] as f32, p[2] as f32]
                    })
                    .collect();
                if pts.is_empty() {
                    ImmutableKdTree::new_from_slice(&[[0.0f32; 3]]).expect("one point")
                } else {
                    ImmutableKdTree::new_from_slice(&pts).expect("finite points")
                }
            })
            .collect();
        Self {
            ids: ids.to_vec(),
            members,
            trees,
        }
    }

    /// Global indices of strip `k`'s points within `radius` of `q`, at most `max` (nearest first).
    pub fn within(&self, k: usize, q: &Vector3<f64>, radius: f64, max: usize, out: &mut Vec<u32>) {
        out.clear();
        if self.members[k].is_empty() {
            return;
        }
        let qf = [q.x as f32, q.y as f32, q.z as f32];
        let r2 = (radius * radius) as f32;
        let found = self.trees[k]
            .query(&qf)
            .nearest_n::<SquaredEuclidean<f32>>(NonZero::new(max.max(1)).expect("non-zero"))
            .within(r2)
            .execute();
        out.extend(found.iter().map(|r| self.members[k][r.item as usize]));
    }
}

/// Point density of a strip (points per m²), from its occupancy of 10 m cells.
fn density(points: &[[f64; 3]], members: &[u32]) -> f64 {
    let mut cells: HashMap<(i64, i64), ()> = HashMap::new();
    for &i in members.iter().step_by(4) {
        let p = points[i as usize];
        cells.insert(((p[0] / 10.0).floor() as i64, (p[1] / 10.0).floor() as i64), ());
    }
    if cells.is_empty() {
        return 0.0;
    }
    members.len() as f64 / (cells.len() as f64 * 100.0)
}

/// The patch radius for a density: about 30 points of a strip in a disc, between 1.5 m and 30 m.
pub fn radius_for_density(rho: f64) -> f64 {
    if rho <= 0.0 {
        return 30.0;
    }
    (30.0 / (core::f64::consts::PI * rho)).sqrt().clamp(1.5, 30.0)
}

/// A seed cell: its grid index and a seed point (strip slot, measurement index) per strip.
type Cell = ((i64, i64), Vec<(usize, u32)>);

/// Finds the planar patches of the current point cloud (see the module documentation).
pub fn find_patches(
    points: &[[f64; 3]],
    trees: &StripTrees,
    settings: &PatchSettings,
    gate: f64,
    radius: Option<f64>,
) -> PatchSet {
    let radius = radius.or(settings.radius).unwrap_or_else(|| {
        let mut d: Vec<f64> = trees
            .members
            .iter()
            .map(|m| density(points, m))
            .filter(|d| *d > 0.0)
            .collect();
        d.sort_by(f64::total_cmp);
        radius_for_density(d.get(d.len() / 2).copied().unwrap_or(0.0))
    });
    let cell = 3.0 * radius;
    // Seeds: the first point of each strip in each cell.
    let mut seeds: HashMap<(i64, i64), Vec<(usize, u32)>> = HashMap::new();
    for (k, m) in trees.members.iter().enumerate() {
        let mut first: HashMap<(i64, i64), u32> = HashMap::new();
        for &i in m.iter().step_by(3) {
            let p = points[i as usize];
            first
                .entry(((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64))
                .or_insert(i);
        }
        for (c, i) in first {
            seeds.entry(c).or_default().push((k, i));
        }
    }
    let mut cells: Vec<Cell> = seeds.into_iter().collect();
    cells.sort_by_key(|(c, _)| *c);
    for (_, v) in cells.iter_mut() {
        v.sort();
    }
    let max_query = (settings.points_per_strip * 8).max(64);
    let found: Vec<Option<(Patch, Vec<u32>)>> = cells
        .par_iter()
        .map_init(Vec::new, |buf: &mut Vec<u32>, (_, cand)| {
            if cand.len() < 2 {
                return None;
            }
            for &(k, seed) in cand {
                let q = Vector3::from(points[seed as usize]);
                trees.within(k, &q, radius, max_query, buf);
                if buf.len() < settings.min_points {
                    continue;
                }
                let fit = fit_plane(buf.iter().map(|&i| Vector3::from(points[i as usize])))?;
                if !(fit.rms() <= settings.planarity && fit.variances[1] >= 0.05 * radius * radius) {
                    continue;
                }
                // Observations: every strip's points in the cylinder around the plane.
                let mut obs: Vec<u32> = Vec::new();
                let mut nstrips = 0u16;
                let search = (radius * radius + gate * gate).sqrt();
                for kk in 0..trees.ids.len() {
                    trees.within(kk, &fit.centre, search, max_query * 2, buf);
                    let sel: Vec<u32> = buf
                        .iter()
                        .copied()
                        .filter(|&i| {
                            let d = Vector3::from(points[i as usize]) - fit.centre;
                            let across = fit.normal.dot(&d);
                            across.abs() <= gate && (d - fit.normal * across).norm() <= radius
                        })
                        .collect();
                    if sel.len() < settings.min_points {
                        continue;
                    }
                    nstrips += 1;
                    let m = settings.points_per_strip.min(sel.len());
                    let mut sel = sel;
                    sel.sort_unstable();
                    obs.extend((0..m).map(|j| sel[j * sel.len() / m]));
                }
                if nstrips < 2 {
                    return None;
                }
                let patch = Patch {
                    centre: fit.centre,
                    normal: fit.normal,
                    seed_strip: trees.ids[k],
                    start: 0,
                    end: 0,
                    strips: nstrips,
                    fit_rms: fit.rms(),
                    control: None,
                };
                return Some((patch, obs));
            }
            None
        })
        .collect();
    let mut set = PatchSet {
        radius,
        gate,
        ..Default::default()
    };
    let mut rms = Vec::new();
    for (mut p, o) in found.into_iter().flatten() {
        p.start = set.obs.len() as u32;
        set.obs.extend_from_slice(&o);
        p.end = set.obs.len() as u32;
        rms.push(p.fit_rms);
        set.patches.push(p);
    }
    rms.sort_by(f64::total_cmp);
    set.noise = rms.get(rms.len() / 2).copied().unwrap_or(f64::NAN);
    set
}

/// Keeps every k-th patch so that at most `max` observations remain (spread over the survey).
fn thin(set: &mut PatchSet, max: usize) {
    if set.obs.len() <= max || max == 0 {
        return;
    }
    let keep = max as f64 / set.obs.len() as f64;
    let mut obs = Vec::with_capacity(max + 1024);
    let mut patches = Vec::with_capacity((set.patches.len() as f64 * keep) as usize + 1);
    let mut acc = 0.0;
    for p in &set.patches {
        acc += keep;
        if acc >= 1.0 {
            acc -= 1.0;
            let mut q = *p;
            q.start = obs.len() as u32;
            obs.extend_from_slice(&set.obs[p.start as usize..p.end as usize]);
            q.end = obs.len() as u32;
            patches.push(q);
        }
    }
    set.obs = obs;
    set.patches = patches;
}

/// The patches of the point cloud georeferenced at `at` (its points into `points`, reused): the
/// strips' overlaps within `gate` across a plane (metres), with the patch radius of the first
/// search (`None`: from the point density), thinned to the most observations, and the control
/// targets added as patches.
pub(crate) fn patches_at(
    survey: &Survey,
    at: Estimates,
    controls: &[ControlTarget],
    settings: &Settings,
    gate: f64,
    radius: Option<f64>,
    points: &mut Vec<[f64; 3]>,
) -> PatchSet {
    survey.georeference_into(at.system, at.corrections, points);
    let ids = survey.strip_ids();
    let trees = StripTrees::build(points, &survey.strips, &ids);
    let mut set = find_patches(points, &trees, &settings.patches, gate, radius);
    thin(&mut set, settings.max_observations);
    add_controls(&mut set, points, &trees, controls, &settings.patches);
    set
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_fit_recovers_a_known_plane() {
        // Points on z = 0.2 x − 0.1 y + 3 on a grid: the normal is (−0.2, 0.1, 1)/‖·‖ exactly.
        let pts: Vec<Vector3<f64>> = (0..100)
            .map(|i| {
                let (x, y) = ((i % 10) as f64, (i / 10) as f64);
                Vector3::new(x, y, 0.2 * x - 0.1 * y + 3.0)
            })
            .collect();
        let f = fit_plane(pts.iter().copied()).unwrap();
        let n = Vector3::new(-0.2, 0.1, 1.0).normalize();
        assert!((f.normal - n).norm() < 1e-12);
        // The smallest eigenvalue carries rounding of ~1e-15 × the largest (≈ 8 m²), so the RMS is
        // zero only to √(1e-14) ≈ 1e-7 m.
        assert!(f.rms() < 1e-6, "{}", f.rms());
        assert!((f.centre - Vector3::new(4.5, 4.5, 0.2 * 4.5 - 0.1 * 4.5 + 3.0)).norm() < 1e-12);
    }
}
