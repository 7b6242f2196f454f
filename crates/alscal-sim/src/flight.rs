//! The flight plan and the true trajectory.
//!
//! **Plan.** Strips are straight lines in the scene's tangent plane (metres east/north of the
//! origin), given by their ends or laid over an area: `n = ⌈width / spacing⌉ + 1` parallel lines,
//! `spacing = line_spacing` or `swath · (1 − side_overlap)` with `swath = 2 H tan(FOV/2)`, flown in
//! alternating directions, then optional extra altitudes and cross strips. A strip's height is
//! `height` above the ellipsoid or above the mean terrain under it.
//!
//! **Path.** The aircraft flies a run-in before each strip, the strip, and a turn to the next
//! run-in: a cubic Hermite curve between the two lines (heights blended by a smoothstep), flown at
//! the same speed, recorded in the trajectory but not as a strip (no pulses).
//!
//! **Dynamics** (the truth, at `navigation.truth_rate`): the nominal path plus a cross-track
//! deviation and an altitude variation; heading = the air-velocity direction (crab into the wind,
//! exact from the wind triangle) plus turbulence; roll = the coordinated-turn bank
//! `atan(v² κ / g)` plus turbulence; pitch = trim + climb angle + turbulence. Turbulence is
//! third-order Gauss–Markov noise (white noise through three cascaded first-order filters, scaled
//! to the asked σ).

use crate::error::SimError;
use crate::scenario::{HeightReference, Scenario};
use crate::scene::Scene;
#[cfg(test)]
use alscal_model::rotation::RollPitchYaw;
use alscal_model::trajectory::{Trajectory, TrajectorySample};
use rand::Rng;
use rand_distr::StandardNormal;

/// One planned strip.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedStrip {
    /// Strip number (1-based, as written to `point_source_id`).
    pub id: u16,
    /// Start `[east, north]`, metres from the scene origin.
    pub start: [f64; 2],
    /// End `[east, north]`, metres.
    pub end: [f64; 2],
    /// Nominal ellipsoidal flying height, metres.
    pub height: f64,
    /// True for a cross strip.
    pub cross: bool,
}

impl PlannedStrip {
    /// Length, metres.
    pub fn length(&self) -> f64 {
        (self.end[0] - self.start[0]).hypot(self.end[1] - self.start[1])
    }
    /// Unit direction (east, north).
    pub fn direction(&self) -> [f64; 2] {
        let l = self.length();
        [(self.end[0] - self.start[0]) / l, (self.end[1] - self.start[1]) / l]
    }
}

/// When a strip is flown.
#[derive(Clone, Debug, PartialEq)]
pub struct StripTiming {
    /// The strip.
    pub strip: PlannedStrip,
    /// Time the aircraft passes the strip's start, s.
    pub start_time: f64,
    /// Time it passes the end, s.
    pub end_time: f64,
}

/// Mean terrain height along a segment of the plan (nodata and outside ignored).
fn mean_ground(scene: &Scene, a: [f64; 2], b: [f64; 2]) -> Option<f64> {
    let mut sum = 0.0;
    let mut n = 0;
    for k in 0..=50 {
        let f = k as f64 / 50.0;
        let (lat, lon) = scene
            .frame
            .en_to_latlon(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]));
        if let Some(h) = scene.terrain.height(lat, lon) {
            sum += h;
            n += 1;
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// The strips of the scenario's flight plan, in flying order.
pub fn plan(scenario: &Scenario, scene: &Scene) -> Result<Vec<PlannedStrip>, SimError> {
    let f = &scenario.flight;
    let to_ellipsoid = |h: f64, a: [f64; 2], b: [f64; 2], field: &str| -> Result<f64, SimError> {
        match f.height_reference {
            HeightReference::Ellipsoid => Ok(h),
            HeightReference::Ground => mean_ground(scene, a, b)
                .map(|g| g + h)
                .ok_or_else(|| SimError::scenario(field, "the strip lies entirely outside the terrain")),
        }
    };
    let mut out = Vec::new();
    if !f.strips.is_empty() {
        for (i, s) in f.strips.iter().enumerate() {
            let h = to_ellipsoid(
                s.height.unwrap_or(f.height),
                s.start,
                s.end,
                &format!("flight.strips[{i}]"),
            )?;
            out.push(PlannedStrip {
                id: (i + 1) as u16,
                start: s.start,
                end: s.end,
                height: h,
                cross: false,
            });
        }
        return Ok(out);
    }
    let a = &f.area;
    let half_fov = (0.5 * scenario.scanner.fov).to_radians();
    let agl = match f.height_reference {
        HeightReference::Ground => f.height,
        HeightReference::Ellipsoid => {
            let (lat, lon) = scene.frame.en_to_latlon(a.centre[0], a.centre[1]);
            f.height - scene.terrain.height(lat, lon).unwrap_or(0.0)
        }
    };
    let swath = 2.0 * agl.max(1.0) * half_fov.tan();
    let spacing = if a.line_spacing > 0.0 {
        a.line_spacing
    } else {
        swath * (1.0 - a.side_overlap)
    };
    let n = if a.width > 0.0 {
        (a.width / spacing).ceil() as usize + 1
    } else {
        1
    };
    if n > 500 {
        return Err(SimError::scenario(
            "flight.area",
            format!("{n} strips: too many (spacing {spacing:.1} m)"),
        ));
    }
    let dir = a.direction.to_radians();
    let along = [dir.sin(), dir.cos()];
    let across = [dir.cos(), -dir.sin()];
    let mut heights = vec![f.height];
    heights.extend(f.altitudes.iter().copied());
    let mut id = 1u16;
    for h_nominal in heights {
        for i in 0..n {
            let off = (i as f64 - 0.5 * (n as f64 - 1.0)) * spacing;
            let c = [a.centre[0] + across[0] * off, a.centre[1] + across[1] * off];
            let half = 0.5 * a.length;
            let mut s = [c[0] - along[0] * half, c[1] - along[1] * half];
            let mut e = [c[0] + along[0] * half, c[1] + along[1] * half];
            if a.alternate && i % 2 == 1 {
                core::mem::swap(&mut s, &mut e);
            }
            let h = to_ellipsoid(h_nominal, s, e, "flight.area")?;
            out.push(PlannedStrip {
                id,
                start: s,
                end: e,
                height: h,
                cross: false,
            });
            id += 1;
        }
    }
    for k in 0..a.cross_strips {
        let off = (k as f64 - 0.5 * (a.cross_strips as f64 - 1.0)) * spacing;
        let c = [a.centre[0] + along[0] * off, a.centre[1] + along[1] * off];
        let half = 0.5 * a.width.max(a.length * 0.5) + 0.5 * swath * 0.5;
        let mut s = [c[0] - across[0] * half, c[1] - across[1] * half];
        let mut e = [c[0] + across[0] * half, c[1] + across[1] * half];
        if k % 2 == 1 {
            core::mem::swap(&mut s, &mut e);
        }
        let h = to_ellipsoid(a.cross_height.unwrap_or(f.height), s, e, "flight.area.cross_height")?;
        out.push(PlannedStrip {
            id,
            start: s,
            end: e,
            height: h,
            cross: true,
        });
        id += 1;
    }
    Ok(out)
}

/// A piece of the nominal path, parametrised by arc length.
enum Piece {
    Line {
        p0: [f64; 2],
        p1: [f64; 2],
        h0: f64,
        h1: f64,
    },
    Turn(Box<Turn>),
}

/// A cubic Hermite turn with an arc-length table.
struct Turn {
    p0: [f64; 2],
    t0: [f64; 2],
    p1: [f64; 2],
    t1: [f64; 2],
    h0: f64,
    h1: f64,
    /// Cumulative length at `u = k / (len − 1)`.
    table: Vec<f64>,
}

impl Turn {
    fn point(&self, u: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let (u2, u3) = (u * u, u * u * u);
        let (h00, h10, h01, h11) = (
            2.0 * u3 - 3.0 * u2 + 1.0,
            u3 - 2.0 * u2 + u,
            -2.0 * u3 + 3.0 * u2,
            u3 - u2,
        );
        let (d00, d10, d01, d11) = (
            6.0 * u2 - 6.0 * u,
            3.0 * u2 - 4.0 * u + 1.0,
            -6.0 * u2 + 6.0 * u,
            3.0 * u2 - 2.0 * u,
        );
        let (s00, s10, s01, s11) = (12.0 * u - 6.0, 6.0 * u - 4.0, -12.0 * u + 6.0, 6.0 * u - 2.0);
        let mut p = [0.0; 2];
        let mut d = [0.0; 2];
        let mut dd = [0.0; 2];
        for k in 0..2 {
            p[k] = h00 * self.p0[k] + h10 * self.t0[k] + h01 * self.p1[k] + h11 * self.t1[k];
            d[k] = d00 * self.p0[k] + d10 * self.t0[k] + d01 * self.p1[k] + d11 * self.t1[k];
            dd[k] = s00 * self.p0[k] + s10 * self.t0[k] + s01 * self.p1[k] + s11 * self.t1[k];
        }
        (p, d, dd)
    }
    fn new(p0: [f64; 2], dir0: [f64; 2], p1: [f64; 2], dir1: [f64; 2], h0: f64, h1: f64, scale: f64) -> Self {
        let mut t = Self {
            p0,
            t0: [dir0[0] * scale, dir0[1] * scale],
            p1,
            t1: [dir1[0] * scale, dir1[1] * scale],
            h0,
            h1,
            table: Vec::new(),
        };
        let n = 2001;
        let mut acc = 0.0;
        let mut prev = t.point(0.0).0;
        t.table.push(0.0);
        for k in 1..n {
            let p = t.point(k as f64 / (n - 1) as f64).0;
            acc += (p[0] - prev[0]).hypot(p[1] - prev[1]);
            t.table.push(acc);
            prev = p;
        }
        t
    }
    fn length(&self) -> f64 {
        *self.table.last().unwrap_or(&0.0)
    }
    fn u_at(&self, s: f64) -> f64 {
        let i = self.table.partition_point(|x| *x < s).clamp(1, self.table.len() - 1);
        let (a, b) = (self.table[i - 1], self.table[i]);
        let f = if b > a { (s - a) / (b - a) } else { 0.0 };
        ((i - 1) as f64 + f) / (self.table.len() - 1) as f64
    }
}

/// Nominal state at an arc length: position, height, track azimuth, curvature, climb dh/ds.
struct Nominal {
    e: f64,
    n: f64,
    h: f64,
    track: f64,
    curvature: f64,
    climb: f64,
}

impl Piece {
    fn length(&self) -> f64 {
        match self {
            Piece::Line { p0, p1, .. } => (p1[0] - p0[0]).hypot(p1[1] - p0[1]),
            Piece::Turn(t) => t.length(),
        }
    }
    fn at(&self, s: f64) -> Nominal {
        match self {
            Piece::Line { p0, p1, h0, h1 } => {
                let l = self.length();
                let f = if l > 0.0 { s / l } else { 0.0 };
                Nominal {
                    e: p0[0] + f * (p1[0] - p0[0]),
                    n: p0[1] + f * (p1[1] - p0[1]),
                    h: h0 + f * (h1 - h0),
                    track: (p1[0] - p0[0]).atan2(p1[1] - p0[1]),
                    curvature: 0.0,
                    climb: if l > 0.0 { (h1 - h0) / l } else { 0.0 },
                }
            }
            Piece::Turn(t) => {
                let u = t.u_at(s);
                let (p, d, dd) = t.point(u);
                let speed = d[0].hypot(d[1]).max(1e-9);
                let blend = u * u * (3.0 - 2.0 * u);
                let dblend = 6.0 * u * (1.0 - u);
                Nominal {
                    e: p[0],
                    n: p[1],
                    h: t.h0 + blend * (t.h1 - t.h0),
                    track: d[0].atan2(d[1]),
                    // Signed curvature, positive turning right (clockwise seen from above).
                    curvature: (dd[0] * d[1] - dd[1] * d[0]) / (speed * speed * speed),
                    // dh/ds = (dh/du) / (ds/du).
                    climb: dblend * (t.h1 - t.h0) / speed,
                }
            }
        }
    }
}

/// Smooth Gauss–Markov turbulence at step `dt` with stationary σ `sigma`: white noise through
/// three cascaded first-order low-pass filters of time constant `tau` (third order: the process and
/// its first two derivatives are continuous, so interpolating it between 200 Hz epochs errs by
/// micrometres, as real aircraft motion does). The gain is set from the cascade's impulse response,
/// `σ² = g² Σ hₖ²`, and the state is warmed up for 10 τ so that it starts stationary.
struct Turbulence {
    a: f64,
    gain: f64,
    s: [f64; 3],
}

impl Turbulence {
    fn new(sigma: f64, tau: f64, dt: f64, rng: &mut impl Rng) -> Self {
        let a = (-dt / tau).exp();
        let mut t = Self {
            a,
            gain: 0.0,
            s: [0.0; 3],
        };
        if sigma == 0.0 {
            return t;
        }
        // Impulse response of the cascade, summed in squares until it has decayed (40 τ).
        let steps = ((40.0 * tau / dt).ceil() as usize).clamp(100, 5_000_000);
        let mut h = [1.0, 0.0, 0.0];
        let mut sum = 0.0;
        for _ in 0..steps {
            h[1] = a * h[1] + (1.0 - a) * h[0];
            h[2] = a * h[2] + (1.0 - a) * h[1];
            sum += h[2] * h[2];
            h[0] *= a;
        }
        t.gain = sigma / sum.sqrt();
        let warm = ((10.0 * tau / dt).ceil() as usize).min(1_000_000);
        for _ in 0..warm {
            t.next(rng);
        }
        t
    }
    fn next(&mut self, rng: &mut impl Rng) -> f64 {
        if self.gain == 0.0 {
            return 0.0;
        }
        let w: f64 = rng.sample(StandardNormal);
        let a = self.a;
        self.s[0] = a * self.s[0] + w;
        self.s[1] = a * self.s[1] + (1.0 - a) * self.s[0];
        self.s[2] = a * self.s[2] + (1.0 - a) * self.s[1];
        self.s[2] * self.gain
    }
}

/// The true trajectory and the strips' timing.
pub struct TruthFlight {
    /// The truth at `navigation.truth_rate` (IMU positions, true attitude).
    pub trajectory: Trajectory,
    /// When each strip is flown.
    pub strips: Vec<StripTiming>,
}

/// Flies the plan: the truth trajectory from `scenario.start_time` with the dynamics of `[dynamics]`.
pub fn fly(
    scenario: &Scenario,
    scene: &Scene,
    strips: &[PlannedStrip],
    rng: &mut impl Rng,
) -> Result<TruthFlight, SimError> {
    let f = &scenario.flight;
    let v = f.speed;
    if strips.is_empty() {
        return Err(SimError::scenario("flight", "the plan has no strip"));
    }
    // Pieces: run-in, strip, (turn, run-in, strip)*, run-out.
    let mut pieces: Vec<Piece> = Vec::new();
    let mut strip_pieces = Vec::new();
    let run_in = f.run_in.max(2.0 * v); // at least 2 s of straight flight around each strip
    for (k, s) in strips.iter().enumerate() {
        let d = s.direction();
        let a = [s.start[0] - d[0] * run_in, s.start[1] - d[1] * run_in];
        if k > 0 {
            let prev = &strips[k - 1];
            let pd = prev.direction();
            let pe = [prev.end[0] + pd[0] * run_in, prev.end[1] + pd[1] * run_in];
            let gap = (a[0] - pe[0]).hypot(a[1] - pe[1]);
            let scale = gap.max(600.0) * 1.2;
            pieces.push(Piece::Turn(Box::new(Turn::new(
                pe,
                pd,
                a,
                d,
                prev.height,
                s.height,
                scale,
            ))));
        }
        pieces.push(Piece::Line {
            p0: a,
            p1: s.start,
            h0: s.height,
            h1: s.height,
        });
        strip_pieces.push(pieces.len());
        pieces.push(Piece::Line {
            p0: s.start,
            p1: s.end,
            h0: s.height,
            h1: s.height,
        });
        let e = [s.end[0] + d[0] * run_in, s.end[1] + d[1] * run_in];
        pieces.push(Piece::Line {
            p0: s.end,
            p1: e,
            h0: s.height,
            h1: s.height,
        });
    }
    let starts: Vec<f64> = pieces
        .iter()
        .scan(0.0, |acc, p| {
            let s = *acc;
            *acc += p.length();
            Some(s)
        })
        .collect();
    let total = starts.last().copied().unwrap_or(0.0) + pieces.last().map_or(0.0, |p| p.length());
    let rate = scenario.navigation.truth_rate;
    let dt = 1.0 / rate;
    let n_samples = (total / v * rate).floor() as usize + 1;
    if n_samples > 50_000_000 {
        return Err(SimError::scenario(
            "flight",
            format!("{:.0} s of flight at {rate} Hz: too long a truth trajectory", total / v),
        ));
    }
    let dy = &scenario.dynamics;
    let t0 = scenario.start_time;
    let mut roll_t = Turbulence::new(dy.roll_sigma.to_radians(), dy.attitude_tau, dt, rng);
    let mut pitch_t = Turbulence::new(dy.pitch_sigma.to_radians(), dy.attitude_tau, dt, rng);
    let mut head_t = Turbulence::new(dy.heading_sigma.to_radians(), dy.attitude_tau, dt, rng);
    let mut alt_t = Turbulence::new(dy.altitude_sigma, dy.altitude_tau, dt, rng);
    let mut lat_t = Turbulence::new(dy.lateral_sigma, dy.lateral_tau, dt, rng);
    let wind_from = dy.wind_from.to_radians();
    // The wind blows towards wind_from + 180°.
    let wind = [-dy.wind_speed * wind_from.sin(), -dy.wind_speed * wind_from.cos()];
    let mut samples = Vec::with_capacity(n_samples);
    let mut piece = 0;
    for k in 0..n_samples {
        let s = (k as f64 * dt * v).min(total);
        while piece + 1 < pieces.len() && s >= starts[piece + 1] {
            piece += 1;
        }
        let nom = pieces[piece].at(s - starts[piece]);
        let lateral = lat_t.next(rng);
        let (st, ct) = nom.track.sin_cos();
        // Cross-track to the right of the track: (cos χ, −sin χ).
        let e = nom.e + lateral * ct;
        let n = nom.n - lateral * st;
        let (lat, lon) = scene.frame.en_to_latlon(e, n);
        let ground = [v * st, v * ct];
        let air = [ground[0] - wind[0], ground[1] - wind[1]];
        let heading = air[0].atan2(air[1]) + head_t.next(rng);
        let bank = (v * v * nom.curvature / 9.80665).atan();
        samples.push(TrajectorySample {
            time: t0 + k as f64 * dt,
            lat,
            lon,
            height: nom.h + alt_t.next(rng),
            roll: bank + roll_t.next(rng),
            pitch: dy.pitch_trim.to_radians() + nom.climb.atan() + pitch_t.next(rng),
            heading: alscal_model::geodesy::wrap_pi(heading),
        });
    }
    let strips_timed = strips
        .iter()
        .zip(&strip_pieces)
        .map(|(s, &pi)| StripTiming {
            strip: s.clone(),
            start_time: t0 + starts[pi] / v,
            end_time: t0 + (starts[pi] + pieces[pi].length()) / v,
        })
        .collect();
    Ok(TruthFlight {
        trajectory: Trajectory::new(samples)?,
        strips: strips_timed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{StripSpec, TerrainKind};
    use crate::scene::LocalFrame;
    use crate::terrain::Terrain;
    use alscal_dem::generate::{generate, TerrainSpec};
    use rand::SeedableRng;

    fn flat_scene(height: f64) -> Scene {
        let dem = generate(&TerrainSpec::Flat { height }, 45.0, 7.0, [6000.0, 6000.0], 20.0).unwrap();
        Scene::new(
            LocalFrame::new(45f64.to_radians(), 7f64.to_radians()),
            Terrain::new(dem).unwrap(),
            &[],
        )
        .unwrap()
    }

    fn calm() -> Scenario {
        let mut s = Scenario::default();
        s.terrain.kind = TerrainKind::Flat;
        let d = &mut s.dynamics;
        d.roll_sigma = 0.0;
        d.pitch_sigma = 0.0;
        d.heading_sigma = 0.0;
        d.altitude_sigma = 0.0;
        d.lateral_sigma = 0.0;
        s
    }

    #[test]
    fn area_plan_follows_overlap_alternates_and_adds_the_cross_strip() {
        let scene = flat_scene(100.0);
        let s = Scenario::default();
        let strips = plan(&s, &scene).unwrap();
        // Swath at 300 m with 60°: 346.4 m; 50 % overlap: 173.2 m spacing; 550 m → ⌈3.18⌉ + 1 = 5
        // strips, flown again at 1400 m (the extra altitude) on the same lines.
        let parallel: Vec<_> = strips.iter().filter(|s| !s.cross).collect();
        assert_eq!(parallel.len(), 10);
        let spacing = parallel[1].start[0] - parallel[0].start[0];
        assert!(
            (spacing - 2.0 * 300.0 * 30f64.to_radians().tan() * 0.5).abs() < 1e-9,
            "{spacing}"
        );
        for (i, p) in parallel.iter().enumerate() {
            assert!((p.length() - 900.0).abs() < 1e-9);
            assert_eq!(p.direction()[1].signum(), if i % 5 % 2 == 0 { 1.0 } else { -1.0 });
            // Above ground: the flat terrain is at 100 m.
            let agl = if i < 5 { 300.0 } else { 1400.0 };
            assert!((p.height - 100.0 - agl).abs() < 1e-9);
        }
        // Two cross strips, one each way, at 900 m above ground.
        let cross: Vec<_> = strips.iter().filter(|s| s.cross).collect();
        assert_eq!(cross.len(), 2);
        assert!(cross[0].direction()[0] > 0.999 && cross[1].direction()[0] < -0.999);
        assert!(cross.iter().all(|c| (c.height - 1000.0).abs() < 1e-9));
        let ids: Vec<u16> = strips.iter().map(|s| s.id).collect();
        assert_eq!(ids, (1..=12).collect::<Vec<u16>>());
    }

    #[test]
    fn explicit_strips_over_the_ellipsoid_and_extra_altitudes() {
        let scene = flat_scene(100.0);
        let mut s = Scenario::default();
        s.flight.height_reference = HeightReference::Ellipsoid;
        s.flight.strips = vec![
            StripSpec {
                start: [0.0, 0.0],
                end: [500.0, 0.0],
                height: Some(1200.0),
            },
            StripSpec {
                start: [500.0, 200.0],
                end: [0.0, 200.0],
                height: None,
            },
        ];
        let strips = plan(&s, &scene).unwrap();
        assert_eq!(strips.len(), 2);
        assert_eq!(strips[0].height, 1200.0);
        assert_eq!(strips[1].height, 300.0);
        let mut s = Scenario::default();
        s.flight.altitudes = vec![900.0];
        s.flight.area.cross_strips = 0;
        let strips = plan(&s, &scene).unwrap();
        assert_eq!(strips.len(), 10);
        assert!((strips[5].height - 1000.0).abs() < 1e-9);
    }

    #[test]
    fn calm_flight_crabs_into_the_wind_at_constant_speed_and_times_the_strips() {
        let scene = flat_scene(0.0);
        let mut s = calm();
        s.dynamics.wind_speed = 10.0;
        s.dynamics.wind_from = 270.0; // from the west, the strips fly north and south
        s.dynamics.pitch_trim = 0.0;
        let strips = plan(&s, &scene).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let f = fly(&s, &scene, &strips, &mut rng).unwrap();
        assert_eq!(f.strips.len(), strips.len());
        for t in &f.strips {
            // Each strip takes length / speed, and scanning happens only within it.
            assert!((t.end_time - t.start_time - t.strip.length() / 60.0).abs() < 1e-9);
            let mid = 0.5 * (t.start_time + t.end_time);
            let a = RollPitchYaw::from_matrix(&f.trajectory.interpolate(mid).unwrap().attitude.m);
            if !t.strip.cross {
                // Crab: the nose points into the wind by asin(w / v_air), with v_air = √(v² + w²)
                // here: heading atan2(−w, ±v) for a northbound / southbound ground track.
                let north = t.strip.direction()[1] > 0.0;
                let expected = if north {
                    (-10.0f64).atan2(60.0)
                } else {
                    (-10.0f64).atan2(-60.0)
                };
                assert!(
                    alscal_model::geodesy::wrap_pi(a.yaw - expected).abs() < 1e-3,
                    "{} {}",
                    a.yaw,
                    expected
                );
                assert!(a.roll.abs() < 1e-9 && a.pitch.abs() < 1e-9);
            }
        }
        // Constant ground speed along the whole flight, turns included (consecutive epochs).
        let sm = f.trajectory.samples();
        let frame = scene.frame;
        let en = |i: usize| frame.latlon_to_en(sm[i].lat, sm[i].lon);
        for i in (1..sm.len()).step_by(97) {
            let (a, b) = (en(i - 1), en(i));
            let v = (b.0 - a.0).hypot(b.1 - a.1) / (sm[i].time - sm[i - 1].time);
            assert!((v - 60.0).abs() < 0.6, "speed {v} at {}", sm[i].time);
        }
        // Turns bank: somewhere between strips the roll exceeds 10°.
        assert!(sm.iter().any(|s| s.roll.abs() > 10f64.to_radians()));
    }

    #[test]
    fn turbulence_has_the_asked_sigma() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut t = Turbulence::new(0.5, 2.0, 1e-3, &mut rng);
        // 2000 time constants: the sample σ is within a few % of 0.5.
        let n = 4_000_000;
        let var = (0..n).map(|_| t.next(&mut rng).powi(2)).sum::<f64>() / n as f64;
        assert!((var.sqrt() - 0.5).abs() < 0.04, "{}", var.sqrt());
    }
}
