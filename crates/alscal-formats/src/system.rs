//! The system file (TOML): trajectory reference point, lever arms, nominal mounting and the
//! systematic errors of docs/model.md section 4. Every section and key is optional (default 0,
//! reference `imu`); an unknown key anywhere is an error that names it.
//!
//! ```toml
//! [trajectory]
//! reference = "imu"                     # "imu" or "antenna"
//! [lever_arms]                          # metres, body frame (x forward, y right, z down), from the IMU origin
//! scanner = [0.0, 0.0, 0.0]
//! antenna = [0.0, 0.0, 0.0]
//! [mounting]                            # nominal R_LN, degrees, Rz(yaw) Ry(pitch) Rx(roll)
//! roll = 0.0
//! pitch = 0.0
//! yaw = 0.0
//! [errors]                              # docs/model.md section 4
//! range_bias = 0.0                      # m
//! boresight = [0.0, 0.0, 0.0]           # deg: roll, pitch, yaw
//! ```
//!
//! The `[errors]` table is read by [`ParamTable::Errors`], on the parameter registry
//! ([`alscal_model::params::ERROR_KEYS`]), so a parameter added there is a key here.

use crate::atomic::write_atomic;
use crate::error::{FormatError, Result};
use crate::param_table::ParamTable;
use alscal_model::frames::Vector;
use alscal_model::params::{Param, ERROR_KEYS};
use alscal_model::rotation::RollPitchYaw;
use alscal_model::system::{SystemModel, TrajectoryReference};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::Path;

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct SystemFile {
    #[serde(default)]
    trajectory: TrajectorySection,
    #[serde(default)]
    lever_arms: LeverArms,
    #[serde(default)]
    mounting: Mounting,
    #[serde(default)]
    errors: toml::Table,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct TrajectorySection {
    #[serde(default)]
    reference: Reference,
}

#[derive(Deserialize, Default, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum Reference {
    #[default]
    Imu,
    Antenna,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct LeverArms {
    #[serde(default)]
    scanner: [f64; 3],
    #[serde(default)]
    antenna: [f64; 3],
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct Mounting {
    #[serde(default)]
    roll: f64,
    #[serde(default)]
    pitch: f64,
    #[serde(default)]
    yaw: f64,
}

/// Parses a system file's text; `path` is used in messages.
pub fn parse_system(path: &Path, text: &str) -> Result<SystemModel> {
    let file: SystemFile = toml::from_str(text).map_err(|e| FormatError::toml(path, text, &e))?;
    let finite = |name: &str, v: &[f64]| -> Result<()> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(FormatError::invalid(path, format!("{name} is not finite ({v:?})")))
        }
    };
    finite("lever_arms.scanner", &file.lever_arms.scanner)?;
    finite("lever_arms.antenna", &file.lever_arms.antenna)?;
    let m = &file.mounting;
    finite("mounting", &[m.roll, m.pitch, m.yaw])?;
    let errors = ParamTable::Errors
        .parse(&file.errors)
        .map_err(|source| FormatError::Table {
            path: path.to_owned(),
            source,
        })?;
    Ok(SystemModel {
        reference: match file.trajectory.reference {
            Reference::Imu => TrajectoryReference::Imu,
            Reference::Antenna => TrajectoryReference::Antenna,
        },
        lever_arm_scanner: Vector::from_array(file.lever_arms.scanner),
        lever_arm_antenna: Vector::from_array(file.lever_arms.antenna),
        mounting: RollPitchYaw::from_degrees(m.roll, m.pitch, m.yaw),
        errors,
    })
}

/// Reads a system file.
pub fn read_system(path: impl AsRef<Path>) -> Result<SystemModel> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| FormatError::io(path, e))?;
    parse_system(path, &text)
}

/// The system as TOML text, every key written (a valid system file).
pub fn system_to_toml(s: &SystemModel) -> String {
    let mut t = String::new();
    let v3 = |v: [f64; 3]| format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2]);
    let reference = match s.reference {
        TrajectoryReference::Imu => "imu",
        TrajectoryReference::Antenna => "antenna",
    };
    let _ = writeln!(t, "[trajectory]\nreference = \"{reference}\"");
    let _ = writeln!(
        t,
        "\n[lever_arms]  # metres, body frame (x forward, y right, z down), from the IMU origin"
    );
    let _ = writeln!(t, "scanner = {}", v3(s.lever_arm_scanner.to_array()));
    let _ = writeln!(t, "antenna = {}", v3(s.lever_arm_antenna.to_array()));
    let _ = writeln!(t, "\n[mounting]  # nominal R_LN, degrees, Rz(yaw) Ry(pitch) Rx(roll)");
    let m = s.mounting;
    let _ = writeln!(
        t,
        "roll = {:?}\npitch = {:?}\nyaw = {:?}",
        m.roll.to_degrees(),
        m.pitch.to_degrees(),
        m.yaw.to_degrees()
    );
    let _ = writeln!(t, "\n[errors]  # docs/model.md section 4");
    for (key, comps) in ERROR_KEYS.iter() {
        let unit = comps[0].unit().symbol();
        if comps.len() == 1 {
            let _ = writeln!(t, "{key} = {:?}  # {unit}", s.errors[comps[0]]);
        } else {
            let names: Vec<_> = comps
                .iter()
                .map(|p: &Param| p.name().rsplit('.').next().unwrap_or(""))
                .collect();
            let _ = writeln!(
                t,
                "{key} = {}  # {unit}: {}",
                v3([s.errors[comps[0]], s.errors[comps[1]], s.errors[comps[2]]]),
                names.join(", ")
            );
        }
    }
    t
}

/// Writes a system file atomically.
pub fn write_system(path: impl AsRef<Path>, s: &SystemModel) -> Result<()> {
    write_atomic(path, system_to_toml(s).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    const CONTRACT: &str = r#"
[trajectory]
reference = "antenna"
[lever_arms]
scanner = [0.1, -0.2, 0.3]
antenna = [0.0, 0.5, -1.5]
[mounting]
roll = 1.0
pitch = -2.0
yaw = 180.0
[errors]
range_bias = 0.02
range_scale_ppm = 5
scan_angle_offset = 0.033
scan_angle_scale_ppm = 100.0
scan_plane_tilt = 0.02
boresight = [0.3, -0.2, 0.1]
ins_attitude = [0.01, 0.02, 0.03]
lever_arm_scanner = [0.03, 0.0, 0.0]
lever_arm_antenna = [0.0, 0.03, 0.0]
gnss_bias_ned = [0.1, 0.2, 0.3]
time_offset = 0.00017
"#;

    #[test]
    fn parses_the_contract_and_round_trips() {
        let p = Path::new("s.toml");
        let s = parse_system(p, CONTRACT).unwrap();
        assert_eq!(s.reference, TrajectoryReference::Antenna);
        assert_eq!(s.errors[Param::BoresightPitch], -0.2);
        assert_eq!(s.errors[Param::RangeScalePpm], 5.0);
        assert_eq!(s.errors[Param::GnssBiasD], 0.3);
        assert_eq!(s.lever_arm_antenna.to_array(), [0.0, 0.5, -1.5]);
        assert!((s.mounting.yaw - core::f64::consts::PI).abs() < 1e-15);
        let again = parse_system(p, &system_to_toml(&s)).unwrap();
        assert_eq!(again.errors, s.errors);
        assert_eq!(again.reference, s.reference);
        // Degrees → radians → degrees is exact to the last bit or one ulp; compare in radians.
        assert!((again.mounting.pitch - s.mounting.pitch).abs() < 1e-15);
        // An empty file is the error-free nominal system.
        assert_eq!(parse_system(p, "").unwrap(), SystemModel::default());
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let p = Path::new("cal.toml");
        for (text, needle) in [
            ("[errors]\nboresite = [0, 0, 0]\n", "errors.boresite"),
            ("[mounting]\nrol = 1\n", "rol"),
            ("[lever_arm]\nscanner = [0, 0, 0]\n", "lever_arm"),
            ("[trajectory]\nreference = \"gps\"\n", "gps"),
            (
                "[errors]\nboresight = [0, 0]\n",
                "errors.boresight must be an array of 3",
            ),
            ("[errors]\nrange_bias = nan\n", "errors.range_bias is not finite"),
            ("[errors]\nrange_bias = \"1\"\n", "errors.range_bias must be a number"),
        ] {
            let e = parse_system(p, text).unwrap_err().to_string();
            assert!(e.starts_with("cal.toml: ") && e.contains(needle), "{text:?} -> {e}");
        }
    }
}
