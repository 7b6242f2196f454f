//! SBET reading against other tools' published expectations.
#![allow(clippy::excessive_precision)] // values as PDAL prints them

use alscal_formats::sbet::{read_sbet, write_sbet};
use alscal_formats::trajectory::read_trajectory;
use std::path::PathBuf;

fn data(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data")
        .join(p)
}

#[test]
fn pdal_two_points_match_sbet_reader_test() {
    // PDAL test/unit/io/SbetReaderTest.cpp, testReadAsRadians (PDAL checks to 1e-4).
    let r = read_sbet(data("pdal-sbet/2-points.sbet")).unwrap();
    assert_eq!(r.len(), 2);
    let expected = [
        [
            1.516310028360710e+05,
            5.680211852972264e-01,
            -2.041654392303940e+00,
            1.077152953296560e+02,
            -2.332420866600025e+00,
            -3.335067504871401e-01,
            -3.093961631767838e-02,
            -2.813407149321339e-02,
            -2.429905393889139e-02,
            3.046773230278662e+00,
            -2.198414736922658e-02,
            7.859639737752390e-01,
            7.849084719295495e-01,
            -2.978807916450262e-01,
            6.226807982589819e-05,
            9.312162756440178e-03,
            7.217812320996525e-02,
        ],
        [
            1.516310078318641e+05,
            5.680211834722869e-01,
            -2.041654392034053e+00,
            1.077151424357507e+02,
            -2.336228229691271e+00,
            -3.324663118952635e-01,
            -3.022948961008987e-02,
            -2.813856631423094e-02,
            -2.425215669392169e-02,
            3.047131105236811e+00,
            -2.198416007932108e-02,
            8.397590491636475e-01,
            3.252165276637165e-01,
            -1.558883225990844e-01,
            8.379685112283802e-04,
            7.372886784718076e-03,
            7.179027672314571e-02,
        ],
    ];
    for (rec, exp) in r.iter().zip(expected) {
        let got = [
            rec.time,
            rec.latitude,
            rec.longitude,
            rec.altitude,
            rec.x_velocity,
            rec.y_velocity,
            rec.z_velocity,
            rec.roll,
            rec.pitch,
            rec.platform_heading,
            rec.wander_angle,
            rec.x_acceleration,
            rec.y_acceleration,
            rec.z_acceleration,
            rec.x_angular_rate,
            rec.y_angular_rate,
            rec.z_angular_rate,
        ];
        for (g, e) in got.iter().zip(exp) {
            // PDAL prints 16 significant digits: relative 1e-14 is what the printed values hold.
            assert!((g - e).abs() <= 1e-14 * e.abs().max(1e-3), "{g} vs {e}");
        }
        // True heading = platform heading − wander angle.
        assert!((rec.true_heading() - (exp[9] - exp[10])).abs() < 1e-15);
    }
}

#[test]
fn pdal_badfile_is_rejected_clearly() {
    let e = read_sbet(data("pdal-sbet/badfile.sbet")).unwrap_err().to_string();
    assert!(
        e.contains("badfile.sbet") && e.contains("271 bytes") && e.contains("136-byte records"),
        "{e}"
    );
    let e = read_trajectory(data("pdal-sbet/badfile.sbet")).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
}

#[test]
fn leeward_sbet_is_the_flight_its_readme_describes() {
    let t = read_trajectory(data("leeward/sbet.out")).unwrap();
    let s = t.samples();
    assert_eq!(s.len(), 200);
    let (t0, t1) = t.span();
    // 200 Hz records of GPS seconds of week 400825.00–400826.00.
    assert!(
        (400825.0..400825.01).contains(&t0) && (400825.99..=400826.0).contains(&t1),
        "{t0} {t1}"
    );
    let rate = (s.len() - 1) as f64 / (t1 - t0);
    assert!((rate - 200.0).abs() < 1.0, "{rate} Hz");
    let first = &s[0];
    assert!((first.lat.to_degrees() - 37.764).abs() < 0.001);
    assert!((first.lon.to_degrees() + 119.024).abs() < 0.001);
    assert!((first.height - 6992.0).abs() < 1.0);
    // Heading ≈ 165° (platform heading − wander angle).
    assert!(
        (first.heading.to_degrees() - 164.0).abs() < 1.5,
        "{}",
        first.heading.to_degrees()
    );
}

#[test]
fn write_read_round_trip_is_exact() {
    let r = read_sbet(data("leeward/sbet.out")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("copy.sbet");
    write_sbet(&p, &r).unwrap();
    assert_eq!(
        std::fs::read(&p).unwrap(),
        std::fs::read(data("leeward/sbet.out")).unwrap()
    );
}
