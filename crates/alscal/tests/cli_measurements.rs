//! `alscal measurements` end to end: leeward's known answer, round trips LAS → measurements →
//! LAS through `alscal georef`, GPS time scales, and bad input.

use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn alscal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_alscal"))
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn ok(o: Output) -> Output {
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn measurements(las: &Path, traj: &Path, system: &Path, out: &Path, extra: &[&str]) -> Output {
    alscal()
        .arg("measurements")
        .arg("--las")
        .arg(las)
        .arg("--trajectory")
        .arg(traj)
        .arg("--system")
        .arg(system)
        .arg("--output")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap()
}

fn georef(meas: &Path, traj: &Path, system: &Path, out: &Path, crs: &str) -> Output {
    alscal()
        .arg("georef")
        .arg("--measurements")
        .arg(meas)
        .arg("--trajectory")
        .arg(traj)
        .arg("--system")
        .arg(system)
        .arg("--output")
        .arg(out)
        .arg("--crs")
        .arg(crs)
        .arg("--quiet")
        .output()
        .unwrap()
}

/// Rows of a CSV with a header, as (header, rows of f64).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_string).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn leeward_first_point_recovers_its_range_and_scan_angle() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.csv");
    let d = repo().join("tests/data/leeward");
    ok(measurements(
        &d.join("points.las"),
        &d.join("sbet.out"),
        &d.join("system.toml"),
        &out,
        &[],
    ));
    let (h, rows) = read_csv(&out);
    assert_eq!(rows.len(), 1325);
    let first = &rows[0];
    assert_eq!(first[col(&h, "time")], 400825.80571932);
    // leeward's own test: range ≈ 4660.10 m (max_relative 1e-2). Its range is the same quantity
    // (scanner-to-point distance, zero lever arm); it takes the nearest SBET record where alscal
    // interpolates, a pose difference of up to 2.5 ms (0.27 m along track at 110 m/s): 0.1 m.
    let range = first[col(&h, "range")];
    assert!((range - 4660.10).abs() < 0.1, "range {range}");
    // The LAS file's own scan angle rank for this point is 22 (whole degrees); leeward's
    // body-frame off-nadir angle is 23.1°: within a degree of 22.
    let angle = first[col(&h, "scan_angle")];
    assert!((angle - 22.0).abs() < 1.0, "scan angle {angle}");
    // Strip and attributes come from the LAS point.
    assert_eq!(first[col(&h, "strip")], 36.0);
    assert_eq!(first[col(&h, "return_number")], 1.0);
    // The recovered angles follow the file's scan angle ranks (−30…29) within a degree.
    let mut las = alscal_formats::las_read::LasReader::open(d.join("points.las")).unwrap();
    let mut pts = Vec::new();
    las.next_chunk(&mut pts, 2000).unwrap();
    let worst = pts
        .iter()
        .zip(&rows)
        .map(|(p, r)| (p.scan_angle_deg - r[col(&h, "scan_angle")]).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1.0, "worst scan angle difference to the LAS ranks {worst}°");
}

#[test]
fn leeward_round_trip_las_measurements_las_reproduces_the_coordinates() {
    // LAS → measurements → LAS on a real flight: the recovered (range, scan angle, along-track
    // angle) put every point back where it was, although leeward's config omits a ~14° scan-plane
    // yaw (docs/leeward.md) and the points lie up to 600 m off its scan plane: the along-track
    // angle carries that residual exactly.
    let dir = tempfile::tempdir().unwrap();
    let d = repo().join("tests/data/leeward");
    for meas_name in ["m.csv", "m.alsm"] {
        let m = dir.path().join(meas_name);
        ok(measurements(
            &d.join("points.las"),
            &d.join("sbet.out"),
            &d.join("system.toml"),
            &m,
            &[],
        ));
        let back = dir.path().join("back.las");
        ok(georef(
            &m,
            &d.join("sbet.out"),
            &d.join("system.toml"),
            &back,
            "EPSG:32611",
        ));
        let mut las = alscal_formats::las_read::LasReader::open(d.join("points.las")).unwrap();
        let scale_in = las.info().scale;
        let mut pts = Vec::new();
        las.next_chunk(&mut pts, 2000).unwrap();
        let mut out = alscal_formats::las_read::LasReader::open(&back).unwrap();
        let scale_out = out.info().scale;
        let mut got = Vec::new();
        out.next_chunk(&mut got, 2000).unwrap();
        assert_eq!(got.len(), pts.len());
        let mut worst = [0.0f64; 3];
        for (p, q) in pts.iter().zip(&got) {
            assert_eq!(p.gps_time, q.gps_time);
            assert_eq!(p.point_source_id, q.point_source_id);
            for ((w, a), b) in worst.iter_mut().zip(p.xyz).zip(q.xyz) {
                *w = w.max((a - b).abs());
            }
        }
        // The bound: 1 mm beyond the LAS grids' resolution (half a step of the input's scale, half
        // of the output's 0.1 mm). What remains after that is the model's rounding.
        for k in 0..3 {
            let grid = 0.5 * (scale_in[k] + scale_out[k]);
            assert!(
                worst[k] <= grid + 1e-3,
                "{meas_name}: axis {k}: worst {} m against the grid {grid} m + 1 mm",
                worst[k]
            );
        }
        eprintln!(
            "leeward {meas_name}: LAS → measurements → LAS worst |Δ| {:.2e} {:.2e} {:.2e} m (grids {:?}, {:?})",
            worst[0], worst[1], worst[2], scale_in, scale_out
        );
    }
}

#[test]
fn leeward_without_the_along_track_angle_each_point_moves_by_its_out_of_plane_residual() {
    // Treating the scanner as planar (dropping the along_angle column) puts each point on the
    // scan plane at the same range and scan angle: it moves by √(s_x² + (√(s_x² + s_z²) − s_z)²)
    // (inverse.rs).
    let dir = tempfile::tempdir().unwrap();
    let d = repo().join("tests/data/leeward");
    let m = dir.path().join("m.csv");
    ok(measurements(
        &d.join("points.las"),
        &d.join("sbet.out"),
        &d.join("system.toml"),
        &m,
        &[],
    ));
    let (hm, rm) = read_csv(&m);
    let planar = dir.path().join("planar.csv");
    let keep: Vec<usize> = (0..hm.len()).filter(|&i| hm[i] != "along_angle").collect();
    let mut text = keep.iter().map(|&i| hm[i].as_str()).collect::<Vec<_>>().join(",") + "\n";
    for r in &rm {
        text += &(keep.iter().map(|&i| r[i].to_string()).collect::<Vec<_>>().join(",") + "\n");
    }
    std::fs::write(&planar, text).unwrap();
    let back = dir.path().join("back.csv");
    ok(georef(
        &planar,
        &d.join("sbet.out"),
        &d.join("system.toml"),
        &back,
        "utm:11n",
    ));
    let (hb, rb) = read_csv(&back);
    let mut las = alscal_formats::las_read::LasReader::open(d.join("points.las")).unwrap();
    let mut pts = Vec::new();
    las.next_chunk(&mut pts, 2000).unwrap();
    let crs = alscal_formats::crs::PointCrs::from_epsg(32611).unwrap();
    let mut worst: f64 = 0.0;
    let mut moved: f64 = 0.0;
    for ((p, m), b) in pts.iter().zip(&rm).zip(&rb) {
        // Compared in ECEF (UTM distances carry the point scale factor).
        let e0 = crs.to_ecef(p.xyz).unwrap();
        let e1 = crs
            .to_ecef([b[col(&hb, "easting")], b[col(&hb, "northing")], b[col(&hb, "height")]])
            .unwrap();
        // s = (s_x, s_y, s_z) with s_y = ρ sin α; the planar point is (0, s_y, √(s_x² + s_z²)).
        let r = m[col(&hm, "out_of_plane")];
        let rho = m[col(&hm, "range")];
        let s_y = rho * m[col(&hm, "scan_angle")].to_radians().sin();
        let s_z = (rho * rho - s_y * s_y - r * r).sqrt();
        let predicted = (r * r + ((r * r + s_z * s_z).sqrt() - s_z).powi(2)).sqrt();
        worst = worst.max(((e1 - e0).norm() - predicted).abs());
        moved = moved.max((e1 - e0).norm());
    }
    // CSV carries full precision; UTM ↔ geodetic round trips are sub-micrometre: 1 mm.
    eprintln!("leeward planar: points move up to {moved:.1} m, as predicted within {worst:.3e} m");
    assert!(moved > 100.0, "the residuals reach hundreds of metres: {moved}");
    assert!(worst < 1e-3, "worst {worst} m");
}

/// A synthetic survey: a 10 Hz trajectory over 20 s and random measurements.
fn synthetic(dir: &Path, time0: f64) -> (PathBuf, PathBuf, PathBuf) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let traj = dir.join("traj.csv");
    let mut t = String::from("time,lat,lon,height,roll,pitch,heading\n");
    for i in 0..=200 {
        let s = i as f64 * 0.1;
        t.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            time0 + s,
            37.7 + s * 4e-4,
            -119.0 + s * 3e-4,
            2500.0 + 3.0 * (s * 0.3).sin(),
            2.0 * (s * 0.5).sin(),
            1.0 + 0.5 * (s * 0.4).cos(),
            33.0 + 0.2 * s
        ));
    }
    std::fs::write(&traj, t).unwrap();
    let meas = dir.join("meas.csv");
    let mut m = String::from("time,range,scan_angle,intensity,return_number,strip\n");
    for i in 0..3000 {
        m.push_str(&format!(
            "{},{},{},{},{},{}\n",
            time0 + 0.05 + i as f64 * 19.9 / 3000.0,
            rng.random_range(800.0..3500.0),
            rng.random_range(-35.0..35.0),
            rng.random_range(0..60000),
            rng.random_range(1..5),
            7 + i / 1000
        ));
    }
    std::fs::write(&meas, m).unwrap();
    let system = dir.join("system.toml");
    std::fs::write(
        &system,
        "[trajectory]\nreference = \"antenna\"\n[lever_arms]\nscanner = [0.3, -0.1, 0.4]\nantenna = [-0.5, 0.2, -1.6]\n\
         [mounting]\nroll = 0.5\npitch = -0.3\nyaw = 1.0\n[errors]\nrange_bias = 0.05\nrange_scale_ppm = 30\n\
         scan_angle_offset = 0.02\nscan_angle_scale_ppm = 200\nscan_plane_tilt = 0.03\nboresight = [0.1, -0.2, 0.3]\n\
         ins_attitude = [0.01, 0.02, -0.03]\nlever_arm_scanner = [0.02, 0.01, -0.03]\nlever_arm_antenna = [0.0, 0.03, 0.01]\n\
         gnss_bias_ned = [0.1, -0.2, 0.05]\ntime_offset = 0.0003\n",
    )
    .unwrap();
    (traj, meas, system)
}

#[test]
fn synthetic_round_trip_reproduces_coordinates_and_measurements() {
    let dir = tempfile::tempdir().unwrap();
    let (traj, meas, system) = synthetic(dir.path(), 400000.0);
    for ext in ["las", "laz"] {
        let las = dir.path().join(format!("p.{ext}"));
        ok(georef(&meas, &traj, &system, &las, "utm"));
        let rec = dir.path().join("rec.csv");
        ok(measurements(&las, &traj, &system, &rec, &[]));
        // The recovered measurements are the original ones: the LAS stores coordinates to 0.1 mm
        // (rounding ≤ 0.05 mm per axis, 0.087 mm in 3D), which moves range and ρ·Δα by as much;
        // 1 mm beyond that resolution is the brief's bound.
        let (h0, r0) = read_csv(&meas);
        let (h1, r1) = read_csv(&rec);
        assert_eq!(r0.len(), r1.len());
        let bound = 1e-3 + 0.087e-3;
        for (a, b) in r0.iter().zip(&r1) {
            assert_eq!(a[col(&h0, "time")], b[col(&h1, "time")]);
            assert!((a[col(&h0, "range")] - b[col(&h1, "range")]).abs() < bound);
            let dang = (a[col(&h0, "scan_angle")] - b[col(&h1, "scan_angle")]).to_radians();
            assert!((dang * a[col(&h0, "range")]).abs() < bound);
            assert!(b[col(&h1, "out_of_plane")].abs() < bound);
            for c in ["intensity", "return_number", "strip"] {
                assert_eq!(a[col(&h0, c)], b[col(&h1, c)], "{c}");
            }
        }
        // Georeferencing the recovered measurements reproduces the points.
        let p0 = dir.path().join("p0.csv");
        let p1 = dir.path().join("p1.csv");
        ok(georef(&meas, &traj, &system, &p0, "ecef"));
        ok(georef(&rec, &traj, &system, &p1, "ecef"));
        let (_, q0) = read_csv(&p0);
        let (_, q1) = read_csv(&p1);
        let worst = q0
            .iter()
            .zip(&q1)
            .map(|(a, b)| ((a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2) + (a[3] - b[3]).powi(2)).sqrt())
            .fold(0.0, f64::max);
        eprintln!("{ext}: re-georeferenced points within {worst:.3e} m of the originals");
        assert!(worst < bound, "{ext}: worst {worst} m");
    }
}

#[test]
fn adjusted_standard_las_times_need_and_use_the_gps_week() {
    let dir = tempfile::tempdir().unwrap();
    // The LAS in adjusted standard GPS time: week 1660, second 400000 → 1660·604800 + 400000 − 1e9.
    let week = 1660u32;
    let adjusted0 = week as f64 * 604_800.0 - 1e9 + 400000.0;
    let (traj_adj, meas_adj, system) = synthetic(dir.path(), adjusted0);
    let las = dir.path().join("adj.las");
    ok(georef(&meas_adj, &traj_adj, &system, &las, "utm"));
    // The same trajectory in seconds of the week.
    let sub = dir.path().join("sow");
    std::fs::create_dir(&sub).unwrap();
    let (traj_sow, meas_sow, _) = synthetic(&sub, 400000.0);
    let rec = dir.path().join("rec.csv");
    let o = measurements(&las, &traj_sow, &system, &rec, &[]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--gps-week") && e.contains("adj.las"), "{e}");
    assert!(!rec.exists());
    ok(measurements(&las, &traj_sow, &system, &rec, &["--gps-week", "1660"]));
    let (h0, r0) = read_csv(&meas_sow);
    let (h1, r1) = read_csv(&rec);
    for (a, b) in r0.iter().zip(&r1) {
        // Adjusted times near 4e7 s carry 7e-9 s of f64 resolution, the conversion adds
        // one rounding: 1e-7 s; at 250 m/s that is 25 μm.
        assert!((a[col(&h0, "time")] - b[col(&h1, "time")]).abs() < 1e-7);
        assert!((a[col(&h0, "range")] - b[col(&h1, "range")]).abs() < 1.1e-3);
    }
    // A wrong week puts every point outside the trajectory: an error naming the point.
    let o = measurements(&las, &traj_sow, &system, &rec, &["--gps-week", "1661"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("point 1:") && e.contains("outside the trajectory"), "{e}");
}

#[test]
fn bad_inputs_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = repo().join("tests/data/leeward");
    let out = dir.path().join("m.csv");
    // Point format 0 has no GPS time.
    let o = measurements(
        &repo().join("tests/data/las/formats/pf0.las"),
        &d.join("sbet.out"),
        &d.join("system.toml"),
        &out,
        &[],
    );
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("pf0.las") && e.contains("no GPS time"), "{e}");
    // Points outside the trajectory's time span.
    let o = measurements(
        &repo().join("tests/data/las/mvk-thin.las"),
        &d.join("sbet.out"),
        &d.join("system.toml"),
        &out,
        &[],
    );
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("mvk-thin.las: point 1:") && e.contains("outside the trajectory"),
        "{e}"
    );
    assert!(!out.exists());
    // A LAS file without a CRS: said, not guessed.
    let o = measurements(
        &repo().join("tests/data/las/formats/nocrs.las"),
        &d.join("sbet.out"),
        &d.join("system.toml"),
        &out,
        &[],
    );
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("nocrs.las") && e.contains("no CRS"), "{e}");
    // Unsupported output extension.
    let o = measurements(
        &d.join("points.las"),
        &d.join("sbet.out"),
        &d.join("system.toml"),
        &dir.path().join("m.txt"),
        &[],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("must end in .csv, .alsm, .las or .laz"));
}

#[test]
fn geodetic_las_output_has_longitude_in_x() {
    // ASPRS LAS: a geographic CRS stores longitude as x, latitude as y.
    let dir = tempfile::tempdir().unwrap();
    let (traj, meas, system) = synthetic(dir.path(), 400000.0);
    let las = dir.path().join("g.las");
    ok(georef(&meas, &traj, &system, &las, "geodetic"));
    let csv = dir.path().join("g.csv");
    ok(georef(&meas, &traj, &system, &csv, "geodetic"));
    let (h, rows) = read_csv(&csv);
    let mut r = alscal_formats::las_read::LasReader::open(&las).unwrap();
    assert!(matches!(
        r.crs().unwrap().kind,
        alscal_formats::crs::PointKind::Geographic
    ));
    let mut pts = Vec::new();
    r.next_chunk(&mut pts, 10).unwrap();
    for (p, row) in pts.iter().zip(&rows) {
        // 1e-9 degree scale: half a step.
        assert!((p.xyz[0] - row[col(&h, "lon")]).abs() <= 0.5e-9 + 1e-12);
        assert!((p.xyz[1] - row[col(&h, "lat")]).abs() <= 0.5e-9 + 1e-12);
    }
}

/// A trajectory over a LAS file's points and times: 1 Hz, 3 km above their centroid, moving
/// slowly north-east (recovery works for any geometry; the residuals are then large).
fn trajectory_over(las: &Path, out: &Path) {
    let mut r = alscal_formats::las_read::LasReader::open(las).unwrap();
    let crs = r.crs().unwrap();
    let mut pts = Vec::new();
    let mut all = Vec::new();
    while r.next_chunk(&mut pts, 10_000).unwrap() > 0 {
        all.extend_from_slice(&pts);
    }
    let (t0, t1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
        (a.min(p.gps_time), b.max(p.gps_time))
    });
    let mut c = [0.0; 3];
    for p in &all {
        let e = crs.to_ecef(p.xyz).unwrap().to_array();
        for k in 0..3 {
            c[k] += e[k] / all.len() as f64;
        }
    }
    let g = alscal_model::geodesy::ecef_to_geodetic(&alscal_model::frames::Vector::from_array(c));
    let (lat, lon) = (g.lat.to_degrees(), g.lon.to_degrees());
    let mut t = String::from("time,lat,lon,height,roll,pitch,heading\n");
    let n = ((t1 - t0).ceil() as usize).max(1) + 2;
    for i in 0..=n {
        let s = i as f64 - 1.0;
        t.push_str(&format!(
            "{},{},{},{},1.0,-0.5,{}\n",
            t0 + s,
            lat + s * 1e-6,
            lon + s * 1e-6,
            g.height + 3000.0,
            45.0 + 0.01 * s
        ));
    }
    std::fs::write(out, t).unwrap();
}

#[test]
fn las_output_keeps_the_input_crs_scale_offset_and_classes() {
    // test1_4.las: a WKT VLR (NAD83(HARN) / New Mexico Central (ftUS) + NAVD88), copied verbatim;
    // mvk-thin.las: GeoTIFF keys (EPSG:26995 in US survey feet), written as WKT in feet.
    // The points are the input's: same integers (scale and offsets kept), same classes.
    let dir = tempfile::tempdir().unwrap();
    let system = synthetic(dir.path(), 400000.0).2;
    for name in ["test1_4.las", "mvk-thin.las"] {
        let input = repo().join("tests/data/las").join(name);
        let traj = dir.path().join("over.csv");
        trajectory_over(&input, &traj);
        let out = dir.path().join(format!("m-{name}"));
        ok(measurements(&input, &traj, &system, &out, &[]));
        let read = |p: &Path| {
            let mut r = alscal_formats::las_read::LasReader::open(p).unwrap();
            let (mut all, mut extra, mut buf, mut e) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            while r.next_chunk_with_extra(&mut buf, &mut e, 4096).unwrap() > 0 {
                all.extend_from_slice(&buf);
                extra.extend_from_slice(&e);
            }
            (r, all, extra)
        };
        let (ri, pi, _) = read(&input);
        let (ro, po, eo) = read(&out);
        let (ci, co) = (ri.crs().unwrap(), ro.crs().unwrap());
        assert_eq!(co.epsg, ci.epsg, "{name}");
        assert_eq!(co.horizontal_unit.metres, ci.horizontal_unit.metres, "{name}");
        assert_eq!(co.vertical_unit.metres, ci.vertical_unit.metres, "{name}");
        // mvk-thin.las cites NAVD88 in its GeoTIFF keys: the output WKT names it.
        assert_eq!(
            co.vertical_datum.as_deref(),
            ci.vertical_datum.as_deref().or(ci.vertical_citation.as_deref()),
            "{name}"
        );
        assert_eq!(ro.info().scale, ri.info().scale, "{name}");
        assert_eq!(ro.info().offset, ri.info().offset, "{name}");
        // The times are the input's, on its scale (test1_4: adjusted standard; mvk-thin: week).
        assert_eq!(ro.info().time_scale, ri.info().time_scale, "{name}");
        assert_eq!(po.len(), pi.len());
        for (a, b) in pi.iter().zip(&po) {
            assert_eq!(a.xyz, b.xyz, "{name}");
            assert_eq!(a.gps_time, b.gps_time);
            assert_eq!(a.classification, b.classification);
            assert_eq!(a.point_source_id, b.point_source_id);
        }
        // The recovered measurements are those of the CSV output of the same run.
        let csv = dir.path().join("m.csv");
        ok(measurements(&input, &traj, &system, &csv, &[]));
        let (h, rows) = read_csv(&csv);
        for (i, row) in rows.iter().enumerate() {
            // Four extra fields per point: range, recovered_scan_angle, out_of_plane, along_angle.
            assert_eq!(eo[4 * i], row[col(&h, "range")]);
            assert_eq!(eo[4 * i + 2], row[col(&h, "out_of_plane")]);
            assert_eq!(eo[4 * i + 3], row[col(&h, "along_angle")]);
        }
    }
}

#[test]
fn unwritable_input_crs_falls_back_to_utm_with_a_warning() {
    // leeward's points.las with its ProjLinearUnitsGeoKey (3076 = metre) turned into a
    // user-defined VerticalCSTypeGeoKey (4096 = 32767): readable (heights taken as ellipsoidal
    // metres), but the vertical CRS cannot be named in a WKT. The LAS output says so and is
    // written in WGS 84 / UTM instead, never labelled with a guess.
    let dir = tempfile::tempdir().unwrap();
    let d = repo().join("tests/data/leeward");
    let mut bytes = std::fs::read(d.join("points.las")).unwrap();
    let key = |id: u16, v: u16| [id, 0, 1, v].iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let (from, to) = (key(3076, 9001), key(4096, 32767));
    let at = bytes.windows(8).position(|w| w == from.as_slice()).unwrap();
    bytes[at..at + 8].copy_from_slice(&to);
    let las = dir.path().join("uservert.las");
    std::fs::write(&las, bytes).unwrap();
    let out = dir.path().join("m.las");
    let o = ok(measurements(
        &las,
        &d.join("sbet.out"),
        &d.join("system.toml"),
        &out,
        &[],
    ));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("warning") && e.contains("uservert.las") && e.contains("WGS 84 / UTM"),
        "{e}"
    );
    let mut r = alscal_formats::las_read::LasReader::open(&out).unwrap();
    assert_eq!(r.crs().unwrap().epsg, 32611);
    let mut src = alscal_formats::las_read::LasReader::open(d.join("points.las")).unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    src.next_chunk(&mut a, 2000).unwrap();
    r.next_chunk(&mut b, 2000).unwrap();
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(&b) {
        // The input is WGS 84 / UTM 11N already: UTM → ECEF → UTM is sub-micrometre, then the
        // 0.1 mm output scale rounds by at most 0.05 mm.
        for k in 0..3 {
            assert!((p.xyz[k] - q.xyz[k]).abs() <= 0.5e-4 + 1e-6);
        }
    }
}
