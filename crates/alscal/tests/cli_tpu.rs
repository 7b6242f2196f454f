//! `alscal tpu` end to end: the leeward flight from LAS, measurements from CSV with an
//! independent check of the numbers, Monte Carlo, determinism, and bad inputs giving an error
//! naming the file and the problem, a non-zero exit and no output left.

use std::path::{Path, PathBuf};
use std::process::Command;

fn alscal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_alscal"))
}

fn leeward(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/leeward")
        .join(name)
}

fn run(args: &[&std::ffi::OsStr]) -> std::process::Output {
    alscal().arg("tpu").args(args).arg("--quiet").output().unwrap()
}

fn rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    (
        header,
        lines.map(|l| l.split(',').map(String::from).collect()).collect(),
    )
}

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn leeward_las_gives_per_point_sigmas_summary_report_and_monte_carlo() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tpu.csv");
    let o = run(&[
        "--las".as_ref(),
        leeward("points.las").as_os_str(),
        "--trajectory".as_ref(),
        leeward("sbet.out").as_os_str(),
        "--system".as_ref(),
        leeward("system.toml").as_os_str(),
        "--uncertainty".as_ref(),
        leeward("uncertainty.toml").as_os_str(),
        "--output".as_ref(),
        out.as_os_str(),
        "--monte-carlo".as_ref(),
        "2000".as_ref(),
        "--mc-pulses".as_ref(),
        "5".as_ref(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, r) = rows(&out);
    assert_eq!(r.len(), 1325);
    let f = |row: &Vec<String>, name: &str| row[col(&h, name)].parse::<f64>().unwrap();
    for row in &r {
        let (se, sn, su) = (f(row, "sigma_east"), f(row, "sigma_north"), f(row, "sigma_up"));
        // Columns are printed to 0.01 mm: the relations hold to that rounding.
        assert!((f(row, "sigma_horizontal") - se.hypot(sn)).abs() < 2e-5);
        assert!((f(row, "sigma_vertical") - su).abs() < 1e-9);
        assert!((f(row, "horizontal_95") - 2.4477 / 2f64.sqrt() * se.hypot(sn)).abs() < 5e-5);
        assert!((f(row, "vertical_95") - 1.96 * su).abs() < 5e-5);
        // The level-ground incidence is the off-nadir angle: leeward's scan ±30° plus attitude.
        let inc = f(row, "incidence");
        assert!((0.0..35.0).contains(&inc), "{inc}");
        assert_eq!(row[col(&h, "strip")], "36");
        // Points are near leeward's (37.76°, −119.04°): the swath is ±2.5 km wide.
        assert!((f(row, "latitude") - 37.757).abs() < 0.05 && (f(row, "longitude") + 119.042).abs() < 0.05);
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("tpu.summary.json")).unwrap()).unwrap();
    assert_eq!(s["points"], 1325);
    assert_eq!(s["strips"][0]["strip"], 36);
    let mc = &s["monte_carlo"];
    assert_eq!(mc["pulses"].as_array().unwrap().len(), 5);
    // 2000 samples: σ standard error 1.6 %; 5 % is 3 standard errors.
    assert!(mc["worst_relative_difference"].as_f64().unwrap() < 0.05, "{mc}");
    let page = std::fs::read_to_string(dir.path().join("tpu.html")).unwrap();
    assert!(page.contains("<svg") && page.contains("Monte Carlo") && !page.contains("<script"));
}

/// LAS output: the σ as f32 extra bytes equal the CSV's, points in UTM with their GPS times.
#[test]
fn las_output_carries_the_sigmas_as_extra_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let base = |out: &Path| {
        run(&[
            "--las".as_ref(),
            leeward("points.las").as_os_str(),
            "--trajectory".as_ref(),
            leeward("sbet.out").as_os_str(),
            "--system".as_ref(),
            leeward("system_fitted.toml").as_os_str(),
            "--uncertainty".as_ref(),
            leeward("uncertainty.toml").as_os_str(),
            "--output".as_ref(),
            out.as_os_str(),
        ])
    };
    let (csv, laz) = (dir.path().join("t.csv"), dir.path().join("t.laz"));
    assert!(base(&csv).status.success());
    let o = base(&laz);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, r) = rows(&csv);
    let mut reader = las::Reader::from_path(&laz).unwrap();
    let names: Vec<String> = reader
        .header()
        .vlrs()
        .iter()
        .filter(|v| v.record_id == 4)
        .flat_map(|v| {
            v.data
                .chunks(192)
                .map(|d| String::from_utf8_lossy(&d[4..36]).trim_end_matches('\0').to_string())
        })
        .collect();
    assert_eq!(
        names,
        [
            "sigma_east",
            "sigma_north",
            "sigma_up",
            "sigma_horizontal",
            "sigma_vertical",
            "horizontal_95",
            "vertical_95",
            "incidence"
        ]
    );
    let data = reader.read_all().unwrap();
    let pts: Vec<las::Point> = data.points().map(|p| p.unwrap()).collect();
    assert_eq!(pts.len(), r.len());
    for (p, row) in pts.iter().zip(&r) {
        let f = |k: usize| f32::from_le_bytes(p.extra_bytes[4 * k..4 * k + 4].try_into().unwrap()) as f64;
        for (k, name) in [
            "sigma_east",
            "sigma_north",
            "sigma_up",
            "sigma_horizontal",
            "sigma_vertical",
            "horizontal_95",
            "vertical_95",
            "incidence",
        ]
        .iter()
        .enumerate()
        {
            let c: f64 = row[col(&h, name)].parse().unwrap();
            // CSV rounds to 1e-5 m (1e-3 deg), f32 to 6e-8 relative.
            assert!((f(k) - c).abs() < 1e-3, "{name}: {} vs {c}", f(k));
        }
        assert!((p.gps_time.unwrap() - row[col(&h, "time")].parse::<f64>().unwrap()).abs() < 1e-5);
        assert_eq!(p.point_source_id, 36);
        // UTM zone 11 north (the first point's): leeward's points are near (320 km, 4181 km).
        assert!(
            (p.x - 320_000.0).abs() < 5_000.0 && (p.y - 4_181_000.0).abs() < 5_000.0,
            "{} {}",
            p.x,
            p.y
        );
    }
}

struct Synthetic {
    dir: tempfile::TempDir,
}

impl Synthetic {
    fn new() -> Self {
        let s = Synthetic {
            dir: tempfile::tempdir().unwrap(),
        };
        // 10 s of level flight north at 1000 m, 10 Hz epochs.
        let mut traj = String::from("time,lat,lon,height,roll,pitch,heading\n");
        for i in 0..=100 {
            let t = 100.0 + i as f64 * 0.1;
            traj += &format!("{t},{},8.0,1000.0,0.0,0.0,0.0\n", 47.0 + 60.0 * (t - 100.0) / 111_200.0);
        }
        s.write("traj.csv", &traj);
        // A 60 × 20 grid of pulses: ±30° every ~1° (17–23 m apart), 20 lines 9 m apart.
        let mut meas = String::from("time,range,scan_angle,intensity,return_number,strip\n");
        for line in 0..20 {
            for k in 0..60 {
                let a = -30.0 + 60.0 * k as f64 / 59.0;
                let t = 101.0 + line as f64 * 0.15 + k as f64 * 0.001;
                meas += &format!(
                    "{t},{},{a},1,1,{}\n",
                    1000.0 / f64::cos(a * std::f64::consts::PI / 180.0),
                    1 + line / 10
                );
            }
        }
        s.write("meas.csv", &meas);
        s.write("system.toml", "[lever_arms]\nscanner = [0.0, 0.0, 0.0]\n");
        s
    }
    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
    fn write(&self, name: &str, text: &str) {
        std::fs::write(self.path(name), text).unwrap();
    }
    fn tpu(&self, uncertainty: &str, out: &str, extra: &[&str]) -> std::process::Output {
        self.write("u.toml", uncertainty);
        let mut c = alscal();
        c.arg("tpu")
            .arg("--trajectory")
            .arg(self.path("traj.csv"))
            .arg("--measurements")
            .arg(self.path("meas.csv"))
            .arg("--system")
            .arg(self.path("system.toml"))
            .arg("--uncertainty")
            .arg(self.path("u.toml"))
            .arg("--output")
            .arg(self.path(out))
            .arg("--quiet")
            .args(extra);
        c.output().unwrap()
    }
}

#[test]
fn measurements_input_gives_the_expected_sigmas_for_simple_models() {
    let s = Synthetic::new();
    // GNSS noise alone passes through: σ_E, σ_N, σ_U are the GNSS east, north, down sigmas.
    let o = s.tpu("[gnss]\nnorth = 0.03\neast = 0.04\ndown = 0.07\n", "a.csv", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, r) = rows(&s.path("a.csv"));
    assert_eq!(r.len(), 1200);
    let f = |row: &Vec<String>, name: &str| row[col(&h, name)].parse::<f64>().unwrap();
    for row in &r {
        // ENU at the point vs NED at the aircraft: ≤ 1e-4 rad apart over 600 m; printed to 1e-5 m.
        assert!((f(row, "sigma_east") - 0.04).abs() < 2e-5);
        assert!((f(row, "sigma_north") - 0.03).abs() < 2e-5);
        assert!((f(row, "sigma_up") - 0.07).abs() < 2e-5);
    }
    // Range noise alone over level flight at 1000 m: along the beam, so σ_U = σ_r cos α and
    // σ_E = σ_r sin α (heading north, positive scan angle to the east).
    let o = s.tpu("[range]\nsigma = 0.05\n", "b.csv", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, r) = rows(&s.path("b.csv"));
    let text = std::fs::read_to_string(s.path("meas.csv")).unwrap();
    for (row, m) in r.iter().zip(text.lines().skip(1)) {
        let a = m.split(',').nth(2).unwrap().parse::<f64>().unwrap().to_radians();
        let g = |name: &str| row[col(&h, name)].parse::<f64>().unwrap();
        assert!((g("sigma_up") - 0.05 * a.cos()).abs() < 2e-5, "{} {a}", g("sigma_up"));
        assert!((g("sigma_east") - 0.05 * a.sin().abs()).abs() < 2e-5);
        assert!(g("sigma_north") < 2e-5);
    }
    // PCA normals on the flat grid: incidence equals the scan angle (level terrain), as with the
    // vertical normal, to the PCA's accuracy (points are exact: 0.1°).
    let o = s.tpu(
        "[range]\nsigma = 0.02\n[footprint]\nbeam_divergence = 0.5\nnormals = \"pca\"\nneighbours = 8\n",
        "c.csv",
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, r) = rows(&s.path("c.csv"));
    for (row, m) in r.iter().zip(text.lines().skip(1)) {
        let a = m.split(',').nth(2).unwrap().parse::<f64>().unwrap();
        let inc = row[col(&h, "incidence")].parse::<f64>().unwrap();
        assert!((inc - a.abs()).abs() < 0.1, "{inc} vs {a}");
    }
    let sj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.path("c.summary.json")).unwrap()).unwrap();
    assert_eq!(sj["strips"].as_array().unwrap().len(), 2);
    assert_eq!(sj["pca_fallback_to_vertical"], 0);
}

/// Per-epoch sigmas from an SMRMSG file replace [gnss] and [ins], interpolated to each pulse; a
/// calibration covariance gives the same σ as the equivalent uncertainty-file entry.
#[test]
fn smrmsg_and_calibration_sources_are_used() {
    use alscal_formats::smrmsg::{write_smrmsg, AccuracyRecord};
    let s = Synthetic::new();
    // North RMS ramps 0.01 → 0.11 m over 100–110 s; east and down constant; no attitude RMS.
    let recs: Vec<AccuracyRecord> = (0..=10)
        .map(|i| AccuracyRecord {
            time: 100.0 + i as f64,
            position_ned: [0.01 + 0.01 * i as f64, 0.04, 0.07],
            velocity_ned: [0.0; 3],
            attitude: [0.0; 3],
        })
        .collect();
    write_smrmsg(s.path("smrmsg.out"), &recs).unwrap();
    let o = s.tpu(
        "[gnss]\nnorth = 9.0\n[sources]\nsmrmsg = \"smrmsg.out\"\n",
        "a.csv",
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (h, r) = rows(&s.path("a.csv"));
    for row in &r {
        let g = |name: &str| row[col(&h, name)].parse::<f64>().unwrap();
        let expected_n = 0.01 + 0.01 * (g("time") - 100.0);
        assert!(
            (g("sigma_north") - expected_n).abs() < 3e-5,
            "{} vs {expected_n}",
            g("sigma_north")
        );
        assert!((g("sigma_east") - 0.04).abs() < 2e-5 && (g("sigma_up") - 0.07).abs() < 2e-5);
    }

    s.write(
        "cal.json",
        r#"{"estimates": [{"name": "boresight.roll", "estimate": 0.0, "sigma": 0.01, "unit": "deg"}]}"#,
    );
    let a = s.tpu("[sources]\ncalibration = \"cal.json\"\n", "c.csv", &[]);
    let b = s.tpu("[boresight]\nroll = 0.01\n", "d.csv", &[]);
    assert!(
        a.status.success() && b.status.success(),
        "{}",
        String::from_utf8_lossy(&a.stderr)
    );
    let ((h, ra), (_, rb)) = (rows(&s.path("c.csv")), rows(&s.path("d.csv")));
    for (x, y) in ra.iter().zip(&rb) {
        for name in ["sigma_east", "sigma_north", "sigma_up"] {
            let (u, v): (f64, f64) = (x[col(&h, name)].parse().unwrap(), y[col(&h, name)].parse().unwrap());
            assert!((u - v).abs() < 2e-5, "{name}: {u} vs {v}");
        }
    }
    // 0.01° at about 1000–1150 m is 0.17–0.20 m across track (east, heading north).
    let e: f64 = ra[0][col(&h, "sigma_east")].parse().unwrap();
    assert!((0.15..0.22).contains(&e), "{e}");
}

#[test]
fn same_seed_gives_the_same_bytes() {
    let s = Synthetic::new();
    let u = "[gnss]\nnorth = 0.03\n[ins]\nroll = 0.005\n[scan_angle]\nsigma = 0.002\n";
    let a = s.tpu(u, "a.csv", &["--monte-carlo", "500", "--seed", "7"]);
    let b = s.tpu(u, "b.csv", &["--monte-carlo", "500", "--seed", "7"]);
    assert!(a.status.success() && b.status.success());
    let sa = std::fs::read_to_string(s.path("a.summary.json")).unwrap();
    let sb = std::fs::read_to_string(s.path("b.summary.json")).unwrap();
    assert_eq!(sa.replace("a.csv", ""), sb.replace("b.csv", ""));
    assert_eq!(
        std::fs::read(s.path("a.csv")).unwrap(),
        std::fs::read(s.path("b.csv")).unwrap()
    );
}

#[test]
fn bad_inputs_fail_cleanly_without_output() {
    let s = Synthetic::new();
    let o = s.tpu("[gnss]\nup = 0.1\n", "x.csv", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("u.toml") && err.contains("up"),
        "{err}"
    );
    assert!(!s.path("x.csv").exists() && !s.path("x.summary.json").exists());

    let o = s.tpu("[range]\nsigma = -1\n", "x.csv", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("range.sigma"), "{err}");

    // A pulse outside the trajectory: the record is named, nothing is left behind.
    let mut meas = std::fs::read_to_string(s.path("meas.csv")).unwrap();
    meas += "500.0,1000.0,0.0,1,1,1\n";
    s.write("meas.csv", &meas);
    let o = s.tpu("[range]\nsigma = 0.01\n", "x.csv", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("record 1201") && err.contains("outside"),
        "{err}"
    );
    assert!(!s.path("x.csv").exists());
    assert!(!err.contains("panicked"));

    // A calibration file that does not exist is named.
    let o = s.tpu("[sources]\ncalibration = \"nope.json\"\n", "x.csv", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("nope.json"), "{err}");
    // The output must be CSV or LAS/LAZ.
    let o = s.tpu("", "x.txt", &[]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains(".csv"));
}
