//! The LAS/LAZ reader against laspy (an independent implementation): every file of
//! tests/data/las (the real files from other projects and one file per point format 0–10, some
//! as LAZ) and tests/data/leeward reads, in chunks, with the coordinates and attributes laspy
//! reads (reference values made by scripts/make_las_fixtures.py).

use alscal_formats::crs::{PointKind, US_SURVEY_FOOT};
use alscal_formats::gpstime::TimeScale;
use alscal_formats::las_read::{LasReader, LasRecord};
use std::collections::BTreeMap;
use std::path::PathBuf;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn read_all(path: &std::path::Path, chunk: usize) -> (LasReader, Vec<LasRecord>) {
    let mut r = LasReader::open(path).unwrap_or_else(|e| panic!("{e}"));
    let mut all = Vec::new();
    let mut buf = Vec::new();
    while r.next_chunk(&mut buf, chunk).unwrap() > 0 {
        all.extend_from_slice(&buf);
    }
    (r, all)
}

#[test]
fn every_file_reads_as_laspy_reads_it() {
    let text = std::fs::read_to_string(repo().join("tests/data/las/laspy_points.csv")).unwrap();
    let mut by_file: BTreeMap<String, Vec<Vec<String>>> = BTreeMap::new();
    for line in text.lines().skip(1) {
        let f: Vec<String> = line.split(',').map(str::to_string).collect();
        by_file.entry(f[0].clone()).or_default().push(f);
    }
    assert!(by_file.len() >= 20, "{} files", by_file.len());
    let mut formats_seen = std::collections::BTreeSet::new();
    for (file, rows) in &by_file {
        // Chunks of 7 points exercise chunk boundaries.
        let (r, pts) = read_all(&repo().join(file), 7);
        formats_seen.insert(r.info().point_format);
        for row in rows {
            if row[1] == "count" {
                assert_eq!(pts.len() as u64, row[2].parse::<u64>().unwrap(), "{file}");
                assert_eq!(r.info().points, pts.len() as u64);
                continue;
            }
            let i: usize = row[1].parse().unwrap();
            let p = &pts[i];
            let num = |k: usize| row[k].parse::<f64>().unwrap();
            // Both readers compute offset + scale · integer in f64; they may differ in the last bit.
            for (a, k) in p.xyz.iter().zip(2..5) {
                assert!(
                    (a - num(k)).abs() <= 1e-9 * a.abs().max(1.0),
                    "{file} point {i}: {a} vs {}",
                    row[k]
                );
            }
            let t = num(5);
            assert!(
                t.is_nan() && p.gps_time.is_nan() || t == p.gps_time,
                "{file} point {i} time"
            );
            assert_eq!(p.intensity as f64, num(6), "{file} {i}");
            assert_eq!(p.return_number as f64, num(7), "{file} {i}");
            assert_eq!(p.number_of_returns as f64, num(8), "{file} {i}");
            assert_eq!(p.classification as f64, num(9), "{file} {i}");
            // laspy's 0.006° steps times 0.006 in f64, ours in f32: within f32 precision.
            assert!((p.scan_angle_deg - num(10)).abs() < 1e-5, "{file} {i}");
            assert_eq!(p.point_source_id as f64, num(11), "{file} {i}");
        }
    }
    assert_eq!(formats_seen, (0u8..=10).collect());
}

#[test]
fn header_facts_of_the_real_files() {
    let r = LasReader::open(repo().join("tests/data/las/mvk-thin.las")).unwrap();
    let i = r.info();
    assert_eq!((i.version, i.point_format, i.points), ((1, 2), 1, 6280));
    assert_eq!(i.time_scale, TimeScale::WeekSeconds);
    let crs = i.crs.as_ref().unwrap();
    assert_eq!(crs.epsg, 26995);
    assert_eq!(crs.horizontal_unit.metres, US_SURVEY_FOOT);

    let r = LasReader::open(repo().join("tests/data/las/test1_4.las")).unwrap();
    let i = r.info();
    assert_eq!((i.version, i.point_format, i.points), ((1, 4), 6, 1000));
    assert_eq!(i.time_scale, TimeScale::AdjustedStandard);
    assert_eq!(i.crs.as_ref().unwrap().epsg, 2903);

    let r = LasReader::open(repo().join("tests/data/las/32-1-472-150-76.laz")).unwrap();
    let i = r.info();
    assert!(i.compressed);
    assert_eq!((i.version, i.point_format, i.points), ((1, 1), 1, 5658));
    assert_eq!(i.crs.as_ref().unwrap().epsg, 25832);

    let r = LasReader::open(repo().join("tests/data/leeward/points.las")).unwrap();
    let crs = r.info().crs.as_ref().unwrap();
    assert_eq!(crs.epsg, 32611);
    assert!(matches!(crs.kind, PointKind::Utm(_)));
    let r = LasReader::open(repo().join("tests/data/leeward/points_ecef.las")).unwrap();
    assert!(matches!(r.info().crs.as_ref().unwrap().kind, PointKind::Ecef));
}

#[test]
fn leeward_ecef_file_agrees_with_utm_file_through_the_crs() {
    // points_ecef.las (PDAL) holds the same points as points.las in ECEF: our UTM → ECEF must
    // agree to the files' 1 cm resolution (half a step per axis on each side: 1.7 cm worst case).
    let (a, pa) = read_all(&repo().join("tests/data/leeward/points.las"), 1000);
    let (b, pb) = read_all(&repo().join("tests/data/leeward/points_ecef.las"), 1000);
    let (ca, cb) = (a.crs().unwrap(), b.crs().unwrap());
    assert_eq!(pa.len(), pb.len());
    let mut worst: f64 = 0.0;
    for (p, q) in pa.iter().zip(&pb) {
        assert_eq!(p.gps_time, q.gps_time);
        let e = ca.to_ecef(p.xyz).unwrap() - cb.to_ecef(q.xyz).unwrap();
        worst = worst.max(e.norm());
    }
    assert!(worst < 0.02, "worst {worst} m");
}

#[test]
fn truncated_and_garbage_files_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let src = std::fs::read(repo().join("tests/data/leeward/points.las")).unwrap();
    let cut = dir.path().join("cut.las");
    std::fs::write(&cut, &src[..src.len() - 500]).unwrap();
    let mut r = LasReader::open(&cut).unwrap();
    let mut buf = Vec::new();
    let e = loop {
        match r.next_chunk(&mut buf, 100) {
            Ok(0) => panic!("truncation not detected"),
            Ok(_) => {}
            Err(e) => break e.to_string(),
        }
    };
    assert!(e.contains("cut.las"), "{e}");
    let junk = dir.path().join("junk.las");
    std::fs::write(&junk, b"this is not a las file at all").unwrap();
    let e = LasReader::open(&junk).unwrap_err().to_string();
    assert!(e.contains("junk.las") && e.contains("LAS"), "{e}");
}

#[test]
fn corrupt_laz_data_is_an_error_not_a_panic() {
    // Byte 2075 of pf8.laz set to 0 (found by a scan over single-byte damage) makes laz 0.13's
    // point 6 GPS-time model overflow an integer multiplication: a panic in builds with overflow
    // checks (debug), wrapped arithmetic in release. Either way the reader must not panic.
    let mut bytes = std::fs::read(repo().join("tests/data/las/formats/pf8.laz")).unwrap();
    bytes[2075] = 0;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("damaged.laz");
    std::fs::write(&p, &bytes).unwrap();
    let mut r = LasReader::open(&p).unwrap();
    let mut buf = Vec::new();
    let mut error = None;
    for _ in 0..10 {
        match r.next_chunk(&mut buf, 100) {
            Ok(0) => break,
            Ok(_) => {}
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        }
    }
    if cfg!(debug_assertions) {
        let e = error.expect("the overflow is caught and reported");
        assert!(e.contains("damaged.laz") && e.contains("decoder failed"), "{e}");
        // And the reader stays stopped.
        assert!(r.next_chunk(&mut buf, 100).is_err());
    }
}

#[test]
fn scaled_extra_bytes_read_as_laspy_reads_them() {
    // extra_scaled.las (scripts/make_extra_bytes_fixture.py): descriptors with scale and offset,
    // scale only, offset only (the unused slot holding a wrong 777 that must be ignored), a
    // 3-element array (sized, not decoded) and unscaled fields; laspy's values in the CSV.
    let d = repo().join("tests/data/las/formats");
    let mut r = LasReader::open(d.join("extra_scaled.las")).unwrap();
    let fields = r.info().extra_bytes.clone();
    let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        ["sigma_u16", "depth_i32", "flag_u8", "vec3", "range_f64", "angle_i16"]
    );
    assert_eq!((fields[1].scale, fields[1].offset), (Some(1e-3), None));
    assert_eq!((fields[2].scale, fields[2].offset), (None, Some(-5.0)));
    assert_eq!(fields[3].size, 24);
    assert_eq!(r.info().extra_bytes_len, 0);
    let text = std::fs::read_to_string(d.join("extra_scaled.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let (mut recs, mut vals) = (Vec::new(), Vec::new());
    assert_eq!(r.next_chunk_with_extra(&mut recs, &mut vals, 100).unwrap(), rows.len());
    let k = fields.len();
    for (i, row) in rows.iter().enumerate() {
        for (c, name) in header.iter().enumerate().skip(1) {
            let j = names.iter().position(|n| n == name).unwrap();
            let (ours, laspy) = (vals[i * k + j], row[c]);
            // Both compute raw · scale + offset in f64: the same operations, the same rounding;
            // 1e-12 relative allows a fused multiply-add on either side.
            assert!(
                (ours - laspy).abs() <= 1e-12 * laspy.abs().max(1.0),
                "point {i} {name}: alscal {ours}, laspy {laspy}"
            );
        }
        assert!(vals[i * k + 3].is_nan(), "arrays are not decoded");
    }
}

#[test]
fn statistics_agree_with_the_points_they_summarise() {
    for name in ["mvk-thin.las", "test1_4.las", "32-1-472-150-76.laz"] {
        let path = repo().join("tests/data/las").join(name);
        let (_, points) = read_all(&path, 1 << 20);
        let s = LasReader::open(&path).unwrap().statistics().unwrap();
        assert_eq!(s.points, points.len() as u64, "{name}");
        let [lo, hi] = s.bounds.unwrap();
        for p in &points {
            for k in 0..3 {
                assert!(lo[k] <= p.xyz[k] && p.xyz[k] <= hi[k], "{name}");
            }
        }
        assert!(points.iter().any(|p| p.xyz[2] == lo[2]) && points.iter().any(|p| p.xyz[2] == hi[2]));
        assert_eq!(s.strips.values().sum::<u64>(), s.points);
        assert_eq!(s.returns.values().sum::<u64>(), s.points);
        let times: Vec<f64> = points.iter().map(|p| p.gps_time).filter(|t| t.is_finite()).collect();
        match s.gps_time {
            Some(t) => {
                assert_eq!(t.first_point, times[0]);
                assert_eq!(t.last_point, *times.last().unwrap());
                assert_eq!(t.min, times.iter().cloned().fold(f64::INFINITY, f64::min));
                assert_eq!(t.max, times.iter().cloned().fold(f64::NEG_INFINITY, f64::max));
            }
            None => assert!(times.is_empty(), "{name}"),
        }
    }
}
