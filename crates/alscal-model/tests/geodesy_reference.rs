//! Geodesy against PROJ 9.5 (via pyproj; `scripts/make_pyproj_fixture.py` made the fixture):
//! 400 points, poles and equator included, heights −1 km to +30 km.

use alscal_model::geodesy::{ecef_to_geodetic, Geodetic};
use alscal_model::utm::{from_utm, to_utm, UtmZone};

fn rows() -> Vec<Vec<f64>> {
    include_str!("data/pyproj_geodesy.csv")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("lat"))
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect()
}

#[test]
fn ecef_matches_proj() {
    let (mut worst_fwd, mut worst_inv) = (0.0f64, 0.0f64);
    for r in rows() {
        let g = Geodetic::from_degrees(r[0], r[1], r[2]);
        let p = g.to_ecef();
        worst_fwd = worst_fwd.max((p.v - nalgebra::Vector3::new(r[3], r[4], r[5])).norm());
        let back = ecef_to_geodetic(&nalgebra::Vector3::new(r[3], r[4], r[5]).into_ecef());
        // Compare the inverse through positions, so the poles' undefined longitude does not count.
        worst_inv = worst_inv.max((back.to_ecef() - p).norm());
    }
    // PROJ and alscal evaluate the same closed form in f64: agreement to nanometres is expected;
    // 1e-6 m (a micrometre) is three orders below the sub-millimetre requirement.
    assert!(worst_fwd < 1e-6, "forward {worst_fwd} m");
    assert!(worst_inv < 1e-6, "inverse {worst_inv} m");
}

#[test]
fn utm_matches_proj() {
    let mut worst = 0.0f64;
    let mut n = 0;
    for r in rows() {
        if r[8].is_nan() {
            continue;
        }
        let zone = UtmZone {
            zone: r[6] as u8,
            north: r[7] == 1.0,
        };
        let (e, no) = to_utm(r[0].to_radians(), r[1].to_radians(), zone);
        worst = worst.max((e - r[8]).hypot(no - r[9]));
        let (lat, lon) = from_utm(r[8], r[9], zone);
        let g = Geodetic::new(lat, lon, 0.0).to_ecef() - Geodetic::from_degrees(r[0], r[1], 0.0).to_ecef();
        worst = worst.max(g.norm());
        n += 1;
    }
    assert!(n > 300);
    // PROJ's utm uses the same Krüger series (Poder/Engsager, order 6): agreement to 0.1 mm
    // within the zones, well below the 1 mm contract.
    assert!(worst < 1e-4, "worst {worst} m");
}

trait IntoEcef {
    fn into_ecef(self) -> alscal_model::frames::Vector<alscal_model::frames::Ecef>;
}
impl IntoEcef for nalgebra::Vector3<f64> {
    fn into_ecef(self) -> alscal_model::frames::Vector<alscal_model::frames::Ecef> {
        alscal_model::frames::Vector::from_raw(self)
    }
}

#[test]
fn ecef_to_utm_matches_proj() {
    // The trig-free path (sines and cosines carried through Bowring's iteration) against PROJ,
    // for points up to 30 km above and 1 km below the ellipsoid.
    let mut worst = 0.0f64;
    for r in rows() {
        if r[8].is_nan() {
            continue;
        }
        let zone = UtmZone {
            zone: r[6] as u8,
            north: r[7] == 1.0,
        };
        let p = nalgebra::Vector3::new(r[3], r[4], r[5]).into_ecef();
        let [e, n, h] = alscal_model::utm::ecef_to_utm(&p, zone);
        worst = worst.max((e - r[8]).hypot(n - r[9])).max((h - r[2]).abs());
    }
    assert!(worst < 1e-4, "worst {worst} m");
}
