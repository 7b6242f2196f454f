//! Outputs: `sensitivity.json`, `sensitivity.csv`, `correlation.json`, a Markdown summary and the
//! self-contained HTML report (inline SVG from [`crate::svg`], no scripts, no network).
//!
//! Files are written to a temporary file beside the target and renamed on success, so a failed
//! run never leaves a half-written output.

use crate::analysis::{ParameterSummary, SensitivityReport};
use crate::budget::ErrorBudget;
use crate::error::SensitivityError;
use crate::svg;
use alscal_design::CorrelationReport;
use alscal_design::NominalStrip;
use alscal_model::geodesy::{geodetic_to_ecef, r_ecef_enu, Geodetic};
use alscal_model::params::{Param, N_PARAMS};
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// Writes `bytes` to `path` through a temporary file in the same directory, renamed on success.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SensitivityError> {
    let io = |source| SensitivityError::Io {
        path: path.to_owned(),
        source,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// One row of the flying-height sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HeightRow {
    /// Flying height above ground, metres.
    pub flying_height: f64,
    /// Exact 3D RMS per component, metres ([`Param::ALL`] order).
    pub rms_3d: Vec<f64>,
    /// Exact horizontal RMS per component, metres.
    pub rms_horizontal: Vec<f64>,
    /// Exact vertical RMS per component, metres.
    pub rms_vertical: Vec<f64>,
}

/// One row of the scan-angle sweep: the exact displacement of the point at that scan angle in
/// the middle of the strip.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AngleRow {
    /// Scan angle, degrees.
    pub scan_angle_deg: f64,
    /// Horizontal displacement per component, metres.
    pub horizontal: Vec<f64>,
    /// Signed vertical displacement per component, metres.
    pub vertical: Vec<f64>,
}

/// What design mode adds to `sensitivity.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DesignInfo {
    /// The nominal strip analysed.
    pub strip: NominalStrip,
    /// Component names, the order of every per-component list.
    pub parameters: Vec<String>,
    /// Displacements against flying height.
    pub flying_height_sweep: Vec<HeightRow>,
    /// Displacements against scan angle.
    pub scan_angle_sweep: Vec<AngleRow>,
}

#[derive(Serialize)]
struct SensitivityDocument<'a> {
    budget: Vec<BudgetEntry>,
    #[serde(flatten)]
    report: &'a SensitivityReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    design: Option<&'a DesignInfo>,
}

#[derive(Serialize)]
struct BudgetEntry {
    parameter: &'static str,
    unit: &'static str,
    typical: f64,
}

/// `sensitivity.json` as text.
pub fn sensitivity_json(report: &SensitivityReport, budget: &ErrorBudget, design: Option<&DesignInfo>) -> String {
    let doc = SensitivityDocument {
        budget: Param::ALL
            .iter()
            .map(|p| BudgetEntry {
                parameter: p.name(),
                unit: p.unit().symbol(),
                typical: budget.typical(*p),
            })
            .collect(),
        report,
        design,
    };
    serde_json::to_string_pretty(&doc).expect("plain data serialises")
}

/// `correlation.json` as text.
pub fn correlation_json(report: &CorrelationReport) -> String {
    serde_json::to_string_pretty(report).expect("plain data serialises")
}

/// The header of `sensitivity.csv`.
pub const CSV_HEADER: &str = "scope,parameter,unit,typical,\
exact_rms_horizontal,exact_max_horizontal,exact_rms_vertical,exact_max_vertical,exact_rms_3d,exact_max_3d,\
first_order_rms_horizontal,first_order_max_horizontal,first_order_rms_vertical,first_order_max_vertical,first_order_rms_3d,first_order_max_3d,\
linearisation_max_3d,rank";

/// `sensitivity.csv`: one row per component over all points (scope `all`), then per strip
/// (scope `strip N`); `rank` is the position in that scope's ranking by exact 3D RMS (1 = largest).
pub fn sensitivity_csv(report: &SensitivityReport) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    let mut scope = |name: &str, params: &[ParameterSummary], ranking: &[String]| {
        for p in params {
            let rank = ranking.iter().position(|r| *r == p.name).map(|i| i + 1).unwrap_or(0);
            let (e, f) = (&p.exact, &p.first_order);
            let _ = writeln!(
                out,
                "{name},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{rank}",
                p.name,
                p.unit,
                p.typical,
                e.rms_horizontal,
                e.max_horizontal,
                e.rms_vertical,
                e.max_vertical,
                e.rms_3d,
                e.max_3d,
                f.rms_horizontal,
                f.max_horizontal,
                f.rms_vertical,
                f.max_vertical,
                f.rms_3d,
                f.max_3d,
                p.linearisation_max_3d,
            );
        }
    };
    scope("all", &report.parameters, &report.ranking);
    for s in &report.strips {
        scope(&format!("strip {}", s.strip), &s.parameters, &s.ranking);
    }
    out
}

/// Millimetres to 0.1 mm; a value that rounds to zero prints as `0.0` whatever its sign (the sign
/// of a rounding residue is not information, and would make generated documents flicker).
fn mm(v: f64) -> String {
    let s = format!("{:.1}", v * 1000.0);
    if s == "-0.0" {
        "0.0".into()
    } else {
        s
    }
}

/// A Markdown table of the displacements (millimetres) and the ranking.
pub fn markdown(report: &SensitivityReport, design: Option<&DesignInfo>) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "| rank | parameter | typical | RMS horiz. | max horiz. | RMS vert. | max vert. | RMS 3D | max 3D | first-order max 3D | exact − first-order max |"
    );
    let _ = writeln!(out, "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for (i, name) in report.ranking.iter().enumerate() {
        let p = report
            .parameters
            .iter()
            .find(|p| p.name == *name)
            .expect("ranked names exist");
        let _ = writeln!(
            out,
            "| {} | `{}` | {} {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            i + 1,
            p.name,
            p.typical,
            p.unit,
            mm(p.exact.rms_horizontal),
            mm(p.exact.max_horizontal),
            mm(p.exact.rms_vertical),
            mm(p.exact.max_vertical),
            mm(p.exact.rms_3d),
            mm(p.exact.max_3d),
            mm(p.first_order.max_3d),
            mm(p.linearisation_max_3d),
        );
    }
    if let Some(d) = design {
        if !d.scan_angle_sweep.is_empty() {
            let _ = writeln!(
                out,
                "\nExact displacement (mm, horizontal / vertical) of the point at a given scan angle, mid-strip:\n"
            );
            let angles: Vec<&AngleRow> = d
                .scan_angle_sweep
                .iter()
                .filter(|r| (r.scan_angle_deg.round() as i64) % 10 == 0)
                .collect();
            let _ = write!(out, "| parameter |");
            for a in &angles {
                let _ = write!(out, " {:+.0}° |", a.scan_angle_deg);
            }
            let _ = write!(out, "\n|---|");
            for _ in &angles {
                let _ = write!(out, "---:|");
            }
            out.push('\n');
            for (k, name) in d.parameters.iter().enumerate() {
                let _ = write!(out, "| `{name}` |");
                for a in &angles {
                    let _ = write!(out, " {} / {} |", mm(a.horizontal[k]), mm(a.vertical[k]));
                }
                out.push('\n');
            }
        }
        if !d.flying_height_sweep.is_empty() {
            let _ = writeln!(out, "\nExact 3D RMS (mm) against flying height:\n");
            let _ = write!(out, "| parameter |");
            for h in &d.flying_height_sweep {
                let _ = write!(out, " {} m |", h.flying_height);
            }
            let _ = write!(out, "\n|---|");
            for _ in &d.flying_height_sweep {
                let _ = write!(out, "---:|");
            }
            out.push('\n');
            for (k, name) in d.parameters.iter().enumerate() {
                let _ = write!(out, "| `{name}` |");
                for h in &d.flying_height_sweep {
                    let _ = write!(out, " {} |", mm(h.rms_3d[k]));
                }
                out.push('\n');
            }
        }
    }
    out
}

/// The self-contained HTML report.
pub fn html(
    report: &SensitivityReport,
    budget: &ErrorBudget,
    correlation: Option<&CorrelationReport>,
    design: Option<&DesignInfo>,
    title: &str,
) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>\
         body{{font-family:sans-serif;max-width:1200px;margin:1em auto;padding:0 1em;color:#222}}\
         table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:right}}\
         td:nth-child(2),th:nth-child(2){{text-align:left}}.grid{{display:flex;flex-wrap:wrap;gap:6px}}\
         .note{{color:#555;font-size:13px}}</style></head><body>",
        svg::escape(title)
    );
    let _ = write!(
        h,
        "<h1>{}</h1><p class=\"note\">{} points. Displacements are in the local east/north/up frame at each point \
         (docs/model.md section 5): horizontal √(dE²+dN²), vertical dU. Exact: P*(p<sub>typ</sub>) − P from the full \
         equation; first order: J·p<sub>typ</sub> from the analytic derivatives.</p>",
        svg::escape(title),
        report.points
    );
    // Ranking table and bar chart.
    h.push_str("<h2>Ranking by 3D RMS of the exact displacement</h2><table><tr><th>rank</th><th>parameter</th><th>typical</th><th>RMS horiz. mm</th><th>max horiz. mm</th><th>RMS vert. mm</th><th>max vert. mm</th><th>RMS 3D mm</th><th>max 3D mm</th><th>first-order max 3D mm</th><th>exact − first order max mm</th></tr>");
    for (i, name) in report.ranking.iter().enumerate() {
        let p = report.parameters.iter().find(|p| p.name == *name).expect("ranked");
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{} {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            i + 1,
            svg::escape(&p.name),
            p.typical,
            p.unit,
            mm(p.exact.rms_horizontal),
            mm(p.exact.max_horizontal),
            mm(p.exact.rms_vertical),
            mm(p.exact.max_vertical),
            mm(p.exact.rms_3d),
            mm(p.exact.max_3d),
            mm(p.first_order.max_3d),
            mm(p.linearisation_max_3d)
        );
    }
    h.push_str("</table>");
    let labels: Vec<String> = report
        .ranking
        .iter()
        .map(|n| {
            let k = Param::from_name(n).map(|p| p.index()).unwrap_or(0);
            format!("{n} ({} {})", budget.typical.0[k], Param::ALL[k].unit().symbol())
        })
        .collect();
    let values: Vec<f64> = report
        .ranking
        .iter()
        .map(|n| {
            report
                .parameters
                .iter()
                .find(|p| p.name == *n)
                .map(|p| p.exact.rms_3d)
                .unwrap_or(0.0)
        })
        .collect();
    h.push_str(&svg::bar_chart_log(
        "3D RMS displacement at the typical error size",
        "m",
        &labels,
        &values,
        900.0,
    ));

    if !report.strips.is_empty() {
        h.push_str("<h2>Per strip</h2><table><tr><th>strip</th><th>points</th><th style=\"text-align:left\">largest three (3D RMS, mm)</th></tr>");
        for s in &report.strips {
            let top: Vec<String> = s
                .ranking
                .iter()
                .take(3)
                .filter_map(|n| s.parameters.iter().find(|p| p.name == *n))
                .map(|p| format!("{} {}", svg::escape(&p.name), mm(p.exact.rms_3d)))
                .collect();
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td style=\"text-align:left\">{}</td></tr>",
                s.strip,
                s.points,
                top.join(" · ")
            );
        }
        h.push_str("</table>");
    }

    // Displacement against scan angle, per parameter.
    h.push_str("<h2>Displacement against scan angle</h2><p class=\"note\">Mean horizontal and mean signed vertical exact displacement per 1° scan-angle bin, metres.</p><div class=\"grid\">");
    for name in &report.ranking {
        let Some(p) = Param::from_name(name) else { continue };
        let k = p.index();
        let hz = report
            .scan_angle_profile
            .iter()
            .map(|b| (b.scan_angle_deg, b.mean_horizontal[k]))
            .collect();
        let vt = report
            .scan_angle_profile
            .iter()
            .map(|b| (b.scan_angle_deg, b.mean_vertical[k]))
            .collect();
        h.push_str(&svg::line_plot(
            &format!("{name} ({} {})", budget.typical(p), p.unit().symbol()),
            "scan angle (deg)",
            "displacement (m)",
            &[
                svg::Series {
                    name: "horizontal".into(),
                    points: hz,
                },
                svg::Series {
                    name: "vertical".into(),
                    points: vt,
                },
            ],
            380.0,
            230.0,
        ));
    }
    h.push_str("</div>");

    // Map of the dominant parameter.
    if let (Some(first), Some(dom)) = (
        report.map.first(),
        report.ranking.first().and_then(|n| Param::from_name(n)),
    ) {
        let o = Geodetic::from_degrees(first.lat, first.lon, 0.0);
        let (oe, r) = (geodetic_to_ecef(&o), r_ecef_enu(o.lat, o.lon));
        let pts: Vec<(f64, f64, f64)> = report
            .map
            .iter()
            .map(|m| {
                let p = geodetic_to_ecef(&Geodetic::from_degrees(m.lat, m.lon, 0.0));
                let e = (r * (p - oe)).v;
                (e.x, e.y, m.displacement_3d[dom.index()] as f64)
            })
            .collect();
        let _ = write!(
            h,
            "<h2>Map of the dominant parameter's displacement</h2><p class=\"note\">{} of {} points; 3D exact displacement of <b>{}</b>, metres; east/north metres from the first point.</p>",
            report.map.len(),
            report.points,
            dom.name()
        );
        h.push_str(&svg::scatter_map(
            &format!("{} displacement", dom.name()),
            "east (m)",
            "north (m)",
            "3D (m)",
            &pts,
            900.0,
        ));
    }

    if let Some(d) = design {
        if !d.flying_height_sweep.is_empty() {
            h.push_str("<h2>Against flying height</h2><div class=\"grid\">");
            let top: Vec<usize> = report
                .ranking
                .iter()
                .take(8)
                .filter_map(|n| Param::from_name(n).map(|p| p.index()))
                .collect();
            let series: Vec<svg::Series> = top
                .iter()
                .map(|&k| svg::Series {
                    name: Param::ALL[k].name().into(),
                    points: d
                        .flying_height_sweep
                        .iter()
                        .map(|r| (r.flying_height, r.rms_3d[k]))
                        .collect(),
                })
                .collect();
            h.push_str(&svg::line_plot(
                "3D RMS of the eight largest",
                "flying height (m)",
                "3D RMS (m)",
                &series,
                700.0,
                320.0,
            ));
            h.push_str("</div>");
        }
    }

    if let Some(c) = correlation {
        let _ = write!(
            h,
            "<h2>Calibration design: correlation and recommendation</h2><p class=\"note\">{} {} observations; condition number of the unit-diagonal normal matrix: {}. Parameters in units of their typical size; recommended while σ ≤ {} × typical.</p>",
            svg::escape(&c.design),
            c.observations,
            c.condition_number.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "∞ (singular)".into()),
            c.max_sigma_ratio
        );
        h.push_str(
            "<h3>Recommended</h3><table><tr><th>#</th><th>parameter</th><th>σ in this design</th><th>typical</th></tr>",
        );
        for (i, r) in c.recommended.iter().enumerate() {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{:.3e}</td><td>{}</td></tr>",
                i + 1,
                svg::escape(&r.name),
                r.sigma,
                r.typical
            );
        }
        h.push_str("</table><h3>Not recommended</h3><table><tr><th>#</th><th>parameter</th><th style=\"text-align:left\">why</th></tr>");
        for (i, e) in c.excluded.iter().enumerate() {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{}</td><td style=\"text-align:left\">{}</td></tr>",
                i + 1,
                svg::escape(&e.name),
                svg::escape(&e.reason)
            );
        }
        h.push_str("</table>");
        let merged: Vec<&alscal_design::correlation::Candidate> =
            c.candidates.iter().filter(|x| x.merged_because.is_some()).collect();
        if !merged.is_empty() {
            h.push_str("<h3>Merged (identical in the equations)</h3><ul>");
            for m in merged {
                let _ = write!(
                    h,
                    "<li><b>{}</b>: {}</li>",
                    svg::escape(&m.name),
                    svg::escape(m.merged_because.as_deref().unwrap_or(""))
                );
            }
            h.push_str("</ul>");
        }
        let labels: Vec<String> = c.candidates.iter().map(|x| x.name.clone()).collect();
        h.push_str(&svg::heat_map(
            "Correlation of the estimates",
            &labels,
            &c.correlation,
            22.0,
        ));
    }
    h.push_str("</body></html>\n");
    h
}

/// The exact displacement at fixed scan angles for the point mid-strip (design mode).
pub fn scan_angle_sweep(
    system: &alscal_model::system::SystemModel,
    budget: &ErrorBudget,
    strip: &NominalStrip,
    step_deg: f64,
) -> Result<Vec<AngleRow>, SensitivityError> {
    let trajectory = strip.trajectory()?;
    let kernel = crate::kernel::DisplacementKernel::new(system, budget, &trajectory);
    let geo = alscal_model::georef::Georeferencer::new(system);
    let time = 0.5 * strip.duration();
    let pose = trajectory
        .interpolate(time + geo.time_offset)
        .map_err(|source| SensitivityError::Measurement { index: 0, time, source })?;
    let half = 0.5 * strip.fov;
    let n = (2.0 * half / step_deg).floor() as i64;
    let mut rows = Vec::new();
    for i in 0..=n {
        let deg = -half + step_deg * i as f64;
        let alpha = deg.to_radians();
        let range = alscal_design::strip::range_to_height(
            &geo,
            &pose,
            alpha,
            strip.ground_height,
            strip.flying_height / alpha.cos(),
        );
        let m = alscal_model::georef::Measurement {
            time,
            range,
            scan_angle: alpha,
            along_angle: 0.0,
        };
        let d = kernel
            .evaluate(&m, &mut [0, 0])
            .map_err(|source| SensitivityError::Measurement {
                index: i as u64,
                time,
                source,
            })?;
        rows.push(AngleRow {
            scan_angle_deg: deg,
            horizontal: (0..N_PARAMS).map(|k| d.exact[k][0].hypot(d.exact[k][1])).collect(),
            vertical: (0..N_PARAMS).map(|k| d.exact[k][2]).collect(),
        });
    }
    Ok(rows)
}

/// Displacements against flying height: the strip flown at each height (thinned tenfold: the
/// statistics do not depend on the point density).
pub fn height_sweep(
    system: &alscal_model::system::SystemModel,
    budget: &ErrorBudget,
    strip: &NominalStrip,
    heights: &[f64],
) -> Result<Vec<HeightRow>, SensitivityError> {
    let mut rows = Vec::new();
    for &h in heights {
        let s = NominalStrip {
            flying_height: h,
            pulse_rate: (strip.pulse_rate / 10.0).max(20.0 * strip.scan_rate),
            ..*strip
        };
        let t = s.trajectory()?;
        let ms = s.measurements(system, &t)?;
        let r = crate::analysis::analyse(system, budget, &t, &ms, None)?;
        rows.push(HeightRow {
            flying_height: h,
            rms_3d: r.parameters.iter().map(|p| p.exact.rms_3d).collect(),
            rms_horizontal: r.parameters.iter().map(|p| p.exact.rms_horizontal).collect(),
            rms_vertical: r.parameters.iter().map(|p| p.exact.rms_vertical).collect(),
        });
    }
    Ok(rows)
}

/// The design-mode additions for a strip: sweeps over flying height and scan angle (1° steps).
pub fn design_info(
    system: &alscal_model::system::SystemModel,
    budget: &ErrorBudget,
    strip: &NominalStrip,
    heights: &[f64],
) -> Result<DesignInfo, SensitivityError> {
    Ok(DesignInfo {
        strip: *strip,
        parameters: Param::ALL.iter().map(|p| p.name().to_string()).collect(),
        flying_height_sweep: height_sweep(system, budget, strip, heights)?,
        scan_angle_sweep: scan_angle_sweep(system, budget, strip, 1.0)?,
    })
}

/// Runs design mode: the nominal strip, the sweeps over flying height and scan angle.
pub fn design_mode(
    system: &alscal_model::system::SystemModel,
    budget: &ErrorBudget,
    strip: &NominalStrip,
    heights: &[f64],
) -> Result<(SensitivityReport, DesignInfo), SensitivityError> {
    let trajectory = strip.trajectory()?;
    let measurements = strip.measurements(system, &trajectory)?;
    let report = crate::analysis::analyse(system, budget, &trajectory, &measurements, None)?;
    Ok((report, design_info(system, budget, strip, heights)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_rank_and_markdown_of_a_small_strip() {
        let strip = NominalStrip {
            pulse_rate: 400.0,
            scan_rate: 10.0,
            length: 30.0,
            ..Default::default()
        };
        let system = alscal_model::system::SystemModel::default();
        let budget = ErrorBudget::seed();
        let t = strip.trajectory().unwrap();
        let ms = strip.measurements(&system, &t).unwrap();
        let strips: Vec<u32> = (0..ms.len()).map(|i| (i * 2 / ms.len()) as u32 + 7).collect();
        let r = crate::analysis::analyse(&system, &budget, &t, &ms, Some(&strips)).unwrap();
        let csv = sensitivity_csv(&r);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(lines.len(), 1 + 21 * 3);
        assert!(lines[1].starts_with("all,range_bias,m,0.02,"));
        assert!(lines.iter().any(|l| l.starts_with("strip 8,")));
        // Ranks 1..=21 once each in every scope.
        let mut ranks: Vec<usize> = lines[1..22]
            .iter()
            .map(|l| l.rsplit(',').next().unwrap().parse().unwrap())
            .collect();
        ranks.sort();
        assert_eq!(ranks, (1..=21).collect::<Vec<_>>());
        // The overall figures are the merge of the strips': the counts add up.
        assert_eq!(r.strips.iter().map(|s| s.points).sum::<u64>(), r.points);
        let md = markdown(&r, None);
        assert!(md.lines().count() == 2 + 21 && !md.contains("-0.0 "));
    }

    #[test]
    fn atomic_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("alscal-sens-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.json");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        // A directory that does not exist is an error naming the file.
        let e = write_atomic(&dir.join("missing/x.json"), b"x").unwrap_err().to_string();
        assert!(e.contains("x.json"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
