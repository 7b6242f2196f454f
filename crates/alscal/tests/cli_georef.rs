//! `alscal georef` end to end: outputs, and every kind of bad input giving a
//! one-line error naming the file and record, a non-zero exit, no panic and no output left.

use std::path::{Path, PathBuf};
use std::process::Command;

fn alscal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_alscal"))
}

struct Case {
    dir: tempfile::TempDir,
}

impl Case {
    fn new() -> Self {
        let c = Case {
            dir: tempfile::tempdir().unwrap(),
        };
        c.write(
            "traj.csv",
            "time,lat,lon,height,roll,pitch,heading,extra\n\
             100.0,37.0,-119.0,1000.0,0.5,-0.3,359.0,x\n\
             101.0,37.0005,-119.0,1001.0,0.7,-0.2,1.0,y\n\
             102.0,37.0010,-119.0,1002.0,0.6,-0.1,3.0,z\n",
        );
        c.write(
            "meas.csv",
            "time,range,scan_angle,intensity,return_number,strip\n\
             100.5,1000.0,0.0,10,1,7\n\
             101.2,1200.5,-25.0,20,2,7\n\
             101.9,900.25,30.0,30,1,8\n",
        );
        c.write(
            "system.toml",
            "[lever_arms]\nscanner = [0.1, 0.0, 0.2]\n[errors]\nboresight = [0.01, 0.02, 0.03]\n",
        );
        c
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    fn write(&self, name: &str, text: &str) {
        std::fs::write(self.path(name), text).unwrap();
    }
    fn georef(&self, traj: &str, meas: &str, system: &str, out: &Path, extra: &[&str]) -> std::process::Output {
        alscal()
            .arg("georef")
            .arg("--trajectory")
            .arg(self.path(traj))
            .arg("--measurements")
            .arg(self.path(meas))
            .arg("--system")
            .arg(self.path(system))
            .arg("--output")
            .arg(out)
            .arg("--quiet")
            .args(extra)
            .output()
            .unwrap()
    }
    /// Runs, expects failure with a single error line containing all `needles`, and no output file.
    fn fails(&self, traj: &str, meas: &str, system: &str, needles: &[&str]) {
        let out = self.path("out.csv");
        let o = self.georef(traj, meas, system, &out, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "expected failure: {err}");
        assert_eq!(o.status.code(), Some(1), "exit code (101 would be a panic): {err}");
        assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
        for n in needles {
            assert!(err.contains(n), "'{n}' not in: {err}");
        }
        assert!(!out.exists(), "output left behind");
        let left: Vec<_> = std::fs::read_dir(self.dir.path())
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(left.is_empty(), "temporary files left: {left:?}");
    }
}

#[test]
fn csv_output_has_the_contract_columns_and_carries_attributes() {
    let c = Case::new();
    for (crs, header) in [
        (None, "time,x,y,z,intensity,return_number,strip"),
        (Some("geodetic"), "time,lat,lon,height,intensity,return_number,strip"),
        (
            Some("utm"),
            "time,easting,northing,height,intensity,return_number,strip",
        ),
        (
            Some("EPSG:32611"),
            "time,easting,northing,height,intensity,return_number,strip",
        ),
    ] {
        let out = c.path("pts.csv");
        let extra: Vec<&str> = crs.map(|s| vec!["--crs", s]).unwrap_or_default();
        let o = c.georef("traj.csv", "meas.csv", "system.toml", &out, &extra);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(&out).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), header);
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[1][0], 101.2);
        assert_eq!(&rows[2][4..], &[30.0, 1.0, 8.0]);
        match crs {
            None => {
                let r = (rows[0][1].powi(2) + rows[0][2].powi(2) + rows[0][3].powi(2)).sqrt();
                assert!((6.3e6..6.4e6).contains(&r));
            }
            Some("geodetic") => {
                // Nadir-ish point from 1000.5 m: about 0.5 m above the ellipsoid (tilted by roll/pitch).
                assert!((rows[0][1] - 37.00025).abs() < 1e-3 && (rows[0][2] + 119.0).abs() < 1e-3);
                assert!(rows[0][3].abs() < 2.0, "{}", rows[0][3]);
            }
            _ => assert!((rows[0][1] - 322_000.0).abs() < 5_000.0 && (rows[0][2] - 4_096_000.0).abs() < 5_000.0),
        }
    }
}

#[test]
fn las_and_laz_outputs_are_written() {
    let c = Case::new();
    for name in ["pts.las", "pts.laz"] {
        let out = c.path(name);
        let o = c.georef("traj.csv", "meas.csv", "system.toml", &out, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(&bytes[..4], b"LASF");
        assert_eq!((bytes[24], bytes[25]), (1, 4)); // LAS 1.4
    }
}

#[test]
fn malformed_row() {
    let c = Case::new();
    c.write("bad.csv", "time,range,scan_angle\n100.5,1000,0\n100.6,10x0,0\n");
    c.fails(
        "traj.csv",
        "bad.csv",
        "system.toml",
        &["bad.csv", "record 2", "range '10x0' is not a number"],
    );
}

#[test]
fn nan_value() {
    let c = Case::new();
    c.write("nan.csv", "time,range,scan_angle\n100.5,1000,0\n100.6,1000,NaN\n");
    c.fails(
        "traj.csv",
        "nan.csv",
        "system.toml",
        &["nan.csv", "record 2", "scan_angle is not finite"],
    );
}

#[test]
fn measurement_outside_trajectory() {
    let c = Case::new();
    c.write(
        "late.csv",
        "time,range,scan_angle\n100.5,1000,0\n101.0,1000,0\n102.5,1000,0\n",
    );
    c.fails(
        "traj.csv",
        "late.csv",
        "system.toml",
        &[
            "late.csv",
            "record 3",
            "102.5",
            "outside the trajectory",
            "100.000000",
            "102.000000",
        ],
    );
}

#[test]
fn non_increasing_trajectory_times() {
    let c = Case::new();
    c.write(
        "t.csv",
        "time,lat,lon,height,roll,pitch,heading\n1,37,-119,1000,0,0,0\n2,37,-119,1000,0,0,0\n2,37,-119,1000,0,0,0\n",
    );
    c.fails(
        "t.csv",
        "meas.csv",
        "system.toml",
        &["t.csv", "record 3", "does not increase"],
    );
}

#[test]
fn truncated_sbet() {
    let c = Case::new();
    let sbet =
        std::fs::read(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/leeward/sbet.out")).unwrap();
    std::fs::write(c.path("cut.sbet"), &sbet[..sbet.len() - 40]).unwrap();
    c.fails(
        "cut.sbet",
        "meas.csv",
        "system.toml",
        &["cut.sbet", "truncated", "136-byte records"],
    );
}

#[test]
fn unknown_toml_key() {
    let c = Case::new();
    c.write("typo.toml", "[errors]\nboresigth = [0.1, 0.0, 0.0]\n");
    c.fails("traj.csv", "meas.csv", "typo.toml", &["typo.toml", "errors.boresigth"]);
}

#[test]
fn unwritable_output_path() {
    let c = Case::new();
    let out = PathBuf::from("/nonexistent-dir/out.csv");
    let o = c.georef("traj.csv", "meas.csv", "system.toml", &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("/nonexistent-dir/out.csv") && err.trim().lines().count() == 1,
        "{err}"
    );
}

#[test]
fn missing_input_file() {
    let c = Case::new();
    c.fails("nope.csv", "meas.csv", "system.toml", &["nope.csv", "No such file"]);
    // The cause is said once, not once by the library and again by the binary.
    let o = c.georef("nope.csv", "meas.csv", "system.toml", &c.path("o.csv"), &[]);
    assert_eq!(String::from_utf8_lossy(&o.stderr).matches("No such file").count(), 1);
}

#[test]
fn failure_mid_stream_leaves_no_las_behind() {
    // The LAS writer runs on its own thread: an error in a later chunk must still remove its
    // temporary file. 300 000 good pulses (more than one chunk), then one outside the trajectory.
    let c = Case::new();
    let mut text = String::from("time,range,scan_angle\n");
    for i in 0..300_000 {
        text.push_str(&format!(
            "{},1000,{}\n",
            100.0 + i as f64 * 6e-6,
            (i % 60) as f64 - 30.0
        ));
    }
    text.push_str("150.0,1000,0\n");
    c.write("long.csv", &text);
    let out = c.path("out.las");
    let o = c.georef("traj.csv", "long.csv", "system.toml", &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("record 300001") && err.contains("outside the trajectory"),
        "{err}"
    );
    assert!(!out.exists());
    let left: Vec<_> = std::fs::read_dir(c.dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

#[test]
fn projected_epsg_output_through_the_projection_database() {
    // NAD83 / UTM 11N (EPSG:26911) goes through proj4rs; WGS 84 / UTM 11N through alscal's own
    // Krüger series. NAD83 is realised here with a zero datum shift and GRS80 differs from WGS84 by
    // 0.1 mm in the semi-minor axis: the two must agree to 1 mm.
    let c = Case::new();
    let read = |name: &str| -> Vec<Vec<f64>> {
        let text = std::fs::read_to_string(c.path(name)).unwrap();
        text.lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    for (crs, name) in [("EPSG:26911", "nad83.csv"), ("utm:11n", "wgs84.csv")] {
        let o = c.georef("traj.csv", "meas.csv", "system.toml", &c.path(name), &["--crs", crs]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let header = std::fs::read_to_string(c.path("nad83.csv")).unwrap();
    assert!(header.starts_with("time,easting,northing,height"));
    for (a, b) in read("nad83.csv").iter().zip(read("wgs84.csv")) {
        assert!((a[1] - b[1]).abs() < 1e-3 && (a[2] - b[2]).abs() < 1e-3, "{a:?} {b:?}");
        assert!((a[3] - b[3]).abs() < 1e-9);
    }
    let o = c.georef(
        "traj.csv",
        "meas.csv",
        "system.toml",
        &c.path("x.csv"),
        &["--crs", "EPSG:999999"],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unsupported EPSG code 999999"));
}
