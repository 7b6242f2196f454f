//! A sensitivity analysis over a survey: measurements streamed in chunks, evaluated in parallel
//! (rayon over sub-chunks, no allocation per point), summarised over all points, per strip and
//! per scan angle, and ranked by 3D RMS of the exact displacement.

use crate::budget::ErrorBudget;
use crate::error::SensitivityError;
use crate::kernel::{DisplacementKernel, PointDisplacements};
use crate::stats::{DisplacementStats, ProfileBin, ScanAngleProfile, Summary};
use alscal_model::georef::Measurement;
use alscal_model::params::{Param, N_PARAMS};
use alscal_model::system::SystemModel;
use alscal_model::trajectory::Trajectory;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;

/// Points per parallel work item.
const SUB_CHUNK: usize = 4096;
/// Ground points kept for the report's map (decimated evenly over the survey).
const MAP_CAPACITY: usize = 4000;

/// The analysis state while measurements stream in.
pub struct SensitivityAnalysis<'a> {
    kernel: DisplacementKernel<'a>,
    overall: DisplacementStats,
    strips: BTreeMap<u32, DisplacementStats>,
    profile: ScanAngleProfile,
    map: MapSamples,
    points: u64,
    fallbacks: u64,
}

#[derive(Clone, Debug, Default)]
struct MapSamples {
    stride: u64,
    points: Vec<MapPoint>,
}

/// One ground point kept for the map: position and the 3D exact displacement of every component.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapPoint {
    /// Index of the measurement in the input.
    pub index: u64,
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Ellipsoidal height, metres.
    pub height: f64,
    /// 3D exact displacement per component, metres ([`Param::ALL`] order).
    pub displacement_3d: Vec<f32>,
}

struct ChunkResult {
    overall: DisplacementStats,
    strips: BTreeMap<u32, DisplacementStats>,
    profile: ScanAngleProfile,
    fallbacks: u64,
}

impl<'a> SensitivityAnalysis<'a> {
    /// Starts an analysis of one system over one trajectory.
    pub fn new(system: &SystemModel, budget: &ErrorBudget, trajectory: &'a Trajectory) -> Self {
        Self {
            kernel: DisplacementKernel::new(system, budget, trajectory),
            overall: DisplacementStats::default(),
            strips: BTreeMap::new(),
            profile: ScanAngleProfile::default(),
            map: MapSamples {
                stride: 1,
                points: Vec::new(),
            },
            points: 0,
            fallbacks: 0,
        }
    }

    /// The kernel (for per-point use).
    pub fn kernel(&self) -> &DisplacementKernel<'a> {
        &self.kernel
    }

    /// Points analysed so far.
    pub fn points(&self) -> u64 {
        self.points
    }

    /// Adds a chunk of measurements, with their strip numbers when known. When `per_point` is
    /// given it receives the chunk's displacements in input order (cleared first).
    pub fn add_chunk(
        &mut self,
        measurements: &[Measurement],
        strips: Option<&[u32]>,
        mut per_point: Option<&mut Vec<PointDisplacements>>,
    ) -> Result<(), SensitivityError> {
        if let Some(s) = strips {
            assert_eq!(s.len(), measurements.len(), "one strip number per measurement");
        }
        let first = self.points;
        let kernel = &self.kernel;
        if let Some(out) = per_point.as_deref_mut() {
            out.clear();
            out.resize(measurements.len(), PointDisplacements::default());
        }
        let work = |(c, (ms, out)): (usize, (&[Measurement], Option<&mut [PointDisplacements]>))| {
            let mut r = ChunkResult {
                overall: DisplacementStats::default(),
                strips: BTreeMap::new(),
                profile: ScanAngleProfile::default(),
                fallbacks: 0,
            };
            let mut hints = [0usize; 2];
            let mut out = out;
            // With strips, points go to their strip's statistics only (the overall figures are
            // their merge); the current strip's are kept at hand, as strips come in runs.
            let mut current: Option<(u32, DisplacementStats)> = None;
            let mut local = PointDisplacements::default();
            for (i, m) in ms.iter().enumerate() {
                let index = c * SUB_CHUNK + i;
                let d: &mut PointDisplacements = match out.as_deref_mut() {
                    Some(o) => &mut o[i],
                    None => &mut local,
                };
                kernel
                    .evaluate_into(m, &mut hints, d)
                    .map_err(|source| SensitivityError::Measurement {
                        index: first + index as u64,
                        time: m.time,
                        source,
                    })?;
                let d: &PointDisplacements = d;
                r.profile.add(m.scan_angle, d);
                if d.time_offset_fallback {
                    r.fallbacks += 1;
                }
                match strips {
                    Some(s) => {
                        let strip = s[index];
                        match &mut current {
                            Some((cs, st)) if *cs == strip => st.add(d),
                            _ => {
                                if let Some((cs, st)) = current.take() {
                                    r.strips.entry(cs).or_default().merge(&st);
                                }
                                let mut st = DisplacementStats::default();
                                st.add(d);
                                current = Some((strip, st));
                            }
                        }
                    }
                    None => r.overall.add(d),
                }
            }
            if let Some((cs, st)) = current.take() {
                r.strips.entry(cs).or_default().merge(&st);
            }
            Ok::<ChunkResult, SensitivityError>(r)
        };
        let results: Vec<Result<ChunkResult, SensitivityError>> = match per_point {
            Some(out) => measurements
                .par_chunks(SUB_CHUNK)
                .zip(out.par_chunks_mut(SUB_CHUNK))
                .enumerate()
                .map(|(c, (ms, o))| work((c, (ms, Some(o)))))
                .collect(),
            None => measurements
                .par_chunks(SUB_CHUNK)
                .enumerate()
                .map(|(c, ms)| work((c, (ms, None))))
                .collect(),
        };
        for r in results {
            let r = r?;
            self.overall.merge(&r.overall);
            self.profile.merge(&r.profile);
            self.fallbacks += r.fallbacks;
            for (s, st) in r.strips {
                self.overall.merge(&st);
                self.strips.entry(s).or_default().merge(&st);
            }
        }
        // The map: every `stride`-th point by global index, thinned by two when full. The few
        // points kept are evaluated again here (cheap), so the parallel pass stays allocation-free.
        let mut hints = [0usize; 2];
        let end = first + measurements.len() as u64;
        let mut idx = first.div_ceil(self.map.stride) * self.map.stride;
        while idx < end {
            let m = &measurements[(idx - first) as usize];
            if let Ok(d) = self.kernel.evaluate(m, &mut hints) {
                let g = alscal_model::geodesy::ecef_to_geodetic(&d.point);
                self.map.points.push(MapPoint {
                    index: idx,
                    lat: g.lat.to_degrees(),
                    lon: g.lon.to_degrees(),
                    height: g.height,
                    displacement_3d: d
                        .exact
                        .iter()
                        .map(|e| (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt() as f32)
                        .collect(),
                });
            }
            if self.map.points.len() >= 2 * MAP_CAPACITY {
                self.map.stride *= 2;
                let stride = self.map.stride;
                self.map.points.retain(|p| p.index % stride == 0);
                idx = (idx / stride + 1) * stride;
            } else {
                idx += self.map.stride;
            }
        }
        self.points += measurements.len() as u64;
        Ok(())
    }

    /// The summaries and ranking.
    pub fn finish(self) -> Result<SensitivityReport, SensitivityError> {
        if self.points == 0 {
            return Err(SensitivityError::Empty);
        }
        let typical = *self.kernel.typical();
        let parameters = summaries(&self.overall, &typical);
        let ranking = ranking(&parameters);
        let strips = self
            .strips
            .iter()
            .map(|(s, st)| {
                let parameters = summaries(st, &typical);
                StripReport {
                    strip: *s,
                    points: st.count(),
                    ranking: ranking_names(&parameters),
                    parameters,
                }
            })
            .collect();
        Ok(SensitivityReport {
            points: self.points,
            time_offset_first_order_fallbacks: self.fallbacks,
            ranking: ranking.iter().map(|&k| Param::ALL[k].name().to_string()).collect(),
            parameters,
            strips,
            scan_angle_profile: self.profile.bins(),
            map: self.map.points,
        })
    }
}

fn summaries(st: &DisplacementStats, typical: &[f64; N_PARAMS]) -> Vec<ParameterSummary> {
    Param::ALL
        .iter()
        .map(|p| {
            let k = p.index();
            let (lin_rms, lin_max) = st.linearisation(k);
            ParameterSummary {
                name: p.name().to_string(),
                unit: p.unit().symbol().to_string(),
                typical: typical[k],
                exact: st.exact[k].summary(),
                first_order: st.first_order[k].summary(),
                linearisation_rms_3d: lin_rms,
                linearisation_max_3d: lin_max,
            }
        })
        .collect()
}

/// Indices of the components by decreasing exact 3D RMS (ties by registry order).
fn ranking(parameters: &[ParameterSummary]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..parameters.len()).collect();
    idx.sort_by(|&a, &b| {
        parameters[b]
            .exact
            .rms_3d
            .total_cmp(&parameters[a].exact.rms_3d)
            .then(a.cmp(&b))
    });
    idx
}

fn ranking_names(parameters: &[ParameterSummary]) -> Vec<String> {
    ranking(parameters)
        .iter()
        .map(|&k| parameters[k].name.clone())
        .collect()
}

/// The figures of one component.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParameterSummary {
    /// Component name (`boresight.roll`).
    pub name: String,
    /// Its unit (`m`, `ppm`, `deg`, `s`).
    pub unit: String,
    /// The typical value evaluated, in `unit`.
    pub typical: f64,
    /// Exact displacement statistics, metres.
    pub exact: Summary,
    /// First-order displacement statistics, metres.
    pub first_order: Summary,
    /// RMS of the 3D difference between exact and first order, metres.
    pub linearisation_rms_3d: f64,
    /// Largest 3D difference between exact and first order, metres.
    pub linearisation_max_3d: f64,
}

/// The figures of one strip.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StripReport {
    /// Strip number (as in the measurements' `strip` column).
    pub strip: u32,
    /// Points in the strip.
    pub points: u64,
    /// Every component's figures in this strip.
    pub parameters: Vec<ParameterSummary>,
    /// Component names by decreasing exact 3D RMS in this strip.
    pub ranking: Vec<String>,
}

/// The result of a sensitivity analysis (serialised as `sensitivity.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensitivityReport {
    /// Points analysed.
    pub points: u64,
    /// Points whose time-offset exact displacement fell back to first order (trajectory end).
    pub time_offset_first_order_fallbacks: u64,
    /// Component names by decreasing exact 3D RMS.
    pub ranking: Vec<String>,
    /// Every component's figures over all points, in registry order.
    pub parameters: Vec<ParameterSummary>,
    /// The same per strip, when strips are known.
    pub strips: Vec<StripReport>,
    /// Mean displacement per scan-angle bin.
    pub scan_angle_profile: Vec<ProfileBin>,
    /// A decimated set of ground points with every component's displacement, for maps.
    pub map: Vec<MapPoint>,
}

impl SensitivityReport {
    /// The figures of one component.
    pub fn parameter(&self, p: Param) -> &ParameterSummary {
        &self.parameters[p.index()]
    }
}

/// Analyses a whole set of measurements held in memory (convenience for designs and tests).
pub fn analyse(
    system: &SystemModel,
    budget: &ErrorBudget,
    trajectory: &Trajectory,
    measurements: &[Measurement],
    strips: Option<&[u32]>,
) -> Result<SensitivityReport, SensitivityError> {
    let mut a = SensitivityAnalysis::new(system, budget, trajectory);
    const CHUNK: usize = 1 << 18;
    for (c, ms) in measurements.chunks(CHUNK).enumerate() {
        let s = strips.map(|s| &s[c * CHUNK..c * CHUNK + ms.len()]);
        a.add_chunk(ms, s, None)?;
    }
    a.finish()
}
