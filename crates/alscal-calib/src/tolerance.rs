//! Acceptance tolerances of a calibration: how close to the truth the estimates of a simulated
//! survey must come for the calibration to pass (the demo's report and the acceptance tests check
//! them, beside every estimate being within 3σ of the truth).
//!
//! - **0.002°** for the three boresight rotations: about the scan axis (with the scan-angle
//!   offset when the two are one parameter), about the scanner's y axis (with the scan-plane tilt)
//!   and about the vertical (with the INS heading error in level flight; docs/model.md section 7). At
//!   1000 m above the ground, 0.002° moves a point by 3.5 cm;
//! - **1 cm** for the range bias and the horizontal lever-arm components.
//!
//! These are the values the project's acceptance tests require of the calibration of its
//! simulated surveys (`alscal demo`, the calibration crate's tests). Other parameters (the
//! vertical lever arm, the scale factors, the navigation errors) have no tolerance: the 3σ test
//! alone applies to them.

use alscal_model::params::Param;

/// The components with a tolerance and their tolerances, in the component's unit (degrees,
/// metres).
pub const ACCEPTANCE: [(Param, f64); 6] = [
    (Param::BoresightRoll, 0.002),
    (Param::BoresightPitch, 0.002),
    (Param::BoresightYaw, 0.002),
    (Param::RangeBias, 0.01),
    (Param::LeverArmScannerX, 0.01),
    (Param::LeverArmScannerY, 0.01),
];

/// The tolerance of an estimated parameter, a component or a combination of the given members:
/// that of its first member in [`ACCEPTANCE`] order (a boresight rotation before the others),
/// `None` when no member has one.
pub fn acceptance_tolerance(members: impl IntoIterator<Item = Param>) -> Option<f64> {
    let members: Vec<Param> = members.into_iter().collect();
    ACCEPTANCE
        .iter()
        .find(|(p, _)| members.contains(p))
        .map(|(_, tol)| *tol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn combinations_take_their_boresight_member_s_tolerance() {
        use Param::*;
        assert_eq!(acceptance_tolerance([BoresightRoll, ScanAngleOffset]), Some(0.002));
        assert_eq!(acceptance_tolerance([BoresightYaw, InsAttitudeD]), Some(0.002));
        assert_eq!(acceptance_tolerance([LeverArmScannerX, LeverArmAntennaX]), Some(0.01));
        assert_eq!(acceptance_tolerance([RangeBias]), Some(0.01));
        assert_eq!(acceptance_tolerance([LeverArmScannerZ, LeverArmAntennaZ]), None);
        assert_eq!(acceptance_tolerance([ScanAngleOffset]), None);
        assert_eq!(acceptance_tolerance([]), None);
    }
}
