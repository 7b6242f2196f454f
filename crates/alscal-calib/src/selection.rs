//! The automatic choice of the unknowns (`--params auto`): the design analysis's recommendation
//! on this survey's reduced normal matrix (the seed's "large sensitivity and low correlation",
//! with the parameters' standard deviations as the criterion), and its repetition at the solution
//! with the σ the adjustment reports.

use crate::covariance::sandwich_meat;
use crate::normals::linearize;
use crate::observations::plane::PlaneState;
use crate::observations::{Estimates, Observations};
use crate::random_effects::navigation_gls;
use crate::result::Calibration;
use crate::robust::Robust;
use crate::settings::Settings;
use crate::solve::ABSORBED;
use crate::survey::Survey;
use crate::unknowns::{exact_groups, Unknown};
use alscal_design::correlation::Exclusion;
use alscal_design::{analyse_design, CorrelationReport, DesignNormals, NormalMatrix};
use alscal_model::identities::LEVEL_FLIGHT_PAIRS;
use alscal_model::params::{Param, N_PARAMS};
use alscal_model::system::SystemModel;
use nalgebra::DMatrix;

pub(crate) fn auto_select(
    obs: &Observations,
    system: &SystemModel,
    planes: &[PlaneState],
    sigma_hat: f64,
    settings: &Settings,
) -> (Vec<Unknown>, CorrelationReport, Vec<String>) {
    let all: Vec<Unknown> = Param::ALL.iter().map(|p| Unknown::single(*p)).collect();
    let lin = linearize(obs, Estimates::system(system), &all, planes, sigma_hat, None);
    let mut normal = NormalMatrix::zeros();
    let mut sum_sq = [0.0; N_PARAMS];
    for i in 0..N_PARAMS {
        let seen = lin.s[i * N_PARAMS + i] > ABSORBED * lin.diag[i];
        for j in 0..N_PARAMS {
            let seen_j = lin.s[j * N_PARAMS + j] > ABSORBED * lin.diag[j];
            if seen && seen_j {
                normal[(i, j)] = lin.s[i * N_PARAMS + j];
            }
        }
        if seen {
            sum_sq[i] = lin.s[i * N_PARAMS + i] * obs.sigma_p * obs.sigma_p;
        }
    }
    let typical: [f64; N_PARAMS] = Param::ALL.map(|p| p.typical());
    let normals = DesignNormals {
        normal,
        sum_sq,
        observations: lin.used,
        surfaces_seen: Vec::new(),
        along_track: obs.survey.has_along_track_angles(),
    };
    let report = analyse_design(system, &typical, &normals, settings.max_sigma_ratio);
    let groups = exact_groups(system, normals.along_track);
    let mut unknowns: Vec<Unknown> = report
        .recommended
        .iter()
        .filter_map(|r| groups.iter().find(|g| g.name == r.name).cloned())
        .collect();
    let mut merges = Vec::new();
    // Level-flight identities the design cannot separate: report the kept one as the combination.
    for ex in &report.excluded {
        let Some(partner) = &ex.partner else { continue };
        let Some(g_ex) = groups.iter().find(|g| g.name == ex.name) else {
            continue;
        };
        let Some(ip) = unknowns.iter().position(|u| u.name == *partner) else {
            continue;
        };
        for pair in &LEVEL_FLIGHT_PAIRS {
            let (pa, pb, why) = (pair.body, pair.level, pair.reason);
            let pair =
                (unknowns[ip].contains(pa) && g_ex.contains(pb)) || (unknowns[ip].contains(pb) && g_ex.contains(pa));
            if pair {
                let before = unknowns[ip].name.clone();
                unknowns[ip].absorb(g_ex, 1.0, why);
                merges.push(format!(
                    "{before} and {} merged into {}: {why}",
                    g_ex.name, unknowns[ip].name
                ));
            }
        }
    }
    (unknowns, report, merges)
}

/// The auto choice fixed in advance: unknowns, the design report and its merges.
pub(crate) type FixedChoice = (Vec<Unknown>, CorrelationReport, Vec<String>);

/// Repeats the auto choice's forward selection (the chosen unknowns in the design analysis's
/// order of decreasing sensitivity, each kept while every σ stays at most `max_sigma_ratio` × its
/// typical size) with the σ the adjustment reports at the solution of `cal`: σ0 times the formal one
/// and the cluster-robust sandwich, the larger. `None` if it keeps them all.
pub(crate) fn reselect_with_reported_sigma(
    survey: &Survey,
    cal: &Calibration,
    settings: &Settings,
) -> Option<(Vec<Unknown>, Vec<Exclusion>)> {
    let judge = ReportedSigma::at(survey, cal, settings)?;
    let unknowns = &cal.unknowns;
    let mut kept: Vec<usize> = Vec::new();
    // Kept although weak (leaving them out would bias the others): the limit is not applied to them
    // again when later candidates are tried.
    let mut exempt: Vec<usize> = Vec::new();
    let mut exclusions = Vec::new();
    for i in 0..unknowns.len() {
        let mut trial = kept.clone();
        trial.push(i);
        let ok = judge.solve(&trial).map(|(_, sg)| {
            trial
                .iter()
                .zip(&sg)
                .filter(|(j, _)| !exempt.contains(j))
                .map(|(&j, s)| (j, s / unknowns[j].typical()))
                .find(|(_, r)| *r > settings.max_sigma_ratio)
        });
        match ok {
            Some(None) => kept.push(i),
            // Weak, but leaving it out would bias what is kept by more than its σ: keep it, as the
            // formal choice did (it is separable; its σ is reported).
            Some(Some(_)) if !kept.is_empty() && judge.omission_matters(&kept, i) => {
                kept.push(i);
                exempt.push(i);
            }
            Some(Some((j, ratio))) => exclusions.push(Exclusion {
                name: unknowns[i].name.clone(),
                partner: (j != i).then(|| unknowns[j].name.clone()),
                correlation: None,
                sigma_ratio: ratio,
                reason: format!(
                    "too weakly determined with the σ the adjustment reports ({}): {} would have σ = {:.2} × its \
                     typical size (limit {}), and leaving it out moves no other estimate by more than its σ",
                    if judge.reduced.is_some() {
                        "the navigation errors estimated as random effects"
                    } else {
                        "cluster-robust, navigation errors correlated along the flight"
                    },
                    unknowns[j].name,
                    ratio,
                    settings.max_sigma_ratio
                ),
            }),
            None => exclusions.push(Exclusion {
                name: unknowns[i].name.clone(),
                partner: None,
                correlation: None,
                sigma_ratio: f64::INFINITY,
                reason: "not determined beside the parameters chosen before it".into(),
            }),
        }
    }
    if exclusions.is_empty() || kept.is_empty() {
        return None;
    }
    Some((kept.into_iter().map(|i| unknowns[i].clone()).collect(), exclusions))
}

/// The σ that the adjustment reports for any subset of a calibration's unknowns, at its solution.
struct ReportedSigma<'a> {
    cal: &'a Calibration,
    settings: &'a Settings,
    lin: crate::normals::NormalEquations,
    /// With the navigation random effects: the normal matrix of θ with them eliminated.
    reduced: Option<DMatrix<f64>>,
}

impl<'a> ReportedSigma<'a> {
    /// At `cal`'s solution; `None` with fewer than two clusters.
    fn at(survey: &Survey, cal: &'a Calibration, settings: &'a Settings) -> Option<Self> {
        let unknowns = &cal.unknowns;
        let obs = Observations {
            survey,
            set: &cal.patch_set,
            sigma_p: cal.sigma_point_apriori,
            robust: settings.robust,
        };
        let at = Estimates::system(&cal.system);
        let lin = linearize(
            &obs,
            at,
            unknowns,
            &cal.planes,
            cal.sigma_hat,
            Some(settings.cluster_seconds),
        );
        if lin.cluster_count() < 2 {
            return None;
        }
        // With the navigation random effects, the estimates and σ that will be reported are the joint
        // estimator's: judge with its normal matrix of θ (the random effects eliminated) and its
        // formal σ; otherwise with least squares' S and the larger of formal and sandwich σ.
        let reduced = match (settings.navigation.as_ref(), settings.random_effects_seconds) {
            (Some(nav), Some(tb)) => {
                // Equal weights, without the robust cut: `cal.system` is the random-effects solution,
                // `cal.planes` the least-squares one, and on a design with a weak direction the step
                // between them moves whole strips past Tukey's cut (weight zero, no information left:
                // negative variances on strips without control, and a choice that collapsed to one
                // unknown).
                let obs = obs.with_robust(Robust::None);
                let lin_re = linearize(&obs, at, unknowns, &cal.planes, cal.sigma_hat, Some(tb));
                navigation_gls(&lin_re, unknowns, nav, tb, cal.sigma0).and_then(|g| g.theta_inverse.try_inverse())
            }
            _ => None,
        };
        Some(Self {
            cal,
            settings,
            lin,
            reduced,
        })
    }

    fn s_of(&self, i: usize, j: usize) -> f64 {
        let n = self.lin.k;
        self.reduced.as_ref().map_or(self.lin.s[i * n + j], |r| r[(i, j)])
    }

    /// The inverse normal matrix over `set` and its reported σ; `None` if singular.
    fn solve(&self, set: &[usize]) -> Option<(DMatrix<f64>, Vec<f64>)> {
        let cal = self.cal;
        let m = set.len();
        let s = DMatrix::from_fn(m, m, |i, j| self.s_of(set[i], set[j]));
        let d: Vec<f64> = (0..m).map(|i| s[(i, i)]).collect();
        if d.iter().any(|x| x.is_nan() || *x <= 0.0) {
            return None;
        }
        let c = DMatrix::from_fn(m, m, |i, j| s[(i, j)] / (d[i] * d[j]).sqrt());
        let eig = c.symmetric_eigen();
        let (mx, mn) = eig
            .eigenvalues
            .iter()
            .fold((0.0f64, f64::INFINITY), |(a, b), &e| (a.max(e), b.min(e)));
        if mn.is_nan() || mn <= 1e-9 * mx {
            return None;
        }
        let mut ci = DMatrix::<f64>::zeros(m, m);
        for (k, &ev) in eig.eigenvalues.iter().enumerate() {
            let v = eig.eigenvectors.column(k);
            ci += v * v.transpose() / ev;
        }
        let inv = DMatrix::from_fn(m, m, |i, j| ci[(i, j)] / (d[i] * d[j]).sqrt());
        if self.reduced.is_some() {
            let sig = (0..m).map(|i| inv[(i, i)].max(0.0).sqrt() * cal.sigma0).collect();
            return Some((inv, sig));
        }
        let meat = sandwich_meat(&self.lin, set, &inv, &cal.unknowns, None, self.settings).total();
        let sandwich = &inv * meat * &inv;
        let sig = (0..m)
            .map(|i| (inv[(i, i)].max(0.0).sqrt() * cal.sigma0).max(sandwich[(i, i)].max(0.0).sqrt()))
            .collect();
        Some((inv, sig))
    }

    /// Leaving `i` out (holding it at its input value) shifts the kept parameters by
    /// `S_KK⁻¹ S_Ki δ_i`: with `δ_i` the change the calibration estimated for it, or its typical
    /// size if larger, is any shift larger than that parameter's reported σ? (A separable 4 cm
    /// lever arm left out moves boresight pitch by 0.003°.)
    fn omission_matters(&self, kept: &[usize], i: usize) -> bool {
        let e = &self.cal.estimates[i];
        let size = (e.estimate - e.initial).abs().max(self.cal.unknowns[i].typical());
        let Some((inv, sig)) = self.solve(kept) else {
            return true;
        };
        let m = kept.len();
        (0..m).any(|a| {
            let shift: f64 = (0..m).map(|b| inv[(a, b)] * self.s_of(kept[b], i)).sum::<f64>() * size;
            shift.abs() > sig[a]
        })
    }
}
