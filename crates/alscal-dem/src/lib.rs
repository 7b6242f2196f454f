//! # alscal-dem: digital elevation models
//!
//! A [`Dem`] is a regular grid of heights ([`Grid`]) and the georeference that places its nodes
//! on the Earth ([`Georeference`]): geographic (longitude/latitude in degrees) or projected
//! (easting/northing in metres, with its EPSG code). Heights between nodes are the **bilinear
//! interpolation** of the four surrounding nodes; this surface is *the* terrain everywhere in
//! alscal (the simulator's ray caster hits exactly it, docs/model.md section 6: "a realistic flight path
//! and DEM", the seed's future work).
//!
//! - [`geotiff::read_geotiff`] reads single-band GeoTIFF files (float32/float64/integer samples,
//!   stripped or tiled, any compression the `tiff` crate decodes) with the georeference taken from
//!   the GeoKey directory (tag 34735), `ModelPixelScale` (33550) and `ModelTiepoint` (33922) or
//!   `ModelTransformation` (34264), and nodata from `GDAL_NODATA` (42113).
//! - [`generate`] builds flat, sloped and hilly terrains on a geographic grid, for simulations
//!   that need no file.
//!
//! Heights are in metres as stored. The simulator reads them as ellipsoidal heights (WGS84);
//! a DEM of orthometric heights is then a terrain shifted by the geoid undulation, which does
//! not matter for a simulation whose truth is the DEM itself.
//!
//! ```
//! use alscal_dem::generate::{generate, TerrainSpec};
//! let dem = generate(&TerrainSpec::Slope { height: 100.0, gradient_east: 0.1, gradient_north: 0.0 },
//!                    49.0, 8.0, [1000.0, 1000.0], 10.0).unwrap();
//! let (lon, lat) = (8.0, 49.0);
//! let h = dem.height_at(lon, lat).unwrap();
//! assert!((h - 100.0).abs() < 0.01); // the centre is at the base height
//! ```
#![warn(missing_docs)]

pub mod error;
pub mod generate;
pub mod geotiff;
pub mod grid;

pub use error::DemError;
pub use grid::{Crs, Dem, GeoTransform, Georeference, Grid};
