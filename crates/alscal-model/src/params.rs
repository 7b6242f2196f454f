//! The systematic error parameters of the seed's eq. (2), each defined once
//! (docs/model.md section 4, seed Tables 3 and 4).
//!
//! [`Param`] names one scalar component (`boresight.roll`, `lever_arm_scanner.z`, ...);
//! [`Param::spec`] gives its name, unit, typical size, the seed's symbol and how it enters
//! the equation. Everything that iterates over parameters (georeferencing, sensitivity,
//! calibration, uncertainty, reports) iterates over [`Param::ALL`]; adding a parameter
//! is one entry here, one term in [`crate::georef`] and one arm in the (exhaustive)
//! derivative match in the `jacobian` module.
//!
//! Values are held in the units users write them in ([`Unit`]: metres, ppm, degrees,
//! seconds); [`ErrorParams::si`] converts to SI (radians, metres, seconds, ratio).

use core::ops::{Index, IndexMut};

/// Number of scalar error parameter components.
pub const N_PARAMS: usize = 21;

/// The unit a parameter is written in.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Unit {
    /// Metres.
    Metre,
    /// Parts per million (a scale factor of 1 + value·10⁻⁶).
    Ppm,
    /// Degrees of arc.
    Degree,
    /// Seconds of time.
    Second,
}

impl Unit {
    /// Symbol for tables and headers.
    pub const fn symbol(self) -> &'static str {
        match self {
            Unit::Metre => "m",
            Unit::Ppm => "ppm",
            Unit::Degree => "deg",
            Unit::Second => "s",
        }
    }
    /// Factor from this unit to SI (metre, ratio, radian, second).
    pub const fn to_si(self) -> f64 {
        match self {
            Unit::Metre | Unit::Second => 1.0,
            Unit::Ppm => 1e-6,
            Unit::Degree => core::f64::consts::PI / 180.0,
        }
    }
    /// Factor from SI (metre, ratio, radian, second) to this unit.
    pub const fn from_si(self) -> f64 {
        match self {
            Unit::Metre | Unit::Second => 1.0,
            Unit::Ppm => 1e6,
            Unit::Degree => 180.0 / core::f64::consts::PI,
        }
    }
}

/// One scalar component of a systematic error parameter.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
#[allow(missing_docs)]
pub enum Param {
    RangeBias,
    RangeScalePpm,
    ScanAngleOffset,
    ScanAngleScalePpm,
    ScanPlaneTilt,
    BoresightRoll,
    BoresightPitch,
    BoresightYaw,
    InsAttitudeN,
    InsAttitudeE,
    InsAttitudeD,
    LeverArmScannerX,
    LeverArmScannerY,
    LeverArmScannerZ,
    LeverArmAntennaX,
    LeverArmAntennaY,
    LeverArmAntennaZ,
    GnssBiasN,
    GnssBiasE,
    GnssBiasD,
    TimeOffset,
}

/// Everything known about one parameter component.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct ParamSpec {
    /// The component.
    pub param: Param,
    /// Its name in every output (`boresight.roll`).
    pub name: &'static str,
    /// The key of the system file's `[errors]` table that holds it.
    pub key: &'static str,
    /// Index in that key's 3-vector, `None` for a scalar key.
    pub component: Option<usize>,
    /// The unit its value is written in.
    pub unit: Unit,
    /// The typical size of the error (docs/model.md section 4, seed Table 4), in `unit`.
    pub typical: f64,
    /// Where the typical value comes from.
    pub typical_source: &'static str,
    /// The seed's symbol (Table 3).
    pub seed_symbol: &'static str,
    /// How it enters the multi-sensor equation (docs/model.md section 4).
    pub enters_as: &'static str,
}

macro_rules! spec {
    ($p:ident, $name:literal, $key:literal, $comp:expr, $unit:ident, $typ:expr, $src:expr, $sym:literal, $enters:literal) => {
        ParamSpec {
            param: Param::$p,
            name: $name,
            key: $key,
            component: $comp,
            unit: Unit::$unit,
            typical: $typ,
            typical_source: $src,
            seed_symbol: $sym,
            enters_as: $enters,
        }
    };
}

const T4: &str = "seed Table 4";
const TIME_TYP: f64 = 1.7e-4;

/// The registry, in [`Param`] order.
pub static SPECS: [ParamSpec; N_PARAMS] = [
    spec!(
        RangeBias,
        "range_bias",
        "range_bias",
        None,
        Metre,
        0.02,
        "not in the seed; 2 cm, the project's choice",
        "Δr",
        "ρ* = ρ(1 + s_r) + Δr"
    ),
    spec!(
        RangeScalePpm,
        "range_scale_ppm",
        "range_scale_ppm",
        None,
        Ppm,
        20.0,
        "beyond the seed; 20 ppm, the project's choice",
        "s_r",
        "ρ* = ρ(1 + s_r) + Δr"
    ),
    spec!(
        ScanAngleOffset,
        "scan_angle_offset",
        "scan_angle_offset",
        None,
        Degree,
        0.033,
        T4,
        "ΔR_0L",
        "α* = α(1 + s_α) + Δα"
    ),
    spec!(
        ScanAngleScalePpm,
        "scan_angle_scale_ppm",
        "scan_angle_scale_ppm",
        None,
        Ppm,
        100.0,
        "beyond the seed; 100 ppm, the project's choice",
        "s_α",
        "α* = α(1 + s_α) + Δα"
    ),
    spec!(
        ScanPlaneTilt,
        "scan_plane_tilt",
        "scan_plane_tilt",
        None,
        Degree,
        0.02,
        T4,
        "ΔR_0L",
        "d = Ry(ε)·(0, sin α*, cos α*)"
    ),
    spec!(
        BoresightRoll,
        "boresight.roll",
        "boresight",
        Some(0),
        Degree,
        0.3,
        "seed Table 4 (before calibration; 0.01° after)",
        "ΔR_LN",
        "R_LN* = Rz(yaw) Ry(pitch) Rx(roll) · R_LN"
    ),
    spec!(
        BoresightPitch,
        "boresight.pitch",
        "boresight",
        Some(1),
        Degree,
        0.3,
        "seed Table 4 (before calibration; 0.01° after)",
        "ΔR_LN",
        "R_LN* = Rz(yaw) Ry(pitch) Rx(roll) · R_LN"
    ),
    spec!(
        BoresightYaw,
        "boresight.yaw",
        "boresight",
        Some(2),
        Degree,
        0.3,
        "seed Table 4 (before calibration; 0.01° after)",
        "ΔR_LN",
        "R_LN* = Rz(yaw) Ry(pitch) Rx(roll) · R_LN"
    ),
    spec!(
        InsAttitudeN,
        "ins_attitude.n",
        "ins_attitude",
        Some(0),
        Degree,
        0.01,
        T4,
        "ΔR_NG",
        "R_NG* = Rz(δD) Ry(δE) Rx(δN) · R_NG"
    ),
    spec!(
        InsAttitudeE,
        "ins_attitude.e",
        "ins_attitude",
        Some(1),
        Degree,
        0.01,
        T4,
        "ΔR_NG",
        "R_NG* = Rz(δD) Ry(δE) Rx(δN) · R_NG"
    ),
    spec!(
        InsAttitudeD,
        "ins_attitude.d",
        "ins_attitude",
        Some(2),
        Degree,
        0.01,
        T4,
        "ΔR_NG",
        "R_NG* = Rz(δD) Ry(δE) Rx(δN) · R_NG"
    ),
    spec!(
        LeverArmScannerX,
        "lever_arm_scanner.x",
        "lever_arm_scanner",
        Some(0),
        Metre,
        0.03,
        T4,
        "Δt_NL",
        "a_L* = a_L + Δa_L"
    ),
    spec!(
        LeverArmScannerY,
        "lever_arm_scanner.y",
        "lever_arm_scanner",
        Some(1),
        Metre,
        0.03,
        T4,
        "Δt_NL",
        "a_L* = a_L + Δa_L"
    ),
    spec!(
        LeverArmScannerZ,
        "lever_arm_scanner.z",
        "lever_arm_scanner",
        Some(2),
        Metre,
        0.03,
        T4,
        "Δt_NL",
        "a_L* = a_L + Δa_L"
    ),
    spec!(
        LeverArmAntennaX,
        "lever_arm_antenna.x",
        "lever_arm_antenna",
        Some(0),
        Metre,
        0.03,
        T4,
        "Δt_NG",
        "a_G* = a_G + Δa_G (also for an IMU trajectory)"
    ),
    spec!(
        LeverArmAntennaY,
        "lever_arm_antenna.y",
        "lever_arm_antenna",
        Some(1),
        Metre,
        0.03,
        T4,
        "Δt_NG",
        "a_G* = a_G + Δa_G (also for an IMU trajectory)"
    ),
    spec!(
        LeverArmAntennaZ,
        "lever_arm_antenna.z",
        "lever_arm_antenna",
        Some(2),
        Metre,
        0.03,
        T4,
        "Δt_NG",
        "a_G* = a_G + Δa_G (also for an IMU trajectory)"
    ),
    spec!(
        GnssBiasN,
        "gnss_bias_ned.n",
        "gnss_bias_ned",
        Some(0),
        Metre,
        0.10,
        T4,
        "Δt_WG",
        "t_W* = t_W + R_GW · Δ_NED"
    ),
    spec!(
        GnssBiasE,
        "gnss_bias_ned.e",
        "gnss_bias_ned",
        Some(1),
        Metre,
        0.10,
        T4,
        "Δt_WG",
        "t_W* = t_W + R_GW · Δ_NED"
    ),
    spec!(
        GnssBiasD,
        "gnss_bias_ned.d",
        "gnss_bias_ned",
        Some(2),
        Metre,
        0.10,
        T4,
        "Δt_WG",
        "t_W* = t_W + R_GW · Δ_NED"
    ),
    spec!(
        TimeOffset,
        "time_offset",
        "time_offset",
        None,
        Second,
        TIME_TYP,
        "seed Table 4 gives 1 cm of displacement; 1 cm at 60 m/s is 0.17 ms",
        "Δt_TI",
        "trajectory evaluated at t + δt"
    ),
];

/// The keys of the system file's `[errors]` table, each with its components in order.
pub static ERROR_KEYS: [(&str, &[Param]); 11] = [
    ("range_bias", &[Param::RangeBias]),
    ("range_scale_ppm", &[Param::RangeScalePpm]),
    ("scan_angle_offset", &[Param::ScanAngleOffset]),
    ("scan_angle_scale_ppm", &[Param::ScanAngleScalePpm]),
    ("scan_plane_tilt", &[Param::ScanPlaneTilt]),
    (
        "boresight",
        &[Param::BoresightRoll, Param::BoresightPitch, Param::BoresightYaw],
    ),
    (
        "ins_attitude",
        &[Param::InsAttitudeN, Param::InsAttitudeE, Param::InsAttitudeD],
    ),
    (
        "lever_arm_scanner",
        &[
            Param::LeverArmScannerX,
            Param::LeverArmScannerY,
            Param::LeverArmScannerZ,
        ],
    ),
    (
        "lever_arm_antenna",
        &[
            Param::LeverArmAntennaX,
            Param::LeverArmAntennaY,
            Param::LeverArmAntennaZ,
        ],
    ),
    ("gnss_bias_ned", &[Param::GnssBiasN, Param::GnssBiasE, Param::GnssBiasD]),
    ("time_offset", &[Param::TimeOffset]),
];

impl Param {
    /// Every component, in registry order.
    pub const ALL: [Param; N_PARAMS] = [
        Param::RangeBias,
        Param::RangeScalePpm,
        Param::ScanAngleOffset,
        Param::ScanAngleScalePpm,
        Param::ScanPlaneTilt,
        Param::BoresightRoll,
        Param::BoresightPitch,
        Param::BoresightYaw,
        Param::InsAttitudeN,
        Param::InsAttitudeE,
        Param::InsAttitudeD,
        Param::LeverArmScannerX,
        Param::LeverArmScannerY,
        Param::LeverArmScannerZ,
        Param::LeverArmAntennaX,
        Param::LeverArmAntennaY,
        Param::LeverArmAntennaZ,
        Param::GnssBiasN,
        Param::GnssBiasE,
        Param::GnssBiasD,
        Param::TimeOffset,
    ];

    /// Position in [`Param::ALL`] and in [`ErrorParams`].
    #[inline]
    pub const fn index(self) -> usize {
        self as usize
    }
    /// The registry entry.
    #[inline]
    pub fn spec(self) -> &'static ParamSpec {
        &SPECS[self.index()]
    }
    /// The component's name (`boresight.roll`).
    pub fn name(self) -> &'static str {
        self.spec().name
    }
    /// The unit its values are written in.
    pub fn unit(self) -> Unit {
        self.spec().unit
    }
    /// Typical error size, in [`Param::unit`].
    pub fn typical(self) -> f64 {
        self.spec().typical
    }
    /// The component named `name` (as in outputs: `boresight.roll`, `time_offset`).
    pub fn from_name(name: &str) -> Option<Param> {
        SPECS.iter().find(|s| s.name == name).map(|s| s.param)
    }
    /// The components held by an `[errors]` key (`boresight` → roll, pitch, yaw), or a
    /// single component by its full name.
    pub fn components_of(key: &str) -> Option<&'static [Param]> {
        ERROR_KEYS.iter().find(|(k, _)| *k == key).map(|(_, c)| *c).or_else(|| {
            SPECS
                .iter()
                .position(|s| s.name == key)
                .map(|i| core::slice::from_ref(&Param::ALL[i]))
        })
    }
}

impl core::fmt::Display for Param {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// Values of every systematic error parameter, in their written units (see [`Unit`]).
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct ErrorParams(pub [f64; N_PARAMS]);

impl ErrorParams {
    /// All zero: the error-free equation (seed eq. 1).
    pub const fn zero() -> Self {
        Self([0.0; N_PARAMS])
    }
    /// Every parameter at its typical value (seed Table 4 where it gives one).
    pub fn typical() -> Self {
        let mut e = Self::zero();
        for p in Param::ALL {
            e[p] = p.typical();
        }
        e
    }
    /// Only `p` set, to `value` (in `p`'s unit).
    pub fn only(p: Param, value: f64) -> Self {
        let mut e = Self::zero();
        e[p] = value;
        e
    }
    /// The value of `p` in SI units (radians, metres, seconds, ratio).
    #[inline]
    pub fn si(&self, p: Param) -> f64 {
        self.0[p.index()] * p.unit().to_si()
    }
    /// The three components of a vector-valued key in SI units.
    #[inline]
    pub fn si3(&self, first: Param) -> [f64; 3] {
        let i = first.index();
        let s = first.unit().to_si();
        [self.0[i] * s, self.0[i + 1] * s, self.0[i + 2] * s]
    }
    /// True if every value is zero.
    pub fn is_zero(&self) -> bool {
        self.0.iter().all(|v| *v == 0.0)
    }
}

impl Index<Param> for ErrorParams {
    type Output = f64;
    #[inline]
    fn index(&self, p: Param) -> &f64 {
        &self.0[p.index()]
    }
}

impl IndexMut<Param> for ErrorParams {
    #[inline]
    fn index_mut(&mut self, p: Param) -> &mut f64 {
        &mut self.0[p.index()]
    }
}

/// The parameter table as Markdown (docs/parameters.md is this text; a test keeps them equal).
pub fn markdown_table() -> String {
    let mut s = String::from(
        "| parameter | unit | typical | source of the typical value | seed symbol | enters as |\n|---|---|---|---|---|---|\n",
    );
    for p in SPECS.iter() {
        s.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | `{}` |\n",
            p.name,
            p.unit.symbol(),
            p.typical,
            p.typical_source,
            p.seed_symbol,
            p.enters_as
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registry_is_in_enum_order_and_names_are_unique() {
        for (i, p) in Param::ALL.iter().enumerate() {
            assert_eq!(p.index(), i);
            assert_eq!(SPECS[i].param, *p);
            assert_eq!(Param::from_name(p.name()), Some(*p));
        }
        let mut names: Vec<_> = SPECS.iter().map(|s| s.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), N_PARAMS);
    }

    #[test]
    fn error_keys_cover_every_component_once() {
        let mut seen = [0; N_PARAMS];
        for (key, comps) in ERROR_KEYS.iter() {
            for (j, p) in comps.iter().enumerate() {
                seen[p.index()] += 1;
                assert_eq!(p.spec().key, *key);
                assert_eq!(p.spec().component, if comps.len() == 1 { None } else { Some(j) });
            }
        }
        assert!(seen.iter().all(|&n| n == 1));
        // Vector keys are stored contiguously, so si3 reads the right components.
        assert_eq!(Param::BoresightYaw.index(), Param::BoresightRoll.index() + 2);
    }

    #[test]
    fn si_conversion() {
        let e = ErrorParams::only(Param::BoresightRoll, 180.0);
        assert!((e.si(Param::BoresightRoll) - core::f64::consts::PI).abs() < 1e-15);
        let e = ErrorParams::only(Param::RangeScalePpm, 5.0);
        assert!((e.si(Param::RangeScalePpm) - 5e-6).abs() < 1e-20);
    }
}
