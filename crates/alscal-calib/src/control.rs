//! Control targets from CSV: `id,x,y,z,sigma` (metres) in a stated CRS (`ecef`, or WGS 84 / UTM
//! easting, northing and ellipsoidal height: `utm:<zone><n|s>`, or `utm` for the survey's zone).
//!
//! A row whose id appears once is a **control point** on a surface (a surveyed point on flat open
//! ground, a roof): the strips' points around it must pass through it, within `sigma` along the
//! surface normal. Three or more rows with the same id are a **control plane** (e.g. the corners of
//! a surveyed roof face): the plane through them is held, its offset with `sigma` and its normal
//! with `sigma` over its extent.

use crate::adjust::ControlTarget;
use crate::error::CalibError;
use crate::patches::fit_plane;
use crate::survey::LocalFrame;
use alscal_formats::crs::CrsRequest;
use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, geodetic_to_ecef, Geodetic};
use alscal_model::utm::{from_utm, UtmZone};
use nalgebra::Vector3;
use std::path::Path;

/// Reads a control file into targets in the survey's local frame.
pub fn read_control(path: &Path, crs: &str, frame: &LocalFrame) -> Result<Vec<ControlTarget>, CalibError> {
    let bad = |record: usize, message: String| CalibError::Control {
        path: path.to_owned(),
        record,
        message,
    };
    let request = CrsRequest::parse(crs).map_err(|m| bad(0, m))?;
    let zone = match request {
        CrsRequest::Ecef => None,
        CrsRequest::Utm(Some(z)) => Some(z),
        CrsRequest::Utm(None) => {
            let g = ecef_to_geodetic(&Vector::<Ecef>::from_raw(frame.origin));
            Some(UtmZone::from_lon_lat(g.lon.to_degrees(), g.lat.to_degrees()))
        }
        CrsRequest::Geodetic | CrsRequest::Epsg(_) => {
            return Err(bad(
                0,
                "control coordinates must be WGS 84 metres: use ecef or utm[:<zone><n|s>]".into(),
            ))
        }
    };
    let text = std::fs::read_to_string(path).map_err(|source| CalibError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| bad(0, format!("bad header: {e}")))?
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    if header != ["id", "x", "y", "z", "sigma"] {
        return Err(bad(
            0,
            format!("header must be id,x,y,z,sigma, found {}", header.join(",")),
        ));
    }
    let mut rows: Vec<(String, Vector3<f64>, f64)> = Vec::new();
    for (i, rec) in reader.records().enumerate() {
        let rec = rec.map_err(|e| bad(i + 1, e.to_string()))?;
        if rec.len() != 5 {
            return Err(bad(i + 1, format!("{} fields, expected 5", rec.len())));
        }
        let num = |k: usize, name: &str| -> Result<f64, CalibError> {
            let v: f64 = rec[k]
                .parse()
                .map_err(|_| bad(i + 1, format!("{name} '{}' is not a number", &rec[k])))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(bad(i + 1, format!("{name} is not finite")))
            }
        };
        let (x, y, z, sigma) = (num(1, "x")?, num(2, "y")?, num(3, "z")?, num(4, "sigma")?);
        if sigma <= 0.0 {
            return Err(bad(i + 1, format!("sigma {sigma} must be positive")));
        }
        let ecef = match zone {
            None => Vector::<Ecef>::new(x, y, z),
            Some(zn) => {
                let (lat, lon) = from_utm(x, y, zn);
                geodetic_to_ecef(&Geodetic { lat, lon, height: z })
            }
        };
        rows.push((rec[0].to_string(), frame.to_local(&ecef), sigma));
    }
    if rows.is_empty() {
        return Err(bad(0, "no control records".into()));
    }
    let mut ids: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    ids.sort();
    ids.dedup();
    let mut out = Vec::new();
    for id in ids {
        let members: Vec<&(String, Vector3<f64>, f64)> = rows.iter().filter(|r| r.0 == id).collect();
        let sigma = members.iter().map(|r| r.2).fold(0.0, f64::max);
        match members.len() {
            1 => out.push(ControlTarget {
                id,
                position: members[0].1,
                sigma,
                plane: None,
                outline: Vec::new(),
            }),
            2 => {
                return Err(bad(
                    0,
                    format!("control id '{id}' has two rows: one row is a point, three or more a plane"),
                ))
            }
            _ => {
                let fit = fit_plane(members.iter().map(|r| r.1)).expect("three points");
                let extent = members.iter().map(|r| (r.1 - fit.centre).norm()).fold(0.0, f64::max);
                if fit.variances[1] < 1e-4 * extent * extent {
                    return Err(bad(0, format!("control plane '{id}': its points are collinear")));
                }
                out.push(ControlTarget {
                    id,
                    position: fit.centre,
                    sigma,
                    plane: Some((fit.normal, extent)),
                    outline: members.iter().map(|r| r.1).collect(),
                });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use alscal_model::utm::to_utm;

    #[test]
    fn reads_points_and_planes_in_ecef_and_utm() {
        let origin = geodetic_to_ecef(&Geodetic::from_degrees(37.5, 127.0, 50.0));
        let frame = LocalFrame::at(&origin);
        let dir = tempfile::tempdir().unwrap();
        // ECEF: the origin itself is local (0, 0, 0).
        let p = dir.path().join("c.csv");
        std::fs::write(
            &p,
            format!(
                "id,x,y,z,sigma\ncp1,{},{},{},0.02\n",
                origin.v.x, origin.v.y, origin.v.z
            ),
        )
        .unwrap();
        let c = read_control(&p, "ecef", &frame).unwrap();
        assert_eq!(c.len(), 1);
        assert!(c[0].position.norm() < 1e-6);
        // UTM: three corners of a level square 10 m above the origin make a plane with normal up.
        let zone = UtmZone::from_lon_lat(127.0, 37.5);
        let (e, n) = to_utm(37.5f64.to_radians(), 127.0f64.to_radians(), zone);
        let text = format!(
            "id,x,y,z,sigma\nroof,{},{},60,0.03\nroof,{},{},60,0.03\nroof,{},{},60,0.03\n",
            e,
            n,
            e + 10.0,
            n,
            e,
            n + 10.0
        );
        std::fs::write(&p, text).unwrap();
        let c = read_control(&p, "utm", &frame).unwrap();
        let (normal, extent) = c[0].plane.unwrap();
        // 10 m from the origin the UTM grid and the local frame differ by the meridian convergence
        // (~0.6° here) and the scale (~1e-4): the normal stays vertical to 1e-6, heights to 1 cm.
        assert!(normal.z > 1.0 - 1e-6, "{normal:?}");
        assert!((c[0].position.z - 10.0).abs() < 0.01, "{:?}", c[0].position);
        assert!(extent > 5.0);
        // Bad records are named.
        std::fs::write(&p, "id,x,y,z,sigma\na,1,2,x,0.1\n").unwrap();
        let e = read_control(&p, "ecef", &frame).unwrap_err().to_string();
        assert!(e.contains("record 1") && e.contains("'x'"), "{e}");
        std::fs::write(&p, "id,x,y,z\na,1,2,3\n").unwrap();
        assert!(read_control(&p, "ecef", &frame)
            .unwrap_err()
            .to_string()
            .contains("header"));
    }
}
