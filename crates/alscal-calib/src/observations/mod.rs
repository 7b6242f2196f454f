//! The observations of the adjustment, one kind per module, and where they come from.
//!
//! - [`patches`]: the planar patches in the strips' overlaps (the correspondences);
//! - `plane`: a pulse on a patch: its point-to-plane residual and its row over the unknowns;
//! - [`control`]: surveyed control points and planes, observed as patches with priors;
//! - `prior`: a priori knowledge as pseudo-observations (a control target's plane, the
//!   parameters' a priori σ).
//!
//! Every observation is evaluated at the same estimates: the system and, when asked for, the
//! per-strip trajectory corrections.

pub mod control;
pub mod patches;
pub(crate) mod plane;
pub(crate) mod prior;

use crate::robust::Robust;
use crate::survey::Survey;
use crate::timevarying::TvModel;
use alscal_model::georef::Georeferencer;
use alscal_model::system::SystemModel;
use patches::PatchSet;
use plane::PlaneState;
use rayon::prelude::*;

/// What the observations are evaluated at: the system and, when asked for, the per-strip
/// trajectory corrections ([`crate::timevarying`]).
#[derive(Copy, Clone)]
pub(crate) struct Estimates<'a> {
    /// The system parameters.
    pub system: &'a SystemModel,
    /// The per-strip corrections, if estimated.
    pub corrections: Option<&'a TvModel>,
}

impl<'a> Estimates<'a> {
    /// The system alone.
    pub fn system(system: &'a SystemModel) -> Self {
        Self {
            system,
            corrections: None,
        }
    }
}

/// The observations of one outer iteration: the survey's pulses on the patches, the a-priori
/// noise of a point across a plane, and the robust kernel that weights them.
#[derive(Copy, Clone)]
pub(crate) struct Observations<'a> {
    /// The survey.
    pub survey: &'a Survey,
    /// The patches and their pulses.
    pub set: &'a PatchSet,
    /// A-priori noise of a point across a plane, metres.
    pub sigma_p: f64,
    /// The robust kernel.
    pub robust: Robust,
}

impl Observations<'_> {
    /// The same observations under another kernel.
    pub fn with_robust(&self, robust: Robust) -> Self {
        Self { robust, ..*self }
    }

    /// The residual of every observation at `at`, in parallel, into `out` (in the order of
    /// `set.obs`; NaN for a pulse moved outside the trajectory).
    pub fn residuals(&self, at: Estimates, planes: &[PlaneState], out: &mut Vec<f64>) {
        let geo = Georeferencer::new(at.system);
        let (survey, set) = (self.survey, self.set);
        out.resize(set.obs.len(), 0.0);
        // Split `out` by patch ranges (patches are contiguous and in order).
        let mut slices: Vec<&mut [f64]> = Vec::with_capacity(set.patches.len());
        let mut rest: &mut [f64] = out.as_mut_slice();
        for p in &set.patches {
            let (a, b) = rest.split_at_mut((p.end - p.start) as usize);
            slices.push(a);
            rest = b;
        }
        slices
            .into_par_iter()
            .zip(set.patches.par_iter())
            .zip(planes.par_iter())
            .for_each(|((o, patch), pl)| {
                let mut hint = 0;
                for (v, &oi) in o.iter_mut().zip(&set.obs[patch.start as usize..patch.end as usize]) {
                    let x = survey.point(&geo, at.corrections, oi as usize, &mut hint);
                    *v = pl.residual(&x);
                }
            });
    }
}
