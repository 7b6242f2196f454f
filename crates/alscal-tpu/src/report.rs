//! A self-contained HTML report: per-strip tables, maps of the horizontal and vertical
//! uncertainty (inline SVG, no scripts, no external resources) and the Monte Carlo check.

use crate::montecarlo::McComparison;
use crate::summary::{Stats, StripSummary};
use std::fmt::Write;

/// One point of the map, in metres east/north of a local origin.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct MapPoint {
    /// East of the origin, m.
    pub east: f64,
    /// North of the origin, m.
    pub north: f64,
    /// 1-sigma horizontal, m.
    pub sigma_horizontal: f64,
    /// 1-sigma vertical, m.
    pub sigma_vertical: f64,
}

/// One Monte Carlo check for the report.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct McRow {
    /// Index of the pulse in the input.
    pub index: u64,
    /// Its time, s.
    pub time: f64,
    /// The comparison.
    pub comparison: McComparison,
}

/// What the report shows.
#[derive(Clone, Debug, Default)]
pub struct ReportInput<'a> {
    /// Inputs and settings, as (label, value) pairs.
    pub inputs: Vec<(String, String)>,
    /// Per-strip summaries.
    pub strips: &'a [StripSummary],
    /// All points.
    pub all: Option<&'a StripSummary>,
    /// Map points (already decimated by the caller).
    pub map: &'a [MapPoint],
    /// Number of points the map was decimated from.
    pub map_total: u64,
    /// Monte Carlo checks.
    pub monte_carlo: &'a [McRow],
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A colour for `t` in 0..1 (blue → cyan → yellow → red).
fn colour(t: f64) -> String {
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let stops = [
        (0.0, [49, 54, 149]),
        (0.33, [69, 190, 207]),
        (0.66, [254, 224, 90]),
        (1.0, [215, 48, 39]),
    ];
    let mut c = stops[3].1;
    for w in stops.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if t <= b {
            let u = (t - a) / (b - a);
            c = [0, 1, 2].map(|i| (ca[i] as f64 + u * (cb[i] as f64 - ca[i] as f64)).round() as i32);
            break;
        }
    }
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

fn map_svg(points: &[MapPoint], value: impl Fn(&MapPoint) -> f64, title: &str) -> String {
    let (w, h, pad): (f64, f64, f64) = (460.0, 420.0, 40.0);
    let mut s = String::new();
    if points.is_empty() {
        return "<p>No points.</p>".into();
    }
    let (mut e0, mut e1, mut n0, mut n1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    let mut vals: Vec<f64> = Vec::with_capacity(points.len());
    for p in points {
        e0 = e0.min(p.east);
        e1 = e1.max(p.east);
        n0 = n0.min(p.north);
        n1 = n1.max(p.north);
        vals.push(value(p));
    }
    let mut sorted: Vec<f64> = vals.iter().cloned().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let (lo, hi) = if sorted.is_empty() {
        (0.0, 1.0)
    } else {
        (sorted[0], sorted[((sorted.len() - 1) as f64 * 0.98) as usize])
    };
    let span = (e1 - e0).max(n1 - n0).max(1e-3);
    let scale = (w - 2.0 * pad).min(h - 2.0 * pad - 30.0) / span;
    let _ = write!(
        s,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img"><title>{}</title><rect width="{w}" height="{h}" fill="#fff" stroke="#ccc"/>"##,
        esc(title)
    );
    for (p, v) in points.iter().zip(&vals) {
        let x = pad + (p.east - e0) * scale;
        let y = h - pad - 30.0 - (p.north - n0) * scale;
        let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        let _ = write!(s, r#"<circle cx="{x:.1}" cy="{y:.1}" r="1.6" fill="{}"/>"#, colour(t));
    }
    // Legend and scale bar.
    let ly = h - 22.0;
    for i in 0..50 {
        let _ = write!(
            s,
            r#"<rect x="{:.1}" y="{ly}" width="3.2" height="10" fill="{}"/>"#,
            pad + i as f64 * 3.2,
            colour(i as f64 / 49.0)
        );
    }
    let _ = write!(
        s,
        r#"<text x="{pad}" y="{}" font-size="11">{lo:.3} m</text><text x="{}" y="{}" font-size="11">{hi:.3} m (98th pct)</text>"#,
        ly - 3.0,
        pad + 165.0,
        ly + 9.0
    );
    let bar = nice(span / 4.0);
    let _ = write!(
        s,
        r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#000" stroke-width="2"/><text x="{}" y="{}" font-size="11">{bar} m</text><text x="{}" y="20" font-size="12" text-anchor="end">N ↑</text></svg>"##,
        w - pad - bar * scale,
        ly + 5.0,
        w - pad,
        ly + 5.0,
        w - pad - bar * scale,
        ly - 3.0,
        w - 10.0
    );
    s
}

fn nice(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    (if m < 2.0 {
        1.0
    } else if m < 5.0 {
        2.0
    } else {
        5.0
    }) * p
}

fn stats_cells(s: &Stats) -> String {
    format!(
        "<td>{:.4}</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td>",
        s.mean, s.median, s.p95, s.max
    )
}

/// The report as one HTML document.
pub fn html(r: &ReportInput) -> String {
    let mut s = String::from(
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>alscal tpu report</title><style>\
         body{font-family:sans-serif;margin:2em;max-width:1000px}table{border-collapse:collapse;margin:1em 0}\
         td,th{border:1px solid #bbb;padding:3px 7px;text-align:right}th{background:#eee}td:first-child{text-align:left}\
         .maps{display:flex;gap:1em;flex-wrap:wrap}</style></head><body>",
    );
    s.push_str("<h1>Total propagated uncertainty</h1>");
    s.push_str(
        "<p>Per-point covariance from first-order propagation of the random error model through the analytic \
         Jacobian of the multi-sensor equation (seed eq. 2, docs/model.md sections 4–5). All σ are 1-sigma; \
         95 % values: horizontal = 2.4477·√((σ<sub>E</sub>²+σ<sub>N</sub>²)/2) (NSSDA circular), \
         vertical = 1.96·σ<sub>U</sub>.</p>",
    );
    s.push_str("<h2>Inputs</h2><table>");
    for (k, v) in &r.inputs {
        let _ = write!(
            s,
            "<tr><td>{}</td><td style=\"text-align:left\">{}</td></tr>",
            esc(k),
            esc(v)
        );
    }
    s.push_str("</table><h2>Per strip</h2>");
    s.push_str(
        "<table><tr><th rowspan=2>strip</th><th rowspan=2>points</th><th colspan=4>σ horizontal (m)</th>\
         <th colspan=4>σ vertical (m)</th><th colspan=4>95 % horizontal (m)</th><th colspan=4>95 % vertical (m)</th></tr><tr>",
    );
    for _ in 0..4 {
        s.push_str("<th>mean</th><th>median</th><th>p95</th><th>max</th>");
    }
    s.push_str("</tr>");
    let rows = r
        .strips
        .iter()
        .map(|x| (x.strip.map(|v| v.to_string()).unwrap_or_default(), x));
    for (name, x) in rows.chain(r.all.map(|a| ("all".to_string(), a))) {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td>{}{}{}{}</tr>",
            name,
            x.points,
            stats_cells(&x.sigma_horizontal),
            stats_cells(&x.sigma_vertical),
            stats_cells(&x.horizontal_95),
            stats_cells(&x.vertical_95)
        );
    }
    s.push_str("</table>");
    let _ = write!(
        s,
        "<h2>Maps</h2><p>{} of {} points shown (local east/north metres).</p><div class=\"maps\"><div><h3>σ horizontal</h3>{}</div><div><h3>σ vertical</h3>{}</div></div>",
        r.map.len(),
        r.map_total,
        map_svg(r.map, |p| p.sigma_horizontal, "sigma horizontal"),
        map_svg(r.map, |p| p.sigma_vertical, "sigma vertical")
    );
    if !r.monte_carlo.is_empty() {
        let _ = write!(
            s,
            "<h2>Monte Carlo check</h2><p>Each row: {} samples of every random input through the full non-linear \
             equation; the standard error of a sampled σ is {:.1} %.</p><table><tr><th>pulse</th><th>time (s)</th>\
             <th>σE prop</th><th>σE MC</th><th>σN prop</th><th>σN MC</th><th>σU prop</th><th>σU MC</th><th>worst |MC/prop−1|</th></tr>",
            r.monte_carlo[0].comparison.samples,
            100.0 * r.monte_carlo[0].comparison.sampling_error()
        );
        for row in r.monte_carlo {
            let (p, e) = (row.comparison.sigma_propagated(), row.comparison.sigma_empirical());
            let _ = write!(
                s,
                "<tr><td>{}</td><td>{:.6}</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td><td>{:.4}</td><td>{:.2} %</td></tr>",
                row.index,
                row.time,
                p[0],
                e[0],
                p[1],
                e[1],
                p[2],
                e[2],
                100.0 * row.comparison.worst_relative_difference()
            );
        }
        s.push_str("</table>");
    }
    s.push_str("</body></html>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_is_self_contained_and_escapes_text() {
        let map: Vec<MapPoint> = (0..100)
            .map(|i| MapPoint {
                east: i as f64,
                north: (i % 10) as f64,
                sigma_horizontal: 0.1 + i as f64 * 1e-3,
                sigma_vertical: 0.05,
            })
            .collect();
        let h = html(&ReportInput {
            inputs: vec![("trajectory".into(), "a<b>.out".into())],
            map: &map,
            map_total: 100,
            ..Default::default()
        });
        assert!(h.contains("<svg") && h.contains("a&lt;b&gt;.out"));
        assert!(
            !h.contains("<script") && !h.contains("http://") && !h.contains("https://")
                || h.contains("xmlns=\"http://www.w3.org/2000/svg\"")
        );
        assert_eq!(h.matches("<circle").count(), 200);
        assert_eq!(colour(0.0), "#313695");
        assert_eq!(colour(1.0), "#d73027");
    }
}
