//! Strip-to-strip discrepancies before and after calibration, on the same pulses.
//!
//! For every strip-to-strip patch of the final adjustment, the points of the seed strip `A` are
//! fitted by a plane at the given system; each other strip `B`'s points on the patch give signed
//! distances to that plane. On near-horizontal patches (normal within 10° of vertical) the
//! distance over `n_z` is a **height difference** `B − A`. Per strip pair, the mean distances of
//! all its patches `d_p = n_pᵀ Δ` are solved for a translation `Δ` (east, north, up): its horizontal
//! part is the pair's **planimetric difference** (sloped patches of several aspects make it
//! determined), its up part the pair's height offset. The within-strip RMS of `A` about its own
//! plane (dof-corrected) is the **noise level** that a perfect calibration reaches.

use crate::observations::control::ControlTarget;
use crate::observations::patches::{fit_plane, Patch, PatchSet};
use crate::survey::Survey;
use crate::timevarying::TvModel;
use alscal_model::georef::Georeferencer;
use alscal_model::system::SystemModel;
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// Summary of a set of values.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Default)]
pub struct Summary {
    /// Count.
    pub count: usize,
    /// Mean.
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Median of the absolute values.
    pub median_abs: f64,
    /// Largest absolute value.
    pub max_abs: f64,
}

impl Summary {
    /// Of the finite values.
    pub fn of(v: &[f64]) -> Self {
        let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        if f.is_empty() {
            return Self::default();
        }
        let n = f.len() as f64;
        let mut a: Vec<f64> = f.iter().map(|x| x.abs()).collect();
        a.sort_by(f64::total_cmp);
        Self {
            count: f.len(),
            mean: f.iter().sum::<f64>() / n,
            rms: (f.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
            median_abs: a[a.len() / 2],
            max_abs: a[a.len() - 1],
        }
    }
}

/// The translation between two strips from their common patches.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairShift {
    /// Seed strip (reference).
    pub a: u16,
    /// Other strip.
    pub b: u16,
    /// Patches in common.
    pub patches: usize,
    /// `B − A`, east, north, up, metres (`null` when the patches do not determine it).
    pub shift: Option<[f64; 3]>,
}

/// One point of a strip-difference map: a flat patch's mean height difference.
#[derive(Copy, Clone, Debug, PartialEq, Serialize)]
pub struct MapPoint {
    /// East, local frame, metres.
    pub east: f64,
    /// North, metres.
    pub north: f64,
    /// Mean height difference B − A, metres.
    pub dz: f64,
}

/// A control target's height residual for one strip.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ControlResidual {
    /// Target id.
    pub id: String,
    /// Strip.
    pub strip: u16,
    /// Surface height from the strip's points minus the target height (along the vertical), metres.
    pub dz: f64,
}

/// Discrepancies of a system over a patch set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Discrepancies {
    /// Height differences B − A per point on near-horizontal patches.
    pub height: Summary,
    /// Per-patch mean height differences.
    pub height_patch_mean: Summary,
    /// Signed point-to-plane distances B to A on all patches.
    pub normal_distance: Summary,
    /// Within-strip RMS about the own plane (noise level), metres.
    pub noise_rms: f64,
    /// Per strip pair translation.
    pub pairs: Vec<PairShift>,
    /// RMS over pairs of the horizontal shift, metres.
    pub planimetric_rms: f64,
    /// RMS over pairs of the vertical shift, metres.
    pub pair_height_rms: f64,
    /// Control residuals.
    pub control: Vec<ControlResidual>,
    /// Their summary.
    pub control_summary: Summary,
    /// Map of flat patches.
    #[serde(skip)]
    pub map: Vec<MapPoint>,
    /// A sample of the point-to-plane distances (for histograms).
    #[serde(skip)]
    pub sample: Vec<f64>,
}

/// Per strip pair: `Σ n nᵀ`, `Σ n d`, patch count.
type PairNormals = (Matrix3<f64>, Vector3<f64>, usize);

const FLAT_COS: f64 = 0.984_807_753_012_208; // cos 10°

struct PatchOut {
    heights: Vec<f64>,
    distances: Vec<f64>,
    noise: Option<f64>,
    flat_mean: Option<MapPoint>,
    pair_means: Vec<(u16, u16, Vector3<f64>, f64)>,
    control: Vec<ControlResidual>,
}

/// The discrepancies of `system` on the pulses of `set`, with the per-strip trajectory corrections
/// of `corrections` applied when given.
pub fn discrepancies(
    survey: &Survey,
    system: &SystemModel,
    corrections: Option<&TvModel>,
    set: &PatchSet,
    controls: &[ControlTarget],
) -> Discrepancies {
    let geo = Georeferencer::new(system);
    let outs: Vec<PatchOut> = set
        .patches
        .par_iter()
        .map(|p| patch_discrepancies(survey, &geo, corrections, set, p, controls))
        .collect();
    let mut heights = Vec::new();
    let mut distances = Vec::new();
    let mut noise2 = Vec::new();
    let mut map = Vec::new();
    let mut control = Vec::new();
    let mut pairs: BTreeMap<(u16, u16), PairNormals> = BTreeMap::new();
    for o in outs {
        heights.extend(o.heights);
        distances.extend(o.distances);
        if let Some(n) = o.noise {
            noise2.push(n * n);
        }
        map.extend(o.flat_mean);
        control.extend(o.control);
        for (a, b, n, d) in o.pair_means {
            // Orient pairs (low, high) so that A→B and B→A patches agree: d(B−A) = −d(A−B).
            let (key, sign) = if a < b { ((a, b), 1.0) } else { ((b, a), -1.0) };
            let e = pairs.entry(key).or_insert((Matrix3::zeros(), Vector3::zeros(), 0));
            e.0 += n * n.transpose();
            e.1 += n * (sign * d);
            e.2 += 1;
        }
    }
    let pair_list: Vec<PairShift> = pairs
        .into_iter()
        .map(|((a, b), (m, v, count))| {
            let eig = m.symmetric_eigen();
            let max = eig.eigenvalues.max();
            let ok = eig.eigenvalues.min() > 1e-3 * max && count >= 6;
            PairShift {
                a,
                b,
                patches: count,
                shift: if ok {
                    m.try_inverse().map(|i| (i * v).into())
                } else {
                    None
                },
            }
        })
        .collect();
    let det: Vec<[f64; 3]> = pair_list.iter().filter_map(|p| p.shift).collect();
    let rms = |f: &dyn Fn(&[f64; 3]) -> f64| {
        if det.is_empty() {
            f64::NAN
        } else {
            (det.iter().map(|s| f(s).powi(2)).sum::<f64>() / det.len() as f64).sqrt()
        }
    };
    let sample: Vec<f64> = distances
        .iter()
        .step_by((distances.len() / 20000).max(1))
        .copied()
        .collect();
    let control_dz: Vec<f64> = control.iter().map(|c| c.dz).collect();
    Discrepancies {
        height: Summary::of(&heights),
        height_patch_mean: Summary::of(&map.iter().map(|m| m.dz).collect::<Vec<_>>()),
        normal_distance: Summary::of(&distances),
        noise_rms: if noise2.is_empty() {
            f64::NAN
        } else {
            (noise2.iter().sum::<f64>() / noise2.len() as f64).sqrt()
        },
        planimetric_rms: rms(&|s| s[0].hypot(s[1])),
        pair_height_rms: rms(&|s| s[2]),
        pairs: pair_list,
        control_summary: Summary::of(&control_dz),
        control,
        map,
        sample,
    }
}

/// One patch's discrepancies: for a control target, each strip's height residual; otherwise the
/// other strips' distances to the seed strip's plane, the seed strip's noise, the flat patch's mean
/// height difference and each strip pair's mean distance.
fn patch_discrepancies(
    survey: &Survey,
    geo: &Georeferencer,
    corrections: Option<&TvModel>,
    set: &PatchSet,
    p: &Patch,
    controls: &[ControlTarget],
) -> PatchOut {
    let mut hint = 0;
    let obs = &set.obs[p.start as usize..p.end as usize];
    let pts: Vec<(u16, Vector3<f64>)> = obs
        .iter()
        .map(|&i| {
            (
                survey.strips[i as usize],
                survey.point(geo, corrections, i as usize, &mut hint),
            )
        })
        .collect();
    let mut out = PatchOut {
        heights: Vec::new(),
        distances: Vec::new(),
        noise: None,
        flat_mean: None,
        pair_means: Vec::new(),
        control: Vec::new(),
    };
    let mut by_strip: BTreeMap<u16, Vec<Vector3<f64>>> = BTreeMap::new();
    for (s, x) in &pts {
        by_strip.entry(*s).or_default().push(*x);
    }
    if let Some(ci) = p.control {
        let c = &controls[ci as usize];
        for (s, xs) in &by_strip {
            if let Some(f) = fit_plane(xs.iter().copied()) {
                if f.normal.z > 0.1 {
                    let dz = f.normal.dot(&(f.centre - c.position)) / f.normal.z;
                    out.control.push(ControlResidual {
                        id: c.id.clone(),
                        strip: *s,
                        dz,
                    });
                }
            }
        }
        return out;
    }
    let Some(a_pts) = by_strip.get(&p.seed_strip) else {
        return out;
    };
    let Some(fa) = fit_plane(a_pts.iter().copied()) else {
        return out;
    };
    let flat = fa.normal.z >= FLAT_COS;
    if flat {
        out.noise = Some(fa.rms());
    }
    let mut flat_sum = 0.0;
    let mut flat_n = 0usize;
    for (s, xs) in &by_strip {
        if *s == p.seed_strip {
            continue;
        }
        let mut sum = 0.0;
        for x in xs {
            let d = fa.normal.dot(&(x - fa.centre));
            out.distances.push(d);
            sum += d;
            if flat {
                out.heights.push(d / fa.normal.z);
                flat_sum += d / fa.normal.z;
                flat_n += 1;
            }
        }
        out.pair_means
            .push((p.seed_strip, *s, fa.normal, sum / xs.len() as f64));
    }
    if flat && flat_n > 0 {
        out.flat_mean = Some(MapPoint {
            east: fa.centre.x,
            north: fa.centre.y,
            dz: flat_sum / flat_n as f64,
        });
    }
    out
}
