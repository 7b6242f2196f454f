//! Per-strip statistics of the per-point uncertainties, accumulated in bounded memory.
//!
//! Each quantity keeps its count, sum, minimum, maximum and a logarithmic histogram (bins a factor
//! 1.002 wide from 1 μm to 10 km), from which the median and the 95th percentile are read to 0.1 %
//! (the bin's geometric centre). Accumulators from parallel chunks merge exactly.

use crate::propagate::PointTpu;
use serde::Serialize;
use std::collections::BTreeMap;

const LO: f64 = 1e-6;
const RATIO: f64 = 1.002;
const BINS: usize = 11_525; // ln(1e10)/ln(1.002)

/// Count, mean, extremes and quantiles of one quantity.
#[derive(Clone, Debug, PartialEq)]
pub struct Accumulator {
    count: u64,
    sum: f64,
    min: f64,
    max: f64,
    below: u64,
    bins: Vec<u64>,
}

impl Default for Accumulator {
    fn default() -> Self {
        Self {
            count: 0,
            sum: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            below: 0,
            bins: vec![0; BINS + 1],
        }
    }
}

impl Accumulator {
    /// Adds a value (non-finite values are ignored).
    #[inline]
    pub fn add(&mut self, v: f64) {
        if !v.is_finite() {
            return;
        }
        self.count += 1;
        self.sum += v;
        self.min = self.min.min(v);
        self.max = self.max.max(v);
        if v < LO {
            self.below += 1;
        } else {
            let i = ((v / LO).ln() / RATIO.ln()) as usize;
            self.bins[i.min(BINS)] += 1;
        }
    }
    /// Merges another accumulator.
    pub fn merge(&mut self, o: &Accumulator) {
        self.count += o.count;
        self.sum += o.sum;
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
        self.below += o.below;
        for (a, b) in self.bins.iter_mut().zip(&o.bins) {
            *a += b;
        }
    }
    /// Number of values.
    pub fn count(&self) -> u64 {
        self.count
    }
    /// Mean, or NaN when empty.
    pub fn mean(&self) -> f64 {
        self.sum / self.count as f64
    }
    /// The `q`-quantile (0..1) to the histogram's 0.1 %, or NaN when empty.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.count == 0 {
            return f64::NAN;
        }
        let target = (q * self.count as f64).ceil().max(1.0) as u64;
        let mut seen = self.below;
        if seen >= target {
            return self.min;
        }
        for (i, c) in self.bins.iter().enumerate() {
            seen += c;
            if seen >= target {
                let centre = LO * RATIO.powf(i as f64 + 0.5);
                return centre.clamp(self.min, self.max);
            }
        }
        self.max
    }
    /// The serialisable statistics.
    pub fn stats(&self) -> Stats {
        Stats {
            mean: self.mean(),
            median: self.quantile(0.5),
            p95: self.quantile(0.95),
            min: self.min,
            max: self.max,
        }
    }
}

/// Statistics of one quantity, in its unit.
#[derive(Copy, Clone, Debug, PartialEq, Serialize)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Median (histogram, 0.1 %).
    pub median: f64,
    /// 95th percentile (histogram, 0.1 %).
    pub p95: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

/// The accumulators of one strip (or of all points).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StripAccumulator {
    /// σ east, m.
    pub sigma_east: Accumulator,
    /// σ north, m.
    pub sigma_north: Accumulator,
    /// σ up, m.
    pub sigma_up: Accumulator,
    /// √(σ_E² + σ_N²), m.
    pub sigma_horizontal: Accumulator,
    /// 95 % horizontal, m.
    pub horizontal_95: Accumulator,
    /// 95 % vertical, m.
    pub vertical_95: Accumulator,
    /// Incidence angle, deg.
    pub incidence_deg: Accumulator,
}

impl StripAccumulator {
    /// Adds one point.
    #[inline]
    pub fn add(&mut self, t: &PointTpu) {
        self.sigma_east.add(t.sigma_east());
        self.sigma_north.add(t.sigma_north());
        self.sigma_up.add(t.sigma_up());
        self.sigma_horizontal.add(t.sigma_horizontal());
        self.horizontal_95.add(t.horizontal_95());
        self.vertical_95.add(t.vertical_95());
        self.incidence_deg.add(t.incidence.to_degrees());
    }
    /// Merges another strip's accumulators.
    pub fn merge(&mut self, o: &StripAccumulator) {
        self.sigma_east.merge(&o.sigma_east);
        self.sigma_north.merge(&o.sigma_north);
        self.sigma_up.merge(&o.sigma_up);
        self.sigma_horizontal.merge(&o.sigma_horizontal);
        self.horizontal_95.merge(&o.horizontal_95);
        self.vertical_95.merge(&o.vertical_95);
        self.incidence_deg.merge(&o.incidence_deg);
    }
    /// The serialisable summary.
    pub fn summary(&self, strip: Option<u16>) -> StripSummary {
        StripSummary {
            strip,
            points: self.sigma_up.count(),
            sigma_east: self.sigma_east.stats(),
            sigma_north: self.sigma_north.stats(),
            sigma_horizontal: self.sigma_horizontal.stats(),
            sigma_vertical: self.sigma_up.stats(),
            horizontal_95: self.horizontal_95.stats(),
            vertical_95: self.vertical_95.stats(),
            incidence_deg: (self.incidence_deg.count() > 0).then(|| self.incidence_deg.stats()),
        }
    }
}

/// One strip's summary (JSON).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StripSummary {
    /// The strip (LAS point source id / measurement `strip` column); `None` for all points.
    pub strip: Option<u16>,
    /// Number of points.
    pub points: u64,
    /// 1-sigma east, m.
    pub sigma_east: Stats,
    /// 1-sigma north, m.
    pub sigma_north: Stats,
    /// 1-sigma horizontal `√(σ_E² + σ_N²)`, m.
    pub sigma_horizontal: Stats,
    /// 1-sigma vertical, m.
    pub sigma_vertical: Stats,
    /// 95 % horizontal (NSSDA, `2.4477 √((σ_E²+σ_N²)/2)`), m.
    pub horizontal_95: Stats,
    /// 95 % vertical (`1.96 σ_U`), m.
    pub vertical_95: Stats,
    /// Incidence angle, deg (when a normal was used).
    pub incidence_deg: Option<Stats>,
}

/// Accumulators per strip and for all points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SummaryAccumulator {
    /// Per strip.
    pub strips: BTreeMap<u16, StripAccumulator>,
    /// All points.
    pub all: StripAccumulator,
}

impl SummaryAccumulator {
    /// Adds one point of `strip`.
    #[inline]
    pub fn add(&mut self, strip: u16, t: &PointTpu) {
        self.strips.entry(strip).or_default().add(t);
        self.all.add(t);
    }
    /// Merges another accumulator.
    pub fn merge(&mut self, o: &SummaryAccumulator) {
        for (k, v) in &o.strips {
            self.strips.entry(*k).or_default().merge(v);
        }
        self.all.merge(&o.all);
    }
    /// Per-strip summaries and the total.
    pub fn summaries(&self) -> (Vec<StripSummary>, StripSummary) {
        (
            self.strips.iter().map(|(k, v)| v.summary(Some(*k))).collect(),
            self.all.summary(None),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_within_the_histogram_resolution() {
        let mut a = Accumulator::default();
        let mut b = Accumulator::default();
        for i in 1..=10_000 {
            let v = i as f64 * 1e-4; // 0.1 mm .. 1 m
            if i % 2 == 0 {
                a.add(v)
            } else {
                b.add(v)
            }
        }
        a.merge(&b);
        assert_eq!(a.count(), 10_000);
        // Exact median 0.5 m, 95th percentile 0.95 m; bins 0.2 % wide, centre within 0.1 %.
        assert!((a.quantile(0.5) / 0.5 - 1.0).abs() < 1.1e-3, "{}", a.quantile(0.5));
        assert!((a.quantile(0.95) / 0.95 - 1.0).abs() < 1.1e-3, "{}", a.quantile(0.95));
        assert!((a.mean() - 0.50005).abs() < 1e-9);
        assert_eq!(a.stats().max, 1.0);
        assert!(Accumulator::default().quantile(0.5).is_nan());
    }
}
