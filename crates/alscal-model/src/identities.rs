//! Parameters that cannot be told apart (docs/model.md section 7).
//!
//! Some of the systematic errors of [`crate::params`] are not merely correlated but identical in
//! their effect on every point. Any sensitivity, correlation or calibration result must estimate
//! such parameters once, as one combination. This module is the one place that says which.
//!
//! # Exact identities, from the equations ([`exact_groups`])
//!
//! - **Boresight roll and the scan-angle offset**, when the nominal mounting keeps the scanner's
//!   x axis along the body's (`R_LN e_x = ±e_x`, the usual installation) and every pulse lies in
//!   the scan plane (no along-track angle): `Rx(ω)·(0, sin α, cos α) = (0, sin(α−ω), cos(α−ω))`,
//!   so a roll `ω` about that axis is a scan-angle offset `∓ω`. The combination is
//!   `boresight.roll ∓ scan_angle_offset`. With an along-track angle β ≠ 0 (a Palmer scanner) the
//!   offset turns the beam about the scanner's x axis *before* `Ry(ε + β)`, the roll after it: they
//!   differ by a rotation of about `Δα·β` about the scanner's z axis, so they are kept apart.
//! - **Boresight pitch and the scan-plane tilt**, when `R_LN e_y = ±e_y`: both rotate the beam
//!   about the scanner's y axis; the combination is `boresight.pitch ± scan_plane_tilt`.
//! - **The two lever arms**: they enter the equation only as the body-frame offset `Δa_L − Δa_G`
//!   (docs/model.md section 7 for a trajectory at the IMU; the model's equation treats a trajectory at
//!   the antenna the same way), three combinations `lever_arm_scanner.x-lever_arm_antenna.x`, ….
//!
//! # Level flight ([`LEVEL_FLIGHT_PAIRS`])
//!
//! In level flight the body z axis is the local down axis, so a vertical lever-arm error and the
//! down component of the GNSS bias are one vertical offset, and boresight yaw and the INS heading
//! error are one rotation about the vertical. Only roll and pitch motion separates them: whether a
//! design does is a question of the estimates' standard deviations, so these pairs are not merged
//! here but listed, each with its body-frame x and y partners (through which a mean tilt of the
//! body carries part of the local-level term).
//!
//! ```
//! use alscal_model::identities::exact_groups;
//! use alscal_model::params::{Param, N_PARAMS};
//! use alscal_model::system::SystemModel;
//!
//! // An aligned scanner: two angle merges and three lever-arm merges.
//! let groups = exact_groups(&SystemModel::default(), false);
//! assert_eq!(groups.len(), N_PARAMS - 5);
//! let roll = groups.iter().find(|g| g.contains(Param::BoresightRoll)).unwrap();
//! assert_eq!(roll.name, "boresight.roll-scan_angle_offset");
//! assert_eq!(roll.members, vec![(Param::BoresightRoll, 1.0), (Param::ScanAngleOffset, -1.0)]);
//! ```

use crate::params::{Param, N_PARAMS};
use crate::system::SystemModel;

/// Why the scan-angle offset is merged with boresight roll.
pub const SCAN_ANGLE_IS_ROLL: &str =
    "the scanner's x axis is along the body's: a scan-angle offset is a boresight roll (docs/model.md section 7)";
/// Why the scan-plane tilt is merged with boresight pitch.
pub const SCAN_PLANE_TILT_IS_PITCH: &str =
    "the scanner's y axis is along the body's: a scan-plane tilt is a boresight pitch (docs/model.md section 7)";
/// Why the antenna lever arm is merged with the scanner lever arm.
pub const LEVER_ARMS_AS_DIFFERENCE: &str =
    "the lever arms enter only as their difference Δa_L − Δa_G (docs/model.md section 7)";

/// A parameter as the equations see it: one component, or an exact combination `Σ c_m · p_m` of
/// components that only together have an effect.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactGroup {
    /// The component's name, or the members' joined by `+`/`-` ([`combined_name`]).
    pub name: String,
    /// Members and their coefficients; the first is the representative, with coefficient 1 (its
    /// column of the Jacobian is the group's).
    pub members: Vec<(Param, f64)>,
    /// Why the members were merged (`None` for a single component).
    pub merged_because: Option<&'static str>,
}

impl ExactGroup {
    /// The member whose Jacobian column is the group's.
    pub fn representative(&self) -> Param {
        self.members[0].0
    }

    /// True if `p` is a member.
    pub fn contains(&self, p: Param) -> bool {
        self.members.iter().any(|(q, _)| *q == p)
    }

    /// Typical size: the root sum of squares of the members' `typical` values (indexed by
    /// [`Param::index`]) times their coefficients.
    pub fn typical(&self, typical: &[f64; N_PARAMS]) -> f64 {
        self.members
            .iter()
            .map(|(p, c)| (c * typical[p.index()]).powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

/// The name of a combination: the first member's name, then each other member's preceded by the
/// sign of its coefficient (`boresight.roll-scan_angle_offset`).
pub fn combined_name(members: &[(Param, f64)]) -> String {
    members
        .iter()
        .enumerate()
        .map(|(i, (p, c))| {
            if i == 0 {
                p.name().to_string()
            } else if *c >= 0.0 {
                format!("+{}", p.name())
            } else {
                format!("-{}", p.name())
            }
        })
        .collect()
}

/// The exact identities of docs/model.md section 7 for `system`, as groups over every component: each
/// component belongs to exactly one group, and the groups are in registry order of their
/// representatives (members in registry order after it). `along_track`: some pulse has an
/// along-track angle β ≠ 0 (a Palmer scanner), so boresight roll and the scan-angle offset are
/// not identical (module documentation).
pub fn exact_groups(system: &SystemModel, along_track: bool) -> Vec<ExactGroup> {
    let r_ln = system.mounting.matrix();
    // For each merged component: its representative, its coefficient, why.
    let mut merged: [Option<(Param, f64, &'static str)>; N_PARAMS] = [None; N_PARAMS];
    // R_LN e_x = ±e_x and β = 0: scan_angle_offset is −(±1) times boresight.roll.
    if !along_track && (r_ln[(0, 0)].abs() - 1.0).abs() < 1e-12 {
        let s = r_ln[(0, 0)].signum();
        merged[Param::ScanAngleOffset.index()] = Some((Param::BoresightRoll, -s, SCAN_ANGLE_IS_ROLL));
    }
    // R_LN e_y = ±e_y: scan_plane_tilt is ±1 times boresight.pitch.
    if (r_ln[(1, 1)].abs() - 1.0).abs() < 1e-12 {
        let s = r_ln[(1, 1)].signum();
        merged[Param::ScanPlaneTilt.index()] = Some((Param::BoresightPitch, s, SCAN_PLANE_TILT_IS_PITCH));
    }
    for k in 0..3 {
        merged[Param::LeverArmAntennaX.index() + k] = Some((
            Param::ALL[Param::LeverArmScannerX.index() + k],
            -1.0,
            LEVER_ARMS_AS_DIFFERENCE,
        ));
    }
    Param::ALL
        .iter()
        .filter(|p| merged[p.index()].is_none())
        .map(|&p| {
            let mut members = vec![(p, 1.0)];
            let mut because = None;
            for q in Param::ALL {
                if let Some((rep, coeff, why)) = merged[q.index()] {
                    if rep == p {
                        members.push((q, coeff));
                        because = Some(why);
                    }
                }
            }
            ExactGroup {
                name: combined_name(&members),
                members,
                merged_because: because,
            }
        })
        .collect()
}

/// A pair of parameters that are one parameter in level flight (docs/model.md section 7).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct LevelFlightPair {
    /// The body-frame member: a rotation about, or an offset along, the body z axis.
    pub body: Param,
    /// The local-level member: a rotation about, or an offset along, the local vertical.
    pub level: Param,
    /// The body-frame x and y parameters of the same kind as `body`: with a mean roll or pitch of
    /// the body, the local vertical has body x and y parts, carried by these.
    pub body_partners: [Param; 2],
    /// Why they are one in level flight, in words.
    pub reason: &'static str,
}

/// The level-flight pairs: boresight yaw and the INS heading error; a vertical lever arm and the
/// vertical GNSS bias.
pub const LEVEL_FLIGHT_PAIRS: [LevelFlightPair; 2] = [
    LevelFlightPair {
        body: Param::BoresightYaw,
        level: Param::InsAttitudeD,
        body_partners: [Param::BoresightRoll, Param::BoresightPitch],
        reason: "in level flight the body z axis is the local vertical: boresight yaw and the INS heading error \
                 are one rotation (docs/model.md section 7)",
    },
    LevelFlightPair {
        body: Param::LeverArmScannerZ,
        level: Param::GnssBiasD,
        body_partners: [Param::LeverArmScannerX, Param::LeverArmScannerY],
        reason: "in level flight a vertical lever-arm error and the vertical GNSS bias are one vertical offset \
                 (docs/model.md section 7)",
    },
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::RollPitchYaw;

    fn turned(yaw_deg: f64) -> SystemModel {
        SystemModel {
            mounting: RollPitchYaw::from_degrees(0.0, 0.0, yaw_deg),
            ..Default::default()
        }
    }

    #[test]
    fn every_component_is_in_exactly_one_group() {
        for (system, along) in [
            (SystemModel::default(), false),
            (SystemModel::default(), true),
            (turned(90.0), false),
            (turned(180.0), false),
        ] {
            let groups = exact_groups(&system, along);
            for p in Param::ALL {
                assert_eq!(groups.iter().filter(|g| g.contains(p)).count(), 1, "{p}");
            }
            for g in &groups {
                assert_eq!(g.members[0].1, 1.0);
                assert_eq!(g.name, combined_name(&g.members));
                assert_eq!(g.merged_because.is_some(), g.members.len() > 1);
            }
        }
    }

    #[test]
    fn merges_follow_the_mounting_and_the_along_track_angle() {
        let names = |s: &SystemModel, along: bool| -> Vec<String> {
            exact_groups(s, along).into_iter().map(|g| g.name).collect()
        };
        let aligned = names(&SystemModel::default(), false);
        assert_eq!(aligned.len(), N_PARAMS - 5);
        assert!(aligned.contains(&"boresight.roll-scan_angle_offset".to_string()));
        assert!(aligned.contains(&"boresight.pitch+scan_plane_tilt".to_string()));
        assert!(aligned.contains(&"lever_arm_scanner.z-lever_arm_antenna.z".to_string()));
        // A Palmer scanner: the roll and the offset are apart, the tilt still merged.
        let palmer = names(&SystemModel::default(), true);
        assert_eq!(palmer.len(), N_PARAMS - 4);
        assert!(palmer.contains(&"scan_angle_offset".to_string()));
        // Turned 90° about z: neither scanner axis is a body axis.
        assert_eq!(names(&turned(90.0), false).len(), N_PARAMS - 3);
        // Mounted backwards: both merges hold with the other sign.
        let back = names(&turned(180.0), false);
        assert!(back.contains(&"boresight.roll+scan_angle_offset".to_string()));
        assert!(back.contains(&"boresight.pitch-scan_plane_tilt".to_string()));
    }

    #[test]
    fn a_group_s_typical_size_is_the_root_sum_of_squares() {
        let typical = Param::ALL.map(|p| p.typical());
        let g = exact_groups(&SystemModel::default(), false);
        let lever = g.iter().find(|g| g.contains(Param::LeverArmAntennaX)).unwrap();
        let expected = (Param::LeverArmScannerX.typical().powi(2) + Param::LeverArmAntennaX.typical().powi(2)).sqrt();
        assert_eq!(lever.typical(&typical), expected);
        assert_eq!(lever.representative(), Param::LeverArmScannerX);
    }

    #[test]
    fn level_flight_partners_are_of_the_body_member_s_kind() {
        for pair in LEVEL_FLIGHT_PAIRS {
            assert_eq!(pair.body.unit(), pair.level.unit());
            for q in pair.body_partners {
                assert_eq!(q.unit(), pair.body.unit());
                assert_eq!(q.spec().key, pair.body.spec().key);
            }
            assert!(pair.reason.contains("docs/model.md section 7"));
        }
    }
}
