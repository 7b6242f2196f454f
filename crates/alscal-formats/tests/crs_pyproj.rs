//! Input CRSs against PROJ (pyproj): points projected by PROJ in State Plane (feet, transverse
//! Mercator and Lambert), ETRS89 / UTM and WGS 84 / UTM, brought back by alscal's CRS code to
//! latitude and longitude (fixture made by scripts/make_pyproj_crs_fixture.py).

use alscal_formats::crs::PointCrs;
use alscal_model::geodesy::{ecef_to_geodetic, Geodetic, WGS84_A};

#[test]
fn projections_agree_with_proj() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pyproj_crs.csv")).unwrap();
    let mut worst: f64 = 0.0;
    let mut worst_fwd: f64 = 0.0;
    let mut n = 0;
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let code = f[0] as u32;
        // EPSG:2255 is how a GeoTIFF-key file like mvk-thin.las reads: 26995 in US survey feet.
        let crs = if code == 2255 {
            PointCrs::from_geotiff_keys(&[(1024, 1), (3072, 26995), (3076, 9003)]).unwrap()
        } else {
            PointCrs::from_epsg(code).unwrap()
        };
        let g = ecef_to_geodetic(&crs.to_ecef([f[1], f[2], 0.0]).unwrap());
        // Ground distance of the latitude/longitude difference.
        let dn = (g.lat - f[3].to_radians()) * WGS84_A;
        let de = (g.lon - f[4].to_radians()) * WGS84_A * g.lat.cos();
        worst = worst.max(dn.hypot(de));
        // And forward: geodetic → the CRS's coordinates (in its unit).
        let xyz = crs
            .from_ecef(&Geodetic::from_degrees(f[3], f[4], 0.0).to_ecef())
            .unwrap();
        let unit = crs.horizontal_unit.metres;
        worst_fwd = worst_fwd.max(((xyz[0] - f[1]) * unit).hypot((xyz[1] - f[2]) * unit));
        n += 1;
    }
    assert_eq!(n, 280);
    eprintln!("worst inverse {worst:.3e} m, forward {worst_fwd:.3e} m over {n} points");
    // proj4rs and the Krüger series against PROJ: a millimetre bounds both (observed: sub-mm).
    assert!(worst < 1e-3, "inverse: worst {worst} m");
    assert!(worst_fwd < 1e-3, "forward: worst {worst_fwd} m");
}
