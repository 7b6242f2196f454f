//! Control targets from CSV: `id,x,y,z,sigma` (metres) in a stated CRS (`ecef`, or WGS 84 / UTM
//! easting, northing and ellipsoidal height: `utm:<zone><n|s>`, or `utm` for the survey's zone).
//!
//! A row whose id appears once is a **control point** on a surface (a surveyed point on flat open
//! ground, a roof): the strips' points around it must pass through it, within `sigma` along the
//! surface normal. Three or more rows with the same id are a **control plane** (e.g. the corners of
//! a surveyed roof face): the plane through them is held, its offset with `sigma` and its normal
//! with `sigma` over its extent.

use crate::error::CalibError;
use crate::observations::patches::{fit_plane, Patch, PatchSet, PatchSettings, StripTrees};
use crate::survey::LocalFrame;
use alscal_formats::crs::CrsRequest;
use alscal_model::frames::{Ecef, Vector};
use alscal_model::geodesy::{ecef_to_geodetic, geodetic_to_ecef, Geodetic};
use alscal_model::utm::{from_utm, UtmZone};
use nalgebra::Vector3;
use std::path::Path;

/// A control point or plane in the local frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlTarget {
    /// Its id.
    pub id: String,
    /// Position, local frame (for a plane: the centroid of its points).
    pub position: Vector3<f64>,
    /// Standard deviation of its height across the surface, metres.
    pub sigma: f64,
    /// For a control plane: its normal and extent (metres); the normal is then held (with a prior).
    pub plane: Option<(Vector3<f64>, f64)>,
    /// For a control plane: its points in file order, the outline of the surveyed face (local
    /// frame); only strip points inside it observe the plane. Empty for a control point.
    pub outline: Vec<Vector3<f64>>,
}

/// True if `q` projects inside the polygon `outline` on the plane of normal `n` (even-odd rule).
pub(crate) fn inside_outline(outline: &[Vector3<f64>], n: &Vector3<f64>, q: &Vector3<f64>) -> bool {
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = n.cross(&helper).normalize();
    let e2 = n.cross(&e1);
    let (qx, qy) = (e1.dot(q), e2.dot(q));
    let mut inside = false;
    let m = outline.len();
    for i in 0..m {
        let (a, b) = (&outline[i], &outline[(i + 1) % m]);
        let (ax, ay, bx, by) = (e1.dot(a), e2.dot(a), e1.dot(b), e2.dot(b));
        if (ay > qy) != (by > qy) && qx < ax + (qy - ay) * (bx - ax) / (by - ay) {
            inside = !inside;
        }
    }
    inside
}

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

/// Adds the control targets to a patch set: each becomes a plane through the target (prior on
/// its offset, σ of the target; for a control plane also on its normal), observed by every
/// strip's points around it.
pub(crate) fn add_controls(
    set: &mut PatchSet,
    points: &[[f64; 3]],
    trees: &StripTrees,
    controls: &[ControlTarget],
    settings: &PatchSettings,
) {
    let mut buf = Vec::new();
    let radius = set.radius.max(2.0) * 1.5;
    for (ci, c) in controls.iter().enumerate() {
        let reach = match c.plane {
            Some((_, extent)) if c.outline.len() >= 3 => extent,
            _ => radius,
        };
        let search = (reach * reach + set.gate * set.gate).sqrt();
        let mut obs = Vec::new();
        let mut normal = c.plane.map(|(n, _)| n);
        let mut nstrips = 0u16;
        for k in 0..trees.ids.len() {
            trees.within(k, &c.position, search, settings.points_per_strip * 16, &mut buf);
            let sel: Vec<u32> = buf
                .iter()
                .copied()
                .filter(|&i| {
                    let q = Vector3::from(points[i as usize]);
                    let d = q - c.position;
                    match c.plane {
                        // A surveyed face: the points inside its outline, within the gate across it
                        // (not a disc around its centroid, which on a roof reaches the other face,
                        // the eaves and the ground, and biased roll by 0.00017° on hilly ground).
                        Some((n, _)) if c.outline.len() >= 3 => {
                            n.dot(&d).abs() <= set.gate && inside_outline(&c.outline, &n, &q)
                        }
                        _ => d.xy().norm() <= radius && d.z.abs() <= set.gate,
                    }
                })
                .collect();
            if sel.len() < settings.min_points {
                continue;
            }
            if normal.is_none() {
                normal = fit_plane(sel.iter().map(|&i| Vector3::from(points[i as usize]))).map(|f| f.normal);
            }
            nstrips += 1;
            let m = (settings.points_per_strip * 2).min(sel.len());
            let mut sel = sel;
            sel.sort_unstable();
            obs.extend((0..m).map(|j| sel[j * sel.len() / m]));
        }
        if nstrips == 0 {
            continue;
        }
        let start = set.obs.len() as u32;
        set.obs.extend_from_slice(&obs);
        set.patches.push(Patch {
            centre: c.position,
            normal: normal.unwrap_or(Vector3::z()),
            seed_strip: u16::MAX,
            start,
            end: set.obs.len() as u32,
            strips: nstrips,
            fit_rms: f64::NAN,
            control: Some(ci as u32),
        });
    }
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

    #[test]
    fn a_surveyed_face_is_observed_inside_its_outline_only() {
        // A 10 m × 6 m roof face sloping 35° (corners in order), and points on its plane inside,
        // just outside each edge, and beyond the ridge.
        let (s, c) = 35f64.to_radians().sin_cos();
        let along = Vector3::x();
        let up_slope = Vector3::new(0.0, c, s);
        let n = along.cross(&up_slope);
        let o = Vector3::new(100.0, 200.0, 30.0);
        let at = |u: f64, v: f64| o + along * u + up_slope * v;
        let outline = vec![at(0.0, 0.0), at(10.0, 0.0), at(10.0, 6.0), at(0.0, 6.0)];
        assert!(inside_outline(&outline, &n, &at(5.0, 3.0)));
        assert!(inside_outline(&outline, &n, &at(0.1, 5.9)));
        for (u, v) in [(-0.1, 3.0), (10.1, 3.0), (5.0, -0.1), (5.0, 6.1), (5.0, 9.0)] {
            assert!(!inside_outline(&outline, &n, &at(u, v)), "({u}, {v}) is outside");
        }
        // The test is on the projection: a point off the plane projects by its in-plane position.
        assert!(inside_outline(&outline, &n, &(at(5.0, 3.0) + n * 0.3)));
        // A triangle (a hipped roof's end face) and a concave outline (even-odd rule).
        let tri = vec![at(0.0, 0.0), at(10.0, 0.0), at(5.0, 6.0)];
        assert!(inside_outline(&tri, &n, &at(5.0, 3.0)) && !inside_outline(&tri, &n, &at(1.0, 5.0)));
        let ell = vec![
            at(0.0, 0.0),
            at(10.0, 0.0),
            at(10.0, 2.0),
            at(2.0, 2.0),
            at(2.0, 6.0),
            at(0.0, 6.0),
        ];
        assert!(inside_outline(&ell, &n, &at(1.0, 5.0)) && !inside_outline(&ell, &n, &at(6.0, 4.0)));
    }
}
