//! The LAS/LAZ writer with extra bytes, read back by alscal's reader (laspy reads the same files
//! in scripts/check_las_extra_laspy.py, run by CI).

use alscal_formats::crs::Crs;
use alscal_formats::las::{ExtraField, ExtraType, LasPoint, LasWriter};
use alscal_formats::las_read::LasReader;
use alscal_model::utm::UtmZone;

#[test]
fn extra_bytes_flight_lines_and_scan_angles_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let crs = Crs::Utm(UtmZone { zone: 11, north: true });
    let pts: Vec<LasPoint> = (0..10_000)
        .map(|i| LasPoint {
            xyz: [
                320000.0 + i as f64 * 0.0137,
                4181000.0 - i as f64 * 0.021,
                2500.0 + (i % 97) as f64 * 0.31,
            ],
            gps_time: 400825.0 + i as f64 * 1e-5,
            scan_angle_deg: -30.0 + (i % 1000) as f64 * 0.06,
            intensity: (i * 7 % 65536) as u16,
            return_number: (i % 5 + 1) as u8,
            point_source_id: (i / 2500) as u16 + 100,
            classification: [0u8, 1, 2, 6, 7, 9][i % 6],
        })
        .collect();
    let extra: Vec<f64> = (0..pts.len())
        .flat_map(|i| [i as f64 * 0.001 + 0.1, 1e3 + i as f64 / 3.0])
        .collect();
    for ext in ["las", "laz"] {
        let path = dir.path().join(format!("x.{ext}"));
        let fields = vec![
            ExtraField::new("sigma_vertical", ExtraType::F32, "m"),
            ExtraField::new("range", ExtraType::F64, "m"),
        ];
        let mut w = LasWriter::create_with(&path, crs.into(), fields).unwrap();
        // Two chunks.
        w.write_with_extra(&pts[..4000], &extra[..8000]).unwrap();
        w.write_with_extra(&pts[4000..], &extra[8000..]).unwrap();
        assert_eq!(w.finish().unwrap(), 10_000);
        let mut r = LasReader::open(&path).unwrap();
        let names: Vec<_> = r.info().extra_bytes.iter().map(|f| f.name.clone()).collect();
        assert_eq!(names, ["sigma_vertical", "range"]);
        assert_eq!(r.info().extra_bytes_len, 0);
        let (mut recs, mut vals) = (Vec::new(), Vec::new());
        let mut i = 0;
        while r.next_chunk_with_extra(&mut recs, &mut vals, 3333).unwrap() > 0 {
            for (k, p) in recs.iter().enumerate() {
                let q = &pts[i];
                for a in 0..3 {
                    // 0.1 mm scale: half a step.
                    assert!((p.xyz[a] - q.xyz[a]).abs() <= 0.5e-4 + 1e-9);
                }
                assert_eq!(p.gps_time, q.gps_time);
                assert_eq!(p.point_source_id, q.point_source_id);
                assert_eq!(p.intensity, q.intensity);
                assert_eq!(p.return_number, q.return_number);
                assert_eq!(p.classification, q.classification);
                // 0.006° steps; read back in f32.
                assert!((p.scan_angle_deg - q.scan_angle_deg).abs() <= 0.003 + 1e-5);
                assert_eq!(vals[2 * k], extra[2 * i] as f32 as f64);
                assert_eq!(vals[2 * k + 1], extra[2 * i + 1]);
                i += 1;
            }
        }
        assert_eq!(i, pts.len());
    }
}

#[test]
fn bad_extra_fields_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let crs = Crs::Ecef;
    let bad = [
        vec![ExtraField::new("scan_angle", ExtraType::F64, "")],
        vec![
            ExtraField::new("a", ExtraType::F64, ""),
            ExtraField::new("a", ExtraType::F32, ""),
        ],
        vec![ExtraField::new("", ExtraType::F64, "")],
        vec![ExtraField::new(&"n".repeat(33), ExtraType::F64, "")],
    ];
    for fields in bad {
        assert!(LasWriter::create_with(dir.path().join("x.las"), crs.into(), fields).is_err());
    }
    let mut w = LasWriter::create_with(
        dir.path().join("y.las"),
        crs.into(),
        vec![ExtraField::new("a", ExtraType::F64, "")],
    )
    .unwrap();
    let e = w
        .write_with_extra(&[LasPoint::default(); 2], &[1.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("1 extra values for 2 points"), "{e}");
}

#[test]
fn stated_time_scale_wins_over_the_guess() {
    // 300 000 s looks like seconds of the week, but adjusted standard GPS time takes that value
    // in September 2011: a writer told the scale must not guess it.
    let dir = tempfile::tempdir().unwrap();
    let p = LasPoint {
        xyz: [320000.0, 4181000.0, 2500.0],
        gps_time: 300000.0,
        ..Default::default()
    };
    for (adjusted, scale) in [
        (Some(true), alscal_formats::gpstime::TimeScale::AdjustedStandard),
        (Some(false), alscal_formats::gpstime::TimeScale::WeekSeconds),
        (None, alscal_formats::gpstime::TimeScale::WeekSeconds),
    ] {
        let path = dir.path().join("t.las");
        let mut w = LasWriter::create(&path, Crs::Utm(UtmZone { zone: 11, north: true })).unwrap();
        if let Some(a) = adjusted {
            w.set_adjusted_standard_time(a);
        }
        w.write(&[p]).unwrap();
        w.finish().unwrap();
        assert_eq!(LasReader::open(&path).unwrap().info().time_scale, scale, "{adjusted:?}");
    }
}
