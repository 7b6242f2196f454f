//! `calibration.json` and the self-contained HTML report (inline SVG, no scripts, no network).

use crate::adjust::Calibration;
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
    s.push_str("</body></html>");
    s
}
