//! `alscal sensitivity` end to end: its outputs (names, headers, contents), per-point
//! displacements against an independent evaluation of the equation, design mode, and bad input
//! giving a one-line error naming the file, a non-zero exit and no output left behind.

use alscal_formats::system::read_system;
use alscal_formats::trajectory::read_trajectory;
use alscal_model::geodesy::{ecef_displacement_to_enu, ecef_to_geodetic};
use alscal_model::prelude::*;
use std::path::PathBuf;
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
            "time,lat,lon,height,roll,pitch,heading\n\
             100.0,37.0,-119.0,1000.0,0.5,-0.3,359.0\n\
             101.0,37.0005,-119.0,1001.0,0.7,-0.2,1.0\n\
             102.0,37.0010,-119.0,1002.0,0.6,-0.1,3.0\n",
        );
        let mut meas = String::from("time,range,scan_angle,strip\n");
        for i in 0..40 {
            let t = 100.05 + i as f64 * 0.045;
            let angle = -30.0 + 1.5 * i as f64;
            let range = 1000.0 / angle.to_radians().cos() + 3.0 * i as f64;
            meas.push_str(&format!("{t},{range},{angle},{}\n", 1 + i / 20));
        }
        c.write("meas.csv", &meas);
        c.write(
            "system.toml",
            "[lever_arms]\nscanner = [0.1, -0.2, 0.3]\nantenna = [-0.5, 0.0, -1.2]\n\
             [mounting]\nroll = 0.2\npitch = -0.1\nyaw = 0.0\n\
             [errors]\nboresight = [0.01, 0.02, 0.03]\nrange_bias = 0.01\ntime_offset = 0.0001\n",
        );
        c.write(
            "budget.toml",
            "[typical]\nboresight = [0.1, 0.1, 0.2]\n\"range_bias\" = 0.05\ntime_offset = 0.002\n",
        );
        c
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    fn write(&self, name: &str, text: &str) {
        std::fs::write(self.path(name), text).unwrap();
    }
    fn survey(&self, meas: &str, budget: &str, extra: &[&str]) -> std::process::Output {
        alscal()
            .arg("sensitivity")
            .arg("--trajectory")
            .arg(self.path("traj.csv"))
            .arg("--measurements")
            .arg(self.path(meas))
            .arg("--system")
            .arg(self.path("system.toml"))
            .arg("--budget")
            .arg(self.path(budget))
            .arg("--output")
            .arg(self.path("out"))
            .arg("--per-point")
            .arg(self.path("per_point.csv"))
            .arg("--quiet")
            .args(extra)
            .output()
            .unwrap()
    }
}

#[test]
fn survey_mode_writes_every_output_and_per_point_displacements_match_the_equation() {
    let c = Case::new();
    let out = c.survey("meas.csv", "budget.toml", &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["sensitivity.json", "sensitivity.csv", "correlation.json", "report.html"] {
        assert!(c.path("out").join(f).is_file(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.path("out/sensitivity.json")).unwrap()).unwrap();
    assert_eq!(json["points"], 40);
    assert_eq!(json["ranking"].as_array().unwrap().len(), 21);
    assert_eq!(json["parameters"].as_array().unwrap().len(), 21);
    assert_eq!(json["strips"].as_array().unwrap().len(), 2, "strips 1 and 2");
    // The budget's values are the ones evaluated.
    let p = |name: &str| {
        json["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap()
            .clone()
    };
    assert_eq!(p("boresight.yaw")["typical"], 0.2);
    assert_eq!(p("range_bias")["typical"], 0.05);
    assert_eq!(p("gnss_bias_ned.n")["typical"], 0.1);
    // A GNSS bias passes through: 0.1 m horizontal at every point, exact and first order. (The
    // up axis at a ground point 600 m from the trajectory point is tilted by 600 / 6.4e6 rad from
    // the aircraft's: 1e-5 of the bias may appear as vertical.)
    let g = &p("gnss_bias_ned.n");
    for k in ["exact", "first_order"] {
        assert!((g[k]["rms_horizontal"].as_f64().unwrap() - 0.1).abs() < 1e-9);
        assert!(g[k]["max_vertical"].as_f64().unwrap() < 1e-5);
    }
    let csv = std::fs::read_to_string(c.path("out/sensitivity.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("scope,parameter,unit,typical,exact_rms_horizontal"));
    assert_eq!(lines.count(), 21 * 3, "all points and two strips");
    let corr: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.path("out/correlation.json")).unwrap()).unwrap();
    assert!(!corr["recommended"].as_array().unwrap().is_empty());
    let html = std::fs::read_to_string(c.path("out/report.html")).unwrap();
    assert!(html.contains("<svg") && !html.contains("<script"));

    // Per point: time,parameter,de,dn,du, 21 rows per point, each the exact displacement
    // P*(p + p_typ) − P of an independent georeferencing with the model, in ENU at P. Both are
    // the same equation in double precision: 1e-7 m is rounding (the requirement is 0.1 mm,
    // docs/validation/sensitivity.md).
    let text = std::fs::read_to_string(c.path("per_point.csv")).unwrap();
    let mut rows = text.lines();
    assert_eq!(rows.next(), Some("time,parameter,de,dn,du"));
    let rows: Vec<&str> = rows.collect();
    assert_eq!(rows.len(), 40 * 21);
    let system = read_system(c.path("system.toml")).unwrap();
    let trajectory = read_trajectory(c.path("traj.csv")).unwrap();
    let budget = alscal_sensitivity::budget::ErrorBudget::from_path(&c.path("budget.toml")).unwrap();
    let meas = std::fs::read_to_string(c.path("meas.csv")).unwrap();
    let mut worst: f64 = 0.0;
    for (i, line) in meas.lines().skip(1).enumerate() {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let m = Measurement {
            time: v[0],
            range: v[1],
            scan_angle: v[2].to_radians(),
            along_angle: 0.0,
        };
        let base = Georeferencer::new(&system).point(&trajectory, &m).unwrap();
        let at = ecef_to_geodetic(&base);
        for (k, p) in Param::ALL.iter().enumerate() {
            let row: Vec<&str> = rows[i * 21 + k].split(',').collect();
            assert_eq!(row[1], p.name());
            assert_eq!(row[0].parse::<f64>().unwrap(), m.time);
            let mut e = system.errors;
            e[*p] += budget.typical(*p);
            let moved = Georeferencer::new(&system.with_errors(e))
                .point(&trajectory, &m)
                .unwrap();
            let d = ecef_displacement_to_enu(&(moved - base), &at).v;
            for j in 0..3 {
                worst = worst.max((row[2 + j].parse::<f64>().unwrap() - d[j]).abs());
            }
        }
    }
    assert!(worst < 1e-7, "worst per-point difference {worst:e} m");
}

#[test]
fn design_mode_needs_no_files_and_sweeps_height_and_scan_angle() {
    let dir = tempfile::tempdir().unwrap();
    let out = alscal()
        .args([
            "sensitivity",
            "--flying-height",
            "500",
            "--speed",
            "50",
            "--fov",
            "20",
            "--pulse-rate",
            "2000",
            "--scan-rate",
            "20",
            "--length",
            "100",
            "--sweep-heights",
            "300,600",
            "--quiet",
            "--output",
        ])
        .arg(dir.path().join("d"))
        .arg("--markdown")
        .arg(dir.path().join("d.md"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("d/sensitivity.json")).unwrap()).unwrap();
    let sweep = json["design"]["flying_height_sweep"].as_array().unwrap();
    assert_eq!(sweep.len(), 2);
    // A boresight pitch error's effect is proportional to the flying height: ×2 from 300 to 600 m.
    let k = Param::BoresightPitch.index();
    let ratio = sweep[1]["rms_3d"][k].as_f64().unwrap() / sweep[0]["rms_3d"][k].as_f64().unwrap();
    assert!((ratio - 2.0).abs() < 0.01, "{ratio}");
    // Scan angles from −10° to +10° in 1° steps; the range bias is 2 cm along the beam.
    let angles = json["design"]["scan_angle_sweep"].as_array().unwrap();
    assert_eq!(angles.len(), 21);
    let kr = Param::RangeBias.index();
    for a in angles {
        let alpha = a["scan_angle_deg"].as_f64().unwrap().to_radians();
        let v = a["vertical"][kr].as_f64().unwrap();
        assert!((v + 0.02 * alpha.cos()).abs() < 1e-4, "{alpha}: {v}");
    }
    assert!(std::fs::read_to_string(dir.path().join("d.md"))
        .unwrap()
        .contains("| 1 | `boresight."));
    for f in ["sensitivity.csv", "correlation.json", "report.html"] {
        assert!(dir.path().join("d").join(f).is_file(), "{f}");
    }
}

#[test]
fn bad_input_is_a_one_line_error_naming_the_file_with_no_output_left() {
    let c = Case::new();
    // An unknown budget key.
    c.write("typo.toml", "[typical]\nboresite = [0.1, 0.1, 0.1]\n");
    let out = c.survey("meas.csv", "typo.toml", &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("typo.toml") && err.contains("boresite"), "{err}");
    assert!(!c.path("out/sensitivity.json").exists() && !c.path("per_point.csv").exists());

    // A measurement outside the trajectory: the file and the record are named.
    c.write(
        "late.csv",
        "time,range,scan_angle\n100.5,1000,0\n101.0,1000,5\n150.0,1000,0\n",
    );
    let out = c.survey("late.csv", "budget.toml", &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("late.csv") && err.contains("record 3") && err.contains("outside"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!c.path("out").exists(), "no output directory left on failure");
    assert!(!c.path("per_point.csv").exists(), "no half-written per-point file");
    let leftovers: Vec<_> = std::fs::read_dir(c.dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");

    // Survey mode and design flags do not mix.
    let out = c.survey("meas.csv", "budget.toml", &["--flying-height", "900"]);
    assert!(!out.status.success());
}

#[test]
fn the_readme_design_example_runs_as_written_with_a_default_output_directory() {
    // `alscal sensitivity --flying-height 1000 --speed 60 --fov 60`, thinned for the test.
    let dir = tempfile::tempdir().unwrap();
    let out = alscal()
        .current_dir(dir.path())
        .args(["sensitivity", "--flying-height", "1000", "--speed", "60", "--fov", "60"])
        .args([
            "--pulse-rate",
            "1000",
            "--scan-rate",
            "10",
            "--length",
            "60",
            "--sweep-heights",
            "1000",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("alscal-sensitivity/sensitivity.json")).unwrap())
            .unwrap();
    assert_eq!(
        json["ranking"][0].as_str().unwrap().split('.').next(),
        Some("boresight")
    );
    // The summary on stderr names the largest effect and the recommendation.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("boresight.roll") && err.contains("recommended for calibration"),
        "{err}"
    );
}
