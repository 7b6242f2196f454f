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
