//! Output coordinate systems: ECEF, geodetic, WGS 84 / UTM (zone chosen from the data or
//! given), and the EPSG codes of these (4978, 4979, 4326, 326zz, 327zz).

use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, ecef_to_geodetic_trig};
use alscal_model::utm::{to_utm_trig, UtmZone};

/// A requested output CRS, before the data has fixed an automatic UTM zone.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum CrsRequest {
    /// WGS84 ECEF, metres (EPSG:4978).
    Ecef,
    /// WGS84 latitude, longitude (degrees), ellipsoidal height (EPSG:4979).
    Geodetic,
    /// WGS 84 / UTM; `None` picks the zone of the first point.
    Utm(Option<UtmZone>),
}

impl CrsRequest {
    /// Parses `ecef`, `geodetic`, `utm`, `utm:11n`, `utm:56s` or `EPSG:n`.
    pub fn parse(s: &str) -> Result<Self, String> {
        let l = s.trim().to_ascii_lowercase();
        match l.as_str() {
            "ecef" => return Ok(CrsRequest::Ecef),
            "geodetic" | "lla" | "wgs84" => return Ok(CrsRequest::Geodetic),
            "utm" => return Ok(CrsRequest::Utm(None)),
            _ => {}
        }
        if let Some(z) = l.strip_prefix("utm:") {
            let (num, hemi) = z.split_at(z.len().saturating_sub(1));
            let zone: u8 = num
                .parse()
                .map_err(|_| format!("bad UTM zone '{s}' (expected e.g. utm:11n)"))?;
            if !(1..=60).contains(&zone) || !(hemi == "n" || hemi == "s") {
                return Err(format!(
                    "bad UTM zone '{s}' (zone 1–60 followed by n or s, e.g. utm:11n)"
                ));
            }
            return Ok(CrsRequest::Utm(Some(UtmZone {
                zone,
                north: hemi == "n",
            })));
        }
        if let Some(code) = l.strip_prefix("epsg:") {
            let code: u32 = code.parse().map_err(|_| format!("bad EPSG code '{s}'"))?;
            return match code {
                4978 => Ok(CrsRequest::Ecef),
                4979 | 4326 => Ok(CrsRequest::Geodetic),
                c => UtmZone::from_epsg(c).map(|z| CrsRequest::Utm(Some(z))).ok_or_else(|| {
                    format!(
                        "unsupported EPSG code {c}: alscal writes EPSG:4978 (ECEF), 4979/4326 (geodetic) \
                         and 32601–32660/32701–32760 (WGS 84 / UTM)"
                    )
                }),
            };
        }
        Err(format!(
            "unknown CRS '{s}' (use ecef, geodetic, utm, utm:<zone><n|s> or EPSG:<code>)"
        ))
    }

    /// Fixes an automatic UTM zone from a point.
    pub fn resolve(self, first: &Vector<Ecef>) -> Crs {
        match self {
            CrsRequest::Ecef => Crs::Ecef,
            CrsRequest::Geodetic => Crs::Geodetic,
            CrsRequest::Utm(Some(z)) => Crs::Utm(z),
            CrsRequest::Utm(None) => {
                let g = ecef_to_geodetic(first);
                Crs::Utm(UtmZone::from_lon_lat(g.lon.to_degrees(), g.lat.to_degrees()))
            }
        }
    }
}

/// A resolved output CRS.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Crs {
    /// ECEF metres.
    Ecef,
    /// Latitude, longitude (degrees), ellipsoidal height (m).
    Geodetic,
    /// UTM easting, northing (m), ellipsoidal height (m).
    Utm(UtmZone),
}

impl Crs {
    /// Column names after `time` in CSV output.
    pub fn columns(&self) -> [&'static str; 3] {
        match self {
            Crs::Ecef => ["x", "y", "z"],
            Crs::Geodetic => ["lat", "lon", "height"],
            Crs::Utm(_) => ["easting", "northing", "height"],
        }
    }
    /// The point's coordinates in this CRS.
    #[inline]
    pub fn coordinates(&self, p: &Vector<Ecef>) -> [f64; 3] {
        match self {
            Crs::Ecef => p.to_array(),
            Crs::Geodetic => {
                let g = ecef_to_geodetic(p);
                [g.lat.to_degrees(), g.lon.to_degrees(), g.height]
            }
            Crs::Utm(z) => {
                let (g, sl, cl) = ecef_to_geodetic_trig(p);
                let (e, n) = to_utm_trig(sl, cl, g.lon, *z);
                [e, n, g.height]
            }
        }
    }
    /// The EPSG code.
    pub fn epsg(&self) -> u32 {
        match self {
            Crs::Ecef => 4978,
            Crs::Geodetic => 4979,
            Crs::Utm(z) => z.epsg(),
        }
    }
    /// OGC WKT (version 1, as LAS 1.4 readers expect) of this CRS.
    pub fn wkt(&self) -> String {
        const DATUM: &str = "DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563,AUTHORITY[\"EPSG\",\"7030\"]],AUTHORITY[\"EPSG\",\"6326\"]],PRIMEM[\"Greenwich\",0,AUTHORITY[\"EPSG\",\"8901\"]]";
        let geogcs = |code: u32| {
            format!("GEOGCS[\"WGS 84\",{DATUM},UNIT[\"degree\",0.0174532925199433,AUTHORITY[\"EPSG\",\"9122\"]],AUTHORITY[\"EPSG\",\"{code}\"]]")
        };
        match self {
            Crs::Ecef => format!(
                "GEOCCS[\"WGS 84\",{DATUM},UNIT[\"metre\",1,AUTHORITY[\"EPSG\",\"9001\"]],AXIS[\"Geocentric X\",OTHER],AXIS[\"Geocentric Y\",OTHER],AXIS[\"Geocentric Z\",NORTH],AUTHORITY[\"EPSG\",\"4978\"]]"
            ),
            Crs::Geodetic => geogcs(4979),
            Crs::Utm(z) => format!(
                "PROJCS[\"WGS 84 / UTM zone {}{}\",{},PROJECTION[\"Transverse_Mercator\"],PARAMETER[\"latitude_of_origin\",0],PARAMETER[\"central_meridian\",{}],PARAMETER[\"scale_factor\",0.9996],PARAMETER[\"false_easting\",500000],PARAMETER[\"false_northing\",{}],UNIT[\"metre\",1,AUTHORITY[\"EPSG\",\"9001\"]],AXIS[\"Easting\",EAST],AXIS[\"Northing\",NORTH],AUTHORITY[\"EPSG\",\"{}\"]]",
                z.zone,
                if z.north { "N" } else { "S" },
                geogcs(4326),
                -183 + 6 * z.zone as i32,
                if z.north { 0 } else { 10_000_000 },
                z.epsg()
            ),
        }
    }
    /// Scale of the LAS integer coordinates: 0.1 mm for metres, 1e-9 degree (≈ 0.1 mm) for latitude and longitude.
    pub fn las_scale(&self) -> [f64; 3] {
        match self {
            Crs::Geodetic => [1e-9, 1e-9, 1e-4],
            _ => [1e-4, 1e-4, 1e-4],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_requests() {
        assert_eq!(CrsRequest::parse("ECEF").unwrap(), CrsRequest::Ecef);
        assert_eq!(CrsRequest::parse("EPSG:4979").unwrap(), CrsRequest::Geodetic);
        assert_eq!(
            CrsRequest::parse("utm:11n").unwrap(),
            CrsRequest::Utm(Some(UtmZone { zone: 11, north: true }))
        );
        assert_eq!(
            CrsRequest::parse("epsg:32756").unwrap(),
            CrsRequest::Utm(Some(UtmZone { zone: 56, north: false }))
        );
        assert!(CrsRequest::parse("EPSG:2056")
            .unwrap_err()
            .contains("unsupported EPSG code 2056"));
        assert!(CrsRequest::parse("utm:61n").is_err());
        assert!(CrsRequest::parse("mercator").is_err());
    }
}
