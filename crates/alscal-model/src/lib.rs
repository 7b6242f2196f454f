//! # alscal-model: the airborne LiDAR multi-sensor equation and its systematic errors
//!
//! This crate is the mathematical core of alscal, with no I/O. It implements the sensor model
//! of Yoo, Lee, Kim and Kang, *Error Analysis and Modeling of Airborne LIDAR System* (the
//! "seed"), as fixed by the project's contract, docs/model.md.
//!
//! ## Frames (docs/model.md section 2, seed Table 1)
//!
//! | code | frame | convention | type |
//! |---|---|---|---|
//! | 0 | scanner emission | z along the emitted pulse | [`frames::Emission`] |
//! | L | scanner | x along flight, y–z the scan plane, z at zero scan angle | [`frames::Scanner`] |
//! | N | INS / body | x forward, y starboard, z down (FRD) | [`frames::Body`] |
//! | G | local level | x north, y east, z down (NED) | [`frames::Ned`] |
//! | W | WGS84 ECEF | metres | [`frames::Ecef`] |
//!
//! `R_AB` maps components in frame A to frame B: [`frames::Rotation<A, B>`]. Every
//! roll–pitch–yaw triple means `Rz(yaw) · Ry(pitch) · Rx(roll)` ([`rotation::RollPitchYaw`]).
//!
//! ## The equation (seed eq. 1 and 2, docs/model.md sections 3 and 4)
//!
//! ```text
//! P*_W = t_W(t+δt) + R_GW Δ_NED + R_GW · ΔR_NG · R_NG(t+δt) · ( ΔR_LN R_LN · d(α*, ε) · ρ* + a_L* − a_G* )
//! ```
//!
//! - `t_W`, `R_NG`: the trajectory interpolated at the pulse time plus the time offset
//!   ([`trajectory`]); `R_GW` the NED → ECEF rotation there ([`geodesy::r_gw`]);
//! - `d(α*, ε) = Ry(ε) · (0, sin α*, cos α*)`: positive scan angles point to starboard;
//! - `a_L`, `a_G`: lever arms from the IMU origin to the scanner and to the antenna, body frame.
//!   The seed writes `+ t_NG`; geometry needs `− a_G` (docs/model.md section 3), and `a_G` is applied
//!   only when the trajectory is given at the antenna;
//! - the starred quantities carry the errors of [`params`]: range bias and scale, scan-angle
//!   offset and scale, scan-plane tilt, boresight, INS attitude, both lever arms, GNSS bias,
//!   time offset. Each is defined once, in [`params::SPECS`].
//!
//! ```
//! use alscal_model::prelude::*;
//!
//! // Level flight due north over the equator at 1000 m, scanner looking straight down.
//! let trajectory = Trajectory::new(vec![
//!     TrajectorySample { time: 0.0, height: 1000.0, ..Default::default() },
//!     TrajectorySample { time: 1.0, lat: 1e-5, height: 1000.0, ..Default::default() },
//! ])?;
//! let mut system = SystemModel::default();
//! let nadir = Measurement { time: 0.0, range: 1000.0, scan_angle: 0.0, along_angle: 0.0 };
//! let p = Georeferencer::new(&system).point(&trajectory, &nadir)?;
//! assert!((ecef_to_geodetic(&p).height - 0.0).abs() < 1e-6);
//!
//! // A 2 cm range bias moves the nadir point 2 cm down.
//! system.errors[Param::RangeBias] = 0.02;
//! let q = Georeferencer::new(&system).point(&trajectory, &nadir)?;
//! assert!((ecef_to_geodetic(&q).height + 0.02).abs() < 1e-6);
//! # Ok::<(), alscal_model::ModelError>(())
//! ```
#![warn(missing_docs)]

pub mod error;
pub mod frames;
pub mod geodesy;
pub mod georef;
pub mod identities;
pub mod inverse;
pub mod jacobian;
pub mod params;
pub mod rotation;
pub mod system;
pub mod trajectory;
pub mod utm;

pub use error::ModelError;

/// The types most programs need.
pub mod prelude {
    pub use crate::error::ModelError;
    pub use crate::frames::{Body, Ecef, Enu, Ned, Rotation, Scanner, Vector};
    pub use crate::geodesy::{ecef_displacement_to_enu, ecef_to_geodetic, geodetic_to_ecef, r_gw, Geodetic};
    pub use crate::georef::{beam_direction, Georeferencer, Measurement};
    pub use crate::params::{ErrorParams, Param, Unit, N_PARAMS};
    pub use crate::rotation::RollPitchYaw;
    pub use crate::system::{SystemModel, TrajectoryReference};
    pub use crate::trajectory::{Pose, Trajectory, TrajectorySample};
}
