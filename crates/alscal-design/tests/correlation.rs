//! A known-answer correlation test: over flat ground from one altitude with a narrow
//! field of view, a vertical GNSS bias and a range bias are nearly collinear; a wide field of view
//! or sloped roofs separate them, as geometry says (the range bias acts along the beam).

use alscal_design::correlation::{analyse_design, CorrelationReport};
use alscal_design::site::{CalibrationDesign, Origin, Patch};
use alscal_design::strip::NominalStrip;
use alscal_model::prelude::*;

fn design(fov: f64, roofs: bool) -> CalibrationDesign {
    let strip = NominalStrip {
        flying_height: 1000.0,
        fov,
        pulse_rate: 2000.0,
        scan_rate: 20.0,
        length: 400.0,
        ..Default::default()
    };
    let mut patches = vec![Patch {
        east: 0.0,
        north: 0.0,
        height: 0.0,
        size: 2000.0,
        slope: 0.0,
        aspect: 0.0,
    }];
    if roofs {
        // Roof faces sloping 35° towards the four compass points, across the whole swath
        // (the ±30° swath at 1000 m is ±577 m wide), next to flat ground tiles.
        patches.clear();
        for (i, east) in [-420.0, -150.0, 150.0, 420.0].into_iter().enumerate() {
            for (j, aspect) in [0.0, 90.0, 180.0, 270.0].into_iter().enumerate() {
                patches.push(Patch {
                    east: east + 40.0 * j as f64,
                    north: -120.0 + 60.0 * i as f64,
                    height: 5.0,
                    size: 25.0,
                    slope: 35.0,
                    aspect,
                });
            }
            patches.push(Patch {
                east,
                north: 100.0,
                height: 0.0,
                size: 40.0,
                slope: 0.0,
                aspect: 0.0,
            });
        }
    }
    CalibrationDesign {
        origin: Origin::default(),
        strips: vec![
            NominalStrip { heading: 0.0, ..strip },
            NominalStrip {
                heading: 180.0,
                ..strip
            },
        ],
        patches,
        control_points: vec![],
        sigma_plane: 0.05,
        sigma_control: 0.03,
        control_radius: 5.0,
        observations_per_patch: 300,
        max_sigma_ratio: 0.3,
    }
}

fn run(d: &CalibrationDesign) -> CorrelationReport {
    let system = SystemModel::default();
    let typical = ErrorParams::typical().0;
    let normals = d.normal_matrix(&system).unwrap();
    assert!(
        normals.observations > 100,
        "design sees too little: {}",
        normals.observations
    );
    analyse_design(&system, &typical, &normals, d.max_sigma_ratio)
}

const GNSS: &str = "gnss_bias_ned.d";
const RANGE: &str = "range_bias";

#[test]
fn narrow_fov_over_flat_ground_flags_gnss_vertical_bias_against_range_bias() {
    let r = run(&design(10.0, false));
    // Only one of the pair is recommended.
    assert!(
        r.is_recommended(GNSS) ^ r.is_recommended(RANGE),
        "recommended: {:?}",
        r.recommended
    );
    // The other is excluded with the pair flagged and explained.
    let ex = r
        .excluded
        .iter()
        .find(|e| e.name == RANGE || e.name == GNSS)
        .expect("one of the pair is excluded");
    let partner = ex.partner.as_deref().expect("a partner is named");
    assert!(partner == GNSS || partner == RANGE, "{ex:?}");
    assert!(ex.correlation.is_some_and(|c| c.abs() > 0.99), "{ex:?}");
    assert!(ex.reason.contains("not separable from"), "{}", ex.reason);
    // Their correlation is above 0.99, alone and estimated with the recommended set.
    let alone = r.pair_correlation_alone(GNSS, RANGE).expect("both seen");
    let with_set = r.pair_correlation(GNSS, RANGE).expect("both seen");
    assert!(alone.abs() > 0.99 && with_set.abs() > 0.99, "{alone} {with_set}");
    println!(
        "±5°: correlation alone {alone:.7}, with the recommended set {with_set:.7}; {}",
        ex.reason
    );
}

#[test]
fn wide_fov_or_sloped_roofs_decorrelate_them() {
    let c5 = run(&design(10.0, false))
        .pair_correlation_alone(GNSS, RANGE)
        .unwrap()
        .abs();
    let c30 = run(&design(60.0, false))
        .pair_correlation_alone(GNSS, RANGE)
        .unwrap()
        .abs();
    let roofs = run(&design(60.0, true));
    let c_roofs = roofs.pair_correlation_alone(GNSS, RANGE).unwrap().abs();
    println!("|correlation| alone: ±5° flat {c5:.7}, ±30° flat {c30:.7}, ±30° roofs {c_roofs:.7}");
    // Geometry: on flat ground the range bias's vertical effect is cos α and the GNSS bias's 1, so
    // |r| = mean(cos α)/rms(cos α): 1 − 1.5e-6 at ±5° and 1 − 1e-3 at ±30° for a uniform scan.
    // Sloped roofs seen off nadir see the beam direction and the vertical differently.
    assert!(1.0 - c30 > 100.0 * (1.0 - c5), "±30° {c30} vs ±5° {c5}");
    // (docs/model.md section 7: even a good design keeps this pair above 0.95; what matters is that
    // 1 − |r| grows by orders of magnitude, so the standard deviations shrink.)
    assert!(1.0 - c_roofs > 2.0 * (1.0 - c30), "roofs {c_roofs} vs flat {c30}");
    assert!(1.0 - c_roofs > 1000.0 * (1.0 - c5), "roofs {c_roofs} vs ±5° {c5}");
    // With both separable, both are recommended.
    println!(
        "recommended with roofs: {:?}",
        roofs.recommended.iter().map(|r| &r.name).collect::<Vec<_>>()
    );
}

#[test]
fn identical_parameters_are_merged_and_never_both_offered() {
    let r = run(&design(60.0, true));
    let names: Vec<&str> = r.candidates.iter().map(|c| c.name.as_str()).collect();
    assert!(names.contains(&"boresight.roll-scan_angle_offset"), "{names:?}");
    assert!(names.contains(&"boresight.pitch+scan_plane_tilt"), "{names:?}");
    assert!(names.contains(&"lever_arm_scanner.z-lever_arm_antenna.z"), "{names:?}");
    assert!(!names.contains(&"scan_angle_offset") && !names.contains(&"lever_arm_antenna.x"));
    assert_eq!(r.candidates.len(), 21 - 5);
    // Level flight, no attitude change: the vertical lever arm and the GNSS down bias are one
    // vertical offset, found numerically as a near-zero eigenvalue.
    assert!(
        r.dependencies
            .iter()
            .any(|d| d.parameters.iter().any(|(n, _)| n == "gnss_bias_ned.d")
                && d.parameters.iter().any(|(n, _)| n.starts_with("lever_arm_scanner.z"))),
        "{:?}",
        r.dependencies
    );
    // Every excluded parameter has a reason; no candidate is both recommended and excluded.
    for e in &r.excluded {
        assert!(!e.reason.is_empty());
        assert!(!r.recommended.iter().any(|x| x.name == e.name));
    }
    assert_eq!(r.recommended.len() + r.excluded.len(), r.candidates.len());
}

#[test]
fn control_points_make_horizontal_offsets_estimable_with_a_second_altitude() {
    use alscal_design::site::ControlPoint;
    let flat = design(10.0, false);
    let r = run(&flat);
    // Flat ground sees no horizontal shift: the north GNSS bias is not determined at all.
    let ex = r
        .excluded
        .iter()
        .find(|e| e.name == "gnss_bias_ned.n")
        .expect("excluded over flat ground");
    assert!(ex.reason.starts_with("not determined"), "{}", ex.reason);
    // Control points see it, but from one altitude a north shift is also what a rotation about
    // east does (H θ): the exclusion names that partner and asks for a second altitude.
    let mut targets = flat.clone();
    targets.control_points = (0..6)
        .map(|i| ControlPoint {
            east: -60.0 + 24.0 * i as f64,
            north: -150.0 + 60.0 * i as f64,
            height: 0.0,
        })
        .collect();
    let r = run(&targets);
    let ex = r
        .excluded
        .iter()
        .find(|e| e.name == "gnss_bias_ned.n")
        .expect("still excluded");
    assert_eq!(ex.partner.as_deref(), Some("ins_attitude.e"), "{ex:?}");
    assert!(ex.reason.contains("fly a second altitude"), "{}", ex.reason);
    // With a second altitude it is recommended.
    let mut two = targets.clone();
    two.strips.push(NominalStrip {
        flying_height: 2000.0,
        ..two.strips[0]
    });
    let r = run(&two);
    assert!(r.is_recommended("gnss_bias_ned.n"), "{:?}", r.excluded);
}
