//! Reading single-band GeoTIFF DEMs with the `tiff` crate.
//!
//! # What is read
//!
//! - the first image of the file: one sample per pixel, float32/float64 or signed/unsigned
//!   8–64-bit integers, stripped or tiled;
//! - the GeoKey directory (tag 34735): `GTModelTypeGeoKey` (1024: 1 projected, 2 geographic),
//!   `GTRasterTypeGeoKey` (1025: 1 PixelIsArea, the default, or 2 PixelIsPoint),
//!   `GeographicTypeGeoKey` (2048) and `ProjectedCSTypeGeoKey` (3072) for the EPSG code,
//!   `GeogAngularUnitsGeoKey` (2054) which must be degrees (9102) when present;
//! - `ModelPixelScale` (33550) with `ModelTiepoint` (33922), or `ModelTransformation` (34264)
//!   without rotation terms;
//! - `GDAL_NODATA` (42113), an ASCII number: nodes equal to it are nodata.
//!
//! With PixelIsArea (the GeoTIFF default) the tiepoint is the corner of pixel (0, 0) and the height
//! applies at the pixel centre, so node (0, 0) lies half a pixel inside the corner; with
//! PixelIsPoint the tiepoint is the node itself.
//!
//! # References
//! - OGC GeoTIFF Standard 1.1 (OGC 19-008r4), sections 7.4 (raster space) and the key tables.

use crate::error::DemError;
use crate::grid::{Crs, Dem, GeoTransform, Georeference, Grid};
use std::path::Path;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::ColorType;

const TAG_PIXEL_SCALE: u16 = 33550;
const TAG_TIEPOINT: u16 = 33922;
const TAG_TRANSFORMATION: u16 = 34264;
const TAG_GEOKEYS: u16 = 34735;
const TAG_NODATA: u16 = 42113;

const KEY_MODEL_TYPE: u16 = 1024;
const KEY_RASTER_TYPE: u16 = 1025;
const KEY_GEOGRAPHIC_TYPE: u16 = 2048;
const KEY_GEOG_ANGULAR_UNITS: u16 = 2054;
const KEY_PROJECTED_TYPE: u16 = 3072;

/// Reads a GeoTIFF DEM (see the module documentation for what is supported).
///
/// ```
/// let dem = alscal_dem::geotiff::read_geotiff(concat!(env!("CARGO_MANIFEST_DIR"),
///     "/../../tests/data/dem/dem-hills.tiff"));
/// # if let Ok(dem) = dem {
/// assert_eq!((dem.grid.width(), dem.grid.height()), (333, 218));
/// # }
/// ```
pub fn read_geotiff(path: impl AsRef<Path>) -> Result<Dem, DemError> {
    let path = path.as_ref();
    let file = std::fs::File::open(path).map_err(|source| DemError::Io {
        path: path.into(),
        source,
    })?;
    let tiff_err = |source| DemError::Tiff {
        path: path.into(),
        source,
    };
    let unsupported = |what: String| DemError::Unsupported {
        path: path.into(),
        what,
    };
    let mut dec = Decoder::new(std::io::BufReader::new(file))
        .map_err(tiff_err)?
        .with_limits(Limits::unlimited());
    let (width, height) = dec.dimensions().map_err(tiff_err)?;
    match dec.colortype().map_err(tiff_err)? {
        ColorType::Gray(_) => {}
        other => {
            return Err(unsupported(format!(
                "a DEM has one sample per pixel; this image is {other:?}"
            )))
        }
    }

    // Georeference tags.
    let geokeys: Vec<u16> = dec
        .find_tag(Tag::Unknown(TAG_GEOKEYS))
        .map_err(tiff_err)?
        .map(|v| v.into_u16_vec())
        .transpose()
        .map_err(tiff_err)?
        .ok_or(DemError::MissingTag {
            path: path.into(),
            tag: TAG_GEOKEYS,
            name: "GeoKeyDirectoryTag",
        })?;
    let keys = parse_geokeys(&geokeys).map_err(unsupported)?;
    let key = |id: u16| keys.iter().find(|(k, _)| *k == id).map(|(_, v)| *v);
    let f64_tag = |dec: &mut Decoder<_>, tag: u16| -> Result<Option<Vec<f64>>, DemError> {
        dec.find_tag(Tag::Unknown(tag))
            .map_err(tiff_err)?
            .map(|v| v.into_f64_vec())
            .transpose()
            .map_err(tiff_err)
    };
    let scale = f64_tag(&mut dec, TAG_PIXEL_SCALE)?;
    let tiepoint = f64_tag(&mut dec, TAG_TIEPOINT)?;
    let matrix = f64_tag(&mut dec, TAG_TRANSFORMATION)?;
    // (x, y) of the raster-space point (0, 0) and the steps per pixel.
    let (cx, cy, dx, dy) = match (scale, tiepoint, matrix) {
        (Some(s), Some(t), _) => {
            if s.len() < 2 || t.len() < 6 {
                return Err(unsupported(format!(
                    "ModelPixelScale has {} values and ModelTiepoint {}: need 3 and 6",
                    s.len(),
                    t.len()
                )));
            }
            // Tiepoint (i, j, k) -> (X, Y, Z); y decreases with rows.
            (t[3] - t[0] * s[0], t[4] + t[1] * s[1], s[0], -s[1])
        }
        (_, _, Some(m)) => {
            if m.len() != 16 {
                return Err(unsupported(format!(
                    "ModelTransformation has {} values, need 16",
                    m.len()
                )));
            }
            if m[1] != 0.0 || m[4] != 0.0 {
                return Err(unsupported(
                    "ModelTransformation has rotation terms: only north-up rasters are supported".into(),
                ));
            }
            (m[3], m[7], m[0], m[5])
        }
        _ => {
            return Err(DemError::MissingTag {
                path: path.into(),
                tag: TAG_PIXEL_SCALE,
                name: "ModelPixelScaleTag with ModelTiepointTag (or ModelTransformationTag)",
            })
        }
    };
    let pixel_is_area = match key(KEY_RASTER_TYPE) {
        None | Some(1) => true,
        Some(2) => false,
        Some(v) => {
            return Err(unsupported(format!(
                "GTRasterTypeGeoKey {v} is neither 1 (area) nor 2 (point)"
            )))
        }
    };
    let (x0, y0) = if pixel_is_area {
        (cx + 0.5 * dx, cy + 0.5 * dy)
    } else {
        (cx, cy)
    };
    let crs = match key(KEY_MODEL_TYPE) {
        Some(1) => Crs::Projected {
            epsg: key(KEY_PROJECTED_TYPE).filter(|&c| c != 32767 && c != 0).ok_or_else(|| {
                unsupported("projected GeoTIFF without an EPSG ProjectedCSTypeGeoKey (3072): user-defined projections are not supported".into())
            })?,
        },
        Some(2) => {
            if let Some(u) = key(KEY_GEOG_ANGULAR_UNITS) {
                if u != 9102 {
                    return Err(unsupported(format!(
                        "geographic GeoTIFF with angular unit {u}: only degrees (9102) are supported"
                    )));
                }
            }
            Crs::Geographic {
                epsg: key(KEY_GEOGRAPHIC_TYPE).filter(|&c| c != 32767 && c != 0),
            }
        }
        Some(v) => {
            return Err(unsupported(format!(
                "GTModelTypeGeoKey {v}: only projected (1) and geographic (2) DEMs are supported"
            )))
        }
        None => return Err(unsupported("GeoKey directory lacks GTModelTypeGeoKey (1024)".into())),
    };

    let nodata = match dec.find_tag(Tag::Unknown(TAG_NODATA)).map_err(tiff_err)? {
        None => None,
        Some(v) => {
            let text = v.into_string().map_err(tiff_err)?;
            let t = text.trim_matches(|c: char| c == '\0' || c.is_whitespace());
            if t.eq_ignore_ascii_case("nan") {
                Some(f64::NAN)
            } else {
                Some(
                    t.parse::<f64>()
                        .map_err(|_| unsupported(format!("GDAL_NODATA {text:?} is not a number")))?,
                )
            }
        }
    };

    let data = dec.read_image().map_err(tiff_err)?;
    let mut values: Vec<f64> = match data {
        DecodingResult::U8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::U64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::I8(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::I64(v) => v.into_iter().map(|x| x as f64).collect(),
        DecodingResult::F16(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F32(v) => v.into_iter().map(f64::from).collect(),
        DecodingResult::F64(v) => v,
    };
    let (w, h) = (width as usize, height as usize);
    if values.len() < w * h {
        return Err(unsupported(format!(
            "image holds {} samples for {w}×{h} pixels",
            values.len()
        )));
    }
    values.truncate(w * h);
    if let Some(nd) = nodata {
        // The tag is text; compare in the sample type's precision (a float32 file stores nodata
        // rounded to float32).
        let nd32 = nd as f32 as f64;
        for v in values.iter_mut() {
            if *v == nd || *v == nd32 || (nd.is_nan() && v.is_nan()) {
                *v = f64::NAN;
            }
        }
    }
    if let Some(i) = values.iter().position(|v| v.is_infinite()) {
        return Err(unsupported(format!(
            "pixel (col {}, row {}) holds an infinite height",
            i % w,
            i / w
        )));
    }
    let grid = Grid::new(w, h, values).map_err(|e| unsupported(e.to_string()))?;
    Dem::new(
        grid,
        Georeference {
            crs,
            transform: GeoTransform { x0, y0, dx, dy },
        },
    )
    .map_err(|e| unsupported(e.to_string()))
}

/// The (key id, value) pairs of a GeoKey directory whose values are held in the directory itself
/// (`TIFFTagLocation` 0); keys stored in other tags (ASCII citations, double parameters) are skipped.
fn parse_geokeys(d: &[u16]) -> Result<Vec<(u16, u16)>, String> {
    if d.len() < 4 {
        return Err(format!(
            "GeoKey directory has {} values, fewer than its 4-value header",
            d.len()
        ));
    }
    let n = d[3] as usize;
    if d.len() < 4 + 4 * n {
        return Err(format!(
            "GeoKey directory announces {n} keys but holds {} values",
            d.len()
        ));
    }
    Ok((0..n)
        .filter_map(|k| {
            let e = &d[4 + 4 * k..8 + 4 * k];
            (e[1] == 0).then_some((e[0], e[3]))
        })
        .collect())
}

/// Writes a single-band float64 GeoTIFF (geographic or projected, PixelIsArea), for tests and
/// for exporting generated terrains. Nodata nodes (NaN) are written as `-999999` with `GDAL_NODATA`.
pub fn write_geotiff(path: impl AsRef<Path>, dem: &Dem) -> Result<(), DemError> {
    use tiff::encoder::{colortype::Gray64Float, TiffEncoder};
    let path = path.as_ref();
    let io_err = |source| DemError::Io {
        path: path.into(),
        source,
    };
    let tiff_err = |source| DemError::Tiff {
        path: path.into(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io_err)?;
    let mut enc = TiffEncoder::new(std::io::BufWriter::new(file)).map_err(tiff_err)?;
    let (w, h) = (dem.grid.width() as u32, dem.grid.height() as u32);
    let mut img = enc.new_image::<Gray64Float>(w, h).map_err(tiff_err)?;
    let t = dem.georeference.transform;
    let (model, code_key, code) = match dem.georeference.crs {
        Crs::Geographic { epsg } => (2u16, KEY_GEOGRAPHIC_TYPE, epsg.unwrap_or(4326)),
        Crs::Projected { epsg } => (1u16, KEY_PROJECTED_TYPE, epsg),
    };
    let keys: Vec<u16> = vec![
        1,
        1,
        0,
        3,
        KEY_MODEL_TYPE,
        0,
        1,
        model,
        KEY_RASTER_TYPE,
        0,
        1,
        1,
        code_key,
        0,
        1,
        code,
    ];
    let e = img.encoder();
    e.write_tag(Tag::Unknown(TAG_GEOKEYS), &keys[..]).map_err(tiff_err)?;
    e.write_tag(Tag::Unknown(TAG_PIXEL_SCALE), &[t.dx, -t.dy, 0.0][..])
        .map_err(tiff_err)?;
    let corner = (t.x0 - 0.5 * t.dx, t.y0 - 0.5 * t.dy);
    e.write_tag(
        Tag::Unknown(TAG_TIEPOINT),
        &[0.0, 0.0, 0.0, corner.0, corner.1, 0.0][..],
    )
    .map_err(tiff_err)?;
    e.write_tag(Tag::Unknown(TAG_NODATA), "-999999").map_err(tiff_err)?;
    let data: Vec<f64> = dem
        .grid
        .values()
        .iter()
        .map(|v| if v.is_nan() { -999_999.0 } else { *v })
        .collect();
    img.write_data(&data).map_err(tiff_err)?;
    Ok(())
}
