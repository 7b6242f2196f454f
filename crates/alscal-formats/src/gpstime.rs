//! GPS time scales: seconds of the GPS week and adjusted standard GPS time.
//!
//! - **Seconds of the week** (SOW): seconds since the start of the current GPS week (Sunday
//!   00:00:00 GPS time), in `[0, 604 800)`. SBET files and LAS files whose global-encoding bit 0 is
//!   clear use it; the week itself is not in the file.
//! - **Adjusted standard GPS time**: seconds since the GPS epoch (1980-01-06 00:00:00 UTC) minus
//!   10⁹ (ASPRS LAS 1.4 R15, "Global Encoding" bit 0 and the GPS Time field). LAS files with that
//!   bit set use it.
//!
//! `standard = week · 604 800 + sow`, `adjusted = standard − 10⁹`. Converting between the two needs
//! the GPS week, which a file in seconds of the week cannot tell: the commands take it as
//! `--gps-week N` and say so when it is missing.

/// Seconds in a GPS week.
pub const SECONDS_PER_WEEK: f64 = 604_800.0;
/// The offset of adjusted standard GPS time: `adjusted = standard − 1e9`.
pub const ADJUSTED_OFFSET: f64 = 1e9;

/// The time scale of a file's timestamps.
#[derive(Copy, Clone, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeScale {
    /// Seconds of the GPS week.
    WeekSeconds,
    /// Adjusted standard GPS time (standard GPS time − 10⁹ s).
    AdjustedStandard,
}

impl TimeScale {
    /// A readable name.
    pub fn describe(self) -> &'static str {
        match self {
            TimeScale::WeekSeconds => "GPS seconds of the week",
            TimeScale::AdjustedStandard => "adjusted standard GPS time (GPS seconds − 1e9)",
        }
    }
    /// The scale of a trajectory or measurement file, judged from its times: seconds of the
    /// week lie in `[0, 604 800]`; adjusted standard times of surveys since 1980 do not (they are
    /// negative before 2011-09-14 and beyond a week of seconds after 2011-09-21).
    pub fn guess_from_times(first: f64, last: f64) -> TimeScale {
        if (0.0..=SECONDS_PER_WEEK + 1.0).contains(&first) && (0.0..=SECONDS_PER_WEEK + 86_400.0).contains(&last) {
            TimeScale::WeekSeconds
        } else {
            TimeScale::AdjustedStandard
        }
    }
}

/// Adjusted standard GPS time of a week and second of the week.
#[inline]
pub fn week_seconds_to_adjusted(week: u32, sow: f64) -> f64 {
    // Subtract first: both terms are about 1e9, so the sum keeps sub-microsecond precision.
    (week as f64 * SECONDS_PER_WEEK - ADJUSTED_OFFSET) + sow
}

/// The GPS week and second of the week of an adjusted standard GPS time.
#[inline]
pub fn adjusted_to_week_seconds(adjusted: f64) -> (u32, f64) {
    let standard = adjusted + ADJUSTED_OFFSET;
    let week = (standard / SECONDS_PER_WEEK).floor();
    let sow = (adjusted - (week * SECONDS_PER_WEEK - ADJUSTED_OFFSET)).max(0.0);
    (week.max(0.0) as u32, sow)
}

/// Seconds of week `week` of an adjusted standard GPS time (may fall outside `[0, 604 800)` if
/// the time is in another week).
#[inline]
pub fn adjusted_to_seconds_of_week(adjusted: f64, week: u32) -> f64 {
    adjusted - (week as f64 * SECONDS_PER_WEEK - ADJUSTED_OFFSET)
}

/// Converts `t` from scale `from` to scale `to`; `week` is needed when they differ.
pub fn convert(t: f64, from: TimeScale, to: TimeScale, week: Option<u32>) -> Result<f64, String> {
    match (from, to) {
        (a, b) if a == b => Ok(t),
        (TimeScale::WeekSeconds, TimeScale::AdjustedStandard) => week
            .map(|w| week_seconds_to_adjusted(w, t))
            .ok_or_else(|| missing_week(from, to)),
        (TimeScale::AdjustedStandard, TimeScale::WeekSeconds) => week
            .map(|w| adjusted_to_seconds_of_week(t, w))
            .ok_or_else(|| missing_week(from, to)),
        _ => unreachable!("two scales"),
    }
}

fn missing_week(from: TimeScale, to: TimeScale) -> String {
    format!(
        "times are in {} but the trajectory is in {}: give the GPS week with --gps-week N",
        from.describe(),
        to.describe()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Days from 1970-01-01 of a proleptic Gregorian date (H. Hinnant's `days_from_civil`): an
    /// independent calendar to check the week arithmetic.
    fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
        let y = if m <= 2 { y - 1 } else { y };
        let era = if y >= 0 { y } else { y - 399 } / 400;
        let yoe = y - era * 400;
        let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + d - 1;
        let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
        era * 146_097 + doe - 719_468
    }

    #[test]
    fn adjusted_zero_is_2011_09_14_014640_gps() {
        // Standard GPS time 1e9 s is 2011-09-14 01:46:40 GPS: week 1653 began Sunday 2011-09-11.
        let epoch = days_from_civil(1980, 1, 6);
        let week_start = days_from_civil(2011, 9, 11);
        assert_eq!((week_start - epoch) % 7, 0);
        let week = ((week_start - epoch) / 7) as u32;
        assert_eq!(week, 1653);
        let sow = ((days_from_civil(2011, 9, 14) - week_start) * 86_400 + 3600 + 46 * 60 + 40) as f64;
        assert_eq!(adjusted_to_week_seconds(0.0), (week, sow));
        assert_eq!(week_seconds_to_adjusted(week, sow), 0.0);
    }

    #[test]
    fn round_trips_and_missing_week() {
        // 32-1-472-150-76.laz's first time, 28969704.37 s adjusted: a week in 2012.
        let t = 28_969_704.370_047_52;
        let (w, s) = adjusted_to_week_seconds(t);
        assert!((0.0..SECONDS_PER_WEEK).contains(&s));
        // Sub-microsecond: the f64 spacing at 3e7 s is 4e-9 s.
        assert!((week_seconds_to_adjusted(w, s) - t).abs() < 1e-7);
        assert!((convert(s, TimeScale::WeekSeconds, TimeScale::AdjustedStandard, Some(w)).unwrap() - t).abs() < 1e-7);
        assert!((convert(t, TimeScale::AdjustedStandard, TimeScale::WeekSeconds, Some(w)).unwrap() - s).abs() < 1e-7);
        let e = convert(s, TimeScale::WeekSeconds, TimeScale::AdjustedStandard, None).unwrap_err();
        assert!(e.contains("--gps-week"), "{e}");
        assert_eq!(
            TimeScale::guess_from_times(400_825.0, 400_826.0),
            TimeScale::WeekSeconds
        );
        assert_eq!(TimeScale::guess_from_times(t, t + 10.0), TimeScale::AdjustedStandard);
    }
}
