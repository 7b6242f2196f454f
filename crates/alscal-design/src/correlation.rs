//! Correlation analysis of a calibration design, and the choice of the parameters to estimate
//! (the seed's conclusion: "large sensitivity and low correlation"; docs/model.md sections 6 and 7).
//!
//! The input is a design's normal matrix ([`DesignNormals`], from
//! [`CalibrationDesign::normal_matrix`](crate::site::CalibrationDesign::normal_matrix), or from a
//! calibration's own observations), the output a [`CorrelationReport`].
//!
//! # Parameters the equations make identical (docs/model.md section 7)
//!
//! These are merged into one combined parameter before anything else, never offered twice: the
//! candidates are the groups of [`alscal_model::identities::exact_groups`] (boresight roll with the
//! scan-angle offset and boresight pitch with the scan-plane tilt, as the mounting allows; the lever
//! arms as their difference `Δa_L − Δa_G`).
//!
//! A combined parameter's column is its first member's, its typical size the root sum of squares of
//! its members'. Other dependencies (in level flight a vertical lever arm and `gnss_bias_ned.d`,
//! `boresight.yaw` and `ins_attitude.d`: [`alscal_model::identities::LEVEL_FLIGHT_PAIRS`]) depend
//! on the design; they are found numerically as the near-zero eigenvalues of the normal matrix
//! scaled to unit diagonal, and reported with the parameters that make them up.
//!
//! # The recommendation procedure
//!
//! Parameters are measured in units of their typical size (so a standard deviation of 1 means
//! "the design determines it no better than its typical error").
//!
//! 1. **Sensitivity** of each candidate: the RMS over the design's observations of the change its
//!    typical error causes along the observation directions, metres.
//! 2. Candidates are considered in decreasing sensitivity. A candidate `k` is **added** to the
//!    selected set `S` when, estimating `S ∪ {k}` together, every parameter's standard deviation
//!    stays below `max_sigma_ratio` times its typical size (default 0.3) and the condition number
//!    of the unit-diagonal normal matrix stays below 10¹⁰ (a numerical safeguard).
//! 3. Otherwise `k` is **excluded**, and the reason is found: a (near-)singular normal matrix names
//!    the selected parameters in the null direction; otherwise the selected parameter with the
//!    largest correlation with `k` is its partner. If the largest correlation is below 0.9 the
//!    parameter is only weakly determined, or not determined at all when its standard deviation
//!    would exceed 100 times its typical size. The explanation says what to fly or measure to separate
//!    them (a second altitude when one effect grows with range and the other does not; sloped
//!    surfaces or a wider field of view when both are vertical offsets near nadir; opposite and
//!    crossing strips when both are shifts or rotations about the same axis).
//!
//! Correlation alone never excludes a parameter: a correlated parameter whose standard deviation is
//! small is kept (leaving it out would bias the others, docs/model.md section 7), and such pairs are
//! listed as `correlated_but_kept`.

use crate::site::DesignNormals;
use alscal_model::identities::exact_groups;
use alscal_model::params::{Param, N_PARAMS};
use alscal_model::system::SystemModel;
use nalgebra::DMatrix;
use serde::Serialize;

/// How a parameter's effect behaves, for explanations.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
enum Effect {
    /// A constant shift of the point (lever arms, GNSS bias).
    Offset,
    /// A constant change of range.
    RangeOffset,
    /// A change proportional to range.
    RangeScale,
    /// A rotation of the beam: grows with range.
    Rotation,
    /// A clock offset: a shift along the motion.
    Timing,
}

fn effect(p: Param) -> Effect {
    match p {
        Param::RangeBias => Effect::RangeOffset,
        Param::RangeScalePpm => Effect::RangeScale,
        Param::ScanAngleOffset
        | Param::ScanAngleScalePpm
        | Param::ScanPlaneTilt
        | Param::BoresightRoll
        | Param::BoresightPitch
        | Param::BoresightYaw
        | Param::InsAttitudeN
        | Param::InsAttitudeE
        | Param::InsAttitudeD => Effect::Rotation,
        Param::LeverArmScannerX
        | Param::LeverArmScannerY
        | Param::LeverArmScannerZ
        | Param::LeverArmAntennaX
        | Param::LeverArmAntennaY
        | Param::LeverArmAntennaZ
        | Param::GnssBiasN
        | Param::GnssBiasE
        | Param::GnssBiasD => Effect::Offset,
        Param::TimeOffset => Effect::Timing,
    }
}

/// One candidate parameter: a component or an exact combination of components (docs/model.md section 7).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Its name: the component's, or the members' joined by `+`/`-` (`boresight.roll-scan_angle_offset`).
    pub name: String,
    /// Members and their coefficients in the combination.
    pub members: Vec<(String, f64)>,
    /// Unit.
    pub unit: String,
    /// Typical size (root sum of squares of the members').
    pub typical: f64,
    /// RMS over the observations of the change its typical error causes, metres.
    pub sensitivity: f64,
    /// Why components were merged, for combined parameters.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub merged_because: Option<String>,
    #[serde(skip)]
    representative: Param,
}

/// A numerically detected dependency: a near-zero eigenvalue of the unit-diagonal normal matrix.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Dependency {
    /// The eigenvalue (the largest is of order the number of candidates).
    pub eigenvalue: f64,
    /// The candidates in the null direction and their weights.
    pub parameters: Vec<(String, f64)>,
}

/// A candidate left out of the recommendation, and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Exclusion {
    /// The candidate.
    pub name: String,
    /// The selected parameter it cannot be told from, when there is one.
    pub partner: Option<String>,
    /// Its correlation with the partner when estimated together with the selected set.
    pub correlation: Option<f64>,
    /// Its standard deviation over its typical size when added (∞ when not determined).
    pub sigma_ratio: f64,
    /// The explanation, in surveyor terms.
    pub reason: String,
}

/// A recommended parameter and how well the design determines it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Recommended {
    /// The candidate.
    pub name: String,
    /// Its standard deviation in this design, in its unit.
    pub sigma: f64,
    /// Its typical size.
    pub typical: f64,
}

/// The result of a correlation analysis (serialised as `correlation.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CorrelationReport {
    /// What design this is (set by the caller; empty by default).
    pub design: String,
    /// Scalar observations in the design.
    pub observations: usize,
    /// For each patch then control point, the number of strips that see it.
    pub surfaces_seen: Vec<usize>,
    /// The candidates (merged set), in registry order of their first member.
    pub candidates: Vec<Candidate>,
    /// Correlation of the candidates' estimates (from the pseudo-inverse of the normal matrix;
    /// `null` for a candidate the observations do not see). Rows and columns as `candidates`.
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Eigenvalues (= singular values) of the normal matrix scaled to unit diagonal, descending.
    pub singular_values: Vec<f64>,
    /// Their ratio, largest over smallest (∞ for a singular design, serialised as `null`).
    pub condition_number: Option<f64>,
    /// Near-singular directions: combinations the design cannot determine.
    pub dependencies: Vec<Dependency>,
    /// The recommended parameters, in the order chosen.
    pub recommended: Vec<Recommended>,
    /// The excluded ones, with reasons.
    pub excluded: Vec<Exclusion>,
    /// Recommended pairs that are strongly correlated (|r| > 0.9) but both well determined.
    pub correlated_but_kept: Vec<(String, String, f64)>,
    /// The threshold used: σ ≤ this × typical.
    pub max_sigma_ratio: f64,
    #[serde(skip)]
    scaled: DMatrix<f64>,
}

const NUMERICAL_CONDITION_LIMIT: f64 = 1e10;
const DEPENDENCY_EIGENVALUE: f64 = 1e-8;

/// The candidates for a system: every component, with the exact identities of docs/model.md section 7
/// merged. `along_track`: some pulse has an along-track angle β ≠ 0, so the scan-angle offset is
/// not a boresight roll (module documentation).
pub fn candidates(system: &SystemModel, typical: &[f64; N_PARAMS], along_track: bool) -> Vec<Candidate> {
    exact_groups(system, along_track)
        .into_iter()
        .map(|g| Candidate {
            typical: g.typical(typical),
            members: g.members.iter().map(|(p, c)| (p.name().to_string(), *c)).collect(),
            unit: g.representative().unit().symbol().to_string(),
            sensitivity: 0.0,
            merged_because: g.merged_because.map(str::to_string),
            representative: g.representative(),
            name: g.name,
        })
        .collect()
}

/// Runs the correlation analysis and the recommendation procedure on a design's normal matrix.
pub fn analyse_design(
    system: &SystemModel,
    typical: &[f64; N_PARAMS],
    normals: &DesignNormals,
    max_sigma_ratio: f64,
) -> CorrelationReport {
    let mut cands = candidates(system, typical, normals.along_track);
    let m = cands.len();
    // Scaled normal matrix: parameters in units of their typical size.
    let mut scaled = DMatrix::zeros(m, m);
    for (i, ci) in cands.iter().enumerate() {
        for (j, cj) in cands.iter().enumerate() {
            scaled[(i, j)] =
                normals.normal[(ci.representative.index(), cj.representative.index())] * ci.typical * cj.typical;
        }
    }
    let nobs = normals.observations.max(1) as f64;
    for c in cands.iter_mut() {
        c.sensitivity = (normals.sum_sq[c.representative.index()] / nobs).sqrt() * c.typical;
    }
    let all: Vec<usize> = (0..m).collect();
    let full = Solved::new(&scaled, &all);
    let correlation = (0..m)
        .map(|i| (0..m).map(|j| full.correlation(i, j)).collect())
        .collect();
    let mut singular_values = full.eigenvalues.clone();
    singular_values.sort_by(|a, b| b.total_cmp(a));
    let condition_number = full.condition();
    let dependencies = full
        .sparse_null_directions(DEPENDENCY_EIGENVALUE)
        .into_iter()
        .map(|(ev, v)| Dependency {
            eigenvalue: ev,
            parameters: v
                .iter()
                .enumerate()
                .filter(|(_, w)| w.abs() > 0.1)
                .map(|(i, w)| (cands[full.index[i]].name.clone(), *w))
                .collect(),
        })
        .collect();

    // Forward selection in decreasing sensitivity.
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| cands[b].sensitivity.total_cmp(&cands[a].sensitivity).then(a.cmp(&b)));
    let mut selected: Vec<usize> = Vec::new();
    let mut excluded = Vec::new();
    for &k in &order {
        let c = &cands[k];
        if scaled[(k, k)] <= 0.0 {
            excluded.push(Exclusion {
                name: c.name.clone(),
                partner: None,
                correlation: None,
                sigma_ratio: f64::INFINITY,
                reason: "the design's observations do not see it at all: add sloped surfaces seen from \
                         strips in several directions, or control points"
                    .into(),
            });
            continue;
        }
        let mut trial = selected.clone();
        trial.push(k);
        let s = Solved::new(&scaled, &trial);
        let kk = trial.len() - 1;
        let ratios: Vec<f64> = (0..trial.len()).map(|i| s.sigma(i)).collect();
        let worst = ratios.iter().cloned().fold(0.0, f64::max);
        let cond_ok = s.condition().is_some_and(|c| c < NUMERICAL_CONDITION_LIMIT);
        if cond_ok && worst <= max_sigma_ratio {
            selected.push(k);
            continue;
        }
        // Why not: the null direction of a singular set, or the most correlated selected parameter.
        let singular = s.condition().is_none_or(|c| c > 1e12);
        let null = if singular { s.null_directions(1e-10) } else { Vec::new() };
        let (partner, corr) = if let Some((_, v)) = null.first() {
            let p = (0..kk)
                .max_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
                .filter(|&a| v[a].abs() > 0.05);
            (p, None)
        } else {
            let p = (0..kk).max_by(|&a, &b| {
                s.correlation(kk, a)
                    .unwrap_or(0.0)
                    .abs()
                    .total_cmp(&s.correlation(kk, b).unwrap_or(0.0).abs())
            });
            (p, p.and_then(|a| s.correlation(kk, a)))
        };
        let ratio_k = if singular { f64::INFINITY } else { ratios[kk] };
        let sensitivity_mm = c.sensitivity * 1000.0;
        let reason = match (partner, corr) {
            (Some(a), corr) if corr.is_none_or(|r| r.abs() > 0.9) => {
                let pa = &cands[trial[a]];
                let what = match corr {
                    Some(r) => format!("correlation {r:.4}, σ would be {ratio_k:.2} × its typical size"),
                    None => "they are dependent in this design".to_string(),
                };
                format!(
                    "not separable from {} in this design ({what}): {}",
                    pa.name,
                    advice(c.representative, pa.representative)
                )
            }
            _ if !ratio_k.is_finite() || ratio_k > 100.0 => format!(
                "not determined by this design (its typical error moves the observations by {sensitivity_mm:.1} mm RMS): \
                 add sloped surfaces seen from strips in several directions, or control points"
            ),
            _ => format!(
                "too weakly determined in this design (σ = {:.2} × its typical size; it moves the observations by \
                 {sensitivity_mm:.1} mm RMS): more patches under the swath edges, more strips or control points",
                ratio_k
            ),
        };
        excluded.push(Exclusion {
            name: c.name.clone(),
            partner: partner.map(|a| cands[trial[a]].name.clone()),
            correlation: corr,
            sigma_ratio: if ratio_k.is_finite() { ratio_k } else { f64::INFINITY },
            reason,
        });
    }
    let final_solve = Solved::new(&scaled, &selected);
    let recommended = selected
        .iter()
        .enumerate()
        .map(|(i, &k)| Recommended {
            name: cands[k].name.clone(),
            sigma: final_solve.sigma(i) * cands[k].typical,
            typical: cands[k].typical,
        })
        .collect();
    let mut correlated_but_kept = Vec::new();
    for i in 0..selected.len() {
        for j in i + 1..selected.len() {
            if let Some(r) = final_solve.correlation(i, j) {
                if r.abs() > 0.9 {
                    correlated_but_kept.push((cands[selected[i]].name.clone(), cands[selected[j]].name.clone(), r));
                }
            }
        }
    }
    CorrelationReport {
        design: String::new(),
        observations: normals.observations,
        surfaces_seen: normals.surfaces_seen.clone(),
        candidates: cands,
        correlation,
        singular_values,
        condition_number,
        dependencies,
        recommended,
        excluded,
        correlated_but_kept,
        max_sigma_ratio,
        scaled,
    }
}

fn advice(k: Param, partner: Param) -> &'static str {
    use Effect::*;
    let (a, b) = (effect(k), effect(partner));
    let pair = |x: Effect, y: Effect| (a == x && b == y) || (a == y && b == x);
    if pair(RangeOffset, Offset) {
        "on flat ground seen near nadir both move points vertically: add sloped roofs seen from several directions, or widen the field of view"
    } else if pair(Rotation, Offset) || pair(RangeScale, Offset) || pair(Rotation, RangeOffset) {
        "one effect grows with range and the other does not: fly a second altitude"
    } else if pair(RangeScale, RangeOffset) || pair(RangeScale, Rotation) {
        "both change with range in the same way here: fly a second altitude and add sloped surfaces"
    } else if pair(Rotation, Rotation) {
        "both rotate the beam about nearly the same axis here: fly strips in opposite and crossing directions, with roll and pitch changes (turns), over sloped surfaces"
    } else if pair(Offset, Offset) {
        "both shift the points the same way here: fly strips in opposite and crossing directions (with attitude changes), or add control points"
    } else if a == Timing || b == Timing {
        "at constant speed a time offset is a shift along the flight line: fly strips in opposite directions and at different speeds"
    } else {
        "add strips in other directions and heights, and sloped surfaces"
    }
}

/// The eigen-decomposition of a unit-diagonal subset of the scaled normal matrix.
struct Solved {
    /// The unit-diagonal normal matrix of the subset.
    c: DMatrix<f64>,
    index: Vec<usize>,
    /// 1/√N_ii of the subset (0 for an unseen candidate).
    inv_sqrt_diag: Vec<f64>,
    eigenvalues: Vec<f64>,
    eigenvectors: DMatrix<f64>,
    /// Pseudo-inverse of the unit-diagonal matrix.
    pinv: DMatrix<f64>,
}

impl Solved {
    fn new(scaled: &DMatrix<f64>, index: &[usize]) -> Self {
        let n = index.len();
        let inv_sqrt_diag: Vec<f64> = index
            .iter()
            .map(|&i| {
                let d = scaled[(i, i)];
                if d > 0.0 {
                    1.0 / d.sqrt()
                } else {
                    0.0
                }
            })
            .collect();
        let mut c = DMatrix::zeros(n, n);
        for a in 0..n {
            for b in 0..n {
                c[(a, b)] = scaled[(index[a], index[b])] * inv_sqrt_diag[a] * inv_sqrt_diag[b];
            }
        }
        if n == 0 {
            return Self {
                c,
                index: Vec::new(),
                inv_sqrt_diag,
                eigenvalues: Vec::new(),
                eigenvectors: DMatrix::zeros(0, 0),
                pinv: DMatrix::zeros(0, 0),
            };
        }
        let eig = c.clone().symmetric_eigen();
        let eigenvalues: Vec<f64> = eig.eigenvalues.iter().cloned().collect();
        let max = eigenvalues.iter().cloned().fold(0.0, f64::max);
        let mut pinv = DMatrix::zeros(n, n);
        for (j, &ev) in eigenvalues.iter().enumerate() {
            if ev > 1e-12 * max {
                let v = eig.eigenvectors.column(j);
                pinv += v * v.transpose() / ev;
            }
        }
        Self {
            c,
            index: index.to_vec(),
            inv_sqrt_diag,
            eigenvalues,
            eigenvectors: eig.eigenvectors,
            pinv,
        }
    }

    fn condition(&self) -> Option<f64> {
        if self.eigenvalues.is_empty() {
            return None;
        }
        let max = self.eigenvalues.iter().cloned().fold(0.0, f64::max);
        let min = self.eigenvalues.iter().cloned().fold(f64::INFINITY, f64::min);
        if min > 0.0 && self.inv_sqrt_diag.iter().all(|d| *d > 0.0) {
            Some(max / min)
        } else {
            None
        }
    }

    /// σ of subset member `i` in units of its typical size (observation weights included).
    fn sigma(&self, i: usize) -> f64 {
        if self.condition().is_none_or(|c| c > 1e14) {
            return f64::INFINITY;
        }
        (self.pinv[(i, i)]).sqrt() * self.inv_sqrt_diag[i]
    }

    fn correlation(&self, i: usize, j: usize) -> Option<f64> {
        if self.inv_sqrt_diag[i] == 0.0 || self.inv_sqrt_diag[j] == 0.0 {
            return None;
        }
        let d = (self.pinv[(i, i)] * self.pinv[(j, j)]).sqrt();
        (d > 0.0).then(|| (self.pinv[(i, j)] / d).clamp(-1.0, 1.0))
    }

    fn null_directions(&self, tol: f64) -> Vec<(f64, Vec<f64>)> {
        let max = self.eigenvalues.iter().cloned().fold(0.0, f64::max);
        let mut out: Vec<(f64, Vec<f64>)> = self
            .eigenvalues
            .iter()
            .enumerate()
            .filter(|(_, ev)| **ev < tol * max)
            .map(|(j, ev)| (*ev, self.eigenvectors.column(j).iter().cloned().collect()))
            .collect();
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }

    /// The same null space in a sparse basis (reduced row echelon form of the basis vectors),
    /// so that each direction names the few parameters that make it up; each with its Rayleigh
    /// quotient `vᵀ C v` (how close to zero the direction is).
    fn sparse_null_directions(&self, tol: f64) -> Vec<(f64, Vec<f64>)> {
        let mut rows: Vec<Vec<f64>> = self.null_directions(tol).into_iter().map(|(_, v)| v).collect();
        let (k, n) = (rows.len(), self.index.len());
        let mut r = 0;
        for col in 0..n {
            if r == k {
                break;
            }
            let best = (r..k)
                .max_by(|&a, &b| rows[a][col].abs().total_cmp(&rows[b][col].abs()))
                .expect("r < k");
            if rows[best][col].abs() < 1e-3 {
                continue;
            }
            rows.swap(r, best);
            let p = rows[r][col];
            rows[r].iter_mut().for_each(|x| *x /= p);
            for i in 0..k {
                if i != r {
                    let f = rows[i][col];
                    if f != 0.0 {
                        let pivot_row = rows[r].clone();
                        for (x, y) in rows[i].iter_mut().zip(&pivot_row) {
                            *x -= f * y;
                        }
                    }
                }
            }
            r += 1;
        }
        rows.into_iter()
            .map(|mut v| {
                let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                v.iter_mut().for_each(|x| *x /= norm);
                let dv = nalgebra::DVector::from_vec(v.clone());
                ((dv.transpose() * &self.c * &dv)[(0, 0)], v)
            })
            .collect()
    }
}

impl CorrelationReport {
    /// The candidate named `name` (a component or a combined name).
    pub fn candidate_index(&self, name: &str) -> Option<usize> {
        self.candidates
            .iter()
            .position(|c| c.name == name || c.members.iter().any(|(m, _)| m == name))
    }
    /// True if the candidate holding `name` is recommended.
    pub fn is_recommended(&self, name: &str) -> bool {
        let Some(i) = self.candidate_index(name) else {
            return false;
        };
        self.recommended.iter().any(|r| r.name == self.candidates[i].name)
    }
    /// The correlation of two candidates' estimates when they alone are estimated: the negative
    /// cosine of the angle between their columns, `−N_ab / √(N_aa N_bb)` (`None` if either is unseen).
    pub fn pair_correlation_alone(&self, a: &str, b: &str) -> Option<f64> {
        let (ia, ib) = (self.candidate_index(a)?, self.candidate_index(b)?);
        let d = (self.scaled[(ia, ia)] * self.scaled[(ib, ib)]).sqrt();
        (d > 0.0).then(|| -self.scaled[(ia, ib)] / d)
    }
    /// The correlation of two candidates' estimates when estimated together with the recommended
    /// set (`None` if either is unseen or the set is singular).
    pub fn pair_correlation(&self, a: &str, b: &str) -> Option<f64> {
        let (ia, ib) = (self.candidate_index(a)?, self.candidate_index(b)?);
        let mut idx: Vec<usize> = self
            .recommended
            .iter()
            .filter_map(|r| self.candidates.iter().position(|c| c.name == r.name))
            .filter(|&i| i != ia && i != ib)
            .collect();
        idx.push(ia);
        idx.push(ib);
        let s = Solved::new(&self.scaled, &idx);
        s.condition()?;
        s.correlation(idx.len() - 2, idx.len() - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_follow_the_mounting() {
        let typical = alscal_model::params::ErrorParams::typical().0;
        // Aligned scanner: three merges of lever arms plus two of the scanner angles.
        assert_eq!(candidates(&SystemModel::default(), &typical, false).len(), N_PARAMS - 5);
        // Scanner turned 90° about z: its x axis is the body's y axis, so neither angle merge holds.
        let turned = SystemModel {
            mounting: alscal_model::rotation::RollPitchYaw::from_degrees(0.0, 0.0, 90.0),
            ..Default::default()
        };
        let c = candidates(&turned, &typical, false);
        assert_eq!(c.len(), N_PARAMS - 3);
        assert!(c.iter().any(|x| x.name == "scan_angle_offset"));
        // Mounted backwards (yaw 180°): both axes reversed, the merges hold with the other sign.
        let back = SystemModel {
            mounting: alscal_model::rotation::RollPitchYaw::from_degrees(0.0, 0.0, 180.0),
            ..Default::default()
        };
        let c = candidates(&back, &typical, false);
        assert!(
            c.iter().any(|x| x.name == "boresight.roll+scan_angle_offset"),
            "{:?}",
            c.iter().map(|x| &x.name).collect::<Vec<_>>()
        );
        assert!(c.iter().any(|x| x.name == "boresight.pitch-scan_plane_tilt"));
    }

    #[test]
    fn a_design_that_sees_nothing_recommends_nothing_and_says_why() {
        let mut d = crate::site::CalibrationDesign::from_toml_str(
            "[[strips]]\nflying_height = 500.0\nfov = 20.0\npulse_rate = 200.0\nscan_rate = 10.0\nlength = 50.0\n\
             [[patches]]\neast = 5000.0\nnorth = 0.0\nsize = 10.0\n",
        )
        .unwrap();
        d.observations_per_patch = 10;
        let n = d.normal_matrix(&SystemModel::default()).unwrap();
        assert_eq!(n.observations, 0);
        let typical = alscal_model::params::ErrorParams::typical().0;
        let r = analyse_design(&SystemModel::default(), &typical, &n, 0.3);
        assert!(r.recommended.is_empty());
        assert_eq!(r.excluded.len(), r.candidates.len());
        assert!(r.excluded.iter().all(|e| e.reason.contains("do not see it")));
        assert!(r.condition_number.is_none());
    }
}
