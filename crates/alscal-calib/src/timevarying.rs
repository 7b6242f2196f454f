//! Per-strip, time-varying trajectory corrections estimated beside the system parameters: the
//! seed's future work (docs/model.md section 6: "the project models errors that vary in time along
//! each strip"), as in the time-dependent strip adjustment of Glira, Pfeifer and Mandlburger
//! (2016).
//!
//! # The corrections
//!
//! For a pulse of strip `k` at time `t` the INS attitude error and the GNSS bias of docs/model.md
//! section 4 become
//!
//! ```text
//! ΔR_NG → ΔR_NG · D_k(t),   D_k(t) = Rz(δD_k(t)) Ry(δE_k(t)) Rx(δN_k(t))   (about north, east, down)
//! Δ_NED → Δ_NED + g_k(t)                                                 (north, east, down, metres)
//! δ_k(t) = Σ_j c_kj f_kj(t),     g_k(t) = Σ_j e_kj f_kj(t)               (each axis)
//! ```
//!
//! (the same form the simulator injects: `alscal-sim` navigation.rs). The time bases `f_kj`:
//!
//! | `--drift` | basis | coefficients per axis and strip |
//! |---|---|---|
//! | `constant` | `1` | an offset (deg or m) |
//! | `linear` | `1`, `(t − t_k)/3600 s` | an offset and a rate per hour (deg/h or m/h) |
//! | `rate` | `(t − t_k)/3600 s` | a rate per hour only; the strip's constant is left to the global parameters |
//! | `spline` | uniform cubic B-splines over the strip, knot interval ≤ `--knot-interval` | one per B-spline (deg or m) |
//!
//! Typical sizes (for the observability check and the stopping rules): 0.01° for an INS offset
//! or spline coefficient, 0.1 m for a GNSS one (the system parameters' typical sizes, docs/model.md
//! section 4); for a rate, the rate that changes the correction by that much between the strip's
//! middle and its ends.
//!
//! `t_k` is the middle of strip `k` (the mean of its first and last pulse times); outside the
//! strip's pulse times the correction is held at its value at the nearer end.
//!
//! # Identifiability (docs/model.md section 7)
//!
//! A constant INS rotation of one strip, expressed in the local level, is `R_NG,k ΔR R_NG,kᵀ` of a
//! body-frame rotation `ΔR`: constant offsets free in every strip span the boresight (a body-frame
//! rotation is a heading-rotated NED rotation per strip) and the global `ins_attitude`; constant
//! GNSS biases free in every strip span the lever arms (`R_NG,k Δa`) and the global
//! `gnss_bias_ned`. The per-strip constants are therefore **deviations** with, per kind,
//!
//! ```text
//! Σ_k m_k = 0                 (the common local-level part is the global ins_attitude / gnss_bias_ned)
//! Σ_k R̄_kᵀ m_k = 0            (the common body-frame part is the boresight / the lever arms)
//! ```
//!
//! where `m_k` is strip `k`'s mean correction (its offset; for a spline the B-spline coefficients
//! weighted by their mean over the strip) and `R̄_k` the body → NED rotation at the middle of the
//! strip. These constraints are imposed exactly in the adjustment (the normal equations are solved
//! in their null space, `solve`); what remains inseparable after them (for example the
//! rotation of one strip about its cross-track axis and its along-track GNSS bias, one horizontal
//! shift on flat ground) is found by the adjustment's rank and null-space check and reported, not
//! solved. Rates and higher-order shapes are not spanned by any constant parameter and are free.

use crate::error::CalibError;
use alscal_model::params::Param;
use alscal_model::rotation::RollPitchYaw;
use alscal_model::trajectory::Trajectory;
use nalgebra::Matrix3;
use serde::Serialize;

/// Which trajectory error varies per strip.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TvKind {
    /// INS attitude error about north, east, down (degrees), docs/model.md section 4 `ins_attitude`.
    InsAttitude,
    /// GNSS position bias north, east, down (metres), docs/model.md section 4 `gnss_bias_ned`.
    GnssBias,
}

impl TvKind {
    /// The name used on the command line and in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            TvKind::InsAttitude => "ins_attitude",
            TvKind::GnssBias => "gnss_bias",
        }
    }
    /// The first of the three system parameters (north) whose Jacobian columns carry this kind.
    pub fn param(self) -> Param {
        match self {
            TvKind::InsAttitude => Param::InsAttitudeN,
            TvKind::GnssBias => Param::GnssBiasN,
        }
    }
    /// Unit of an offset.
    pub fn unit(self) -> &'static str {
        match self {
            TvKind::InsAttitude => "deg",
            TvKind::GnssBias => "m",
        }
    }
    /// Axis names.
    pub fn axes(self) -> [&'static str; 3] {
        ["n", "e", "d"]
    }
    fn parse(s: &str) -> Option<Self> {
        match s {
            "ins_attitude" | "ins" => Some(TvKind::InsAttitude),
            "gnss_bias" | "gnss_bias_ned" | "gnss" => Some(TvKind::GnssBias),
            _ => None,
        }
    }
}

/// The time basis of one kind.
#[derive(Copy, Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "model")]
pub enum DriftModel {
    /// One offset per strip.
    Constant,
    /// An offset and a rate per strip.
    Linear,
    /// A rate per strip (the strip's constant is left to the global parameters).
    Rate,
    /// Uniform cubic B-splines over each strip.
    Spline {
        /// Longest knot interval, seconds.
        knot_interval: f64,
    },
}

impl DriftModel {
    /// Parses `constant`, `linear`, `rate` or `spline` (with the knot interval for a spline).
    pub fn parse(s: &str, knot_interval: f64) -> Result<Self, CalibError> {
        match s {
            "constant" => Ok(DriftModel::Constant),
            "linear" => Ok(DriftModel::Linear),
            "rate" => Ok(DriftModel::Rate),
            "spline" => {
                if !(knot_interval.is_finite() && knot_interval > 0.0) {
                    return Err(CalibError::Setting {
                        name: "knot-interval",
                        message: format!("{knot_interval}: must be a positive number of seconds"),
                    });
                }
                Ok(DriftModel::Spline { knot_interval })
            }
            other => Err(CalibError::Setting {
                name: "drift",
                message: format!("'{other}': use constant, linear, rate or spline"),
            }),
        }
    }
    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            DriftModel::Constant => "constant",
            DriftModel::Linear => "linear",
            DriftModel::Rate => "rate",
            DriftModel::Spline { .. } => "spline",
        }
    }
}

/// What to estimate per strip: kinds with their time bases.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TvRequest {
    /// The kinds and their models (each kind at most once).
    pub terms: Vec<(TvKind, DriftModel)>,
    /// Per term, which of its north, east, down axes are estimated.
    pub axes: Vec<[bool; 3]>,
}

impl TvRequest {
    /// Parses `--time-varying` (`ins_attitude,gnss_bias`, each optionally restricted to some of its
    /// axes as `gnss_bias.d` or `ins_attitude.ne`, and optionally `:MODEL`) with the default model of
    /// `--drift` and the spline knot interval (seconds).
    pub fn parse(list: &str, default_model: &str, knot_interval: f64) -> Result<Self, CalibError> {
        let mut terms: Vec<(TvKind, DriftModel)> = Vec::new();
        let mut axes_of: Vec<[bool; 3]> = Vec::new();
        for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (k, m) = match item.split_once(':') {
                Some((k, m)) => (k.trim(), m.trim()),
                None => (item, default_model),
            };
            let (k, axes) = match k.split_once('.') {
                Some((k, a)) => {
                    let mut m = [false; 3];
                    for ch in a.chars() {
                        match ch {
                            'n' => m[0] = true,
                            'e' => m[1] = true,
                            'd' => m[2] = true,
                            _ => {
                                return Err(CalibError::Setting {
                                    name: "time-varying",
                                    message: format!("'{item}': axes are n, e, d (e.g. gnss_bias.d, ins_attitude.ne)"),
                                })
                            }
                        }
                    }
                    if m == [false; 3] {
                        return Err(CalibError::Setting {
                            name: "time-varying",
                            message: format!("'{item}': no axis after the dot"),
                        });
                    }
                    (k, m)
                }
                None => (k, [true; 3]),
            };
            let kind = TvKind::parse(k).ok_or_else(|| CalibError::Setting {
                name: "time-varying",
                message: format!(
                    "'{k}': use ins_attitude and/or gnss_bias (optionally .AXES, e.g. gnss_bias.d, and :constant|linear|rate|spline)"
                ),
            })?;
            if terms.iter().any(|(q, _)| *q == kind) {
                return Err(CalibError::Setting {
                    name: "time-varying",
                    message: format!("{} given twice", kind.name()),
                });
            }
            terms.push((kind, DriftModel::parse(m, knot_interval)?));
            axes_of.push(axes);
        }
        if terms.is_empty() {
            return Err(CalibError::Setting {
                name: "time-varying",
                message: "no kind given (ins_attitude and/or gnss_bias)".into(),
            });
        }
        Ok(Self { terms, axes: axes_of })
    }
}

/// One strip's time frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StripTime {
    /// The strip id.
    pub strip: u16,
    /// First pulse time, s.
    pub t0: f64,
    /// Last pulse time, s.
    pub t1: f64,
    /// Middle, s: the origin of rates.
    pub t_mid: f64,
    /// Heading at the middle, degrees.
    pub heading_deg: f64,
    /// Body → NED rotation at the middle (`R̄_k`).
    #[serde(skip)]
    pub r_mid: Matrix3<f64>,
}

/// One block of coefficients: a kind and axis of one strip.
#[derive(Clone, Debug, PartialEq)]
struct Block {
    strip: usize,
    term: usize,
    axis: usize,
    /// First column (within the time-varying unknowns).
    start: usize,
    /// Number of basis functions.
    len: usize,
    /// Spline: number of knot intervals and their length.
    intervals: usize,
    h: f64,
}

/// The per-strip correction model with its current coefficients.
#[derive(Clone, Debug)]
pub struct TvModel {
    /// What was asked.
    pub request: TvRequest,
    /// The strips, ascending by id.
    pub strips: Vec<StripTime>,
    /// Strip id → index into `strips` (`u32::MAX` if absent).
    strip_index: Vec<u32>,
    blocks: Vec<Block>,
    /// `blocks` index of (strip, term, axis).
    block_of: Vec<usize>,
    /// The coefficients (offsets in deg or m, rates per hour, spline coefficients), in column order.
    pub coefficients: Vec<f64>,
}

/// Most time-varying unknowns (the dense reduced system grows with their square).
pub const MAX_TV_UNKNOWNS: usize = 1500;

/// The uniform cubic B-spline basis on `[0, 1]` for the four coefficients of an interval.
#[inline]
fn bspline4(s: f64) -> [f64; 4] {
    let s2 = s * s;
    let s3 = s2 * s;
    let u = 1.0 - s;
    [
        u * u * u / 6.0,
        (3.0 * s3 - 6.0 * s2 + 4.0) / 6.0,
        (-3.0 * s3 + 3.0 * s2 + 3.0 * s + 1.0) / 6.0,
        s3 / 6.0,
    ]
}

impl TvModel {
    /// Builds the model for the strips of a survey: `times`/`strips` the pulses' times and strip ids,
    /// `trajectory` for each strip's mid-strip attitude.
    pub fn new(
        request: TvRequest,
        times: &[f64],
        strip_ids: &[u16],
        trajectory: &Trajectory,
    ) -> Result<Self, CalibError> {
        let mut lo = vec![f64::INFINITY; 65536];
        let mut hi = vec![f64::NEG_INFINITY; 65536];
        for (t, s) in times.iter().zip(strip_ids) {
            let i = *s as usize;
            lo[i] = lo[i].min(*t);
            hi[i] = hi[i].max(*t);
        }
        let mut strips = Vec::new();
        let mut strip_index = vec![u32::MAX; 65536];
        for id in 0..65536usize {
            if lo[id].is_finite() {
                let (t0, t1) = (lo[id], hi[id]);
                let t_mid = 0.5 * (t0 + t1);
                let pose = trajectory
                    .interpolate(t_mid)
                    .map_err(|source| CalibError::Model { index: 0, source })?;
                let r_mid = pose.attitude.m;
                strip_index[id] = strips.len() as u32;
                strips.push(StripTime {
                    strip: id as u16,
                    t0,
                    t1,
                    t_mid,
                    heading_deg: RollPitchYaw::from_matrix(&r_mid).yaw.to_degrees(),
                    r_mid,
                });
            }
        }
        let nt = request.terms.len();
        let mut blocks = Vec::new();
        let mut block_of = vec![usize::MAX; strips.len() * nt * 3];
        let mut start = 0;
        for (k, st) in strips.iter().enumerate() {
            for (ti, (_, model)) in request.terms.iter().enumerate() {
                let (len, intervals, h) = match model {
                    DriftModel::Constant | DriftModel::Rate => (1, 0, 0.0),
                    DriftModel::Linear => (2, 0, 0.0),
                    DriftModel::Spline { knot_interval } => {
                        let span = (st.t1 - st.t0).max(1e-6);
                        let n = (span / knot_interval).ceil().max(1.0) as usize;
                        (n + 3, n, span / n as f64)
                    }
                };
                for axis in (0..3).filter(|a| request.axes[ti][*a]) {
                    block_of[(k * nt + ti) * 3 + axis] = blocks.len();
                    blocks.push(Block {
                        strip: k,
                        term: ti,
                        axis,
                        start,
                        len,
                        intervals,
                        h,
                    });
                    start += len;
                }
            }
        }
        if start > MAX_TV_UNKNOWNS {
            return Err(CalibError::Setting {
                name: "time-varying",
                message: format!(
                    "{start} per-strip unknowns ({} strips), at most {MAX_TV_UNKNOWNS}: use a longer --knot-interval or a simpler --drift",
                    strips.len()
                ),
            });
        }
        Ok(Self {
            request,
            strips,
            strip_index,
            blocks,
            block_of,
            coefficients: vec![0.0; start],
        })
    }

    #[inline]
    fn block(&self, strip: usize, term: usize, axis: usize) -> Option<&Block> {
        let nt = self.request.terms.len();
        let b = self.block_of[(strip * nt + term) * 3 + axis];
        (b != usize::MAX).then(|| &self.blocks[b])
    }

    /// Number of time-varying unknowns.
    pub fn len(&self) -> usize {
        self.coefficients.len()
    }
    /// True if there are none.
    pub fn is_empty(&self) -> bool {
        self.coefficients.is_empty()
    }
    /// Index into [`TvModel::strips`] of a strip id.
    #[inline]
    pub fn strip_of(&self, id: u16) -> Option<usize> {
        let i = self.strip_index[id as usize];
        (i != u32::MAX).then_some(i as usize)
    }

    /// The non-zero basis values of one block at time `t`: `(column, value)` into `out`; returns
    /// how many (at most 4).
    #[inline]
    fn basis(&self, b: &Block, t: f64, out: &mut [(u32, f64); 4]) -> usize {
        let st = &self.strips[b.strip];
        let t = t.clamp(st.t0, st.t1);
        match self.request.terms[b.term].1 {
            DriftModel::Constant => {
                out[0] = (b.start as u32, 1.0);
                1
            }
            DriftModel::Rate => {
                out[0] = (b.start as u32, (t - st.t_mid) / 3600.0);
                1
            }
            DriftModel::Linear => {
                out[0] = (b.start as u32, 1.0);
                out[1] = (b.start as u32 + 1, (t - st.t_mid) / 3600.0);
                2
            }
            DriftModel::Spline { .. } => {
                let u = (t - st.t0) / b.h;
                let i = (u.floor().max(0.0) as usize).min(b.intervals - 1);
                let w = bspline4(u - i as f64);
                for (j, wj) in w.iter().enumerate() {
                    out[j] = ((b.start + i + j) as u32, *wj);
                }
                4
            }
        }
    }

    /// The columns and basis values of the unknowns that move pulse `(strip, t)`: for each term
    /// and axis `(term, axis, column, value)`, into `out`; returns how many.
    #[inline]
    pub fn active(&self, strip: usize, t: f64, out: &mut [(u8, u8, u32, f64); 24]) -> usize {
        let nt = self.request.terms.len();
        let mut n = 0;
        let mut buf = [(0u32, 0.0f64); 4];
        for ti in 0..nt {
            for axis in 0..3 {
                let Some(b) = self.block(strip, ti, axis) else { continue };
                let m = self.basis(b, t, &mut buf);
                for &(c, v) in &buf[..m] {
                    out[n] = (ti as u8, axis as u8, c, v);
                    n += 1;
                }
            }
        }
        n
    }

    /// The correction of a strip (index) at time `t`: INS attitude (deg, about N, E, D) and GNSS
    /// bias (m, N, E, D), with `coefficients` (the model's own, or trial values).
    #[inline]
    pub fn correction_with(&self, coefficients: &[f64], strip: usize, t: f64) -> ([f64; 3], [f64; 3]) {
        let mut ins = [0.0; 3];
        let mut gnss = [0.0; 3];
        let mut buf = [(0u32, 0.0f64); 4];
        for (ti, (kind, _)) in self.request.terms.iter().enumerate() {
            for axis in 0..3 {
                let Some(b) = self.block(strip, ti, axis) else { continue };
                let m = self.basis(b, t, &mut buf);
                let v: f64 = buf[..m].iter().map(|(c, w)| coefficients[*c as usize] * w).sum();
                match kind {
                    TvKind::InsAttitude => ins[axis] += v,
                    TvKind::GnssBias => gnss[axis] += v,
                }
            }
        }
        (ins, gnss)
    }

    /// The correction with the model's coefficients.
    #[inline]
    pub fn correction(&self, strip: usize, t: f64) -> ([f64; 3], [f64; 3]) {
        self.correction_with(&self.coefficients, strip, t)
    }

    /// The standard deviation of the correction of one term and axis at `t`, from the covariance
    /// `cov` of the time-varying unknowns (row-major, `len × len`).
    pub fn correction_sigma(&self, cov: &[f64], strip: usize, term: usize, axis: usize, t: f64) -> f64 {
        let n = self.len();
        let Some(b) = self.block(strip, term, axis) else {
            return f64::NAN;
        };
        let mut buf = [(0u32, 0.0f64); 4];
        let m = self.basis(b, t, &mut buf);
        let mut var = 0.0;
        for &(ci, wi) in &buf[..m] {
            for &(cj, wj) in &buf[..m] {
                var += wi * wj * cov[ci as usize * n + cj as usize];
            }
        }
        var.max(0.0).sqrt()
    }

    /// The linear constraints on the coefficients (rows over the time-varying unknowns): per kind
    /// with an offset, `Σ_k m_k = 0` and `Σ_k R̄_kᵀ m_k = 0` (module docs), with a description.
    /// `active(kind, body, axis)` says which rows apply: `body = false` for the local-level row of
    /// NED axis `axis`, `true` for the body-frame row of body axis `axis` (see [`GlobalSpan`]).
    pub fn constraints_for(&self, active: &GlobalSpan) -> (Vec<Vec<f64>>, Vec<String>) {
        let n = self.len();
        let mut rows = Vec::new();
        let mut why = Vec::new();
        for (ti, (kind, model)) in self.request.terms.iter().enumerate() {
            // Mean functional of each block: weights over its columns.
            let mean_weights = |b: &Block| -> Vec<(usize, f64)> {
                match model {
                    DriftModel::Constant | DriftModel::Linear => vec![(b.start, 1.0)],
                    DriftModel::Rate => Vec::new(),
                    DriftModel::Spline { .. } => {
                        // Mean of each B-spline over the strip (Simpson-free: 64 midpoints per interval).
                        let mut w = vec![0.0; b.len];
                        let per = 64;
                        for i in 0..b.intervals {
                            for q in 0..per {
                                let s = (q as f64 + 0.5) / per as f64;
                                for (j, v) in bspline4(s).iter().enumerate() {
                                    w[i + j] += v;
                                }
                            }
                        }
                        let total = (b.intervals * per) as f64;
                        w.iter().enumerate().map(|(j, v)| (b.start + j, v / total)).collect()
                    }
                }
            };
            if matches!(model, DriftModel::Rate) {
                continue;
            }
            let (global, body) = match kind {
                TvKind::InsAttitude => ("ins_attitude", "boresight"),
                TvKind::GnssBias => ("gnss_bias_ned", "the lever arms"),
            };
            let on = |body: bool, axis: usize| active.applies(*kind, body, axis);
            // Σ_k m_k,q = 0 for each NED axis q.
            let mut any = false;
            let present = self.request.axes[ti];
            for q in (0..3).filter(|q| on(false, *q) && present[*q]) {
                any = true;
                let mut r = vec![0.0; n];
                for k in 0..self.strips.len() {
                    let Some(b) = self.block(k, ti, q) else { continue };
                    for (c, w) in mean_weights(b) {
                        r[c] += w;
                    }
                }
                rows.push(r);
            }
            if any {
                why.push(format!(
                    "{}: the per-strip mean corrections sum to zero about/along {} (their common local-level part is the global {global}{})",
                    kind.name(),
                    axes_named(|q| on(false, q), ["north", "east", "down"]),
                    if *kind == TvKind::GnssBias { ", a common shift that strips alone cannot see" } else { "" }
                ));
            }
            // Σ_k (R̄_kᵀ m_k)_p = 0 for each body axis p.
            let mut any = false;
            for p in (0..3).filter(|p| on(true, *p)) {
                // With some axes left out, the body-frame row applies only if the estimated axes
                // carry at least half of that body axis's projection (e.g. a vertical-only GNSS term
                // sees the lever arm z fully, x and y only through the pitch: those rows are left out).
                let carried: f64 = self
                    .strips
                    .iter()
                    .map(|st| {
                        (0..3)
                            .filter(|q| present[*q])
                            .map(|q| st.r_mid[(q, p)].powi(2))
                            .sum::<f64>()
                    })
                    .sum();
                if carried < 0.5 * self.strips.len() as f64 {
                    continue;
                }
                any = true;
                let mut r = vec![0.0; n];
                for (k, st) in self.strips.iter().enumerate() {
                    for q in 0..3 {
                        let Some(b) = self.block(k, ti, q) else { continue };
                        for (c, w) in mean_weights(b) {
                            r[c] += st.r_mid[(q, p)] * w;
                        }
                    }
                }
                rows.push(r);
            }
            if any {
                why.push(format!(
                    "{}: the per-strip mean corrections rotated into the body frame sum to zero about/along body {} (their common body-frame part is {body})",
                    kind.name(),
                    axes_named(|p| on(true, p), ["x", "y", "z"])
                ));
            }
        }
        (rows, why)
    }

    /// [`TvModel::constraints_for`] with every row.
    pub fn constraints(&self) -> (Vec<Vec<f64>>, Vec<String>) {
        self.constraints_for(&GlobalSpan::all())
    }

    /// Name, unit and typical size of every unknown, in column order.
    pub fn describe(&self) -> Vec<TvUnknown> {
        let mut out = vec![
            TvUnknown {
                name: String::new(),
                strip: 0,
                kind: TvKind::InsAttitude,
                axis: "n",
                basis: String::new(),
                unit: String::new(),
                typical: 0.0,
            };
            self.len()
        ];
        for b in &self.blocks {
            let (kind, model) = self.request.terms[b.term];
            let st = &self.strips[b.strip];
            let axis = kind.axes()[b.axis];
            // Typical sizes: the system parameter's (0.01° INS, 0.1 m GNSS) for offsets and
            // spline coefficients; for a rate, the one that changes the correction by that much
            // between the strip's middle and its ends (`typical · 3600 s / (T/2)` per hour).
            let typ = match kind {
                TvKind::InsAttitude => kind.param().typical(),
                TvKind::GnssBias => Param::GnssBiasN.typical(),
            };
            let half = (0.5 * (st.t1 - st.t0)).max(1.0);
            for j in 0..b.len {
                let (basis, unit, typical) = match (model, j) {
                    (DriftModel::Constant, _) | (DriftModel::Linear, 0) => {
                        ("offset".to_string(), kind.unit().to_string(), typ)
                    }
                    (DriftModel::Rate, _) | (DriftModel::Linear, _) => {
                        ("rate".to_string(), format!("{}/h", kind.unit()), typ * 3600.0 / half)
                    }
                    (DriftModel::Spline { .. }, j) => (format!("spline{j}"), kind.unit().to_string(), typ),
                };
                out[b.start + j] = TvUnknown {
                    name: format!("strip{}.{}.{axis}.{basis}", st.strip, kind.name()),
                    strip: st.strip,
                    kind,
                    axis,
                    basis,
                    unit,
                    typical,
                };
            }
        }
        out
    }
}

impl TvUnknown {
    /// The kind's name.
    pub fn kind_name(&self) -> &'static str {
        self.kind.name()
    }
}

fn axes_named(on: impl Fn(usize) -> bool, names: [&str; 3]) -> String {
    (0..3)
        .filter(|i| on(*i))
        .map(|i| names[i])
        .collect::<Vec<_>>()
        .join(", ")
}

/// Which global parameters the per-strip constants must stay apart from: the estimated ones.
/// A per-strip constant is a deviation from exactly the global parameters that the adjustment
/// estimates; what no global parameter takes is the per-strip terms' to hold.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct GlobalSpan {
    /// `ins_attitude.n/e/d` estimated (local-level INS rows).
    pub ins_attitude: [bool; 3],
    /// `boresight.roll/pitch/yaw` estimated (body-frame INS rows).
    pub boresight: [bool; 3],
    /// A lever arm x/y/z estimated (body-frame GNSS rows).
    pub lever_arm: [bool; 3],
}

impl GlobalSpan {
    /// Every row.
    pub fn all() -> Self {
        Self {
            ins_attitude: [true; 3],
            boresight: [true; 3],
            lever_arm: [true; 3],
        }
    }
    /// Whether a row applies. The local-level GNSS rows always do: a common shift of every strip is
    /// invisible to strip-to-strip observations (the plane unknowns absorb it), so it is the global
    /// `gnss_bias_ned`'s (estimable only with control) and never the per-strip terms'.
    pub fn applies(&self, kind: TvKind, body: bool, axis: usize) -> bool {
        match (kind, body) {
            (TvKind::InsAttitude, false) => self.ins_attitude[axis],
            (TvKind::InsAttitude, true) => self.boresight[axis],
            (TvKind::GnssBias, false) => true,
            (TvKind::GnssBias, true) => self.lever_arm[axis],
        }
    }
}

/// Description of one time-varying unknown.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TvUnknown {
    /// `strip<id>.<kind>.<axis>.<basis>`, e.g. `strip3.ins_attitude.n.rate`.
    pub name: String,
    /// Strip id.
    pub strip: u16,
    /// Kind.
    pub kind: TvKind,
    /// Axis: n, e or d.
    pub axis: &'static str,
    /// `offset`, `rate` or `spline<j>`.
    pub basis: String,
    /// Unit (deg, m, deg/h, m/h).
    pub unit: String,
    /// Typical size.
    pub typical: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use alscal_model::trajectory::TrajectorySample;

    fn traj() -> Trajectory {
        Trajectory::new(
            (0..=200)
                .map(|i| TrajectorySample {
                    time: i as f64,
                    lat: 0.6,
                    height: 800.0,
                    heading: if i < 100 { 0.0 } else { std::f64::consts::PI },
                    ..Default::default()
                })
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn bsplines_are_a_partition_of_unity_and_reproduce_a_line() {
        // Σ_j B_j = 1 and Σ_j (i + j − 1) B_j(s) = i + s (the Greville abscissae reproduce t):
        // identities of the uniform cubic B-spline, exact to rounding.
        for q in 0..=20 {
            let s = q as f64 / 20.0;
            let w = bspline4(s);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
            let line: f64 = w.iter().enumerate().map(|(j, v)| (j as f64 - 1.0) * v).sum();
            assert!((line - s).abs() < 1e-14);
        }
    }

    #[test]
    fn corrections_follow_their_coefficients_and_the_constraints_hold_for_a_body_pattern() {
        let times: Vec<f64> = (0..100)
            .map(|i| 10.0 + i as f64 * 0.8)
            .chain((0..100).map(|i| 110.0 + i as f64 * 0.8))
            .collect();
        let ids: Vec<u16> = (0..200).map(|i| if i < 100 { 0 } else { 1 }).collect();
        let req = TvRequest::parse("ins_attitude:linear,gnss_bias:spline", "linear", 20.0).unwrap();
        let mut m = TvModel::new(req, &times, &ids, &traj()).unwrap();
        assert_eq!(m.strips.len(), 2);
        // Linear INS: offset + rate about north for strip 1.
        let d = m.describe();
        let off = d.iter().position(|u| u.name == "strip1.ins_attitude.n.offset").unwrap();
        let rate = d.iter().position(|u| u.name == "strip1.ins_attitude.n.rate").unwrap();
        m.coefficients[off] = 0.01;
        m.coefficients[rate] = 3.6; // deg/h: 0.001 deg/s
        let st = m.strips[1].clone();
        let (ins, gnss) = m.correction(1, st.t_mid + 10.0);
        assert!((ins[0] - 0.02).abs() < 1e-12, "{ins:?}");
        assert_eq!(gnss, [0.0; 3]);
        // Held beyond the strip's ends.
        assert_eq!(m.correction(1, st.t1 + 50.0), m.correction(1, st.t1));
        // Spline coefficients all 0.05 give 0.05 everywhere (partition of unity).
        for (i, u) in d.iter().enumerate() {
            if u.basis.starts_with("spline") && u.axis == "d" && u.strip == 0 {
                m.coefficients[i] = 0.05;
            }
        }
        let (_, g) = m.correction(0, 37.3);
        assert!((g[2] - 0.05).abs() < 1e-12);
        // The constraints: a common offset violates Σ m_k = 0; a body-frame rotation of opposite
        // strips (north then south: R̄ flips north and east) violates Σ R̄ᵀ m_k = 0 but not Σ m_k = 0.
        let (rows, why) = m.constraints();
        assert_eq!(rows.len(), 12);
        assert_eq!(why.len(), 4);
        let mut c = vec![0.0; m.len()];
        let o0 = d.iter().position(|u| u.name == "strip0.ins_attitude.n.offset").unwrap();
        c[o0] = 0.01;
        c[off] = -0.01; // boresight roll seen as +roll about north on strip 0, −roll on strip 1
        let dot = |r: &Vec<f64>| r.iter().zip(&c).map(|(a, b)| a * b).sum::<f64>();
        assert!(dot(&rows[0]).abs() < 1e-12);
        assert!((dot(&rows[3]) - 0.02).abs() < 1e-9, "{}", dot(&rows[3]));
    }

    #[test]
    fn bad_requests_are_errors() {
        assert!(TvRequest::parse("ins_attitude,bogus", "linear", 10.0).is_err());
        assert!(TvRequest::parse("gnss_bias,gnss_bias", "linear", 10.0).is_err());
        assert!(TvRequest::parse("gnss_bias", "wiggly", 10.0).is_err());
        assert!(TvRequest::parse("gnss_bias", "spline", 0.0).is_err());
        assert!(TvRequest::parse("", "linear", 10.0).is_err());
    }
}
