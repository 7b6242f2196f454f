//! `calibration.json` and the self-contained HTML report (inline SVG, no scripts, no network).

use crate::result::{Calibration, TimeVaryingResult};
use crate::stats::{Discrepancies, MapPoint};
use serde::Serialize;
use std::fmt::Write;

/// The document written as `calibration.json`.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationDocument<'a> {
    /// What wrote it.
    pub tool: &'static str,
    /// The `--params` given.
    pub params: String,
    /// The slow navigation errors' model the standard deviations account for, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub navigation_noise: Option<alscal_formats::navnoise::NavigationNoise>,
    /// The adjustment's results (estimates, σ, correlation, σ0, iterations, counts, outliers).
    #[serde(flatten)]
    pub calibration: &'a Calibration,
    /// Discrepancies with the input system.
    pub before: &'a Discrepancies,
    /// Discrepancies with the calibrated system.
    pub after: &'a Discrepancies,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// A histogram of `v` (clipped to ±`limit`) as an SVG.
pub fn histogram_svg(title: &str, v: &[f64], limit: f64, colour: &str) -> String {
    let (w, h, bins) = (420.0, 220.0, 60usize);
    let mut counts = vec![0usize; bins];
    for x in v.iter().filter(|x| x.is_finite()) {
        let b = (((x / limit) + 1.0) * 0.5 * bins as f64)
            .floor()
            .clamp(0.0, bins as f64 - 1.0) as usize;
        counts[b] += 1;
    }
    let max = counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    let mut s = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' viewBox='0 0 {w} {h}'>\
         <text x='10' y='16' font-size='13'>{}</text>",
        esc(title)
    );
    let (x0, y0, pw, ph) = (40.0, 30.0, w - 60.0, h - 60.0);
    for (i, c) in counts.iter().enumerate() {
        let bh = ph * *c as f64 / max;
        let bw = pw / bins as f64;
        let _ = write!(
            s,
            "<rect x='{:.1}' y='{:.1}' width='{:.2}' height='{:.1}' fill='{colour}'/>",
            x0 + i as f64 * bw,
            y0 + ph - bh,
            bw * 0.95,
            bh
        );
    }
    let _ = write!(
        s,
        "<line x1='{x0}' y1='{}' x2='{}' y2='{}' stroke='black'/>\
         <text x='{x0}' y='{}' font-size='11'>{:.3} m</text><text x='{}' y='{}' font-size='11' text-anchor='middle'>0</text>\
         <text x='{}' y='{}' font-size='11' text-anchor='end'>{:.3} m</text></svg>",
        y0 + ph,
        x0 + pw,
        y0 + ph,
        y0 + ph + 16.0,
        -limit,
        x0 + pw / 2.0,
        y0 + ph + 16.0,
        x0 + pw,
        y0 + ph + 16.0,
        limit
    );
    s
}

fn diverging(t: f64) -> String {
    // t in [−1, 1]: blue – white – red.
    let t = t.clamp(-1.0, 1.0);
    let (r, g, b) = if t < 0.0 {
        (255.0 * (1.0 + t), 255.0 * (1.0 + t), 255.0)
    } else {
        (255.0, 255.0 * (1.0 - t), 255.0 * (1.0 - t))
    };
    format!("rgb({:.0},{:.0},{:.0})", r, g, b)
}

/// A map of per-patch height differences, coloured ±`limit`.
pub fn map_svg(title: &str, m: &[MapPoint], limit: f64) -> String {
    let (w, h) = (420.0, 420.0);
    let mut s = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' viewBox='0 0 {w} {h}'>\
         <text x='10' y='16' font-size='13'>{} (colour ±{:.3} m; blue: lower, red: higher)</text>",
        esc(title),
        limit
    );
    if m.is_empty() {
        s.push_str("<text x='20' y='60'>no flat patches</text></svg>");
        return s;
    }
    let (mut e0, mut e1, mut n0, mut n1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in m {
        e0 = e0.min(p.east);
        e1 = e1.max(p.east);
        n0 = n0.min(p.north);
        n1 = n1.max(p.north);
    }
    let span = (e1 - e0).max(n1 - n0).max(1.0);
    let (x0, y0, pw) = (20.0, 30.0, w - 40.0);
    for p in m {
        let x = x0 + (p.east - e0) / span * pw;
        let y = y0 + (n1 - p.north) / span * pw;
        let _ = write!(
            s,
            "<circle cx='{x:.1}' cy='{y:.1}' r='2.5' fill='{}'/>",
            diverging(p.dz / limit)
        );
    }
    s.push_str("</svg>");
    s
}

/// The correlation matrix as a heat map.
pub fn correlation_svg(names: &[String], c: &[Vec<f64>]) -> String {
    let n = names.len();
    let cell = 22.0;
    let left = 260.0;
    let (w, h) = (left + cell * n as f64 + 20.0, 40.0 + cell * n as f64 + 20.0);
    let mut s = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' viewBox='0 0 {w} {h}'>\
         <text x='10' y='16' font-size='13'>Correlation of the estimates (blue −1, white 0, red +1)</text>"
    );
    for i in 0..n {
        let _ = write!(
            s,
            "<text x='{}' y='{}' font-size='11' text-anchor='end'>{}</text>",
            left - 6.0,
            40.0 + cell * (i as f64 + 0.7),
            esc(&names[i])
        );
        for j in 0..n {
            let v = c[i][j];
            let _ = write!(
                s,
                "<rect x='{}' y='{}' width='{cell}' height='{cell}' fill='{}' stroke='#ccc'><title>{} / {}: {:.3}</title></rect>",
                left + cell * j as f64,
                40.0 + cell * i as f64,
                diverging(v),
                esc(&names[i]),
                esc(&names[j]),
                v
            );
        }
    }
    s.push_str("</svg>");
    s
}

/// The HTML report.
pub fn html(doc: &CalibrationDocument) -> String {
    let c = doc.calibration;
    let (b, a) = (doc.before, doc.after);
    let mut s = String::from(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>alscal calibration</title>\
         <style>body{font-family:sans-serif;max-width:1000px;margin:auto}table{border-collapse:collapse}\
         td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}th{background:#eee}td.l{text-align:left}</style></head><body>\
         <h1>Calibration report</h1>",
    );
    let _ = write!(
        s,
        "<p>Parameters: <code>{}</code>. {} observations on {} patches and {} control targets; {} outliers; \
         σ0 = {:.3} (point noise across a plane {:.4} m a priori, {:.4} m a posteriori); {} iterations; {}.</p>",
        esc(&doc.params),
        c.observations,
        c.patches,
        c.control_targets,
        c.outliers,
        c.sigma0,
        c.sigma_point_apriori,
        c.sigma_point,
        c.iterations.len(),
        if c.converged { "converged" } else { "NOT converged" }
    );
    s.push_str("<h2>Estimates</h2><table><tr><th>parameter</th><th>unit</th><th>before</th><th>estimate</th><th>σ</th><th>typical</th></tr>");
    for e in &c.estimates {
        let _ = write!(
            s,
            "<tr><td class='l'>{}</td><td class='l'>{}</td><td>{:.6}</td><td>{:.6}</td><td>{:.6}</td><td>{}</td></tr>",
            esc(&e.name),
            e.unit,
            e.initial,
            e.estimate,
            e.sigma,
            e.typical
        );
    }
    s.push_str("</table>");
    for m in c.design_merges.iter().chain(c.warnings.iter()) {
        let _ = write!(s, "<p>{}</p>", esc(m));
    }
    if let Some(sel) = &c.selection {
        s.push_str("<h3>Parameters left out by the design analysis</h3><ul>");
        for e in &sel.excluded {
            let _ = write!(s, "<li><b>{}</b>: {}</li>", esc(&e.name), esc(&e.reason));
        }
        s.push_str("</ul>");
    }
    s.push_str("<h2>Strip-to-strip discrepancies</h2><table><tr><th></th><th>before</th><th>after</th></tr>");
    let row = |s: &mut String, name: &str, x: f64, y: f64| {
        let _ = write!(s, "<tr><td class='l'>{name}</td><td>{x:.4}</td><td>{y:.4}</td></tr>");
    };
    row(
        &mut s,
        "height difference RMS, flat patches (m)",
        b.height.rms,
        a.height.rms,
    );
    row(
        &mut s,
        "per-patch mean height difference RMS (m)",
        b.height_patch_mean.rms,
        a.height_patch_mean.rms,
    );
    row(
        &mut s,
        "point-to-plane distance RMS, all patches (m)",
        b.normal_distance.rms,
        a.normal_distance.rms,
    );
    row(
        &mut s,
        "strip-pair planimetric shift RMS (m)",
        b.planimetric_rms,
        a.planimetric_rms,
    );
    row(
        &mut s,
        "strip-pair height shift RMS (m)",
        b.pair_height_rms,
        a.pair_height_rms,
    );
    row(&mut s, "within-strip noise level (m)", b.noise_rms, a.noise_rms);
    if b.control_summary.count > 0 {
        row(
            &mut s,
            "control residual RMS (m)",
            b.control_summary.rms,
            a.control_summary.rms,
        );
    }
    s.push_str("</table>");
    let lim_b = (3.0 * b.normal_distance.rms).max(1e-3);
    let lim_a = (4.0 * a.normal_distance.rms).max(1e-3);
    s.push_str("<h2>Residual histograms</h2>");
    s.push_str(&histogram_svg(
        "Point-to-plane distances before",
        &b.sample,
        lim_b,
        "#c44",
    ));
    s.push_str(&histogram_svg(
        "Point-to-plane distances after",
        &a.sample,
        lim_a,
        "#48c",
    ));
    s.push_str("<h2>Strip-difference maps (mean height difference per flat patch)</h2>");
    let mb = (2.0 * b.height_patch_mean.rms).max(1e-3);
    let ma = (3.0 * a.height_patch_mean.rms).max(1e-3);
    s.push_str(&map_svg("Before", &b.map, mb));
    s.push_str(&map_svg("After", &a.map, ma));
    s.push_str("<h2>Correlation</h2>");
    let names: Vec<String> = c.estimates.iter().map(|e| e.name.clone()).collect();
    s.push_str(&correlation_svg(&names, &c.correlation));
    if let Some(tv) = &c.time_varying {
        s.push_str(&time_varying_html(tv));
    }
    s.push_str("</body></html>");
    s
}

/// The per-strip corrections sampled every `step` seconds over each strip (and at its last pulse),
/// as `DIR/trajectory_corrections.csv` (docs/calibration.md): `strip,time` (s), the INS attitude
/// correction `ins_n_deg,ins_e_deg,ins_d_deg` (deg, about north, east, down; `ΔR_NG · D(t)`), the
/// GNSS bias correction `gnss_n_m,gnss_e_m,gnss_d_m` (m, added to `Δ_NED`), and the standard
/// deviation of each (`*_sigma_*`, empty for a kind not estimated).
pub fn corrections_csv(tv: &TimeVaryingResult, step: f64) -> String {
    let mut s = String::from(
        "strip,time,ins_n_deg,ins_e_deg,ins_d_deg,gnss_n_m,gnss_e_m,gnss_d_m,\
         ins_n_sigma_deg,ins_e_sigma_deg,ins_d_sigma_deg,gnss_n_sigma_m,gnss_e_sigma_m,gnss_d_sigma_m\n",
    );
    let num = |x: f64| {
        if x.is_finite() {
            format!("{x:.9}")
        } else {
            String::new()
        }
    };
    for st in &tv.strips {
        for t in sample_times(st.t0, st.t1, step) {
            if let Some((ins, gnss, si, sg)) = tv.correction_at(st.strip, t) {
                let _ = writeln!(
                    s,
                    "{},{:.6},{},{},{},{},{},{},{},{},{},{},{},{}",
                    st.strip,
                    t,
                    num(ins[0]),
                    num(ins[1]),
                    num(ins[2]),
                    num(gnss[0]),
                    num(gnss[1]),
                    num(gnss[2]),
                    num(si[0]),
                    num(si[1]),
                    num(si[2]),
                    num(sg[0]),
                    num(sg[1]),
                    num(sg[2])
                );
            }
        }
    }
    s
}

fn sample_times(t0: f64, t1: f64, step: f64) -> Vec<f64> {
    let n = ((t1 - t0) / step).floor().max(0.0) as usize;
    let mut v: Vec<f64> = (0..=n).map(|i| t0 + i as f64 * step).collect();
    if v.last().is_none_or(|l| (t1 - l).abs() > 1e-9) {
        v.push(t1);
    }
    v
}

/// One strip's curve: its label and `(time, value, σ)` samples.
pub type Series = (String, Vec<(f64, f64, f64)>);

/// A plot of one correction component against time for every strip, with its ±1σ band.
pub fn correction_svg(title: &str, unit: &str, series: &[Series]) -> String {
    let (w, h) = (460.0, 240.0);
    let (x0, y0, pw, ph) = (70.0, 30.0, w - 90.0, h - 70.0);
    let pts = series.iter().flat_map(|(_, v)| v.iter());
    let (mut tmin, mut tmax, mut vmin, mut vmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(t, v, sd) in pts {
        tmin = tmin.min(t);
        tmax = tmax.max(t);
        let sd = if sd.is_finite() { sd } else { 0.0 };
        vmin = vmin.min(v - sd);
        vmax = vmax.max(v + sd);
    }
    let mut s = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{h}' viewBox='0 0 {w} {h}'>\
         <text x='10' y='16' font-size='13'>{}</text>",
        esc(title)
    );
    if tmin > tmax {
        s.push_str("<text x='20' y='60'>no data</text></svg>");
        return s;
    }
    let span_v = (vmax - vmin).max(1e-12);
    let (vmin, vmax) = (vmin - 0.05 * span_v, vmax + 0.05 * span_v);
    let span_t = (tmax - tmin).max(1e-9);
    let px = |t: f64| x0 + (t - tmin) / span_t * pw;
    let py = |v: f64| y0 + (vmax - v) / (vmax - vmin) * ph;
    let colours = ["#c44", "#48c", "#4a4", "#c8c", "#c93", "#399", "#666", "#93c"];
    if vmin < 0.0 && vmax > 0.0 {
        let _ = write!(
            s,
            "<line x1='{x0}' y1='{:.1}' x2='{}' y2='{:.1}' stroke='#aaa' stroke-dasharray='3,3'/>",
            py(0.0),
            x0 + pw,
            py(0.0)
        );
    }
    for (i, (label, v)) in series.iter().enumerate() {
        let c = colours[i % colours.len()];
        let line = |f: &dyn Fn(&(f64, f64, f64)) -> f64| -> String {
            v.iter()
                .map(|p| format!("{:.1},{:.1}", px(p.0), py(f(p))))
                .collect::<Vec<_>>()
                .join(" ")
        };
        if v.iter().all(|p| p.2.is_finite()) {
            let upper = line(&|p| p.1 + p.2);
            let lower: Vec<String> = v
                .iter()
                .rev()
                .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1 - p.2)))
                .collect();
            let _ = write!(
                s,
                "<polygon points='{upper} {}' fill='{c}' fill-opacity='0.2' stroke='none'/>",
                lower.join(" ")
            );
        }
        let _ = write!(
            s,
            "<polyline points='{}' fill='none' stroke='{c}' stroke-width='1.5'><title>{}</title></polyline>",
            line(&|p| p.1),
            esc(label)
        );
        let _ = write!(
            s,
            "<text x='{:.1}' y='{:.1}' font-size='10' fill='{c}'>{}</text>",
            px(v.first().map_or(tmin, |p| p.0)),
            y0 + ph + 28.0 + 0.0 * i as f64,
            esc(label)
        );
    }
    let _ = write!(
        s,
        "<line x1='{x0}' y1='{y0}' x2='{x0}' y2='{}' stroke='black'/>\
         <line x1='{x0}' y1='{}' x2='{}' y2='{}' stroke='black'/>\
         <text x='{}' y='{}' font-size='11' text-anchor='end'>{:.4} {unit}</text>\
         <text x='{}' y='{}' font-size='11' text-anchor='end'>{:.4} {unit}</text>\
         <text x='{x0}' y='{}' font-size='11'>{:.0} s</text>\
         <text x='{}' y='{}' font-size='11' text-anchor='end'>{:.0} s (time)</text></svg>",
        y0 + ph,
        y0 + ph,
        x0 + pw,
        y0 + ph,
        x0 - 4.0,
        y0 + 10.0,
        vmax,
        x0 - 4.0,
        y0 + ph,
        vmin,
        y0 + ph + 14.0,
        tmin,
        x0 + pw,
        y0 + ph + 14.0,
        tmax
    );
    s
}

/// The report's section on the per-strip corrections: the coefficients and a plot of each
/// correction component against time per strip (±1σ bands).
pub fn time_varying_html(tv: &TimeVaryingResult) -> String {
    let mut s = String::from("<h2>Per-strip trajectory corrections (time-varying)</h2><p>");
    for t in &tv.terms {
        let _ = write!(s, "{}: {}. ", esc(&t.kind), t.model.name());
    }
    let _ = write!(
        s,
        "Largest |correlation| of a coefficient with a system estimate: {:.3}. σ bands from the {} covariance.</p><ul>",
        tv.max_abs_correlation_with_system, tv.covariance_source
    );
    for c in &tv.constraints {
        let _ = write!(s, "<li>{}</li>", esc(c));
    }
    s.push_str("</ul>");
    for (ti, term) in tv.terms.iter().enumerate() {
        let unit = if term.kind == "ins_attitude" { "deg" } else { "m" };
        for (axis, an) in ["north", "east", "down"].iter().enumerate() {
            if !tv.model.request.axes[ti][axis] {
                continue;
            }
            let series: Vec<Series> = tv
                .strips
                .iter()
                .map(|st| {
                    let k = tv.model.strip_of(st.strip).expect("strip in model");
                    let pts = sample_times(st.t0, st.t1, ((st.t1 - st.t0) / 60.0).max(1e-3))
                        .into_iter()
                        .map(|t| {
                            let (ins, gnss) = tv.model.correction(k, t);
                            let v = if unit == "deg" { ins[axis] } else { gnss[axis] };
                            let sd = tv.model.correction_sigma(&tv.covariance, k, ti, axis, t);
                            (t, v, sd)
                        })
                        .collect();
                    (format!("strip {}", st.strip), pts)
                })
                .collect();
            s.push_str(&correction_svg(
                &format!("{} correction about/along {an} ({unit}) vs time", term.kind),
                unit,
                &series,
            ));
        }
    }
    s.push_str(
        "<table><tr><th>coefficient</th><th>unit</th><th>estimate</th><th>σ</th><th>max |corr| with system</th></tr>",
    );
    for c in &tv.coefficients {
        let mc = c.correlation_with_system.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let _ = write!(
            s,
            "<tr><td class='l'>{}</td><td class='l'>{}</td><td>{:.6}</td><td>{:.6}</td><td>{:.3}</td></tr>",
            esc(&c.unknown.name),
            esc(&c.unknown.unit),
            c.estimate,
            c.sigma,
            mc
        );
    }
    s.push_str("</table>");
    s
}

/// The trajectory with the per-strip corrections applied, so that the calibrated system (whose
/// `[errors]` hold only the constants) reproduces the corrected points: for a sample at time `τ`,
/// the pulse time `τ − δt` (`time_offset`) picks the nearest strip in time and its correction
/// (held beyond the strip's ends), and `R_NG ← D(t) R_NG`, `t_W ← t_W + R_GW g(t)`. The model's
/// `ΔR_NG D R_NG = ΔR_NG (D R_NG)` is then exact; moving the position by `g` turns the local level
/// by |g|/R ≈ 1.6·10⁻⁸ rad per 10 cm, which is neglected (under 0.02 mm at 1 km range).
pub fn corrected_trajectory(
    samples: &[alscal_model::trajectory::TrajectorySample],
    tv: &TimeVaryingResult,
    time_offset: f64,
) -> Vec<alscal_model::trajectory::TrajectorySample> {
    use alscal_model::frames::{Ecef, Vector};
    use alscal_model::geodesy::{ecef_to_geodetic, geodetic_to_ecef, r_gw, wrap_pi, Geodetic};
    use alscal_model::rotation::RollPitchYaw;
    use nalgebra::Vector3;
    let strips = &tv.strips;
    samples
        .iter()
        .map(|s| {
            let t = s.time - time_offset;
            // Nearest strip in time.
            let k = strips
                .iter()
                .enumerate()
                .map(|(i, st)| {
                    (
                        i,
                        if t < st.t0 {
                            st.t0 - t
                        } else if t > st.t1 {
                            t - st.t1
                        } else {
                            0.0
                        },
                    )
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i);
            let Some(k) = k else { return *s };
            let (ins, gnss) = tv.model.correction(k, t);
            let d = RollPitchYaw::new(ins[0].to_radians(), ins[1].to_radians(), ins[2].to_radians()).matrix();
            let r = d * s.attitude().matrix();
            let a = RollPitchYaw::from_matrix(&r);
            let p = geodetic_to_ecef(&Geodetic::new(s.lat, s.lon, s.height)).v;
            let q = p + r_gw(s.lat, s.lon).m * Vector3::from(gnss);
            let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(q));
            alscal_model::trajectory::TrajectorySample {
                time: s.time,
                lat: g.lat,
                lon: g.lon,
                height: g.height,
                roll: a.roll,
                pitch: a.pitch,
                heading: wrap_pi(a.yaw),
            }
        })
        .collect()
}
