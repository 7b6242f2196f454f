//! The two real DEMs of tests/data (dem/ and helios/) read as tests/data/README.md describes them:
//! size, CRS, cell size, extent, height range and nodata; and a GeoTIFF write/read round trip.

use alscal_dem::geotiff::{read_geotiff, write_geotiff};
use alscal_dem::{Crs, Dem, GeoTransform, Georeference, Grid};
use std::path::PathBuf;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data")
        .join(rel)
}

#[test]
fn dem_hills_geographic_float32_with_nodata() {
    // README: 333×218 float32, geographic, about 10 m cells, origin (−87.509, 39.432),
    // heights 138–168 m, nodata −999999.
    let dem = read_geotiff(data("dem/dem-hills.tiff")).unwrap();
    assert_eq!((dem.grid.width(), dem.grid.height()), (333, 218));
    assert!(matches!(dem.georeference.crs, Crs::Geographic { .. }));
    let t = dem.georeference.transform;
    // The origin (upper-left corner) is half a pixel outside node (0, 0).
    let corner = (t.x0 - 0.5 * t.dx, t.y0 - 0.5 * t.dy);
    assert!((corner.0 + 87.509).abs() < 5e-4, "{corner:?}");
    assert!((corner.1 - 39.432).abs() < 5e-4, "{corner:?}");
    // About 10 m cells: 1e-4 degree is 8.6 m of longitude at 39.4°.
    let cell_e = t.dx.to_radians() * 6_378_137.0 * 39.43f64.to_radians().cos();
    assert!(cell_e > 5.0 && cell_e < 15.0, "{cell_e}");
    assert!(t.dy < 0.0);
    let (lo, hi) = dem.grid.min_max().unwrap();
    assert!(
        (137.0..=140.0).contains(&lo) && (166.0..=169.0).contains(&hi),
        "{lo} {hi}"
    );
    // Nodata is recognised: the file has nodata nodes, and none of the −999999 survive as heights.
    assert!(dem.grid.nodata_count() > 0);
    assert!(lo > -1000.0);
    // A height in the middle interpolates between its nodes.
    let (x, y) = dem.node_position(100.5, 100.5);
    let h = dem.height_at(x, y).unwrap();
    let corners = dem.grid.cell(100, 100).unwrap();
    let mean = corners.iter().sum::<f64>() / 4.0;
    assert!((h - mean).abs() < 1e-9, "centre of a cell is the mean of its corners");
}

#[test]
fn helios_dem_projected_utm32n() {
    // README: 1041×713 float, 25 m cells, UTM 32N (EPSG:32632), 26.0 × 17.8 km, heights 34–581 m.
    let dem = read_geotiff(data("helios/dem_hd.tif")).unwrap();
    assert_eq!((dem.grid.width(), dem.grid.height()), (1041, 713));
    assert_eq!(dem.georeference.crs, Crs::Projected { epsg: 32632 });
    let t = dem.georeference.transform;
    assert!((t.dx - 25.0).abs() < 1e-6 && (t.dy + 25.0).abs() < 1e-6, "{t:?}");
    let (x0, x1, y0, y1) = dem.extent();
    assert!(((x1 - x0) / 1000.0 - 26.0).abs() < 0.1, "{x0} {x1}");
    assert!(((y1 - y0) / 1000.0 - 17.8).abs() < 0.1, "{y0} {y1}");
    // Heidelberg: easting ~ 470–500 km, northing ~ 5460–5490 km in UTM 32N.
    assert!(x0 > 400_000.0 && x1 < 600_000.0 && y0 > 5_400_000.0 && y1 < 5_550_000.0);
    let (lo, hi) = dem.grid.min_max().unwrap();
    assert!(
        (33.0..=35.0).contains(&lo) && (580.0..=582.0).contains(&hi),
        "{lo} {hi}"
    );
}

#[test]
fn geotiff_write_read_round_trip_with_nodata() {
    let mut values: Vec<f64> = (0..20).map(|i| 100.0 + 0.25 * i as f64).collect();
    values[7] = f64::NAN;
    let dem = Dem::new(
        Grid::new(5, 4, values).unwrap(),
        Georeference {
            crs: Crs::Projected { epsg: 32611 },
            transform: GeoTransform {
                x0: 320_000.5,
                y0: 4_181_000.5,
                dx: 1.0,
                dy: -1.0,
            },
        },
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.tif");
    write_geotiff(&p, &dem).unwrap();
    let back = read_geotiff(&p).unwrap();
    assert_eq!(back.georeference, dem.georeference);
    assert_eq!(back.grid.nodata_count(), 1);
    for (a, b) in back.grid.values().iter().zip(dem.grid.values()) {
        assert!(a == b || (a.is_nan() && b.is_nan()));
    }
}

#[test]
fn non_tiff_and_missing_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.tif");
    std::fs::write(&p, b"not a tiff at all").unwrap();
    let e = read_geotiff(&p).unwrap_err().to_string();
    assert!(e.contains("bad.tif"), "{e}");
    let e = read_geotiff(dir.path().join("absent.tif")).unwrap_err().to_string();
    assert!(e.contains("absent.tif"), "{e}");
}
