//! Property tests over arbitrary bytes (a fuzzing substitute that runs in `cargo test`): every
//! reader returns an error or a value for any input, and never panics. Inputs are both random
//! bytes and real files with random bytes overwritten (which get past the magic numbers and
//! headers into the record decoding).

use alscal_formats::crs::PointCrs;
use alscal_formats::las_read::LasReader;
use alscal_formats::measurements::MeasurementReader;
use alscal_formats::sbet::parse_sbet;
use alscal_formats::smrmsg::parse_smrmsg;
use alscal_formats::system::parse_system;
use alscal_formats::trajectory::read_trajectory;
use proptest::prelude::*;
use std::path::Path;

fn repo_file(rel: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel)).unwrap()
}

/// A real file with `edits` (position fraction, byte) written over it, possibly truncated.
fn mutate(mut bytes: Vec<u8>, edits: &[(f64, u8)], keep: f64) -> Vec<u8> {
    let n = bytes.len();
    for (at, b) in edits {
        let i = ((at * n as f64) as usize).min(n - 1);
        bytes[i] = *b;
    }
    bytes.truncate(((keep * n as f64) as usize).max(1));
    bytes
}

fn read_las_all(path: &Path) {
    if let Ok(mut r) = LasReader::open(path) {
        let (mut out, mut extra) = (Vec::new(), Vec::new());
        // Bounded: a header may claim billions of points; stop after a few chunks.
        for _ in 0..8 {
            match r.next_chunk_with_extra(&mut out, &mut extra, 4096) {
                Ok(0) | Err(_) => break,
                Ok(_) => {}
            }
        }
    }
}

proptest! {
    // A fixed seed: CI runs the same 200 cases every time (deterministic, as the project requires).
    #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(20261213), .. ProptestConfig::default() })]

    #[test]
    fn sbet_and_smrmsg_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..1000)) {
        let _ = parse_sbet(Path::new("f.sbet"), &bytes);
        let _ = parse_smrmsg(Path::new("smrmsg.out"), &bytes);
    }

    #[test]
    fn system_toml_never_panics(text in ".{0,300}", edits in prop::collection::vec((0.0..1.0f64, any::<u8>()), 0..6)) {
        let _ = parse_system(Path::new("s.toml"), &text);
        let real = mutate(repo_file("tests/data/leeward/system.toml"), &edits, 1.0);
        let _ = parse_system(Path::new("s.toml"), &String::from_utf8_lossy(&real));
    }

    #[test]
    fn measurement_and_trajectory_files_never_panic(
        bytes in prop::collection::vec(any::<u8>(), 0..600),
        header in prop::sample::select(vec!["", "time,range,scan_angle\n", "time,range,scan_angle,intensity,return_number,strip\n", "time,lat,lon,height,roll,pitch,heading\n"]),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let mut content = header.as_bytes().to_vec();
        content.extend_from_slice(&bytes);
        for name in ["m.csv", "m.alsm"] {
            let p = dir.path().join(name);
            std::fs::write(&p, &content).unwrap();
            if let Ok(mut r) = MeasurementReader::open(&p) {
                let mut out = Vec::new();
                while let Ok(n) = r.next_chunk(&mut out, 100) { if n == 0 { break; } }
            }
        }
        let mut alsm = b"ALSMEAS1".to_vec();
        alsm.extend_from_slice(&bytes);
        let p = dir.path().join("b.alsm");
        std::fs::write(&p, &alsm).unwrap();
        if let Ok(mut r) = MeasurementReader::open(&p) {
            let mut out = Vec::new();
            while let Ok(n) = r.next_chunk(&mut out, 100) { if n == 0 { break; } }
        }
        let t = dir.path().join("t.csv");
        std::fs::write(&t, &content).unwrap();
        let _ = read_trajectory(&t);
        let s = dir.path().join("t.sbet");
        std::fs::write(&s, &bytes).unwrap();
        let _ = read_trajectory(&s);
    }

    #[test]
    fn las_reader_never_panics_on_random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        let dir = tempfile::tempdir().unwrap();
        let mut content = b"LASF".to_vec();
        content.extend_from_slice(&bytes);
        let p = dir.path().join("x.las");
        std::fs::write(&p, &content).unwrap();
        read_las_all(&p);
    }

    #[test]
    fn las_reader_never_panics_on_damaged_real_files(
        file in prop::sample::select(vec![
            "tests/data/leeward/points.las",
            "tests/data/las/test1_4.las",
            "tests/data/las/formats/pf8.laz",
            "tests/data/las/formats/pf3.laz",
            "tests/data/las/formats/pf10.las",
        ]),
        edits in prop::collection::vec((0.0..1.0f64, any::<u8>()), 1..8),
        keep in 0.0..1.0f64,
    ) {
        let dir = tempfile::tempdir().unwrap();
        let name = Path::new(file).file_name().unwrap();
        let p = dir.path().join(name);
        let keep = if keep > 0.5 { 1.0 } else { keep * 2.0 };
        std::fs::write(&p, mutate(repo_file(file), &edits, keep)).unwrap();
        read_las_all(&p);
    }

    #[test]
    fn wkt_never_panics(text in "[A-Z_]{0,8}\\[[\"A-Za-z0-9, \\[\\].]{0,200}") {
        let _ = PointCrs::from_wkt(&text);
    }
}
