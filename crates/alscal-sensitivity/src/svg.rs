//! A small, generic SVG plotting module for self-contained reports (no scripts, no network):
//! line plots, horizontal bar charts, scatter maps with a colour scale, and heat maps.
//!
//! Every function returns one `<svg>` element as a string, sized in pixels, with text escaped.

use std::fmt::Write;

/// Escapes text for SVG/HTML.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// About `n` "nice" tick values covering `[lo, hi]` (steps of 1, 2 or 5 × 10ᵏ).
pub fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let start = (lo / step).ceil() as i64;
    let end = (hi / step).floor() as i64;
    (start..=end).map(|i| i as f64 * step).collect()
}

/// A tick label with as few digits as the step needs.
fn label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// A colour on a perceptually ordered scale (dark blue → green → yellow), `t` in [0, 1].
pub fn sequential(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let c = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    format!("#{:02x}{:02x}{:02x}", c(a.0, b.0), c(a.1, b.1), c(a.2, b.2))
}

/// A diverging colour: blue for −1, white for 0, red for +1.
pub fn diverging(v: f64) -> String {
    let v = if v.is_finite() { v.clamp(-1.0, 1.0) } else { 0.0 };
    let (r, g, b) = if v >= 0.0 {
        (255.0, 255.0 * (1.0 - v), 255.0 * (1.0 - v))
    } else {
        (255.0 * (1.0 + v), 255.0 * (1.0 + v), 255.0)
    };
    format!("#{:02x}{:02x}{:02x}", r as u8, g as u8, b as u8)
}

const PALETTE: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2",
];

/// One line of a line plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Points (x, y), drawn in order.
    pub points: Vec<(f64, f64)>,
}

struct Frame {
    w: f64,
    h: f64,
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
    x: (f64, f64),
    y: (f64, f64),
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        self.left + (x - self.x.0) / (self.x.1 - self.x.0) * (self.w - self.left - self.right)
    }
    fn py(&self, y: f64) -> f64 {
        self.h - self.bottom - (y - self.y.0) / (self.y.1 - self.y.0) * (self.h - self.top - self.bottom)
    }
    fn axes(&self, out: &mut String, title: &str, xl: &str, yl: &str) {
        let _ = write!(
            out,
            r##"<text x="{:.1}" y="14" font-size="13" font-weight="bold">{}</text>"##,
            self.left,
            escape(title)
        );
        let (x0, x1, y0, y1) = (self.left, self.w - self.right, self.top, self.h - self.bottom);
        let _ = write!(
            out,
            r##"<rect x="{x0:.1}" y="{y0:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="#444"/>"##,
            x1 - x0,
            y1 - y0
        );
        for t in ticks(self.x.0, self.x.1, 6) {
            let px = self.px(t);
            let _ = write!(
                out,
                r##"<line x1="{px:.1}" y1="{y1:.1}" x2="{px:.1}" y2="{:.1}" stroke="#444"/><text x="{px:.1}" y="{:.1}" font-size="10" text-anchor="middle">{}</text>"##,
                y1 + 4.0,
                y1 + 15.0,
                label(t)
            );
        }
        for t in ticks(self.y.0, self.y.1, 5) {
            let py = self.py(t);
            let _ = write!(
                out,
                r##"<line x1="{:.1}" y1="{py:.1}" x2="{x0:.1}" y2="{py:.1}" stroke="#444"/><line x1="{x0:.1}" y1="{py:.1}" x2="{x1:.1}" y2="{py:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" font-size="10" text-anchor="end">{}</text>"##,
                x0 - 4.0,
                x0 - 6.0,
                py + 3.0,
                label(t)
            );
        }
        let _ = write!(
            out,
            r##"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle">{}</text><text x="12" y="{:.1}" font-size="11" text-anchor="middle" transform="rotate(-90 12 {:.1})">{}</text>"##,
            0.5 * (x0 + x1),
            self.h - 4.0,
            escape(xl),
            0.5 * (y0 + y1),
            0.5 * (y0 + y1),
            escape(yl)
        );
    }
}

fn range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + hi.abs()) {
        let pad = if hi.abs() > 0.0 { 0.1 * hi.abs() } else { 1.0 };
        return (lo - pad, hi + pad);
    }
    (lo, hi)
}

fn open(w: f64, h: f64) -> String {
    format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}" font-family="sans-serif">"##
    )
}

/// A line plot of several series on shared axes, with a legend.
pub fn line_plot(title: &str, x_label: &str, y_label: &str, series: &[Series], width: f64, height: f64) -> String {
    let (x0, x1) = range_of(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let (mut y0, mut y1) = range_of(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let pad = 0.05 * (y1 - y0);
    y0 -= pad;
    y1 += pad;
    let f = Frame {
        w: width,
        h: height,
        left: 58.0,
        right: 10.0,
        top: 34.0 + 11.0 * (series.len().saturating_sub(1) / 4) as f64,
        bottom: 34.0,
        x: (x0, x1),
        y: (y0, y1),
    };
    let mut out = open(width, height);
    f.axes(&mut out, title, x_label, y_label);
    for (i, s) in series.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let pts: Vec<String> = s
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|p| format!("{:.1},{:.1}", f.px(p.0), f.py(p.1)))
            .collect();
        let _ = write!(
            out,
            r##"<polyline fill="none" stroke="{colour}" stroke-width="1.6" points="{}"/><text x="{:.1}" y="{:.1}" font-size="10" fill="{colour}">{}</text>"##,
            pts.join(" "),
            f.left + 0.25 * (f.w - f.left - f.right) * (i % 4) as f64,
            28.0 + 11.0 * (i / 4) as f64,
            escape(&s.name)
        );
    }
    out.push_str("</svg>");
    out
}

/// A horizontal bar chart on a logarithmic axis (displacements span millimetres to metres).
pub fn bar_chart_log(title: &str, unit: &str, labels: &[String], values: &[f64], width: f64) -> String {
    let bar = 16.0;
    let height = 40.0 + bar * labels.len() as f64 + 24.0;
    let positive: Vec<f64> = values.iter().cloned().filter(|v| *v > 0.0 && v.is_finite()).collect();
    let lo = positive.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = positive.iter().cloned().fold(0.0, f64::max);
    let (l0, l1) = if positive.is_empty() {
        (-3.0, 0.0)
    } else {
        (lo.log10().floor(), hi.log10().ceil().max(lo.log10().floor() + 1.0))
    };
    let left = 230.0;
    let right = 70.0;
    let px = |v: f64| left + (v.log10() - l0) / (l1 - l0) * (width - left - right);
    let mut out = open(width, height);
    let _ = write!(
        out,
        r##"<text x="8" y="16" font-size="13" font-weight="bold">{}</text>"##,
        escape(title)
    );
    let top = 28.0;
    let bottom = top + bar * labels.len() as f64;
    for e in (l0 as i64)..=(l1 as i64) {
        let x = px(10f64.powi(e as i32));
        let _ = write!(
            out,
            r##"<line x1="{x:.1}" y1="{top:.1}" x2="{x:.1}" y2="{bottom:.1}" stroke="#ddd"/><text x="{x:.1}" y="{:.1}" font-size="10" text-anchor="middle">{} {}</text>"##,
            bottom + 14.0,
            label(10f64.powi(e as i32)),
            escape(unit)
        );
    }
    for (i, (l, v)) in labels.iter().zip(values).enumerate() {
        let y = top + bar * i as f64;
        let _ = write!(
            out,
            r##"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{}</text>"##,
            left - 6.0,
            y + bar - 4.0,
            escape(l)
        );
        if *v > 0.0 && v.is_finite() {
            let x1 = px(*v).max(left);
            let _ = write!(
                out,
                r##"<rect x="{left:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="#1f77b4"/><text x="{:.1}" y="{:.1}" font-size="10">{}</text>"##,
                y + 2.0,
                x1 - left,
                bar - 4.0,
                x1 + 4.0,
                y + bar - 4.0,
                label(*v)
            );
        }
    }
    out.push_str("</svg>");
    out
}

/// A map: points at (x, y) coloured by value on the sequential scale, with a colour bar.
/// Axes are equal-scaled (a metre is a metre both ways).
pub fn scatter_map(
    title: &str,
    x_label: &str,
    y_label: &str,
    value_label: &str,
    points: &[(f64, f64, f64)],
    width: f64,
) -> String {
    let (x0, x1) = range_of(points.iter().map(|p| p.0));
    let (y0, y1) = range_of(points.iter().map(|p| p.1));
    let (v0, v1) = range_of(points.iter().map(|p| p.2));
    let plot_w = width - 58.0 - 90.0;
    let scale = plot_w / (x1 - x0);
    let plot_h = ((y1 - y0) * scale).clamp(120.0, 700.0);
    // If the height was clamped, widen the x range to keep the scale equal.
    let (x0, x1, y0, y1) = {
        let sy = plot_h / (y1 - y0);
        let s = scale.min(sy);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (
            cx - 0.5 * plot_w / s,
            cx + 0.5 * plot_w / s,
            cy - 0.5 * plot_h / s,
            cy + 0.5 * plot_h / s,
        )
    };
    let height = plot_h + 22.0 + 34.0;
    let f = Frame {
        w: width,
        h: height,
        left: 58.0,
        right: 90.0,
        top: 22.0,
        bottom: 34.0,
        x: (x0, x1),
        y: (y0, y1),
    };
    let mut out = open(width, height);
    f.axes(&mut out, title, x_label, y_label);
    for p in points {
        let t = (p.2 - v0) / (v1 - v0);
        let _ = write!(
            out,
            r##"<circle cx="{:.1}" cy="{:.1}" r="1.6" fill="{}"/>"##,
            f.px(p.0),
            f.py(p.1),
            sequential(t)
        );
    }
    // Colour bar.
    let bx = width - 80.0;
    for i in 0..50 {
        let t = i as f64 / 49.0;
        let y = f.top + (1.0 - t) * (plot_h - 4.0);
        let _ = write!(
            out,
            r##"<rect x="{bx:.1}" y="{y:.1}" width="14" height="{:.1}" fill="{}"/>"##,
            plot_h / 49.0 + 0.5,
            sequential(t)
        );
    }
    let _ = write!(
        out,
        r##"<text x="{:.1}" y="{:.1}" font-size="10">{}</text><text x="{:.1}" y="{:.1}" font-size="10">{}</text><text x="{:.1}" y="{:.1}" font-size="10">{}</text>"##,
        bx + 17.0,
        f.top + 8.0,
        label(v1),
        bx + 17.0,
        f.top + plot_h,
        label(v0),
        bx - 4.0,
        f.top - 6.0,
        escape(value_label)
    );
    out.push_str("</svg>");
    out
}

/// A heat map of a square matrix with values in [−1, 1] (`None` drawn grey), labelled rows and columns.
pub fn heat_map(title: &str, labels: &[String], values: &[Vec<Option<f64>>], cell: f64) -> String {
    let n = labels.len();
    let left = 250.0;
    let top = 30.0;
    let width = left + cell * n as f64 + 20.0;
    let height = top + cell * n as f64 + 200.0;
    let mut out = open(width, height);
    let _ = write!(
        out,
        r##"<text x="8" y="16" font-size="13" font-weight="bold">{}</text>"##,
        escape(title)
    );
    for (i, row) in values.iter().enumerate().take(n) {
        for (j, v) in row.iter().enumerate().take(n) {
            let (fill, text) = match v {
                Some(v) => (
                    diverging(*v),
                    format!("{}: {} / {} = {v:.3}", "r", labels[i], labels[j]),
                ),
                None => (
                    "#bbbbbb".to_string(),
                    format!("{} / {}: not determined", labels[i], labels[j]),
                ),
            };
            let _ = write!(
                out,
                r##"<rect x="{:.1}" y="{:.1}" width="{cell:.1}" height="{cell:.1}" fill="{fill}" stroke="#fff" stroke-width="0.5"><title>{}</title></rect>"##,
                left + cell * j as f64,
                top + cell * i as f64,
                escape(&text)
            );
        }
        let _ = write!(
            out,
            r##"<text x="{:.1}" y="{:.1}" font-size="10" text-anchor="end">{}</text>"##,
            left - 4.0,
            top + cell * (i as f64 + 0.7),
            escape(&labels[i])
        );
    }
    let by = top + cell * n as f64;
    for (j, l) in labels.iter().enumerate() {
        let x = left + cell * (j as f64 + 0.6);
        let _ = write!(
            out,
            r##"<text x="{x:.1}" y="{:.1}" font-size="10" text-anchor="end" transform="rotate(-60 {x:.1} {:.1})">{}</text>"##,
            by + 6.0,
            by + 6.0,
            escape(l)
        );
    }
    let _ = write!(
        out,
        r##"<text x="8" y="{:.1}" font-size="10">blue −1 · white 0 · red +1 · grey: not determined</text>"##,
        height - 6.0
    );
    out.push_str("</svg>");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_nice_and_cover_the_range() {
        assert_eq!(ticks(0.0, 10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks(-30.0, 30.0, 6);
        assert_eq!(t.first(), Some(&-30.0));
        assert_eq!(t.last(), Some(&30.0));
        assert_eq!(label(0.25), "0.25");
    }

    #[test]
    fn plots_are_single_escaped_svg_elements() {
        let s = line_plot(
            "a < b",
            "x",
            "y",
            &[Series {
                name: "s&t".into(),
                points: vec![(0.0, 1.0), (1.0, 2.0)],
            }],
            300.0,
            200.0,
        );
        assert!(s.starts_with("<svg") && s.ends_with("</svg>"));
        assert!(s.contains("a &lt; b") && s.contains("s&amp;t"));
        assert_eq!(s.matches("<svg").count(), 1);
        let b = bar_chart_log("r", "m", &["a".into(), "b".into()], &[0.01, 2.0], 500.0);
        assert_eq!(b.matches("<rect").count(), 2);
        let h = heat_map(
            "c",
            &["a".into(), "b".into()],
            &[vec![Some(1.0), None], vec![None, Some(-1.0)]],
            20.0,
        );
        assert!(h.contains("#ff0000") && h.contains("#0000ff") && h.contains("#bbbbbb"));
        let m = scatter_map("m", "e", "n", "d", &[(0.0, 0.0, 1.0), (10.0, 5.0, 2.0)], 400.0);
        assert_eq!(m.matches("<circle").count(), 2);
    }
}
