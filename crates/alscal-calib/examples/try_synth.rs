use alscal_calib::synthetic::*;
use alscal_calib::*;
use alscal_model::prelude::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rate: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(10000.0);
    let params = args.get(2).cloned().unwrap_or("auto".into());
    let mut truth = SystemModel::default();
    truth.errors[Param::BoresightRoll] = 0.2;
    truth.errors[Param::BoresightPitch] = -0.15;
    truth.errors[Param::BoresightYaw] = 0.25;
    truth.errors[Param::LeverArmScannerX] = 0.05;
    truth.errors[Param::LeverArmScannerY] = -0.08;
    truth.errors[Param::LeverArmScannerZ] = 0.04;
    truth.errors[Param::RangeBias] = 0.05;
    truth.errors[Param::ScanAngleOffset] = 0.03;
    let s = SyntheticSurvey {
        strips: SyntheticSurvey::standard_flight(500.0, 600.0, rate),
        scene: Scene { ground: Ground::Plane { ge: 0.0, gn: 0.0 }, buildings: building_grid(900.0, 45.0, 7) },
        truth: truth.clone(),
        range_noise: 0.02,
        angle_noise: 0.001,
        attitude_oscillation: (1.0, 0.5),
        seed: 42,
    };
    let t = std::time::Instant::now();
    let d = s.generate();
    println!("generated {} pulses ({} misses) in {:?}", d.measurements.len(), d.misses, t.elapsed());
    let nominal = SystemModel::default();
    let survey = Survey::new(d.trajectory, d.measurements, d.strips, &nominal).unwrap();
    let t = std::time::Instant::now();
    let r = calibrate(&survey, &nominal, &ParamChoice::parse(&params).unwrap(), &[], &Settings::default());
    println!("calibrated in {:?}", t.elapsed());
    match r {
        Err(e) => println!("ERROR {e}"),
        Ok(c) => {
            for it in &c.iterations { println!("{it:?}"); }
            if let Some(sel) = &c.selection {
                for e in &sel.excluded { println!("excluded {}: {}", e.name, e.reason); }
            }
            for m in &c.design_merges { println!("merge: {m}"); }
            for w in &c.warnings { println!("warn: {w}"); }
            println!("sigma0 {} sigma_p {} obs {} patches {} outliers {}", c.sigma0, c.sigma_point_apriori, c.observations, c.patches, c.outliers);
            for e in &c.estimates {
                let tv: f64 = e.members.iter().map(|(n, k)| k * truth.errors[Param::from_name(n).unwrap()]).sum();
                println!("{:40} est {:+.5} ± {:.5} truth {:+.5}  dev/σ {:+.2}", e.name, e.estimate, e.sigma, tv, (e.estimate - tv) / e.sigma);
            }
            let set = &c.patch_set;
            for (lbl, sys) in [("before", &nominal), ("after", &c.system), ("truth", &truth)] {
                let dd = alscal_calib::stats::discrepancies(&survey, sys, set, &[]);
                println!("{lbl}: height rms {:.4} (n {}) patchmean rms {:.4} noise {:.4} planim {:.4} pairh {:.4} normal rms {:.4}", dd.height.rms, dd.height.count, dd.height_patch_mean.rms, dd.noise_rms, dd.planimetric_rms, dd.pair_height_rms, dd.normal_distance.rms);
            }
        }
    }
}
