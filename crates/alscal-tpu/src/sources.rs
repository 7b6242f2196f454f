//! The random error sources of the model, and how each acts on a point: one table
//! ([`SOURCES`]) that the uncertainty file, the propagation, the Monte Carlo check and the
//! summary all read.
//!
//! Every source but the INS attitude noise acts through a systematic-error parameter of docs/model.md
//! section 4: a GNSS position error is a `gnss_bias_ned`, range noise a `range_bias`, and so on, so
//! its column of the Jacobian is that parameter's ([`ActsThrough::Param`]). INS attitude noise is
//! noise in the Euler angles of `R_NG`, whose columns are derived in [`crate::propagate`]
//! ([`ActsThrough::InsEuler`]).
//!
//! | source | uncertainty file | unit | acts through |
//! |---|---|---|---|
//! | GNSS position north, east, down | `[gnss]` `north`, `east`, `down` | m | `gnss_bias_ned.n/e/d` |
//! | range noise | `[range]` `sigma` | m | `range_bias` (plus the footprint term) |
//! | range noise proportional to the range | `[range]` `ppm` | ppm | `range_scale_ppm` |
//! | scan-angle noise | `[scan_angle]` `sigma` | deg | `scan_angle_offset` |
//! | boresight | `[boresight]` `roll`, `pitch`, `yaw` | deg | `boresight.roll/pitch/yaw` |
//! | scanner lever arm | `[lever_arm_scanner]` `x`, `y`, `z` | m | `lever_arm_scanner.x/y/z` |
//! | antenna lever arm | `[lever_arm_antenna]` `x`, `y`, `z` | m | `lever_arm_antenna.x/y/z` |
//! | time | `[time]` `sigma` | s | `time_offset` |
//! | INS roll, pitch, heading | `[ins]` `roll`, `pitch`, `heading` | deg | the Euler angles of `R_NG` |
//!
//! The table's order is the order in which the Monte Carlo check draws its samples (the samples a
//! seed gives depend on it) and in which the propagation sums the sources' contributions.

use crate::model::UncertaintyFile;
use alscal_model::params::{Param, Unit};
use core::ops::{Index, IndexMut};

/// Number of random sources.
pub const N_SOURCES: usize = 19;

/// One random error source (1-sigma, independent of the others).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
#[allow(missing_docs)]
pub enum Source {
    GnssNorth,
    GnssEast,
    GnssDown,
    Range,
    RangePpm,
    ScanAngle,
    BoresightRoll,
    LeverArmScannerX,
    LeverArmAntennaX,
    BoresightPitch,
    LeverArmScannerY,
    LeverArmAntennaY,
    BoresightYaw,
    LeverArmScannerZ,
    LeverArmAntennaZ,
    Time,
    InsRoll,
    InsPitch,
    InsHeading,
}

/// What a source moves the point along.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ActsThrough {
    /// The Jacobian column of this systematic-error parameter; the source's standard deviation
    /// is in the parameter's unit there.
    Param(Param),
    /// The derivative with respect to the INS Euler angle `k` (0 roll, 1 pitch, 2 heading) of
    /// `R_NG = Rz(h) Ry(p) Rx(r)`, per radian.
    InsEuler(usize),
}

/// Everything known about one source.
#[derive(Copy, Clone, Debug)]
pub struct SourceSpec {
    /// The source.
    pub source: Source,
    /// Its key in the uncertainty file (`gnss.north`), as messages name it.
    pub key: &'static str,
    /// The unit it is written in (the file, the summary).
    pub unit: Unit,
    /// What it moves the point along.
    pub acts_through: ActsThrough,
    /// The key of the summary's `model` table that lists it (with the other sources of its group,
    /// in table order).
    pub summary_key: &'static str,
    /// Where the uncertainty file holds it.
    pub(crate) read: fn(&UncertaintyFile) -> f64,
}

impl SourceSpec {
    /// Its per-epoch component, when an SMRMSG file gives it: the index in the epochs' north/east/
    /// down position (`Ned`) or roll/pitch/heading attitude (`Rph`) sigmas.
    pub fn per_epoch(&self) -> Option<EpochComponent> {
        match self.source {
            Source::GnssNorth => Some(EpochComponent::Ned(0)),
            Source::GnssEast => Some(EpochComponent::Ned(1)),
            Source::GnssDown => Some(EpochComponent::Ned(2)),
            Source::InsRoll => Some(EpochComponent::Rph(0)),
            Source::InsPitch => Some(EpochComponent::Rph(1)),
            Source::InsHeading => Some(EpochComponent::Rph(2)),
            _ => None,
        }
    }
}

/// A component of a trajectory epoch's standard deviations ([`crate::model::EpochSigma`]).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum EpochComponent {
    /// Position north (0), east (1), down (2).
    Ned(usize),
    /// Attitude roll (0), pitch (1), heading (2).
    Rph(usize),
}

macro_rules! source {
    ($s:ident, $key:literal, $unit:ident, $acts:expr, $summary:literal, $read:expr) => {
        SourceSpec {
            source: Source::$s,
            key: $key,
            unit: Unit::$unit,
            acts_through: $acts,
            summary_key: $summary,
            read: $read,
        }
    };
}

use ActsThrough::{InsEuler, Param as P};

/// The sources, in the order of [`Source`] (module documentation).
pub const SOURCES: [SourceSpec; N_SOURCES] = [
    source!(GnssNorth, "gnss.north", Metre, P(Param::GnssBiasN), "gnss_ned_m", |f| f
        .gnss
        .north),
    source!(GnssEast, "gnss.east", Metre, P(Param::GnssBiasE), "gnss_ned_m", |f| f
        .gnss
        .east),
    source!(GnssDown, "gnss.down", Metre, P(Param::GnssBiasD), "gnss_ned_m", |f| f
        .gnss
        .down),
    source!(Range, "range.sigma", Metre, P(Param::RangeBias), "range_m", |f| f
        .range
        .sigma),
    source!(RangePpm, "range.ppm", Ppm, P(Param::RangeScalePpm), "range_ppm", |f| f
        .range
        .ppm),
    source!(
        ScanAngle,
        "scan_angle.sigma",
        Degree,
        P(Param::ScanAngleOffset),
        "scan_angle_deg",
        |f| f.scan_angle.sigma
    ),
    source!(
        BoresightRoll,
        "boresight.roll",
        Degree,
        P(Param::BoresightRoll),
        "boresight_deg",
        |f| f.boresight.roll
    ),
    source!(
        LeverArmScannerX,
        "lever_arm_scanner.x",
        Metre,
        P(Param::LeverArmScannerX),
        "lever_arm_scanner_m",
        |f| f.lever_arm_scanner.x
    ),
    source!(
        LeverArmAntennaX,
        "lever_arm_antenna.x",
        Metre,
        P(Param::LeverArmAntennaX),
        "lever_arm_antenna_m",
        |f| f.lever_arm_antenna.x
    ),
    source!(
        BoresightPitch,
        "boresight.pitch",
        Degree,
        P(Param::BoresightPitch),
        "boresight_deg",
        |f| f.boresight.pitch
    ),
    source!(
        LeverArmScannerY,
        "lever_arm_scanner.y",
        Metre,
        P(Param::LeverArmScannerY),
        "lever_arm_scanner_m",
        |f| f.lever_arm_scanner.y
    ),
    source!(
        LeverArmAntennaY,
        "lever_arm_antenna.y",
        Metre,
        P(Param::LeverArmAntennaY),
        "lever_arm_antenna_m",
        |f| f.lever_arm_antenna.y
    ),
    source!(
        BoresightYaw,
        "boresight.yaw",
        Degree,
        P(Param::BoresightYaw),
        "boresight_deg",
        |f| f.boresight.yaw
    ),
    source!(
        LeverArmScannerZ,
        "lever_arm_scanner.z",
        Metre,
        P(Param::LeverArmScannerZ),
        "lever_arm_scanner_m",
        |f| f.lever_arm_scanner.z
    ),
    source!(
        LeverArmAntennaZ,
        "lever_arm_antenna.z",
        Metre,
        P(Param::LeverArmAntennaZ),
        "lever_arm_antenna_m",
        |f| f.lever_arm_antenna.z
    ),
    source!(Time, "time.sigma", Second, P(Param::TimeOffset), "time_s", |f| f
        .time
        .sigma),
    source!(
        InsRoll,
        "ins.roll",
        Degree,
        InsEuler(0),
        "ins_roll_pitch_heading_deg",
        |f| f.ins.roll
    ),
    source!(
        InsPitch,
        "ins.pitch",
        Degree,
        InsEuler(1),
        "ins_roll_pitch_heading_deg",
        |f| f.ins.pitch
    ),
    source!(
        InsHeading,
        "ins.heading",
        Degree,
        InsEuler(2),
        "ins_roll_pitch_heading_deg",
        |f| f.ins.heading
    ),
];

impl Source {
    /// Position in [`SOURCES`] and in [`Sigmas`].
    #[inline]
    pub const fn index(self) -> usize {
        self as usize
    }
    /// The table entry.
    #[inline]
    pub fn spec(self) -> &'static SourceSpec {
        &SOURCES[self.index()]
    }
}

/// A standard deviation per source, in SI units (metre, ratio, radian, second).
#[derive(Copy, Clone, Debug, PartialEq, Default)]
pub struct Sigmas(pub [f64; N_SOURCES]);

impl Sigmas {
    /// The standard deviation of `s` in the unit it is written in ([`SourceSpec::unit`]).
    #[inline]
    pub fn written(&self, s: Source) -> f64 {
        self[s] * s.spec().unit.from_si()
    }
}

impl Index<Source> for Sigmas {
    type Output = f64;
    #[inline]
    fn index(&self, s: Source) -> &f64 {
        &self.0[s.index()]
    }
}

impl IndexMut<Source> for Sigmas {
    #[inline]
    fn index_mut(&mut self, s: Source) -> &mut f64 {
        &mut self.0[s.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_in_the_order_of_the_enum_and_each_parameter_appears_once() {
        for (i, s) in SOURCES.iter().enumerate() {
            assert_eq!(s.source.index(), i, "{}", s.key);
            if let ActsThrough::Param(p) = s.acts_through {
                // Written in the parameter's own unit, so its column applies unscaled.
                assert_eq!(s.unit, p.unit(), "{}", s.key);
                assert_eq!(SOURCES.iter().filter(|t| t.acts_through == s.acts_through).count(), 1);
            }
        }
        let euler: Vec<usize> = SOURCES
            .iter()
            .filter_map(|s| match s.acts_through {
                ActsThrough::InsEuler(k) => Some(k),
                _ => None,
            })
            .collect();
        assert_eq!(euler, vec![0, 1, 2]);
        assert_eq!(SOURCES.iter().filter(|s| s.per_epoch().is_some()).count(), 6);
    }

    #[test]
    fn written_values_convert_from_si() {
        let mut s = Sigmas::default();
        s[Source::BoresightYaw] = 1f64.to_radians();
        s[Source::RangePpm] = 2e-6;
        s[Source::GnssDown] = 0.1;
        assert!((s.written(Source::BoresightYaw) - 1.0).abs() < 1e-15);
        assert!((s.written(Source::RangePpm) - 2.0).abs() < 1e-15);
        assert_eq!(s.written(Source::GnssDown), 0.1);
    }
}
