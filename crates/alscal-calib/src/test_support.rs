//! Shared fixtures of the unit tests: the small survey of the dense finite-difference checks.

use crate::observations::patches::{patches_at, PatchSet};
use crate::observations::plane::{initial_planes, PlaneState};
use crate::observations::{Estimates, Observations};
use crate::robust::Robust;
use crate::settings::Settings;
use crate::survey::Survey;
use crate::synthetic::{building_grid, Ground, Scene, SyntheticSurvey};
use crate::unknowns::Unknown;
use alscal_design::NominalStrip;
use alscal_model::params::Param;
use alscal_model::system::SystemModel;
use nalgebra::DMatrix;

/// The small synthetic survey of the dense finite-difference checks: two opposite strips of
/// 200 m at 300 m over a slope with buildings, the first 20 patches and their seed planes.
fn dense_check_survey() -> (Survey, PatchSet, Vec<PlaneState>) {
    let mut truth = SystemModel::default();
    truth.errors[Param::BoresightRoll] = 0.1;
    truth.errors[Param::RangeBias] = 0.05;
    let base = NominalStrip {
        flying_height: 300.0,
        length: 200.0,
        pulse_rate: 4000.0,
        scan_rate: 20.0,
        ..Default::default()
    };
    let s = SyntheticSurvey {
        strips: vec![
            NominalStrip { heading: 0.0, ..base },
            NominalStrip {
                heading: 180.0,
                cross_offset: 60.0,
                ..base
            },
        ],
        scene: Scene {
            ground: Ground::Plane { ge: 0.02, gn: 0.0 },
            buildings: building_grid(300.0, 50.0, 2),
        },
        truth,
        range_noise: 0.01,
        angle_noise: 0.0,
        attitude_oscillation: (0.5, 0.3),
        seed: 5,
    };
    let d = s.generate();
    let system = SystemModel::default();
    let survey = Survey::new(d.trajectory, d.measurements, d.strips, &system).unwrap();
    let mut points = Vec::new();
    let mut set = patches_at(
        &survey,
        Estimates::system(&system),
        &[],
        &Settings::default(),
        5.0,
        None,
        &mut points,
    );
    set.patches.truncate(20);
    assert_eq!(set.patches.len(), 20);
    let planes = initial_planes(&set, &[], &[]);
    (survey, set, planes)
}

/// The dense checks' data: the survey, its first 20 patches and their seed planes, the nominal
/// system and three unknowns (boresight roll, range bias, boresight pitch).
pub(crate) struct DenseCheck {
    pub survey: Survey,
    pub set: PatchSet,
    pub planes: Vec<PlaneState>,
    pub system: SystemModel,
    pub unknowns: Vec<Unknown>,
}

/// The dense checks' data.
pub(crate) fn dense_check() -> DenseCheck {
    let (survey, set, planes) = dense_check_survey();
    DenseCheck {
        survey,
        set,
        planes,
        system: SystemModel::default(),
        unknowns: vec![
            Unknown::single(Param::BoresightRoll),
            Unknown::single(Param::RangeBias),
            Unknown::single(Param::BoresightPitch),
        ],
    }
}

impl DenseCheck {
    /// The observations: σ_p 5 cm, plain least squares.
    pub fn obs(&self) -> Observations<'_> {
        Observations {
            survey: &self.survey,
            set: &self.set,
            sigma_p: 0.05,
            robust: Robust::None,
        }
    }
}

/// Central finite differences of the first `nobs` residuals over each plane's three
/// unknowns (1e-6 rad for the tilts, 1e-4 m for the offset), into `jac` from column `col0`.
pub(crate) fn plane_columns_by_differences(
    obs: &Observations,
    system: &SystemModel,
    planes: &[PlaneState],
    nobs: usize,
    jac: &mut DMatrix<f64>,
    col0: usize,
) {
    let (mut vp, mut vm) = (Vec::new(), Vec::new());
    for j in 0..planes.len() {
        for q in 0..3 {
            let h = if q < 2 { 1e-6 } else { 1e-4 };
            let step = |x: f64| {
                let mut d = [0.0; 3];
                d[q] = x;
                let mut p = planes.to_vec();
                p[j] = planes[j].updated(d[0], d[1], d[2]);
                p
            };
            obs.residuals(Estimates::system(system), &step(h), &mut vp);
            obs.residuals(Estimates::system(system), &step(-h), &mut vm);
            for i in 0..nobs {
                jac[(i, col0 + 3 * j + q)] = (vp[i] - vm[i]) / (2.0 * h);
            }
        }
    }
}
