//! The installed system: lever arms, nominal mounting, trajectory reference point and the
//! systematic errors (the system file's contents, docs/model.md sections 3 and 4).

use crate::frames::{Body, Vector};
use crate::params::ErrorParams;
use crate::rotation::RollPitchYaw;

/// The point whose positions the trajectory gives.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Default)]
pub enum TrajectoryReference {
    /// The IMU origin (the usual SBET): the antenna lever arm `a_G` is not applied.
    #[default]
    Imu,
    /// The GNSS antenna: `− a_G` carries the antenna position to the IMU.
    Antenna,
}

/// A LiDAR system as installed: everything the multi-sensor equation needs besides the
/// trajectory and the measurements.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SystemModel {
    /// Which point the trajectory positions refer to.
    pub reference: TrajectoryReference,
    /// `a_L`: IMU origin → scanner origin, body frame, metres.
    pub lever_arm_scanner: Vector<Body>,
    /// `a_G`: IMU origin → GNSS antenna, body frame, metres.
    pub lever_arm_antenna: Vector<Body>,
    /// Nominal scanner-to-body rotation `R_LN` (radians).
    pub mounting: RollPitchYaw,
    /// The systematic errors of docs/model.md section 4.
    pub errors: ErrorParams,
}

impl Default for Vector<Body> {
    fn default() -> Self {
        Vector::zeros()
    }
}

impl SystemModel {
    /// The same system with other error values.
    pub fn with_errors(&self, errors: ErrorParams) -> Self {
        Self { errors, ..self.clone() }
    }
}
