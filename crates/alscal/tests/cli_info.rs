//! `alscal info` on every real file of tests/data, checked against what the files' sources state
//! (tests/data/README.md, PDAL's and leeward's tests) and, for LAS, against laspy's reading
//! (tests/data/las/laspy_points.csv).

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn info(rel: &str) -> Value {
    let o = Command::new(env!("CARGO_BIN_EXE_alscal"))
        .args(["info", "--json"])
        .arg(repo().join(rel))
        .output()
        .unwrap();
    assert!(o.status.success(), "{rel}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn strips(v: &Value) -> Vec<u64> {
    v["strips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["point_source_id"].as_u64().unwrap())
        .collect()
}

#[test]
fn las_files_are_described_as_their_sources_state() {
    // README: 6,280 points, three flight lines, scan −30…27, State Plane feet.
    let v = info("tests/data/las/mvk-thin.las");
    assert_eq!(v["points"], 6280);
    assert_eq!(strips(&v).len(), 3);
    assert_eq!(v["scan_angle_deg"]["min"], -30.0);
    assert_eq!(v["scan_angle_deg"]["max"], 27.0);
    assert_eq!(v["crs"]["horizontal_unit"], "US survey foot");
    // README: LAS 1.4, point format 6, 1,000 points.
    let v = info("tests/data/las/test1_4.las");
    assert_eq!(
        (v["version"].as_str(), v["point_format"].as_u64(), v["points"].as_u64()),
        (Some("1.4"), Some(6), Some(1000))
    );
    // README: 5,658 points, LAS 1.1, adjusted GPS time, point sources 9077–9081, UTM 32.
    let v = info("tests/data/las/32-1-472-150-76.laz");
    assert_eq!(v["kind"], "LAZ");
    assert_eq!(v["version"], "1.1");
    assert_eq!(v["points"], 5658);
    assert_eq!(v["gps_time"]["scale"], "adjusted_standard");
    assert_eq!(strips(&v), vec![9077, 9078, 9079, 9080, 9081]);
    assert_eq!(v["crs"]["epsg"], 25832);
    // README: 1,325 points, LAS 1.2 format 3, UTM 11N, one flight line, returns 1–6, scan −30…29,
    // times within the SBET's second 400825–400826.
    let v = info("tests/data/leeward/points.las");
    assert_eq!(
        (v["version"].as_str(), v["point_format"].as_u64(), v["points"].as_u64()),
        (Some("1.2"), Some(3), Some(1325))
    );
    assert_eq!(v["crs"]["epsg"], 32611);
    assert_eq!(strips(&v).len(), 1);
    let returns: Vec<u64> = v["returns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["return_number"].as_u64().unwrap())
        .collect();
    assert_eq!(returns, vec![1, 2, 3, 4, 5, 6]);
    assert_eq!(
        (v["scan_angle_deg"]["min"].as_f64(), v["scan_angle_deg"]["max"].as_f64()),
        (Some(-30.0), Some(29.0))
    );
    let (t0, t1) = (
        v["gps_time"]["min"].as_f64().unwrap(),
        v["gps_time"]["max"].as_f64().unwrap(),
    );
    assert!(t0 >= 400825.0 && t1 <= 400826.0);
    // As laspy reads it: the points are not in time order; the first point is the one leeward's
    // tests state (tests/data/README.md), 400825.80571932, the earliest time 400825.10568986 and
    // the latest 400825.89946538. (alscal prints the shortest round-trip decimals; serde_json's
    // default parser, used here, may land one ulp (6e-11 s at 4e5 s) off them: 1e-9 s.)
    let near = |k: &str, t: f64| (v["gps_time"][k].as_f64().unwrap() - t).abs() < 1e-9;
    assert!(near("first_point", 400825.80571932) && near("last_point", 400825.12360973004));
    assert!(near("min", 400825.10568986) && near("max", 400825.89946538));
    // mvk-thin.las cites its heights' datum in VerticalCitationGeoKey (no VerticalCSTypeGeoKey).
    let v = info("tests/data/las/mvk-thin.las");
    assert_eq!(v["crs"]["vertical_citation"], "NAVD88 - Geoid03 (Feet)");
    assert!(v["crs"]["vertical_datum"].is_null());
    let v = info("tests/data/las/32-1-472-150-76.laz");
    assert_eq!(v["crs"]["vertical_datum"], "EPSG:5941");
    assert_eq!(v["crs"]["vertical_citation"], "NN2000");
    // The human text keeps a LAS scale's digits (test1_4.las: 1.16451354e-6 ft, laspy's value).
    let o = Command::new(env!("CARGO_BIN_EXE_alscal"))
        .arg("info")
        .arg(repo().join("tests/data/las/test1_4.las"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("scale: [0.00000116451354, 0.000001164510015, 0.000001003143236]"),
        "{text}"
    );
    let v = info("tests/data/las/formats/nocrs.las");
    assert!(v["crs"]["error"].as_str().unwrap().contains("no CRS"));
    let v = info("tests/data/leeward/points_ecef.las");
    assert_eq!(v["crs"]["epsg"], 4978);
    // One file per point format 0–10 (laspy-written).
    for pf in 0..=10 {
        let v = info(&format!("tests/data/las/formats/pf{pf}.las"));
        assert_eq!(v["point_format"], pf);
        assert_eq!(v["points"], 25);
        assert_eq!(v["gps_time"].is_null(), pf == 0 || pf == 2, "pf{pf}");
    }
}

#[test]
fn trajectories_measurements_and_systems_are_described() {
    // README: 200 SBET records at 200 Hz, 400825.00–400826.00.
    let v = info("tests/data/leeward/sbet.out");
    assert_eq!(v["records"], 200);
    assert!((v["rate_hz"].as_f64().unwrap() - 200.0).abs() < 0.01);
    assert_eq!(v["gaps"], 0);
    assert!((v["time"]["first"].as_f64().unwrap() - 400825.0).abs() < 0.01);
    // PDAL: two records.
    assert_eq!(info("tests/data/pdal-sbet/2-points.sbet")["records"], 2);
    let v = info("tests/data/leeward/system.toml");
    assert_eq!(v["kind"], "system");
    assert!((v["mounting_deg"]["pitch"].as_f64().unwrap() - 1.7637).abs() < 1e-4);
    // A measurement CSV and a trajectory CSV with a gap.
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("m.csv");
    std::fs::write(
        &m,
        "time,range,scan_angle,strip\n1.0,100.0,-5.0,3\n2.0,120.0,5.0,4\n2.5,130.0,6.0,4\n",
    )
    .unwrap();
    let v = info(m.to_str().unwrap());
    assert_eq!(v["records"], 3);
    assert_eq!(v["range_m"], serde_json::json!([100.0, 130.0]));
    assert_eq!(v["strips"].as_array().unwrap().len(), 2);
    let t = dir.path().join("t.csv");
    std::fs::write(
        &t,
        "time,lat,lon,height,roll,pitch,heading\n0,37,-119,1000,0,0,0\n1,37,-119,1000,0,0,0\n2,37,-119,1000,0,0,0\n5,37,-119,1000,0,0,0\n",
    )
    .unwrap();
    let v = info(t.to_str().unwrap());
    assert_eq!(v["gaps"], 1);
    assert_eq!(v["largest_gap"]["length_s"], 3.0);
}

#[test]
fn smrmsg_files_are_described() {
    use alscal_formats::smrmsg::{write_smrmsg, AccuracyRecord, ARCMIN};
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("smrmsg_flight.out");
    let recs: Vec<AccuracyRecord> = (0..100)
        .map(|i| AccuracyRecord {
            time: 400825.0 + i as f64 * 0.01,
            position_ned: [0.02, 0.03, 0.05 + i as f64 * 1e-3],
            velocity_ned: [0.001, 0.001, 0.002],
            attitude: [0.5 * ARCMIN, 0.5 * ARCMIN, 1.5 * ARCMIN],
        })
        .collect();
    write_smrmsg(&p, &recs).unwrap();
    let v = info(p.to_str().unwrap());
    assert_eq!(v["kind"], "SMRMSG accuracy");
    assert_eq!(v["records"], 100);
    assert!((v["rate_hz"].as_f64().unwrap() - 100.0).abs() < 1e-6);
    assert!((v["max_position_rms_ned_m"][2].as_f64().unwrap() - 0.149).abs() < 1e-12);
    // 1.5 arc minutes is 0.025°.
    assert!((v["max_attitude_rms_deg"][2].as_f64().unwrap() - 0.025).abs() < 1e-12);
}

#[test]
fn geotiff_dems_are_described_as_their_sources_state() {
    // README: 333×218 float32, geographic, about 10 m cells, origin (−87.509, 39.432), heights
    // 138–168 m, nodata −999999.
    let v = info("tests/data/dem/dem-hills.tiff");
    assert_eq!((v["columns"].as_u64(), v["rows"].as_u64()), (Some(333), Some(218)));
    assert!(v["crs"]["type"].as_str().unwrap().starts_with("geographic"));
    assert!((v["origin"][0].as_f64().unwrap() + 87.509).abs() < 1e-3);
    assert!((v["origin"][1].as_f64().unwrap() - 39.432).abs() < 1e-3);
    let h = &v["heights_m"];
    assert!(h[0].as_f64().unwrap() >= 138.0 && h[1].as_f64().unwrap() <= 169.0);
    assert!(v["nodata_cells"].as_u64().unwrap() > 0);
    // README: 1041×713, 25 m cells, UTM 32N (EPSG:32632), 26.0 × 17.8 km, heights 34–581 m.
    let v = info("tests/data/helios/dem_hd.tif");
    assert_eq!((v["columns"].as_u64(), v["rows"].as_u64()), (Some(1041), Some(713)));
    assert_eq!(v["crs"]["epsg"], 32632);
    assert_eq!(v["cell_size"][0], 25.0);
    let w = v["extent"]["max"][0].as_f64().unwrap() - v["extent"]["min"][0].as_f64().unwrap();
    assert!((w - 26_000.0).abs() < 30.0, "{w}");
    assert_eq!(v["heights_m"], serde_json::json!([34.0, 581.0]));
}

#[test]
fn bad_and_unknown_files_are_errors() {
    let o = Command::new(env!("CARGO_BIN_EXE_alscal"))
        .args(["info"])
        .arg(repo().join("tests/data/pdal-sbet/badfile.sbet"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("badfile.sbet") && e.contains("136-byte"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("x.xyz");
    std::fs::write(&f, "1 2 3").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_alscal"))
        .arg("info")
        .arg(&f)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown file type"));
}
