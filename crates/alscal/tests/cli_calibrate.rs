//! `alscal calibrate` end to end on a small simulated survey: outputs present and consistent,
//! the injected errors reduced, and bad input failing cleanly with the file and record named.

use std::path::Path;
use std::process::Command;

fn alscal() -> Command {
    Command::new(env!("CARGO_BIN_EXE_alscal"))
}

/// A reduced default scenario (4 strips in both directions, a cross strip higher, hills,
/// buildings) with boresight, lever-arm, range and scan-angle errors and no noise.
const SCENARIO: &str = r#"
[flight]
speed = 60.0
height = 300.0
run_in = 100.0
[flight.area]
length = 300.0
width = 500.0
cross_height = 450.0
[buildings]
count = 40
area = [400.0, 400.0]
[scanner]
pulse_rate = 10000.0
[errors]
boresight = [0.2, -0.15, 0.25]
lever_arm_scanner = [0.05, -0.08, 0.0]
range_bias = 0.05
scan_angle_offset = 0.03
[noise]
range = 0.02
"#;

fn nominal_from_truth(dir: &Path) -> std::path::PathBuf {
    let truth = std::fs::read_to_string(dir.join("truth.toml")).unwrap();
    let nominal = truth.split("[errors]").next().unwrap();
    let p = dir.join("nominal.toml");
    std::fs::write(&p, nominal).unwrap();
    p
}

#[test]
fn calibrate_writes_estimates_system_and_report_and_reduces_the_discrepancies() {
    let tmp = tempfile::tempdir().unwrap();
    let sim = tmp.path().join("sim");
    let scen = tmp.path().join("scenario.toml");
    std::fs::write(&scen, SCENARIO).unwrap();
    let out = alscal()
        .args(["simulate", "--quiet", "--scenario"])
        .arg(&scen)
        .arg("--output")
        .arg(&sim)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let nominal = nominal_from_truth(&sim);
    let cal = tmp.path().join("cal");
    let out = alscal()
        .args(["calibrate", "--quiet", "--trajectory"])
        .arg(sim.join("trajectory.sbet"))
        .arg("--measurements")
        .arg(sim.join("measurements.alsm"))
        .arg("--system")
        .arg(&nominal)
        .args([
            "--params",
            "boresight,range_bias,scan_angle_offset,lever_arm_scanner.x,lever_arm_scanner.y",
        ])
        .arg("--output")
        .arg(&cal)
        .arg("--las-out")
        .arg(cal.join("calibrated.las"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{}",
        stdout,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("report:"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cal.join("calibration.json")).unwrap()).unwrap();
    let est = json["estimates"].as_array().unwrap();
    // roll/offset merged; pitch/tilt merged; yaw; range bias; two lever arms.
    assert_eq!(est.len(), 6, "{est:?}");
    let roll = est
        .iter()
        .find(|e| e["name"] == "boresight.roll-scan_angle_offset")
        .unwrap();
    // Truth 0.2 − 0.03 = 0.17°; with 2 cm range noise and no navigation noise, 0.002° is loose.
    assert!((roll["estimate"].as_f64().unwrap() - 0.17).abs() < 0.002, "{roll}");
    for key in [
        "sigma0",
        "iterations",
        "observations",
        "outliers",
        "correlation",
        "before",
        "after",
    ] {
        assert!(!json[key].is_null(), "missing {key}");
    }
    let before = json["before"]["height"]["rms"].as_f64().unwrap();
    let after = json["after"]["height"]["rms"].as_f64().unwrap();
    assert!(after < 0.2 * before, "{before} -> {after}");
    // The calibrated system is a valid system file: georef accepts it.
    let out = alscal()
        .args(["georef", "--quiet", "--trajectory"])
        .arg(sim.join("trajectory.sbet"))
        .arg("--measurements")
        .arg(sim.join("measurements.alsm"))
        .arg("--system")
        .arg(cal.join("system.calibrated.toml"))
        .arg("--output")
        .arg(tmp.path().join("p.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let html = std::fs::read_to_string(cal.join("report.html")).unwrap();
    assert!(html.contains("<svg") && !html.contains("<script"));
    assert!(cal.join("calibrated.las").metadata().unwrap().len() > 1000);

    // LAS input: observed.las (georeferenced by the simulator with the nominal system) inverted
    // back to measurements with the nominal system; one file, strips from the point source id.
    let cal_las = tmp.path().join("cal-las");
    let out = alscal()
        .args(["calibrate", "--quiet", "--trajectory"])
        .arg(sim.join("trajectory.sbet"))
        .arg("--las")
        .arg(sim.join("observed.las"))
        .arg("--system")
        .arg(&nominal)
        .args([
            "--params",
            "boresight,range_bias,scan_angle_offset,lever_arm_scanner.x,lever_arm_scanner.y",
        ])
        .arg("--output")
        .arg(&cal_las)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cal_las.join("calibration.json")).unwrap()).unwrap();
    let roll_las = json["estimates"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "boresight.roll-scan_angle_offset")
        .unwrap()["estimate"]
        .as_f64()
        .unwrap();
    // The LAS coordinates are quantised to 1 mm: the same answer to far better than 0.002°.
    assert!(
        (roll_las - roll["estimate"].as_f64().unwrap()).abs() < 2e-4,
        "{roll_las} vs {roll}"
    );

    // Bad input: an unknown parameter, a bad control record; non-zero exit, no outputs.
    let bad = tmp.path().join("bad");
    let out = alscal()
        .args(["calibrate", "--quiet", "--trajectory"])
        .arg(sim.join("trajectory.sbet"))
        .arg("--measurements")
        .arg(sim.join("measurements.alsm"))
        .arg("--system")
        .arg(&nominal)
        .args(["--params", "boresight,bogus"])
        .arg("--output")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("bogus"));
    assert!(!bad.join("calibration.json").exists());
    let control = tmp.path().join("control.csv");
    std::fs::write(&control, "id,x,y,z,sigma\nA,1,2,3,0.05\nB,1,2,oops,0.05\n").unwrap();
    let out = alscal()
        .args(["calibrate", "--quiet", "--trajectory"])
        .arg(sim.join("trajectory.sbet"))
        .arg("--measurements")
        .arg(sim.join("measurements.alsm"))
        .arg("--system")
        .arg(&nominal)
        .arg("--control")
        .arg(&control)
        .args(["--control-crs", "ecef", "--output"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("control.csv") && err.contains("record 2"), "{err}");
    assert!(!bad.join("calibration.json").exists());
}

#[test]
fn calibrate_with_per_strip_time_varying_corrections_writes_and_applies_them() {
    // The same survey with a linear INS drift (restarting before each strip) and vertical GNSS
    // biases per strip; the per-strip model estimates them beside the system parameters.
    let tmp = tempfile::tempdir().unwrap();
    let sim = tmp.path().join("sim");
    let scen = tmp.path().join("scenario.toml");
    let scenario = SCENARIO.replace(
        "[noise]",
        "[time_varying]\nins_drift = \"linear\"\nins_drift_rate = [4.0, -3.0, 2.0]\ngnss_bias_per_strip = [0.0, 0.0, 0.05]\n[noise]",
    );
    std::fs::write(&scen, scenario).unwrap();
    let out = alscal()
        .args(["simulate", "--quiet", "--scenario"])
        .arg(&scen)
        .arg("--output")
        .arg(&sim)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let nominal = nominal_from_truth(&sim);
    let cal = tmp.path().join("cal");
    let out = alscal()
        .args(["calibrate", "--quiet", "--trajectory"])
        .arg(sim.join("trajectory.sbet"))
        .arg("--measurements")
        .arg(sim.join("measurements.alsm"))
        .arg("--system")
        .arg(&nominal)
        .args(["--params", "boresight,range_bias,scan_angle_offset,lever_arm_scanner.y"])
        .args([
            "--time-varying",
            "ins_attitude,gnss_bias.d:constant",
            "--drift",
            "linear",
        ])
        .arg("--output")
        .arg(&cal)
        .arg("--las-out")
        .arg(cal.join("calibrated.las"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("per-strip trajectory corrections"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cal.join("calibration.json")).unwrap()).unwrap();
    let tv = &json["time_varying"];
    let coeffs = tv["coefficients"].as_array().unwrap();
    // Per strip: INS offset and rate about three axes, one vertical GNSS offset.
    let strips = tv["strips"].as_array().unwrap().len();
    assert_eq!(coeffs.len(), strips * 7, "{tv}");
    for c in coeffs {
        assert!(c["sigma"].as_f64().unwrap() > 0.0, "{c}");
        assert_eq!(c["correlation_with_system"].as_array().unwrap().len(), 5);
    }
    // The drift rates about north are the injected 4 °/h within 3σ (rate about the along-track
    // axis of the north-south strips: the best determined).
    for c in coeffs.iter().filter(|c| c["basis"] == "rate" && c["axis"] == "n") {
        let (e, s) = (c["estimate"].as_f64().unwrap(), c["sigma"].as_f64().unwrap());
        assert!((e - 4.0).abs() <= 3.0 * s.max(0.05), "{c}");
    }
    let csv = std::fs::read_to_string(cal.join("trajectory_corrections.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "strip,time,ins_n_deg,ins_e_deg,ins_d_deg,gnss_n_m,gnss_e_m,gnss_d_m,ins_n_sigma_deg,ins_e_sigma_deg,ins_d_sigma_deg,gnss_n_sigma_m,gnss_e_sigma_m,gnss_d_sigma_m"
    );
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(row.len(), 14);
    assert!(row[5].parse::<f64>().unwrap() == 0.0 && row[12].is_empty(), "{row:?}");
    let traj = std::fs::read_to_string(cal.join("trajectory.corrected.csv")).unwrap();
    assert!(traj.starts_with("time,lat,lon,height,roll,pitch,heading"));
    let html = std::fs::read_to_string(cal.join("report.html")).unwrap();
    // Five plots of the report, four of the corrections (INS about N, E, D; GNSS down).
    assert!(html.contains("Per-strip trajectory corrections") && html.matches("<svg").count() >= 9);
    // The strips brought together, and the LAS written (along the corrected trajectory).
    let after = json["after"]["height"]["rms"].as_f64().unwrap();
    let before = json["before"]["height"]["rms"].as_f64().unwrap();
    assert!(after < 0.2 * before, "{before} -> {after}");
    assert!(std::fs::metadata(cal.join("calibrated.las")).unwrap().len() > 1000);
    let help = alscal().args(["calibrate", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    for flag in ["--time-varying", "--drift", "--knot-interval", "deg/h", "seconds"] {
        assert!(help.contains(flag), "--help lacks {flag}");
    }
}
