//! A priori knowledge as pseudo-observations.
//!
//! A control target's surveyed plane is a prior on the plane unknown it is observed as: its offset
//! `s` is zero with the target's σ (the plane passes through the surveyed position), and for a
//! control plane its tilts `(a, b)` are those that turn the plane's normal into the surveyed one,
//! with σ = the target's σ over its extent. The pseudo-observations enter the plane's 3 × 3 block
//! of the normal equations before the plane is eliminated.

use super::plane::PlaneState;
use nalgebra::{Matrix3, Vector3};

/// A prior on one plane unknown: a control target's surveyed plane.
#[derive(Copy, Clone, Debug, PartialEq)]
pub(crate) struct PlanePrior {
    /// σ of the plane's offset from the surveyed position, metres.
    pub sigma_offset: f64,
    /// For a control plane: the surveyed normal and the σ of the tilt, radians.
    pub normal: Option<(Vector3<f64>, f64)>,
}

impl PlanePrior {
    /// Adds the prior's pseudo-observations, at the plane's current state, to the plane's normal
    /// matrix `npp` and right-hand side `bp`; returns their weighted square sum (`Σ w v²`).
    #[inline]
    pub fn add_to(&self, plane: &PlaneState, npp: &mut Matrix3<f64>, bp: &mut Vector3<f64>) -> f64 {
        let ws = 1.0 / (self.sigma_offset * self.sigma_offset);
        npp[(2, 2)] += ws;
        bp[2] -= ws * plane.s;
        let mut wvv = ws * plane.s * plane.s;
        if let Some((target, sig_t)) = self.normal {
            let wt = 1.0 / (sig_t * sig_t);
            let (ea, eb) = (-plane.t1.dot(&target), -plane.t2.dot(&target));
            npp[(0, 0)] += wt;
            npp[(1, 1)] += wt;
            bp[0] -= wt * ea;
            bp[1] -= wt * eb;
            wvv += wt * (ea * ea + eb * eb);
        }
        wvv
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_prior_pulls_the_offset_and_the_normal_to_the_surveyed_ones() {
        // A plane 2 cm above the surveyed position, tilted 1 mrad off the surveyed normal: one
        // Gauss-Newton step on the prior alone lands on the surveyed plane to first order.
        let target = Vector3::z();
        let mut p = PlaneState::new(Vector3::new(1e-3, 0.0, 1.0), Vector3::zeros());
        p.s = 0.02;
        let prior = PlanePrior {
            sigma_offset: 0.01,
            normal: Some((target, 1e-3)),
        };
        let (mut npp, mut bp) = (Matrix3::zeros(), Vector3::zeros());
        let wvv = prior.add_to(&p, &mut npp, &mut bp);
        // (0.02/0.01)² + (1e-3/1e-3)² to first order in the tilt.
        assert!((wvv - 5.0).abs() < 1e-5, "{wvv}");
        let step = npp.try_inverse().unwrap() * bp;
        let q = p.updated(step[0], step[1], step[2]);
        assert!(q.s.abs() < 1e-15, "{}", q.s);
        assert!((q.n - target).norm() < 1e-6, "{:?}", q.n);
    }
}
