//! Prints a GeoTIFF DEM's size, georeference, height range and nodata count.
fn main() {
    for p in std::env::args().skip(1) {
        match alscal_dem::geotiff::read_geotiff(&p) {
            Ok(d) => {
                println!(
                    "{p}: {}×{} {:?} {:?} extent {:?} heights {:?} nodata {}",
                    d.grid.width(),
                    d.grid.height(),
                    d.georeference.crs,
                    d.georeference.transform,
                    d.extent(),
                    d.grid.min_max(),
                    d.grid.nodata_count()
                );
            }
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(1);
            }
        }
    }
}
