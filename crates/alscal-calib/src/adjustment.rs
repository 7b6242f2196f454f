//! The adjustment: Gauss-Newton with step control over the chosen unknowns and the plane
//! unknowns, robust weights by iteratively reweighted least squares, inside an outer loop that
//! finds the patches again at the current estimates (the ICP-like loop of rigorous strip
//! adjustment; docs/calibration.md).
//!
//! A calibration runs in stages over one [`Adjustment`] state:
//!
//! 1. **start**: the patches of the strips georeferenced with the input system, their planes, the
//!    a-priori point noise and the robust scale;
//! 2. **choose**: the unknowns (a list, or the design analysis's recommendation for this survey,
//!    [`crate::selection`]);
//! 3. **check the design**: every unknown determined, level-flight pairs merged where the design
//!    cannot separate them ([`crate::design`]);
//! 4. **iterate**: outer iterations (patches found again, the gate narrowed) of inner Gauss-Newton
//!    steps ([`crate::normals`], [`crate::solve`]) until the estimates settle;
//! 5. **finish**: the covariance at the solution ([`crate::covariance`]), with a navigation error
//!    model the navigation errors as random effects ([`crate::random_effects`]), and the result
//!    ([`crate::result`]).
//!
//! With `--params auto` the choice is repeated at the solution with the σ the adjustment reports,
//! and the calibration run again when that leaves a parameter out ([`calibrate`]).

use crate::covariance::{covariance, Covariance};
use crate::design::{attach_level_flight_tilt, check_design};
use crate::error::CalibError;
use crate::normals::linearize;
use crate::observations::control::ControlTarget;
use crate::observations::patches::{patches_at, PatchSet};
use crate::observations::plane::{initial_planes, PlaneState};
use crate::observations::{Estimates, Observations};
use crate::random_effects::{navigation_gls, random_effects_covariance, GlsScorer, MAX_RANDOM_EFFECTS};
use crate::result::{time_varying_result, Calibration, Estimate, IterationLog, NavigationEffects};
use crate::robust::{robust_cost, robust_scale};
use crate::selection::{auto_select, reselect_with_reported_sigma, FixedChoice};
use crate::settings::{Settings, MAX_UNKNOWNS};
use crate::solve::{global_span, Columns};
use crate::survey::Survey;
use crate::timevarying::{TvModel, TvRequest};
use crate::unknowns::{resolve_list, ParamChoice, Unknown};
use alscal_design::CorrelationReport;
use alscal_model::system::SystemModel;
use nalgebra::DMatrix;
use std::time::Instant;

/// Calibrates: estimates the chosen parameters from the strips' overlaps (and control targets),
/// with per-strip time-varying trajectory corrections beside them when `time_varying` asks for
/// them ([`crate::timevarying`]).
pub fn calibrate(
    survey: &Survey,
    system0: &SystemModel,
    choice: &ParamChoice,
    time_varying: Option<&TvRequest>,
    controls: &[ControlTarget],
    settings: &Settings,
) -> Result<Calibration, CalibError> {
    let first = Adjustment::run(survey, system0, choice, None, time_varying, controls, settings)?;
    if *choice != ParamChoice::Auto || time_varying.is_some() {
        // With per-strip corrections the choice stays the design analysis's (formal σ): the
        // repetition below does not carry the per-strip unknowns.
        return Ok(first);
    }
    // `--params auto` with the σ the adjustment reports: the design analysis chose with the formal
    // σ (all it has before any residual exists); at the solution the reported σ (the larger of the
    // formal and the cluster-robust one) is known, and the same forward selection is repeated with
    // it. A parameter it no longer admits is left out and the calibration run again from the start.
    let Some(report) = &first.selection else {
        return Ok(first);
    };
    let Some((keep, exclusions)) = reselect_with_reported_sigma(survey, &first, settings) else {
        return Ok(first);
    };
    let mut report = report.clone();
    let dropped: Vec<String> = exclusions.iter().map(|e| e.name.clone()).collect();
    report.recommended.retain(|r| {
        !dropped
            .iter()
            .any(|d| r.name == *d || d.starts_with(&format!("{}+", r.name)) || d.starts_with(&format!("{}-", r.name)))
    });
    report.excluded.extend(exclusions);
    let fixed = (keep, report, first.design_merges.clone());
    Adjustment::run(survey, system0, choice, Some(fixed), time_varying, controls, settings)
}

/// The state of one adjustment as it moves through its stages.
struct Adjustment<'a> {
    survey: &'a Survey,
    system0: &'a SystemModel,
    controls: &'a [ControlTarget],
    settings: &'a Settings,
    /// The current system.
    system: SystemModel,
    /// The current per-strip corrections, when estimated.
    corrections: Option<TvModel>,
    /// The unknowns.
    unknowns: Vec<Unknown>,
    /// The patches of the current outer iteration and their planes.
    set: PatchSet,
    planes: Vec<PlaneState>,
    /// The survey's points at the current estimates (local frame).
    points: Vec<[f64; 3]>,
    /// The patch radius of the first search, metres.
    radius: f64,
    /// The gate across a plane, metres.
    gate: f64,
    /// A-priori noise of a point across a plane, metres.
    sigma_p: f64,
    /// Robust residual scale, metres.
    sigma_hat: f64,
    /// The residuals at the current state, and scratch for the scale.
    resid: Vec<f64>,
    scratch: Vec<f64>,
    log: Vec<IterationLog>,
    warnings: Vec<String>,
    design_merges: Vec<String>,
    selection: Option<CorrelationReport>,
    converged: bool,
    /// Set by `ALSCAL_CALIB_TRACE`: timings on standard error.
    trace: Option<Instant>,
}

/// The observations of an adjustment's current patches (a macro, so that the borrow is of the
/// fields, not of the whole state).
macro_rules! observations {
    ($a:expr) => {
        Observations {
            survey: $a.survey,
            set: &$a.set,
            sigma_p: $a.sigma_p,
            robust: $a.settings.robust,
        }
    };
}

/// The estimates of an adjustment's current state.
macro_rules! estimates {
    ($a:expr) => {
        Estimates {
            system: &$a.system,
            corrections: $a.corrections.as_ref(),
        }
    };
}

impl<'a> Adjustment<'a> {
    #[allow(clippy::too_many_arguments)]
    fn run(
        survey: &'a Survey,
        system0: &'a SystemModel,
        choice: &ParamChoice,
        fixed: Option<FixedChoice>,
        time_varying: Option<&TvRequest>,
        controls: &'a [ControlTarget],
        settings: &'a Settings,
    ) -> Result<Calibration, CalibError> {
        let mut adj = Self::start(survey, system0, time_varying, controls, settings)?;
        adj.choose(choice, fixed)?;
        adj.check_design()?;
        adj.iterate();
        Ok(adj.finish())
    }

    /// The patches of the strips at the input system, their planes, the point noise and the scale.
    fn start(
        survey: &'a Survey,
        system0: &'a SystemModel,
        time_varying: Option<&TvRequest>,
        controls: &'a [ControlTarget],
        settings: &'a Settings,
    ) -> Result<Self, CalibError> {
        let corrections = match time_varying {
            Some(r) => {
                let times: Vec<f64> = survey.measurements.iter().map(|m| m.time).collect();
                Some(TvModel::new(r.clone(), &times, &survey.strips, &survey.trajectory)?)
            }
            None => None,
        };
        let trace = std::env::var_os("ALSCAL_CALIB_TRACE").map(|_| Instant::now());
        let gate = settings.initial_gate;
        let mut points = Vec::new();
        let set = patches_at(
            survey,
            Estimates::system(system0),
            controls,
            settings,
            gate,
            None,
            &mut points,
        );
        if let Some(t) = trace {
            eprintln!("[calib] patches {} in {:?}", set.patches.len(), t.elapsed());
        }
        if set.patches.len() < 10 {
            return Err(CalibError::TooFewObservations {
                message: format!(
                    "{} planar patches seen by two or more strips (need 10): do the strips overlap, and is the terrain planar somewhere?",
                    set.patches.len()
                ),
            });
        }
        let sigma_p = if set.noise.is_finite() && set.noise > 0.0 {
            set.noise
        } else {
            0.05
        };
        let planes = initial_planes(&set, controls, &points);
        let mut adj = Self {
            survey,
            system0,
            controls,
            settings,
            system: system0.clone(),
            corrections,
            unknowns: Vec::new(),
            radius: set.radius,
            set,
            planes,
            points,
            gate,
            sigma_p,
            sigma_hat: f64::NAN,
            resid: Vec::new(),
            scratch: Vec::new(),
            log: Vec::new(),
            warnings: Vec::new(),
            design_merges: Vec::new(),
            selection: None,
            converged: false,
            trace,
        };
        observations!(adj).residuals(Estimates::system(system0), &adj.planes, &mut adj.resid);
        adj.sigma_hat = robust_scale(&adj.resid, &mut adj.scratch);
        Ok(adj)
    }

    /// The unknowns: fixed in advance, a list, or the design analysis's recommendation.
    fn choose(&mut self, choice: &ParamChoice, fixed: Option<FixedChoice>) -> Result<(), CalibError> {
        self.unknowns = match (choice, fixed) {
            (_, Some((u, report, merges))) => {
                self.design_merges.extend(merges);
                self.selection = Some(report);
                u
            }
            (ParamChoice::List(names), None) => {
                resolve_list(names, self.system0, self.survey.has_along_track_angles())?
            }
            (ParamChoice::Auto, None) => {
                let obs = observations!(self);
                let (u, report, merges) = auto_select(&obs, self.system0, &self.planes, self.sigma_hat, self.settings);
                self.design_merges.extend(merges);
                self.selection = Some(report);
                u
            }
        };
        if self.unknowns.is_empty() {
            return Err(CalibError::Setting {
                name: "params",
                message: "no parameter to estimate (auto found none that this design determines)".into(),
            });
        }
        if self.unknowns.len() > MAX_UNKNOWNS {
            return Err(CalibError::Setting {
                name: "params",
                message: format!("{} unknowns, at most {MAX_UNKNOWNS}", self.unknowns.len()),
            });
        }
        Ok(())
    }

    /// The design check on the first linearisation, with level-flight merges, then the merged
    /// pairs' tilted parts.
    fn check_design(&mut self) -> Result<(), CalibError> {
        loop {
            let obs = observations!(self);
            let at = Estimates {
                system: self.system0,
                corrections: self.corrections.as_ref(),
            };
            let lin = linearize(&obs, at, &self.unknowns, &self.planes, self.sigma_hat, None);
            let joint = random_effects_covariance(&obs, at, &self.unknowns, &self.planes, self.settings);
            match check_design(&lin, &mut self.unknowns, at.corrections, self.settings, joint.as_ref())? {
                Some(m) => self.design_merges.push(m),
                None => break,
            }
        }
        if let Some(m) = attach_level_flight_tilt(&mut self.unknowns, self.survey) {
            self.design_merges.push(m);
        }
        Ok(())
    }

    /// The outer iterations: patches found again at the current estimates, Gauss-Newton steps,
    /// until two outer iterations agree and the gate has stopped narrowing.
    fn iterate(&mut self) {
        let columns = Columns::of(&self.unknowns, self.corrections.as_ref());
        let mut previous_end: Option<Vec<f64>> = None;
        for outer in 0..self.settings.max_outer {
            if outer > 0 {
                self.find_patches_again(outer);
            }
            self.rescale();
            for inner in 0..self.settings.max_inner {
                if self.gauss_newton_step(&columns, outer, inner) {
                    break;
                }
            }
            // σ for the outer test: formal or cluster-robust, whichever is larger.
            let sigma = self.covariance().sig;
            // Converged when the estimates at the end of two outer iterations agree (the patches
            // found again no longer move the solution) and the gate has stopped narrowing.
            let mut end: Vec<f64> = self.unknowns.iter().map(|u| u.value(&self.system.errors)).collect();
            if let Some(t) = &self.corrections {
                end.extend_from_slice(&t.coefficients);
            }
            let moved = previous_end.as_ref().map(|p| {
                let by = |f: &dyn Fn(usize) -> f64| {
                    p.iter()
                        .zip(&end)
                        .enumerate()
                        .map(|(i, (a, b))| (a - b).abs() / f(i))
                        .fold(0.0, f64::max)
                };
                (by(&|i| sigma[i].max(1e-300)), by(&|i| columns.typical[i]))
            });
            previous_end = Some(end);
            if self.trace.is_some() {
                eprintln!("[calib] outer {outer}: moved (σ, typical) {moved:?}");
            }
            let new_gate = (8.0 * self.sigma_hat).clamp(self.settings.min_gate, self.gate);
            let settled = moved.is_some_and(|(m_sigma, m_typical)| {
                m_sigma < self.settings.outer_tolerance || m_typical < self.settings.typical_tolerance
            });
            if settled && (new_gate - self.gate).abs() < 1e-9 {
                self.converged = true;
                break;
            }
            self.gate = new_gate;
        }
        if !self.converged {
            self.warnings.push(format!(
                "the outer loop did not converge within {} iterations: the estimates may still move",
                self.settings.max_outer
            ));
        }
    }

    /// The residuals at the current state and the robust scale from them.
    fn rescale(&mut self) {
        observations!(self).residuals(estimates!(self), &self.planes, &mut self.resid);
        self.sigma_hat = robust_scale(&self.resid, &mut self.scratch);
    }

    /// The covariance of the estimates at the current state.
    fn covariance(&self) -> Covariance {
        let obs = observations!(self);
        covariance(
            &obs,
            estimates!(self),
            &self.unknowns,
            &self.planes,
            self.sigma_hat,
            self.settings,
        )
    }

    /// The patches at the current estimates, within the current gate, and their planes.
    fn find_patches_again(&mut self, outer: usize) {
        self.set = patches_at(
            self.survey,
            estimates!(self),
            self.controls,
            self.settings,
            self.gate,
            Some(self.radius),
            &mut self.points,
        );
        self.planes = initial_planes(&self.set, self.controls, &self.points);
        if let Some(t) = self.trace {
            eprintln!(
                "[calib] outer {outer}: patches {} at {:?}",
                self.set.patches.len(),
                t.elapsed()
            );
        }
    }

    /// One Gauss-Newton step with step halving on the robust cost; true when the step was below
    /// the stopping rules' limits.
    fn gauss_newton_step(&mut self, columns: &Columns, outer: usize, inner: usize) -> bool {
        let obs = observations!(self);
        let lin = linearize(
            &obs,
            estimates!(self),
            &self.unknowns,
            &self.planes,
            self.sigma_hat,
            None,
        );
        let sol = columns.solve(&lin);
        let k = lin.k;
        let dtheta: Vec<f64> = (0..k)
            .map(|i| (0..k).map(|j| sol.inverse[(i, j)] * lin.g[j]).sum())
            .collect();
        let dplanes = lin.plane_steps(&dtheta);
        let (cost0, _) = robust_cost(&self.resid, self.sigma_hat, self.settings.robust);
        let mut step = 1.0;
        let (mut trial_system, mut trial_planes, mut trial_tv);
        loop {
            trial_system = self.system.clone();
            for (u, d) in self.unknowns.iter().zip(&dtheta) {
                u.add(&mut trial_system.errors, d * step);
            }
            trial_tv = self.corrections.clone();
            if let Some(t) = &mut trial_tv {
                let ks = self.unknowns.len();
                for (c, d) in t.coefficients.iter_mut().zip(&dtheta[ks..]) {
                    *c += d * step;
                }
            }
            trial_planes = self
                .planes
                .iter()
                .zip(&dplanes)
                .map(|(p, d)| p.updated(d[0] * step, d[1] * step, d[2] * step))
                .collect::<Vec<_>>();
            let at = Estimates {
                system: &trial_system,
                corrections: trial_tv.as_ref(),
            };
            obs.residuals(at, &trial_planes, &mut self.resid);
            let (cost1, _) = robust_cost(&self.resid, self.sigma_hat, self.settings.robust);
            if cost1 <= cost0 * (1.0 + 1e-12) || step < 0.1 {
                break;
            }
            step *= 0.5;
        }
        self.system = trial_system;
        self.planes = trial_planes;
        self.corrections = trial_tv;
        // σ̂ is held within an outer iteration (IRLS with a fixed scale converges; a scale
        // re-estimated at every step keeps moving the weights), and re-estimated with the patches.
        let (_, outliers) = robust_cost(&self.resid, self.sigma_hat, self.settings.robust);
        let redundancy = lin.used.saturating_sub(k + 3 * self.planes.len()).max(1);
        let sigma0 = (lin.wvv / redundancy as f64).sqrt();
        let sigma: Vec<f64> = (0..k).map(|i| sol.inverse[(i, i)].max(0.0).sqrt() * sigma0).collect();
        let max_step_sigma = dtheta
            .iter()
            .zip(&sigma)
            .map(|(d, s)| (d * step).abs() / s.max(1e-300))
            .fold(0.0, f64::max);
        let max_step_typical = dtheta
            .iter()
            .zip(&columns.typical)
            .map(|(d, t)| (d * step).abs() / t)
            .fold(0.0, f64::max);
        self.log.push(IterationLog {
            outer,
            inner,
            patches: self.set.patches.len(),
            observations: self.set.obs.len(),
            gate: self.gate,
            sigma_robust: self.sigma_hat,
            outliers,
            step,
            max_step_sigma,
        });
        if let Some(t) = self.trace {
            eprintln!(
                "[calib] outer {outer} inner {inner} step {step} max {max_step_sigma:.3} at {:?}",
                t.elapsed()
            );
        }
        max_step_sigma < self.settings.step_tolerance || max_step_typical < self.settings.typical_tolerance
    }

    /// With a navigation error model (constant parameters): the navigation errors as random
    /// effects, one generalised least-squares step from the least-squares solution. Moves the
    /// system and returns the estimator's covariances and σ, or `None` (with a warning when a
    /// model was given but the step could not be made).
    fn random_effects_step(&mut self, sigma0: f64) -> Option<RandomEffects> {
        let settings = self.settings;
        let (Some(nav), None, Some(block_seconds)) = (
            settings.navigation.as_ref(),
            self.corrections.as_ref(),
            settings.random_effects_seconds,
        ) else {
            return None;
        };
        // Weights that fall with the residual, taken at the least-squares solution whose residuals
        // still hold the navigation errors, bias the step (range bias +1σ, range scale −2.5σ with
        // Tukey's weights on a survey with slow navigation errors only; +0.05σ and −1.7σ without):
        // equal weights, without the least-squares solution's rejections.
        let obs = observations!(self);
        let obs = obs.with_robust(obs.robust.without_downweighting());
        let at = Estimates::system(&self.system);
        let lin = linearize(
            &obs,
            at,
            &self.unknowns,
            &self.planes,
            self.sigma_hat,
            Some(block_seconds),
        );
        let Some(gls) = navigation_gls(&lin, &self.unknowns, nav, block_seconds, sigma0) else {
            self.warnings.push(format!(
                "the navigation errors were not estimated as random effects (no modelled component, fewer \
                 than two time blocks, a singular joint system, or more than {MAX_RANDOM_EFFECTS} random \
                 effects): the estimates are the least-squares ones with the model's sandwich σ"
            ));
            return None;
        };
        let sandwich = GlsScorer::new(
            &obs,
            &self.system,
            &self.unknowns,
            &gls,
            self.sigma_hat,
            (block_seconds, settings.cluster_seconds),
        )
        .sandwich(&self.planes);
        for (u, d) in self.unknowns.iter().zip(&gls.step) {
            u.add(&mut self.system.errors, *d);
        }
        let k = self.unknowns.len();
        let sigma = (0..k)
            .map(|i| {
                gls.covariance[(i, i)]
                    .max(0.0)
                    .sqrt()
                    .max(sandwich[(i, i)].max(0.0).sqrt())
            })
            .collect();
        Some(RandomEffects {
            sigma,
            formal: gls.covariance.clone(),
            sandwich,
            effects: NavigationEffects {
                block_seconds,
                blocks: gls.blocks,
                random_effects: gls.random_effects,
            },
        })
    }

    /// The statistics at the solution and the result.
    fn finish(mut self) -> Calibration {
        self.rescale();
        let cov = self.covariance();
        let k = self.unknowns.len();
        let least_squares = (
            cov.formal.view((0, 0), (k, k)).into_owned(),
            cov.sandwich.view((0, 0), (k, k)).into_owned(),
        );
        let random_effects = self.random_effects_step(cov.sigma0);
        let columns = Columns::of(&self.unknowns, self.corrections.as_ref());
        let redundancy = cov
            .lin
            .used
            .saturating_sub(cov.lin.k + 3 * self.planes.len() - columns.constraint_count())
            .max(1);
        let (_, outliers) = robust_cost(&self.resid, self.sigma_hat, self.settings.robust);
        // From the estimator's covariance: S⁻¹ for least squares, the joint one with random effects.
        let corr_source = match &random_effects {
            Some(re) => re.formal.clone(),
            None => cov.sol.inverse.view((0, 0), (k, k)).into_owned(),
        };
        let estimates = self.estimates(&cov, random_effects.as_ref());
        let time_varying = self
            .corrections
            .take()
            .map(|model| time_varying_result(model, &global_span(&self.unknowns), k, &cov));
        self.warn_about(&estimates, time_varying.is_some());
        let (covariance_formal, covariance_cluster, navigation_effects) = match random_effects {
            Some(re) => (re.formal, re.sandwich, Some(re.effects)),
            None => (least_squares.0, least_squares.1, None),
        };
        let control_targets = self.set.patches.iter().filter(|p| p.control.is_some()).count();
        Calibration {
            estimates,
            correlation: correlation_of(&corr_source),
            sigma0: cov.sigma0,
            sigma_point_apriori: self.sigma_p,
            sigma_point: cov.sigma0 * self.sigma_p,
            iterations: self.log,
            observations: cov.lin.used,
            patches: self.set.patches.len() - control_targets,
            control_targets,
            outliers,
            redundancy,
            condition_number: cov.sol.condition,
            converged: self.converged,
            design_merges: self.design_merges,
            warnings: self.warnings,
            selection: self.selection,
            time_varying,
            system: self.system,
            patch_set: self.set,
            unknowns: self.unknowns,
            planes: self.planes,
            sigma_hat: self.sigma_hat,
            covariance_formal,
            covariance_cluster,
            navigation_effects,
        }
    }

    /// The estimates with their σ: the random-effects estimator's when it was used (with the
    /// least-squares σ beside), the least-squares ones otherwise.
    fn estimates(&self, cov: &Covariance, random_effects: Option<&RandomEffects>) -> Vec<Estimate> {
        self.unknowns
            .iter()
            .zip(&cov.sig)
            .enumerate()
            .map(|(i, (u, s))| Estimate {
                name: u.name.clone(),
                members: u.members.clone(),
                applied_to: u.apply_to,
                unit: u.unit().to_string(),
                initial: u.value(&self.system0.errors),
                estimate: u.value(&self.system.errors),
                sigma: random_effects.map_or(*s, |re| re.sigma[i]),
                sigma_least_squares: random_effects.is_some().then_some(*s),
                sigma_formal: cov.sig_formal[i],
                sigma_cluster: cov.sig_cluster[i],
                sigma_navigation: cov.nav_parts[i].clone(),
                typical: u.typical(),
                merged_because: u.merged_because.clone(),
            })
            .collect()
    }

    /// Warnings about weakly determined estimates and unvalidated σ.
    fn warn_about(&mut self, estimates: &[Estimate], time_varying: bool) {
        for e in estimates {
            if e.sigma > self.settings.max_sigma_ratio * e.typical {
                self.warnings.push(format!(
                    "{} is weakly determined: σ = {:.3e} {} against a typical size of {} {}",
                    e.name, e.sigma, e.unit, e.typical, e.unit
                ));
            }
        }
        if time_varying && self.settings.navigation.is_some() {
            self.warnings.push(
                "the standard deviations with per-strip time-varying corrections and a navigation error model \
                 are not validated: on the default scenario (10 seeds, --time-varying ins_attitude,gnss_bias.d \
                 --drift linear) the errors against the simulation's truth were up to 5 times the reported σ \
                 (range_scale_ppm; docs/calibration.md, Limits)"
                    .to_string(),
            );
        }
    }
}

/// The random-effects estimator's results.
struct RandomEffects {
    /// Per unknown, the larger of the formal and the sandwich σ.
    sigma: Vec<f64>,
    /// Formal covariance, σ0² Lᵀ F⁻¹ L.
    formal: DMatrix<f64>,
    /// Sandwich covariance.
    sandwich: DMatrix<f64>,
    effects: NavigationEffects,
}

/// The correlation matrix of a covariance (zero where a variance vanishes).
fn correlation_of(c: &DMatrix<f64>) -> Vec<Vec<f64>> {
    let k = c.nrows();
    (0..k)
        .map(|i| {
            (0..k)
                .map(|j| {
                    let d = (c[(i, i)] * c[(j, j)]).sqrt();
                    if d > 0.0 {
                        (c[(i, j)] / d).clamp(-1.0, 1.0)
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}
