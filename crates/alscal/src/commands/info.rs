//! `alscal info FILE`: what a file holds, for any file alscal reads: LAS/LAZ points, SBET or CSV
//! trajectories, SMRMSG accuracy files, measurements (CSV or .alsm) and system files. Human text,
//! or JSON with `--json`.

use alscal_formats::gpstime::{adjusted_to_week_seconds, TimeScale};
use alscal_formats::las_read::{LasInfo, LasReader, LasTimeSpan};
use alscal_formats::measurements::{is_binary, MeasurementReader};
use alscal_formats::sbet::read_sbet;
use alscal_formats::smrmsg::read_smrmsg;
use alscal_formats::system::{read_system, system_to_toml};
use alscal_formats::trajectory::read_trajectory_csv;
use alscal_model::params::Param;
use alscal_model::system::TrajectoryReference;
use anyhow::{bail, Context, Result};
use clap::Args;
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Describe a file: LAS/LAZ (points, version and point format, CRS, bounds, time span and scale,
/// strips, scan angles), trajectory (SBET .sbet/.out or CSV: records, span, rate, gaps),
/// SMRMSG accuracy (smrmsg*.out), measurements (.alsm or CSV: records, span, strips) or a
/// system file (.toml: its contents) or a GeoTIFF DEM (.tif/.tiff: size, CRS, cells, extent,
/// heights, nodata).
#[derive(Args, Debug)]
pub struct InfoArgs {
    /// The file, by extension: .las/.laz; .sbet/.out (SBET, or SMRMSG when the name contains
    /// "smrmsg"); .csv/.txt (trajectory or measurements, by header); .alsm; .toml (system);
    /// .tif/.tiff (GeoTIFF DEM).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Print JSON (one object) instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs the command.
pub fn run(a: InfoArgs) -> Result<()> {
    let v = describe(&a.file)?;
    let text = if a.json {
        format!("{}\n", serde_json::to_string_pretty(&v)?)
    } else {
        human(&v, 0)
    };
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        // A closed pipe (`alscal info f | head`) is not an error of ours.
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// The description of a file as JSON.
pub fn describe(path: &Path) -> Result<Value> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let mut v = match alscal_formats::extension(path).as_str() {
        "las" | "laz" => las(path)?,
        "alsm" => measurements(path)?,
        "toml" => system(path)?,
        "out" | "sbet" if name.contains("smrmsg") => smrmsg(path)?,
        "out" | "sbet" => {
            let recs = read_sbet(path)?;
            let samples: Vec<_> = recs.iter().map(|r| r.to_sample()).collect();
            trajectory("SBET", &samples)
        }
        "csv" | "txt" => {
            let first = std::fs::read_to_string(path)
                .with_context(|| path.display().to_string())?
                .lines()
                .next()
                .unwrap_or_default()
                .to_string();
            let cols: Vec<&str> = first.split(',').map(str::trim).collect();
            if cols.contains(&"range") && cols.contains(&"scan_angle") {
                measurements(path)?
            } else if cols.contains(&"lat") && cols.contains(&"heading") {
                trajectory("trajectory CSV", &read_trajectory_csv(path)?)
            } else {
                bail!(
                    "{}: a CSV alscal reads has the header time,range,scan_angle (measurements) or \
                     time,lat,lon,height,roll,pitch,heading (trajectory); found: {first}",
                    path.display()
                )
            }
        }
        "tif" | "tiff" => dem(path)?,
        e => bail!(
            "{}: unknown file type '.{e}' (alscal reads .las .laz .sbet .out .csv .alsm .toml)",
            path.display()
        ),
    };
    if let Value::Object(m) = &mut v {
        let mut out = Map::new();
        out.insert("file".into(), json!(path.display().to_string()));
        out.append(m);
        return Ok(Value::Object(out));
    }
    Ok(v)
}

fn time_json(scale: TimeScale, first: f64, last: f64) -> Value {
    let mut t = json!({
        "scale": scale,
        "first": first,
        "last": last,
        "span_s": last - first,
    });
    if scale == TimeScale::AdjustedStandard {
        let (week, sow) = adjusted_to_week_seconds(first);
        t["gps_week"] = json!(week);
        t["first_seconds_of_week"] = json!(sow);
    }
    t
}

fn las(path: &Path) -> Result<Value> {
    let mut r = LasReader::open(path)?;
    let info = r.info().clone();
    let st = r.statistics()?;
    let crs = match &info.crs {
        Ok(c) => json!({
            "epsg": c.epsg,
            "name": c.name,
            "horizontal_unit": c.horizontal_unit.name,
            "vertical_unit": c.vertical_unit.name,
            "vertical_unit_stated": c.vertical_unit_stated,
            "vertical_datum": c.vertical_datum,
            "vertical_citation": c.vertical_citation,
            "heights": "treated as ellipsoidal (no geoid model is applied)",
        }),
        Err(e) => json!({ "error": e }),
    };
    let (lo, hi) = match st.bounds {
        Some([lo, hi]) => (json!(lo), json!(hi)),
        None => (Value::Null, Value::Null),
    };
    let (amin, amax) = match st.scan_angle_deg {
        Some([a, b]) => (json!(a), json!(b)),
        None => (Value::Null, Value::Null),
    };
    let mut v = json!({
        "kind": if info.compressed { "LAZ" } else { "LAS" },
        "version": format!("{}.{}", info.version.0, info.version.1),
        "point_format": info.point_format,
        "points": info.points,
        "crs": crs,
        "bounds": {"min": lo, "max": hi},
        "header_bounds": {"min": info.bounds[0], "max": info.bounds[1]},
        "scale": info.scale,
        "offset": info.offset,
        "scan_angle_deg": {"min": amin, "max": amax},
        "strips": st.strips.iter().map(|(id, c)| json!({"point_source_id": id, "points": c})).collect::<Vec<_>>(),
        "returns": st.returns.iter().map(|(r, c)| json!({"return_number": r, "points": c})).collect::<Vec<_>>(),
        "system_identifier": info.system_identifier,
        "generating_software": info.generating_software,
    });
    v["gps_time"] = match st.gps_time.filter(|_| info.has_gps_time) {
        Some(span) => las_times(&info, span),
        None => Value::Null,
    };
    if !info.extra_bytes.is_empty() || info.extra_bytes_len > 0 {
        v["extra_bytes"] = json!(info.extra_bytes);
        if info.extra_bytes_len > 0 {
            v["undeclared_extra_bytes"] = json!(info.extra_bytes_len);
        }
    }
    Ok(v)
}

/// The GPS times of a LAS file as JSON, with the GPS week for adjusted standard time and a
/// warning when the times contradict the header's time scale.
fn las_times(info: &LasInfo, span: LasTimeSpan) -> Value {
    let (tmin, tmax) = (span.min, span.max);
    let mut t = json!({
        "scale": info.time_scale,
        "min": tmin,
        "max": tmax,
        "span_s": tmax - tmin,
        "first_point": span.first_point,
        "last_point": span.last_point,
    });
    if info.time_scale == TimeScale::AdjustedStandard {
        let (week, sow) = adjusted_to_week_seconds(tmin);
        let (week_max, _) = adjusted_to_week_seconds(tmax);
        t["gps_week"] = json!(week);
        t["min_seconds_of_week"] = json!(sow);
        if week_max != week {
            t["gps_week_of_max"] = json!(week_max);
        }
    }
    // The global-encoding bit is sometimes wrong: say so when the times contradict it.
    let looks = TimeScale::guess_from_times(tmin, tmax);
    if looks != info.time_scale {
        t["warning"] = json!(format!(
            "the header's global encoding says {} but the times look like {}",
            info.time_scale.describe(),
            looks.describe()
        ));
    }
    t
}

/// Records, span, median rate and gaps of a list of times.
fn cadence(times: &[f64]) -> Value {
    if times.len() < 2 {
        return json!({ "records": times.len() });
    }
    let dts: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let mut sorted = dts.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let median = sorted[sorted.len() / 2];
    // A gap: an interval longer than 1.5 times the median spacing.
    let gaps: Vec<(usize, f64)> = dts
        .iter()
        .enumerate()
        .filter(|(_, d)| **d > 1.5 * median)
        .map(|(i, d)| (i, *d))
        .collect();
    let largest = gaps.iter().cloned().fold(None, |m: Option<(usize, f64)>, g| match m {
        Some(x) if x.1 >= g.1 => Some(x),
        _ => Some(g),
    });
    json!({
        "records": times.len(),
        "median_interval_s": median,
        "rate_hz": 1.0 / median,
        "gaps": gaps.len(),
        "largest_gap": largest.map(|(i, d)| json!({"after_record": i + 1, "at_time": times[i], "length_s": d})),
    })
}

fn trajectory(kind: &str, s: &[alscal_model::trajectory::TrajectorySample]) -> Value {
    let times: Vec<f64> = s.iter().map(|x| x.time).collect();
    let mut v = json!({ "kind": kind });
    if s.is_empty() {
        v["records"] = json!(0);
        return v;
    }
    let (first, last) = (times[0], times[times.len() - 1]);
    let mm = |f: &dyn Fn(&alscal_model::trajectory::TrajectorySample) -> f64| {
        let (a, b) = s
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        json!([a, b])
    };
    let increasing = times.windows(2).all(|w| w[1] > w[0]);
    if let (Value::Object(m), Value::Object(c)) = (&mut v, cadence(&times)) {
        m.extend(c);
    }
    v["time"] = time_json(TimeScale::guess_from_times(first, last), first, last);
    v["times_increase"] = json!(increasing);
    v["lat_deg"] = mm(&|x| x.lat.to_degrees());
    v["lon_deg"] = mm(&|x| x.lon.to_degrees());
    v["height_m"] = mm(&|x| x.height);
    v["roll_deg"] = mm(&|x| x.roll.to_degrees());
    v["pitch_deg"] = mm(&|x| x.pitch.to_degrees());
    v["heading_deg"] = mm(&|x| x.heading.to_degrees());
    v
}

fn smrmsg(path: &Path) -> Result<Value> {
    let recs = read_smrmsg(path)?;
    let times: Vec<f64> = recs.iter().map(|r| r.time).collect();
    let mut v = json!({ "kind": "SMRMSG accuracy" });
    if let (Value::Object(m), Value::Object(c)) = (&mut v, cadence(&times)) {
        m.extend(c);
    }
    let max3 = |f: &dyn Fn(&alscal_formats::smrmsg::AccuracyRecord) -> [f64; 3], scale: f64| {
        let mut m = [0.0f64; 3];
        for r in &recs {
            let x = f(r);
            for k in 0..3 {
                m[k] = m[k].max(x[k] * scale);
            }
        }
        json!(m)
    };
    v["time"] = time_json(TimeScale::WeekSeconds, times[0], times[times.len() - 1]);
    v["max_position_rms_ned_m"] = max3(&|r| r.position_ned, 1.0);
    v["max_velocity_rms_ned_m_s"] = max3(&|r| r.velocity_ned, 1.0);
    v["max_attitude_rms_deg"] = max3(&|r| r.attitude, 1.0f64.to_degrees());
    Ok(v)
}

fn measurements(path: &Path) -> Result<Value> {
    let mut r = MeasurementReader::open(path)?;
    let cols = r.columns();
    let mut buf = Vec::new();
    let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut rmin, mut rmax) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut amin, mut amax) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut strips: BTreeMap<u16, u64> = BTreeMap::new();
    let mut n = 0u64;
    while r.next_chunk(&mut buf, 1 << 18)? > 0 {
        for m in &buf {
            tmin = tmin.min(m.time);
            tmax = tmax.max(m.time);
            rmin = rmin.min(m.range);
            rmax = rmax.max(m.range);
            amin = amin.min(m.scan_angle_deg);
            amax = amax.max(m.scan_angle_deg);
            *strips.entry(m.strip).or_default() += 1;
        }
        n += buf.len() as u64;
    }
    let mut v = json!({
        "kind": if is_binary(path) { "measurements (.alsm)" } else { "measurements CSV" },
        "records": n,
        "optional_columns": cols.names(),
    });
    if n > 0 {
        v["time"] = time_json(TimeScale::guess_from_times(tmin, tmax), tmin, tmax);
        v["range_m"] = json!([rmin, rmax]);
        v["scan_angle_deg"] = json!([amin, amax]);
        if cols.strip {
            v["strips"] = strips
                .iter()
                .map(|(id, c)| json!({"strip": id, "records": c}))
                .collect::<Vec<_>>()
                .into();
        }
    }
    Ok(v)
}

fn dem(path: &Path) -> Result<Value> {
    let d = alscal_dem::geotiff::read_geotiff(path)?;
    let (crs, epsg) = match d.georeference.crs {
        alscal_dem::Crs::Geographic { epsg } => ("geographic (longitude, latitude in degrees)", epsg.map(u32::from)),
        alscal_dem::Crs::Projected { epsg } => ("projected (easting, northing in metres)", Some(epsg as u32)),
    };
    let name = epsg
        .and_then(|c| alscal_formats::crs::PointCrs::from_epsg(c).ok())
        .map(|c| c.name);
    let t = &d.georeference.transform;
    let (x_min, x_max, y_min, y_max) = d.extent();
    let heights = d.grid.min_max();
    Ok(json!({
        "kind": "GeoTIFF DEM",
        "columns": d.grid.width(),
        "rows": d.grid.height(),
        "crs": {"type": crs, "epsg": epsg, "name": name},
        "origin": [t.x0, t.y0],
        "cell_size": [t.dx, t.dy],
        "extent": {"min": [x_min, y_min], "max": [x_max, y_max]},
        "heights_m": heights.map(|(a, b)| json!([a, b])).unwrap_or(Value::Null),
        "nodata_cells": d.grid.nodata_count(),
    }))
}

fn system(path: &Path) -> Result<Value> {
    let s = read_system(path)?;
    let mut errors = Map::new();
    for p in Param::ALL {
        if s.errors[p] != 0.0 {
            errors.insert(format!("{} ({})", p.name(), p.unit().symbol()), json!(s.errors[p]));
        }
    }
    Ok(json!({
        "kind": "system",
        "trajectory_reference": match s.reference { TrajectoryReference::Imu => "imu", TrajectoryReference::Antenna => "antenna" },
        "lever_arm_scanner_m": s.lever_arm_scanner.to_array(),
        "lever_arm_antenna_m": s.lever_arm_antenna.to_array(),
        "mounting_deg": {"roll": s.mounting.roll.to_degrees(), "pitch": s.mounting.pitch.to_degrees(), "yaw": s.mounting.yaw.to_degrees()},
        "nonzero_errors": errors,
        "toml": system_to_toml(&s),
    }))
}

/// Indented `key: value` text of a JSON value.
fn human(v: &Value, depth: usize) -> String {
    let pad = "  ".repeat(depth);
    let mut s = String::new();
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let key = k.replace('_', " ");
                match x {
                    Value::Object(_) => s.push_str(&format!("{pad}{key}:\n{}", human(x, depth + 1))),
                    Value::Array(a) if a.iter().any(|e| e.is_object()) => {
                        s.push_str(&format!("{pad}{key}:\n"));
                        for e in a {
                            let line: Vec<String> = e
                                .as_object()
                                .map(|o| {
                                    o.iter()
                                        .map(|(k, v)| format!("{} {}", k.replace('_', " "), scalar(v)))
                                        .collect()
                                })
                                .unwrap_or_else(|| vec![scalar(e)]);
                            s.push_str(&format!("{pad}  - {}\n", line.join(", ")));
                        }
                    }
                    Value::String(t) if t.contains('\n') => {
                        s.push_str(&format!("{pad}{key}:\n"));
                        for l in t.lines() {
                            s.push_str(&format!("{pad}  | {l}\n"));
                        }
                    }
                    _ => s.push_str(&format!("{pad}{key}: {}\n", scalar(x))),
                }
            }
        }
        other => s.push_str(&format!("{pad}{}\n", scalar(other))),
    }
    s
}

fn scalar(v: &Value) -> String {
    match v {
        Value::String(t) => t.clone(),
        Value::Null => "-".into(),
        Value::Array(a) => format!("[{}]", a.iter().map(scalar).collect::<Vec<_>>().join(", ")),
        Value::Number(n) => match n.as_f64() {
            Some(f) if n.is_f64() => {
                // Six decimals, except below 1e-3, where they would swallow the value's own digits
                // (a LAS scale of 1.16451354e-6 is not "0.000001"): shortest round trip there.
                // No negative zero.
                let r = (f * 1e6).round() / 1e6;
                if f != 0.0 && f.abs() < 1e-3 {
                    format!("{f}")
                } else if r == 0.0 {
                    "0".into()
                } else {
                    format!("{r}")
                }
            }
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}
