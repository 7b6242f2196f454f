//! The scenario file: everything a simulation needs, every field with a default
//! (documented key by key in `docs/simulator.md`).
//!
//! A missing table or key takes the built-in default scenario's value ([`Scenario::default`]),
//! so an empty file is the default scenario. Two tables are the exception: when `[errors]` or
//! `[noise]` is present, the keys it leaves out are **zero** (as in a system file), so writing
//! `[errors]` with one key injects that error alone. Unknown keys are errors that name the key.

use crate::error::SimError;
use alscal_formats::param_table::ParamTable;
use alscal_model::params::{ErrorParams, Param, ERROR_KEYS};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A complete simulation scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Seed of every random draw (ChaCha8): the same scenario and seed give the same bytes.
    pub seed: u64,
    /// Time of the first trajectory epoch, seconds (GPS seconds of the week).
    pub start_time: f64,
    /// The terrain.
    pub terrain: TerrainConfig,
    /// The buildings standing on it.
    pub buildings: BuildingsConfig,
    /// The flight plan.
    pub flight: FlightConfig,
    /// The aircraft's motion about the plan.
    pub dynamics: DynamicsConfig,
    /// Truth and navigation sampling rates.
    pub navigation: NavigationConfig,
    /// The laser scanner.
    pub scanner: ScannerConfig,
    /// The nominal installation (as in a system file).
    pub system: SystemConfig,
    /// Constant systematic errors (docs/model.md section 4), written into `truth.toml`.
    pub errors: ErrorsConfig,
    /// Errors that vary in time along each strip (the seed's future work).
    pub time_varying: TimeVaryingConfig,
    /// Random noise.
    pub noise: NoiseConfig,
    /// Surveyed control written to `control.csv`.
    pub control: ControlConfig,
    /// Output options.
    pub output: OutputConfig,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            seed: 42,
            start_time: 300_000.0,
            terrain: TerrainConfig::default(),
            buildings: BuildingsConfig::default(),
            flight: FlightConfig::default(),
            dynamics: DynamicsConfig::default(),
            navigation: NavigationConfig::default(),
            scanner: ScannerConfig::default(),
            system: SystemConfig::default(),
            errors: ErrorsConfig::default_scenario(),
            time_varying: TimeVaryingConfig::default(),
            noise: NoiseConfig::default_scenario(),
            control: ControlConfig::default(),
            output: OutputConfig::default(),
        }
    }
}

/// Terrain source.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TerrainKind {
    /// `height` everywhere.
    Flat,
    /// A plane through `height` at the origin with `gradient`.
    Slope,
    /// Smooth hills of `amplitude` and `wavelength` about `height`.
    Hills,
    /// A GeoTIFF DEM read from `path` (geographic coordinates).
    Geotiff,
}

/// `[terrain]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// `flat`, `slope`, `hills` or `geotiff`.
    pub kind: TerrainKind,
    /// The GeoTIFF file (for `kind = "geotiff"`), relative to the scenario file.
    pub path: Option<PathBuf>,
    /// Scene origin `[lat, lon]` in degrees: the centre of a generated terrain and the point from
    /// which flight-plan and building coordinates (metres east, north) are measured. For a GeoTIFF
    /// it defaults to the DEM's centre.
    pub origin: Option<[f64; 2]>,
    /// Generated terrain: base height, metres (ellipsoidal).
    pub height: f64,
    /// Generated terrain: extent `[east, north]`, metres.
    pub size: [f64; 2],
    /// Generated terrain: cell size, metres.
    pub cell: f64,
    /// Hills: half the typical relief, metres.
    pub amplitude: f64,
    /// Hills: typical distance between hill tops, metres.
    pub wavelength: f64,
    /// Slope: `[dh/de, dh/dn]`, metres per metre.
    pub gradient: [f64; 2],
}

impl Default for TerrainConfig {
    fn default() -> Self {
        Self {
            kind: TerrainKind::Hills,
            path: None,
            origin: None,
            height: 150.0,
            size: [3200.0, 3200.0],
            cell: 5.0,
            amplitude: 20.0,
            wavelength: 700.0,
            gradient: [0.03, 0.01],
        }
    }
}

/// Roof shape.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RoofKind {
    /// Horizontal roof.
    Flat,
    /// Two planes meeting at a ridge along the building's length.
    Gabled,
    /// Four planes: two trapezoids along the length, two triangles at the ends.
    Hipped,
}

/// One explicitly placed building (`[[buildings.list]]`; keys left out take the values of
/// [`BuildingSpec::default`]: a 20 m × 12 m gabled house at the origin).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BuildingSpec {
    /// Footprint centre `[east, north]`, metres from the scene origin.
    pub centre: [f64; 2],
    /// Length along `azimuth`, metres.
    pub length: f64,
    /// Width across, metres.
    pub width: f64,
    /// Azimuth of the length axis (and ridge), degrees clockwise from north.
    pub azimuth: f64,
    /// Eaves height above the highest ground under the footprint, metres.
    pub wall_height: f64,
    /// Roof shape.
    pub roof: RoofKind,
    /// Ridge height above the eaves (ignored for flat roofs), metres.
    pub roof_height: f64,
}

impl Default for BuildingSpec {
    fn default() -> Self {
        Self {
            centre: [0.0, 0.0],
            length: 20.0,
            width: 12.0,
            azimuth: 0.0,
            wall_height: 6.0,
            roof: RoofKind::Gabled,
            roof_height: 3.0,
        }
    }
}

/// `[buildings]`: random buildings in an area, plus an explicit list.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BuildingsConfig {
    /// Number of random buildings.
    pub count: usize,
    /// Area `[east, north]` (metres, centred on the origin) in which they are placed.
    pub area: [f64; 2],
    /// Length range `[min, max]`, metres.
    pub length: [f64; 2],
    /// Width range, metres.
    pub width: [f64; 2],
    /// Eaves height range, metres.
    pub wall_height: [f64; 2],
    /// Ridge height range above the eaves, metres.
    pub roof_height: [f64; 2],
    /// Roof shapes, used in turn.
    pub roofs: Vec<RoofKind>,
    /// Azimuths to choose from (degrees); empty: uniform in [0°, 180°).
    pub azimuths: Vec<f64>,
    /// Explicit buildings.
    pub list: Vec<BuildingSpec>,
}

impl Default for BuildingsConfig {
    fn default() -> Self {
        Self {
            count: 100,
            area: [900.0, 900.0],
            length: [14.0, 40.0],
            width: [9.0, 18.0],
            wall_height: [4.0, 12.0],
            roof_height: [2.5, 6.0],
            roofs: vec![RoofKind::Gabled, RoofKind::Hipped, RoofKind::Flat],
            azimuths: Vec::new(),
            list: Vec::new(),
        }
    }
}

/// How flying heights are measured.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HeightReference {
    /// Above the mean terrain height under the strip.
    Ground,
    /// Above the WGS84 ellipsoid.
    Ellipsoid,
}

/// One explicit strip (`[[flight.strips]]`; keys left out take the values of
/// [`StripSpec::default`]: 1 km northwards through the origin at `flight.height`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StripSpec {
    /// Start `[east, north]`, metres from the scene origin.
    pub start: [f64; 2],
    /// End `[east, north]`, metres.
    pub end: [f64; 2],
    /// Flying height (metres, `flight.height_reference`); default `flight.height`.
    pub height: Option<f64>,
}

impl Default for StripSpec {
    fn default() -> Self {
        Self {
            start: [0.0, -500.0],
            end: [0.0, 500.0],
            height: None,
        }
    }
}

/// `[flight.area]`: parallel strips covering a rectangle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AreaConfig {
    /// Centre `[east, north]`, metres from the scene origin.
    pub centre: [f64; 2],
    /// Extent along the strips, metres (the recorded strip length).
    pub length: f64,
    /// Extent across the strips, metres (covered by the swaths).
    pub width: f64,
    /// Azimuth of the strips, degrees clockwise from north.
    pub direction: f64,
    /// Distance between strip centre lines, metres; 0: from `side_overlap` and the swath.
    pub line_spacing: f64,
    /// Side overlap of neighbouring swaths, 0–0.9 (used when `line_spacing` is 0).
    pub side_overlap: f64,
    /// Fly every other strip in the opposite direction.
    pub alternate: bool,
    /// Number of cross strips (perpendicular, through the centre, `width` + half a swath long) after the parallel ones.
    pub cross_strips: usize,
    /// Flying height of the cross strips (metres, `flight.height_reference`); default `flight.height`.
    pub cross_height: Option<f64>,
}

impl Default for AreaConfig {
    fn default() -> Self {
        Self {
            centre: [0.0, 0.0],
            length: 900.0,
            width: 550.0,
            direction: 0.0,
            line_spacing: 0.0,
            side_overlap: 0.5,
            alternate: true,
            cross_strips: 2,
            cross_height: Some(900.0),
        }
    }
}

/// `[flight]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlightConfig {
    /// Ground speed, m/s.
    pub speed: f64,
    /// Flying height, metres, above `height_reference`.
    pub height: f64,
    /// `ground` (above the mean terrain under each strip) or `ellipsoid`.
    pub height_reference: HeightReference,
    /// Further heights at which the area's parallel strips are flown again.
    pub altitudes: Vec<f64>,
    /// Straight run-in before each strip (flown, not recorded), metres.
    pub run_in: f64,
    /// Explicit strips; when given, `[flight.area]` is not used.
    pub strips: Vec<StripSpec>,
    /// Strips covering an area.
    pub area: AreaConfig,
}

impl Default for FlightConfig {
    fn default() -> Self {
        Self {
            speed: 60.0,
            height: 300.0,
            height_reference: HeightReference::Ground,
            altitudes: vec![1400.0],
            run_in: 300.0,
            strips: Vec::new(),
            area: AreaConfig::default(),
        }
    }
}

/// `[dynamics]`: the aircraft's motion about the plan. Turbulence is third-order Gauss–Markov
/// noise (three cascaded first-order filters of the given time constant) with the given standard
/// deviation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DynamicsConfig {
    /// Wind speed, m/s (gives the crab angle `asin(crosswind / airspeed)`).
    pub wind_speed: f64,
    /// Direction the wind blows from, degrees clockwise from north.
    pub wind_from: f64,
    /// Mean pitch (nose up), degrees.
    pub pitch_trim: f64,
    /// Roll turbulence σ, degrees.
    pub roll_sigma: f64,
    /// Pitch turbulence σ, degrees.
    pub pitch_sigma: f64,
    /// Heading turbulence σ, degrees.
    pub heading_sigma: f64,
    /// Attitude turbulence filter time constant, s.
    pub attitude_tau: f64,
    /// Altitude variation σ, metres.
    pub altitude_sigma: f64,
    /// Altitude variation filter time constant, s.
    pub altitude_tau: f64,
    /// Cross-track deviation σ, metres.
    pub lateral_sigma: f64,
    /// Cross-track deviation filter time constant, s.
    pub lateral_tau: f64,
}

impl Default for DynamicsConfig {
    fn default() -> Self {
        Self {
            wind_speed: 6.0,
            wind_from: 250.0,
            pitch_trim: 2.0,
            roll_sigma: 2.0,
            pitch_sigma: 0.4,
            heading_sigma: 0.3,
            attitude_tau: 2.0,
            altitude_sigma: 2.0,
            altitude_tau: 8.0,
            lateral_sigma: 1.5,
            lateral_tau: 10.0,
        }
    }
}

/// Where the recorded positions come from.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PositionSource {
    /// Positions at every INS epoch (a blended GNSS/INS solution); GNSS noise varies at the GNSS rate.
    Ins,
    /// Positions only at GNSS epochs, linearly interpolated to the INS epochs (the seed's section 2.2).
    Gnss,
}

/// `[navigation]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavigationConfig {
    /// Rate of the truth trajectory, Hz.
    pub truth_rate: f64,
    /// Rate of the recorded navigation solution (INS), Hz.
    pub ins_rate: f64,
    /// GNSS rate, Hz.
    pub gnss_rate: f64,
    /// `ins` or `gnss`.
    pub position_source: PositionSource,
}

impl Default for NavigationConfig {
    fn default() -> Self {
        Self {
            truth_rate: 1000.0,
            ins_rate: 200.0,
            gnss_rate: 2.0,
            position_source: PositionSource::Ins,
        }
    }
}

/// Scan pattern.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScanPattern {
    /// Oscillating mirror at constant angular speed (a zigzag: up- and down-sweeps).
    Sawtooth,
    /// Oscillating mirror with a sinusoidal angle (galvanometer/resonant).
    Sinusoidal,
    /// Rotating polygon: every line sweeps the same way; pulses only inside the field of view.
    Polygon,
    /// Palmer (conical / elliptical) scanner: a nutating mirror sweeps the beam around an ellipse
    /// (`fov` across track, `along_fov` along track), looking forward and backward in turn, so
    /// every pulse has an along-track angle too.
    Palmer,
}

/// `[scanner]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScannerConfig {
    /// Pulse repetition rate, Hz (10 kHz to 2 MHz).
    pub pulse_rate: f64,
    /// `sawtooth`, `sinusoidal`, `polygon` or `palmer`.
    pub pattern: ScanPattern,
    /// Full field of view across track, degrees.
    pub fov: f64,
    /// Full field of view along track of the `palmer` pattern, degrees (ignored by the others,
    /// whose beam stays in the scan plane). Equal to `fov` gives a circular cone.
    pub along_fov: f64,
    /// Scan rate, Hz: full mirror periods per second (two lines each), polygon lines per second,
    /// or Palmer mirror revolutions per second.
    pub scan_rate: f64,
    /// Maximum range, metres: pulses without a hit within it are misses.
    pub max_range: f64,
    /// Full beam divergence, mrad: each pulse's return comes from a random point of the footprint
    /// (0: the beam axis, needed for the 1 mm consistency).
    pub divergence: f64,
}

impl Default for ScannerConfig {
    fn default() -> Self {
        Self {
            pulse_rate: 28_000.0,
            pattern: ScanPattern::Sawtooth,
            fov: 60.0,
            along_fov: 28.0,
            scan_rate: 40.0,
            max_range: 3000.0,
            divergence: 0.0,
        }
    }
}

/// Trajectory reference point (as in a system file).
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Reference {
    /// Positions of the IMU origin.
    Imu,
    /// Positions of the GNSS antenna.
    Antenna,
}

/// `[system]`: the nominal installation (what the integrator measured).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SystemConfig {
    /// `imu` or `antenna`: the point whose positions the recorded trajectory gives.
    pub reference: Reference,
    /// Nominal lever arm IMU → scanner, body frame (x forward, y right, z down), metres.
    pub lever_arm_scanner: [f64; 3],
    /// Nominal lever arm IMU → GNSS antenna, body frame, metres.
    pub lever_arm_antenna: [f64; 3],
    /// Nominal mounting `R_LN` as `[roll, pitch, yaw]`, degrees.
    pub mounting: [f64; 3],
}

impl Default for SystemConfig {
    fn default() -> Self {
        Self {
            reference: Reference::Imu,
            lever_arm_scanner: [0.15, -0.05, 0.30],
            lever_arm_antenna: [-0.80, 0.0, -1.40],
            mounting: [0.0, 0.0, 0.0],
        }
    }
}

/// `[errors]`: the constant systematic errors, with the keys and units of a system file's
/// `[errors]` table (docs/model.md section 4; the list is `alscal_model::params::ERROR_KEYS`).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ErrorsConfig(pub ErrorParams);

impl ErrorsConfig {
    /// The default scenario's errors: every parameter non-zero; the parameters a calibration must
    /// recover at the sizes of an uncalibrated installation, the rest small.
    pub fn default_scenario() -> Self {
        let mut e = ErrorParams::zero();
        let set = |e: &mut ErrorParams, first: Param, v: &[f64]| {
            for (k, x) in v.iter().enumerate() {
                e.0[first.index() + k] = *x;
            }
        };
        // The calibration targets: range bias 5 cm, scan-angle offset 0.03°, boresight 0.1–0.3° (a
        // different value on each axis), scanner lever-arm errors 3–10 cm.
        set(&mut e, Param::RangeBias, &[0.05]);
        set(&mut e, Param::ScanAngleOffset, &[0.03]);
        set(&mut e, Param::BoresightRoll, &[0.2, -0.15, 0.25]);
        set(&mut e, Param::LeverArmScannerX, &[0.05, -0.08, 0.04]);
        // The others small, of the size left after a factory calibration or a careful installation
        // (docs/simulator.md, "The default scenario's errors").
        set(&mut e, Param::RangeScalePpm, &[5.0]);
        set(&mut e, Param::ScanAngleScalePpm, &[20.0]);
        set(&mut e, Param::ScanPlaneTilt, &[0.003]);
        set(&mut e, Param::InsAttitudeN, &[0.003, -0.002, 0.005]);
        set(&mut e, Param::LeverArmAntennaX, &[0.01, 0.015, -0.02]);
        set(&mut e, Param::GnssBiasN, &[0.02, -0.015, 0.03]);
        set(&mut e, Param::TimeOffset, &[0.0001]);
        Self(e)
    }
}

impl Serialize for ErrorsConfig {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(ERROR_KEYS.len()))?;
        for (key, comps) in ERROR_KEYS.iter() {
            if comps.len() == 1 {
                m.serialize_entry(key, &self.0[comps[0]])?;
            } else {
                let v: Vec<f64> = comps.iter().map(|p| self.0[*p]).collect();
                m.serialize_entry(key, &v)?;
            }
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for ErrorsConfig {
    /// The system file's `[errors]` parser ([`ParamTable::Errors`]): the same keys, units and
    /// messages.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let table = toml::Table::deserialize(d)?;
        ParamTable::Errors
            .parse(&table)
            .map(Self)
            .map_err(serde::de::Error::custom)
    }
}

/// Model of the INS attitude drift.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriftModel {
    /// No drift.
    None,
    /// `δ(t) = rate · (t − t_k)`, restarting at `t_k`, the middle of the turn before strip `k` (the flight's start for the first).
    Linear,
    /// A random walk restarting from zero at each strip: σ grows as `sigma · √(t/1 h)`.
    RandomWalk,
    /// A first-order Gauss–Markov process, steady-state σ `sigma`, correlation time `tau`, drawn afresh at each strip.
    GaussMarkov,
}

/// `[time_varying]`: errors that change along and between strips.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeVaryingConfig {
    /// `none`, `linear`, `random_walk` or `gauss_markov`.
    pub ins_drift: DriftModel,
    /// Linear drift rate about north, east, down, degrees per hour (restarting in the turn before each strip).
    pub ins_drift_rate: [f64; 3],
    /// Random walk: degrees per √hour; Gauss–Markov: steady-state σ, degrees (north, east, down).
    pub ins_drift_sigma: [f64; 3],
    /// Gauss–Markov correlation time, s.
    pub ins_drift_tau: f64,
    /// σ of a GNSS bias drawn afresh for each strip (north, east, down), metres.
    pub gnss_bias_per_strip: [f64; 3],
}

impl Default for TimeVaryingConfig {
    fn default() -> Self {
        Self {
            ins_drift: DriftModel::None,
            ins_drift_rate: [0.0; 3],
            ins_drift_sigma: [0.0; 3],
            ins_drift_tau: 300.0,
            gnss_bias_per_strip: [0.0; 3],
        }
    }
}

/// `[noise]`: random noise (standard deviations). The navigation noise has a white part (the
/// epoch-to-epoch scatter) and a time-correlated part (first-order Gauss–Markov, continuous over the
/// whole flight): post-processed GNSS/INS errors are mostly slow.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// White GNSS position noise north, east, down, metres (drawn at GNSS epochs, interpolated to INS epochs).
    pub gnss_position: [f64; 3],
    /// Time-correlated GNSS position error north, east, down: steady-state σ, metres.
    pub gnss_position_correlated: [f64; 3],
    /// Its correlation time, s (needed when `gnss_position_correlated` is not zero).
    pub gnss_correlation_time: f64,
    /// White INS attitude noise roll, pitch, heading, degrees (at INS epochs).
    pub ins_attitude: [f64; 3],
    /// Time-correlated INS attitude error about north, east, down (a tilt of the local level, as
    /// `ins_attitude` in `[errors]`): steady-state σ, degrees.
    pub ins_attitude_correlated: [f64; 3],
    /// Its correlation time, s (needed when `ins_attitude_correlated` is not zero).
    pub ins_correlation_time: f64,
    /// Range noise, metres.
    pub range: f64,
    /// Scan angle noise, degrees.
    pub scan_angle: f64,
}

impl NoiseConfig {
    /// The default scenario's noise: a survey-grade system with a post-processed (PPK) GNSS/INS
    /// solution (sizes and sources in docs/simulator.md, "The default scenario's noise").
    pub fn default_scenario() -> Self {
        Self {
            gnss_position: [0.005, 0.005, 0.008],
            gnss_position_correlated: [0.02, 0.02, 0.03],
            gnss_correlation_time: 1200.0,
            ins_attitude: [0.0005, 0.0005, 0.001],
            ins_attitude_correlated: [0.0025, 0.0025, 0.005],
            ins_correlation_time: 1200.0,
            range: 0.015,
            scan_angle: 0.001,
        }
    }
    /// The navigation error model file ([`alscal_formats::navnoise`]) of this noise with the
    /// solution rates of `navigation`: the time-correlated part and, beside it, the white part at
    /// its rate (GNSS at `gnss_rate`; INS at `ins_rate`, its roll and pitch noise as the larger of
    /// the two about north and east, its heading noise about down). A kind whose slow part is zero
    /// is left out.
    pub fn navigation_noise(&self, navigation: &NavigationConfig) -> alscal_formats::navnoise::NavigationNoise {
        use alscal_formats::navnoise::{GaussMarkov, NavigationNoise};
        let gm = |sigma: [f64; 3], tau: f64, white: [f64; 3], rate: f64| {
            sigma.iter().any(|s| *s > 0.0).then_some(GaussMarkov {
                sigma,
                correlation_time: tau,
                white,
                white_rate: if white.iter().any(|w| *w > 0.0) { rate } else { 0.0 },
            })
        };
        let tilt = self.ins_attitude[0].max(self.ins_attitude[1]);
        NavigationNoise {
            gnss: gm(
                self.gnss_position_correlated,
                self.gnss_correlation_time,
                self.gnss_position,
                navigation.gnss_rate,
            ),
            ins: gm(
                self.ins_attitude_correlated,
                self.ins_correlation_time,
                [tilt, tilt, self.ins_attitude[2]],
                navigation.ins_rate,
            ),
        }
    }
    /// True if every σ is zero.
    pub fn is_zero(&self) -> bool {
        self.gnss_position
            .iter()
            .chain(self.gnss_position_correlated.iter())
            .chain(self.ins_attitude.iter())
            .chain(self.ins_attitude_correlated.iter())
            .all(|v| *v == 0.0)
            && self.range == 0.0
            && self.scan_angle == 0.0
    }
}

/// `[control]`: surveyed reference data written to `control.csv` (the `alscal calibrate
/// --control` format `id,x,y,z,sigma`, WGS 84 / UTM of the scene origin with ellipsoidal heights),
/// taken from the true scene with survey noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Control points on open ground (at least `clearance` from any building), inside the area the
    /// parallel strips cover.
    pub ground_points: usize,
    /// Surveyed sloped roof faces (control planes: their corners, one row each).
    pub roof_planes: usize,
    /// Survey noise σ of each coordinate, metres (also the `sigma` column).
    pub sigma: f64,
    /// Least distance of a ground control point from a building's footprint, metres.
    pub clearance: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            ground_points: 30,
            roof_planes: 12,
            sigma: 0.01,
            clearance: 15.0,
        }
    }
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// Write `measurements.csv` (and `truth.csv`) too when there are at most this many hits.
    pub csv_max_pulses: u64,
    /// Write `trajectory_truth.csv` (the navigation trajectory at the truth rate without noise).
    pub truth_trajectory: bool,
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            csv_max_pulses: 1_000_000,
            truth_trajectory: true,
        }
    }
}

impl Scenario {
    /// Parses a scenario from TOML text; `path` names it in errors and resolves relative paths.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, SimError> {
        let mut s: Scenario = toml::from_str(text).map_err(|e| SimError::ScenarioParse {
            path: path.into(),
            message: e.to_string(),
        })?;
        if let (Some(p), Some(dir)) = (&s.terrain.path, path.parent()) {
            if p.is_relative() && !dir.as_os_str().is_empty() {
                s.terrain.path = Some(dir.join(p));
            }
        }
        s.validate()?;
        Ok(s)
    }
    /// Reads a scenario file.
    pub fn read(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::ScenarioParse {
            path: path.into(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, path)
    }
    /// The scenario as TOML (every key written: the resolved scenario).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// Checks ranges and consistency; the message names the key.
    pub fn validate(&self) -> Result<(), SimError> {
        fn e(field: impl Into<String>, message: impl Into<String>) -> SimError {
            SimError::scenario(field, message)
        }
        let sc = &self.scanner;
        if !(10_000.0..=2_000_000.0).contains(&sc.pulse_rate) {
            return Err(e(
                "scanner.pulse_rate",
                format!("{} Hz: must be 10 kHz to 2 MHz", sc.pulse_rate),
            ));
        }
        if !(sc.fov > 0.0 && sc.fov < 170.0) {
            return Err(e("scanner.fov", format!("{}°: must be in (0°, 170°)", sc.fov)));
        }
        if !(sc.along_fov > 0.0 && sc.along_fov < 170.0) {
            return Err(e(
                "scanner.along_fov",
                format!("{}°: must be in (0°, 170°)", sc.along_fov),
            ));
        }
        if !(sc.scan_rate > 0.0 && sc.scan_rate <= 2000.0) {
            return Err(e(
                "scanner.scan_rate",
                format!("{} Hz: must be in (0, 2000] Hz", sc.scan_rate),
            ));
        }
        if !(sc.max_range > 0.0) {
            return Err(e("scanner.max_range", "must be positive"));
        }
        if !(sc.divergence >= 0.0 && sc.divergence < 50.0) {
            return Err(e("scanner.divergence", "must be in [0, 50) mrad"));
        }
        let n = &self.navigation;
        if !(n.truth_rate >= 10.0 && n.truth_rate <= 10_000.0) {
            return Err(e("navigation.truth_rate", "must be 10 Hz to 10 kHz"));
        }
        if !(n.ins_rate > 0.0 && n.ins_rate <= n.truth_rate) {
            return Err(e(
                "navigation.ins_rate",
                "must be positive and at most navigation.truth_rate",
            ));
        }
        if !(n.gnss_rate > 0.0 && n.gnss_rate <= n.ins_rate) {
            return Err(e(
                "navigation.gnss_rate",
                "must be positive and at most navigation.ins_rate",
            ));
        }
        let f = &self.flight;
        if !(f.speed >= 10.0 && f.speed <= 300.0) {
            return Err(e("flight.speed", "must be 10 to 300 m/s"));
        }
        if !(f.height > 0.0) || f.altitudes.iter().any(|h| !(*h > 0.0)) {
            return Err(e("flight.height", "flying heights must be positive"));
        }
        if !(f.run_in >= 0.0) {
            return Err(e("flight.run_in", "must not be negative"));
        }
        let a = &f.area;
        if f.strips.is_empty() && !(a.length > 0.0 && a.width >= 0.0) {
            return Err(e("flight.area", "length must be positive and width not negative"));
        }
        if !(0.0..=0.9).contains(&a.side_overlap) {
            return Err(e("flight.area.side_overlap", "must be 0 to 0.9"));
        }
        if !(a.line_spacing >= 0.0) {
            return Err(e("flight.area.line_spacing", "must not be negative"));
        }
        for (i, s) in f.strips.iter().enumerate() {
            let d = (s.end[0] - s.start[0]).hypot(s.end[1] - s.start[1]);
            if !(d >= 1.0) {
                return Err(e(
                    format!("flight.strips[{i}]"),
                    "start and end must be at least 1 m apart",
                ));
            }
        }
        if f.speed / self.dynamics.wind_speed.max(1e-9) < 1.5 {
            return Err(e("dynamics.wind_speed", "must be below two thirds of flight.speed"));
        }
        let d = &self.dynamics;
        for (k, v) in [
            ("dynamics.attitude_tau", d.attitude_tau),
            ("dynamics.altitude_tau", d.altitude_tau),
            ("dynamics.lateral_tau", d.lateral_tau),
            ("time_varying.ins_drift_tau", self.time_varying.ins_drift_tau),
        ] {
            if !(v > 0.0) {
                return Err(e(k, "correlation times must be positive"));
            }
        }
        let no = &self.noise;
        for (k, sig, tau) in [
            (
                "noise.gnss_correlation_time",
                no.gnss_position_correlated,
                no.gnss_correlation_time,
            ),
            (
                "noise.ins_correlation_time",
                no.ins_attitude_correlated,
                no.ins_correlation_time,
            ),
        ] {
            if sig.iter().any(|v| !(*v >= 0.0)) {
                return Err(e(k, "correlated noise σ must not be negative"));
            }
            if sig.iter().any(|v| *v > 0.0) && !(tau > 0.0) {
                return Err(e(k, "must be positive when the correlated noise is not zero"));
            }
        }
        let c = &self.control;
        if !(c.sigma > 0.0) {
            return Err(e("control.sigma", "must be positive"));
        }
        if !(c.clearance >= 0.0) {
            return Err(e("control.clearance", "must not be negative"));
        }
        let b = &self.buildings;
        for (k, r) in [
            ("buildings.length", b.length),
            ("buildings.width", b.width),
            ("buildings.wall_height", b.wall_height),
            ("buildings.roof_height", b.roof_height),
        ] {
            if !(r[0] > 0.0 && r[1] >= r[0]) {
                return Err(e(k, "ranges are [min, max] with 0 < min ≤ max"));
            }
        }
        for (i, x) in b.list.iter().enumerate() {
            if !(x.length > 0.0 && x.width > 0.0 && x.wall_height > 0.0 && x.roof_height >= 0.0) {
                return Err(e(
                    format!("buildings.list[{i}]"),
                    "length, width and wall_height must be positive, roof_height not negative",
                ));
            }
        }
        if b.count > 0 && b.roofs.is_empty() {
            return Err(e("buildings.roofs", "needs at least one roof shape"));
        }
        if self.terrain.kind == TerrainKind::Geotiff && self.terrain.path.is_none() {
            return Err(e("terrain.path", "a GeoTIFF terrain needs a path"));
        }
        if !(self.terrain.cell > 0.0 && self.terrain.size[0] > 0.0 && self.terrain.size[1] > 0.0) {
            return Err(e("terrain.size", "size and cell must be positive"));
        }
        if !self.start_time.is_finite() {
            return Err(e("start_time", "must be finite"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_default_scenario_and_round_trips() {
        let s = Scenario::from_toml_str("", Path::new("x.toml")).unwrap();
        assert_eq!(s, Scenario::default());
        let text = s.to_toml_string();
        let back = Scenario::from_toml_str(&text, Path::new("x.toml")).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn the_documented_scenario_is_the_default() {
        // docs/simulator.md lists every key with its default: that block must parse (no unknown
        // or misspelt key) into the built-in default scenario.
        let doc = include_str!("../../../docs/simulator.md");
        let start = doc.find("```toml\nseed = 42").expect("the scenario block") + "```toml\n".len();
        let block = &doc[start..start + doc[start..].find("```").unwrap()];
        let mut s = Scenario::from_toml_str(block, Path::new("docs/simulator.md")).unwrap();
        assert_eq!(s.terrain.origin, Some([49.41, 8.69]));
        s.terrain.origin = None;
        assert_eq!(s, Scenario::default());
    }

    #[test]
    fn list_entries_take_defaults_and_reject_unknown_keys() {
        let s = Scenario::from_toml_str(
            "[[buildings.list]]\ncentre = [10.0, 20.0]\nroof = \"hipped\"\n[[flight.strips]]\nend = [0.0, 800.0]\n",
            Path::new("x.toml"),
        )
        .unwrap();
        assert_eq!(s.buildings.list[0].centre, [10.0, 20.0]);
        assert_eq!(s.buildings.list[0].length, 20.0);
        assert_eq!(s.buildings.list[0].roof, RoofKind::Hipped);
        assert_eq!(s.flight.strips[0].start, [0.0, -500.0]);
        let e = Scenario::from_toml_str("[[buildings.list]]\nhight = 3\n", Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("hight"), "{e}");
        let e = Scenario::from_toml_str("[[buildings.list]]\nwidth = -3\n", Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("buildings.list[0]"), "{e}");
    }

    #[test]
    fn present_errors_table_zeroes_what_it_omits() {
        let s = Scenario::from_toml_str("[errors]\nboresight = [0.1, 0.0, 0.0]\n", Path::new("x.toml")).unwrap();
        assert_eq!(s.errors.0[Param::BoresightRoll], 0.1);
        assert_eq!(s.errors.0[Param::RangeBias], 0.0);
        assert!(Scenario::default().errors.0[Param::RangeBias] != 0.0);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let e = Scenario::from_toml_str("[scanner]\npulse_rat = 1\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("pulse_rat") && e.contains("s.toml"), "{e}");
        let e = Scenario::from_toml_str("[errors]\nboresite = [0,0,0]\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("boresite"), "{e}");
        let e = Scenario::from_toml_str("[errors]\nboresight = 1.0\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("boresight"), "{e}");
        let e = Scenario::from_toml_str("[scanner]\npulse_rate = 5e6\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("scanner.pulse_rate"), "{e}");
        // A Palmer ellipse of 180° along track would put the beam at the horizon (tan 90°).
        let e = Scenario::from_toml_str(
            "[scanner]\npattern = \"palmer\"\nalong_fov = 180.0\n",
            Path::new("s.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("scanner.along_fov") && e.contains("180"), "{e}");
        let e = Scenario::from_toml_str("bogus = 1\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bogus"), "{e}");
    }
}
