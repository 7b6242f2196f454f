//! `alscal simulate` end to end: the default scenario's structure reduced in size, every output
//! present, `alscal georef` of the outputs reproducing the truth to 1 mm, the same seed giving
//! the same bytes, and a bad scenario failing cleanly.

use std::path::Path;
use std::process::Command;

fn alscal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_alscal"))
}

/// The default scenario (3 strips in alternating directions at each of two heights, two cross
/// strips at a third, hills, buildings with every roof shape, every constant error, control)
/// reduced in size, noise off so that the consistency can be checked.
const REDUCED: &str = r#"
[flight]
speed = 100.0
height = 250.0
altitudes = [400.0]
run_in = 100.0
[flight.area]
length = 100.0
width = 250.0
cross_height = 350.0
[buildings]
count = 20
area = [300.0, 300.0]
[scanner]
pulse_rate = 10000.0
[noise]
"#;

fn simulate(dir: &Path, scenario: &Path, seed: &str) {
    let out = alscal()
        .args(["simulate", "--scenario"])
        .arg(scenario)
        .arg("--output")
        .arg(dir)
        .args(["--seed", seed])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("pulses") && text.contains("density"), "{text}");
}

fn read_csv(p: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(p)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn reduced_default_scenario_outputs_are_consistent_and_deterministic() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = tmp.path().join("s.toml");
    std::fs::write(&scenario, REDUCED).unwrap();
    let dir = tmp.path().join("out");
    simulate(&dir, &scenario, "7");
    for f in [
        "trajectory.sbet",
        "trajectory.csv",
        "trajectory_truth.csv",
        "measurements.alsm",
        "measurements.csv",
        "truth.las",
        "truth.csv",
        "observed.las",
        "scenario.toml",
        "truth.toml",
        "summary.json",
        "terrain.tif",
        "buildings.json",
        "control.csv",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    // Noise off: no slow navigation errors, so no model of them.
    assert!(!dir.join("navigation_noise.toml").exists());
    let control = std::fs::read_to_string(dir.join("control.csv")).unwrap();
    assert!(
        control.starts_with("id,x,y,z,sigma\n") && control.lines().count() > 10,
        "{control}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["strip_count"], 8);
    assert_eq!(summary["seed"], 7);
    let (pulses, hits, misses) = (
        summary["pulses"].as_u64().unwrap(),
        summary["hits"].as_u64().unwrap(),
        summary["misses"].as_u64().unwrap(),
    );
    assert_eq!(pulses, hits + misses);
    assert!(hits > 50_000, "{hits}");
    assert!(summary["roof_hits"].as_u64().unwrap() > 0);

    // ASPRS classes: 2 ground for terrain hits, 6 building for roof and wall hits, in truth.las
    // point by point as truth.csv names the surface, and counted as the summary counts the hits;
    // observed.las carries its pulses' classes.
    let classes = |p: &Path| {
        let mut r = alscal_formats::las_read::LasReader::open(p).unwrap();
        let (mut all, mut buf) = (Vec::new(), Vec::new());
        while r.next_chunk(&mut buf, 1 << 16).unwrap() > 0 {
            all.extend(buf.iter().map(|q| q.classification));
        }
        all
    };
    let truth_classes = classes(&dir.join("truth.las"));
    let surfaces = read_csv(&dir.join("truth.csv"));
    assert_eq!(truth_classes.len(), surfaces.len());
    for (c, row) in truth_classes.iter().zip(&surfaces) {
        let expected = match row.last().unwrap().as_str() {
            "ground" => 2,
            "roof" | "wall" => 6,
            other => panic!("surface {other}"),
        };
        assert_eq!(*c, expected);
    }
    let count = |v: &[u8], c: u8| v.iter().filter(|&&k| k == c).count() as u64;
    let n = |k: &str| summary[k].as_u64().unwrap();
    assert_eq!(count(&truth_classes, 2), n("terrain_hits"));
    assert_eq!(count(&truth_classes, 6), n("roof_hits") + n("wall_hits"));
    assert_eq!(count(&truth_classes, 2) + count(&truth_classes, 6), hits);
    let observed_classes = classes(&dir.join("observed.las"));
    assert_eq!(observed_classes.len(), truth_classes.len());
    assert_eq!(observed_classes, truth_classes);

    // Consistency through the georef command: the truth-rate navigation trajectory (the contract)
    // and, with the noise off, the recorded 200 Hz SBET too (its interpolation error is tens of
    // micrometres) + measurements + truth.toml give the true points (ECEF in truth.csv) to 1 mm.
    let truth = read_csv(&dir.join("truth.csv"));
    for (trajectory, name) in [
        ("trajectory_truth.csv", "check_truth.csv"),
        ("trajectory.sbet", "check_sbet.csv"),
    ] {
        let check = dir.join(name);
        let out = alscal()
            .arg("georef")
            .arg("--trajectory")
            .arg(dir.join(trajectory))
            .arg("--measurements")
            .arg(dir.join("measurements.alsm"))
            .arg("--system")
            .arg(dir.join("truth.toml"))
            .arg("--output")
            .arg(&check)
            .arg("--quiet")
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let got = read_csv(&check);
        assert_eq!(got.len(), truth.len());
        assert_eq!(got.len() as u64, hits);
        let mut worst: f64 = 0.0;
        for (g, t) in got.iter().zip(&truth) {
            assert_eq!(g[0], t[0], "times match row by row");
            let d: f64 = (1..4)
                .map(|k| (g[k].parse::<f64>().unwrap() - t[k].parse::<f64>().unwrap()).powi(2))
                .sum::<f64>()
                .sqrt();
            worst = worst.max(d);
        }
        assert!(worst < 1e-3, "{trajectory}: worst consistency error {worst} m");
    }

    // From the files alone: ground points lie on terrain.tif's bilinear surface, roof points on a
    // roof plane of buildings.json, to 1 mm.
    let dem = alscal_dem::geotiff::read_geotiff(dir.join("terrain.tif")).unwrap();
    let scene: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("buildings.json")).unwrap()).unwrap();
    let roof_planes: Vec<([f64; 3], f64)> = scene["buildings"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|b| b["faces"].as_array().unwrap().iter())
        .filter(|f| f["kind"] == "roof")
        .map(|f| {
            let n: Vec<f64> = f["normal_ecef"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            ([n[0], n[1], n[2]], f["offset_ecef"].as_f64().unwrap())
        })
        .collect();
    let (mut worst_ground, mut worst_roof, mut roofs): (f64, f64, usize) = (0.0, 0.0, 0);
    for t in &truth {
        let p: Vec<f64> = (1..4).map(|k| t[k].parse::<f64>().unwrap()).collect();
        match t[5].as_str() {
            "ground" => {
                let g = alscal_model::geodesy::ecef_to_geodetic(&alscal_model::frames::Vector::new(p[0], p[1], p[2]));
                let h = dem.height_at(g.lon.to_degrees(), g.lat.to_degrees()).unwrap();
                worst_ground = worst_ground.max((g.height - h).abs());
            }
            "roof" => {
                roofs += 1;
                let d = roof_planes
                    .iter()
                    .map(|(n, o)| (n[0] * p[0] + n[1] * p[1] + n[2] * p[2] - o).abs())
                    .fold(f64::INFINITY, f64::min);
                worst_roof = worst_roof.max(d);
            }
            _ => {}
        }
    }
    assert!(roofs > 100, "{roofs}");
    // ECEF plane offsets are ~6e6 m: the plane test itself is good to ~1e-8 m.
    assert!(
        worst_ground < 1e-3 && worst_roof < 1e-3,
        "ground {worst_ground} m, roof {worst_roof} m"
    );

    // The recorded trajectory reads back the same from SBET and CSV, at the INS rate (200 Hz).
    let sbet = alscal_formats::trajectory::read_trajectory(dir.join("trajectory.sbet")).unwrap();
    let csv = alscal_formats::trajectory::read_trajectory(dir.join("trajectory.csv")).unwrap();
    assert_eq!(sbet.len(), csv.len());
    let (t0, t1) = sbet.span();
    assert!(((sbet.len() - 1) as f64 / (t1 - t0) - 200.0).abs() < 0.1);
    for (a, b) in sbet.samples().iter().zip(csv.samples()) {
        // Degrees in CSV round-trip to 1e-15 relative; 1e-12 rad is 6 µm.
        assert!((a.lat - b.lat).abs() < 1e-12 && (a.lon - b.lon).abs() < 1e-12 && (a.height - b.height).abs() < 1e-9);
        assert!(alscal_model::geodesy::wrap_pi(a.heading - b.heading).abs() < 1e-12);
    }

    // Same seed, same bytes.
    let dir2 = tmp.path().join("out2");
    simulate(&dir2, &scenario, "7");
    for f in [
        "measurements.alsm",
        "trajectory.sbet",
        "trajectory_truth.csv",
        "truth.csv",
        "summary.json",
    ] {
        assert!(
            std::fs::read(dir.join(f)).unwrap() == std::fs::read(dir2.join(f)).unwrap(),
            "{f} differs between two runs with the same seed"
        );
    }
    // The resolved scenario written beside the outputs reproduces them (it holds the seed).
    let dir4 = tmp.path().join("out4");
    let out = alscal()
        .args(["simulate", "--quiet", "--scenario"])
        .arg(dir.join("scenario.toml"))
        .arg("--output")
        .arg(&dir4)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        std::fs::read(dir.join("measurements.alsm")).unwrap() == std::fs::read(dir4.join("measurements.alsm")).unwrap()
    );
    // A run that writes no CSV removes the CSV copies an earlier run left in the directory.
    let big = tmp.path().join("nocsv.toml");
    std::fs::write(
        &big,
        format!("{REDUCED}\n[output]\ncsv_max_pulses = 10\ntruth_trajectory = false\n"),
    )
    .unwrap();
    simulate(&dir4, &big, "7");
    assert!(!dir4.join("measurements.csv").exists() && !dir4.join("truth.csv").exists());
    assert!(!dir4.join("trajectory_truth.csv").exists() && dir4.join("measurements.alsm").exists());
    let dir3 = tmp.path().join("out3");
    simulate(&dir3, &scenario, "8");
    assert!(
        std::fs::read(dir.join("measurements.alsm")).unwrap() != std::fs::read(dir3.join("measurements.alsm")).unwrap()
    );
}

#[test]
fn unknown_scenario_key_is_a_one_line_error_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = tmp.path().join("bad.toml");
    std::fs::write(&scenario, "[scanner]\npulse_rat = 100000\n").unwrap();
    let dir = tmp.path().join("out");
    let out = alscal()
        .args(["simulate", "--quiet", "--scenario"])
        .arg(&scenario)
        .arg("--output")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("pulse_rat"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.exists());
}

/// With slow navigation errors the simulator writes their model (navigation_noise.toml), which
/// `alscal calibrate --navigation-noise` reads; a bad model file is an error naming the file.
#[test]
fn navigation_noise_model_is_written_and_a_bad_one_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = tmp.path().join("s.toml");
    let text = REDUCED.replace(
        "[noise]\n",
        "[noise]\ngnss_position_correlated = [0.02, 0.02, 0.03]\ngnss_correlation_time = 1200.0\n\
         ins_attitude_correlated = [0.0025, 0.0025, 0.005]\nins_correlation_time = 900.0\n",
    );
    std::fs::write(&scenario, text).unwrap();
    let dir = tmp.path().join("out");
    simulate(&dir, &scenario, "3");
    let nav = alscal_formats::navnoise::read_navigation_noise(dir.join("navigation_noise.toml")).unwrap();
    let gnss = nav.gnss.unwrap();
    let ins = nav.ins.unwrap();
    assert_eq!(gnss.sigma, [0.02, 0.02, 0.03]);
    assert_eq!(gnss.correlation_time, 1200.0);
    assert_eq!(ins.sigma, [0.0025, 0.0025, 0.005]);
    assert_eq!(ins.correlation_time, 900.0);

    let bad = tmp.path().join("bad_nav.toml");
    std::fs::write(&bad, "[gnss]\nsigma = [0.02, 0.02, 0.03]\ncorrelation_time = -5\n").unwrap();
    let system = tmp.path().join("nominal.toml");
    std::fs::write(&system, "[trajectory]\nreference = \"imu\"\n[lever_arms]\nscanner = [0.15, -0.05, 0.3]\nantenna = [-0.8, 0.0, -1.4]\n[mounting]\nroll = 0.0\npitch = 0.0\nyaw = 0.0\n").unwrap();
    let out = alscal()
        .arg("calibrate")
        .arg("--trajectory")
        .arg(dir.join("trajectory.sbet"))
        .arg("--measurements")
        .arg(dir.join("measurements.alsm"))
        .arg("--system")
        .arg(&system)
        .arg("--navigation-noise")
        .arg(&bad)
        .arg("--output")
        .arg(tmp.path().join("cal"))
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad_nav.toml") && err.contains("gnss.correlation_time"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!tmp.path().join("cal").join("calibration.json").exists());

    // Without the option the model beside the trajectory is used, said and recorded; `none` opts out.
    for (arg, used) in [(None, true), (Some("none"), false)] {
        let cal = tmp.path().join(format!("cal-{used}"));
        let mut cmd = alscal();
        cmd.arg("calibrate")
            .arg("--trajectory")
            .arg(dir.join("trajectory.sbet"))
            .arg("--measurements")
            .arg(dir.join("measurements.alsm"))
            .arg("--system")
            .arg(&system)
            .args(["--params", "boresight,scan_angle_offset"])
            .arg("--output")
            .arg(&cal);
        if let Some(v) = arg {
            cmd.args(["--navigation-noise", v]);
        }
        let out = cmd.output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.contains("using the navigation error model"), used, "{err}");
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(cal.join("calibration.json")).unwrap()).unwrap();
        assert_eq!(doc.get("navigation_noise").is_some(), used);
        // With the model the navigation errors are estimated as random effects (one per 0.5 s
        // block and modelled component), and each estimate keeps its least-squares σ beside.
        assert_eq!(doc.get("navigation_effects").is_some(), used);
        if used {
            assert_eq!(doc["navigation_noise"]["ins"]["correlation_time"], 900.0);
            let fx = &doc["navigation_effects"];
            assert_eq!(fx["block_seconds"], 0.5);
            let (blocks, effects) = (fx["blocks"].as_u64().unwrap(), fx["random_effects"].as_u64().unwrap());
            assert!(blocks >= 2 && effects == 6 * blocks, "{fx}");
            for e in doc["estimates"].as_array().unwrap() {
                assert!(e["sigma_least_squares"].as_f64().unwrap() > 0.0, "{e}");
            }
        }
    }
}
