//! Design analysis inside the adjustment: does the survey determine every unknown? Level-flight
//! pairs (docs/model.md section 7) that the design's roll and pitch motion cannot separate are
//! merged into one combined unknown, their tilted parts left to the x and y terms; directions the
//! observations cannot see are reported with advice on what to fly.

use crate::error::{CalibError, NullDirection};
use crate::normals::NormalEquations;
use crate::settings::Settings;
use crate::solve::{Columns, Solution};
use crate::survey::Survey;
use crate::timevarying::TvModel;
use crate::unknowns::Unknown;
use alscal_model::identities::{LevelFlightPair, LEVEL_FLIGHT_PAIRS};
use alscal_model::params::Param;
use nalgebra::DMatrix;

/// A level-flight pair whose estimates correlate beyond this is merged: the design's roll and
/// pitch motion is too small to separate them (the separate estimates would be more than three
/// times as uncertain as their combination, a variance inflation of 1/(1 − r²) > 10).
pub const LEVEL_FLIGHT_CORRELATION: f64 = 0.95;

/// docs/model.md section 7's level-flight identities (boresight yaw and the INS heading error; the
/// vertical lever arm and the vertical GNSS bias) are exact only for a level body. With the
/// survey's mean pitch `p̄` and roll `r̄`, the local vertical seen from the body is
/// `v = (−sin p̄, cos p̄ sin r̄, cos p̄ cos r̄)`, so a local-level term `δ` (rotation about, or offset
/// along, the vertical) is `δ v`: its z part is the merged body-frame member, and its x and y parts
/// are carried by the body x and y partners (boresight roll and pitch; lever arms x and y). When
/// the merged unknown moves the body member, the partners' estimates therefore are `x + v_x δ`
/// and `y + v_y δ`; when it moves the local-level member, a body-frame term `β` along
/// `ẑ = v/(cos p̄ cos r̄) + (tan p̄ / cos r̄, −tan r̄, 0)` leaves `+β tan p̄ / cos r̄` and `−β tan r̄` to
/// the partners. This records those parts
/// as members of the partners' unknowns (the columns do not change). With a 2° pitch trim and
/// δD = 0.005° the roll part is 0.00017°, 70 times the noise-free σ of the default scenario's roll.
/// Returns what was recorded, in words.
pub(crate) fn attach_level_flight_tilt(unknowns: &mut [Unknown], survey: &Survey) -> Option<String> {
    let merged: Vec<_> = LEVEL_FLIGHT_PAIRS
        .iter()
        .filter_map(
            |&LevelFlightPair {
                 body,
                 level,
                 body_partners: [px, py],
                 ..
             }| {
                let u = unknowns.iter().find(|u| u.contains(body) && u.contains(level))?;
                Some((level, px, py, u.apply_to, u.members.clone()))
            },
        )
        .collect();
    if merged.is_empty() {
        return None;
    }
    // Mean attitude at the pulses (every k-th; the turns between strips are not pulses).
    let n = survey.measurements.len();
    let step = (n / 20_000).max(1);
    let (mut sp, mut sr, mut count) = (0.0, 0.0, 0usize);
    let mut hint = 0;
    for m in survey.measurements.iter().step_by(step) {
        if let Ok(pose) = survey.trajectory.interpolate_hinted(m.time, &mut hint) {
            let r = pose.attitude.m;
            // R_NG = Rz(ψ) Ry(p) Rx(r): r31 = −sin p, r32 = cos p sin r, r33 = cos p cos r.
            sp += (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
            sr += r[(2, 1)].atan2(r[(2, 2)]);
            count += 1;
        }
    }
    if count == 0 {
        return None;
    }
    let (p, r) = (sp / count as f64, sr / count as f64);
    let why = format!(
        "a level-flight pair acts about (along) the vertical, which the body sees tilted by the mean \
         pitch {:.2}° and roll {:.2}°: its part about (along) the body x and y axes is carried by \
         the x and y parameters (docs/model.md section 7 holds for a level body)",
        p.to_degrees(),
        r.to_degrees()
    );
    let mut said = Vec::new();
    for (level, px, py, apply, members) in merged {
        // The members carried by the other frame's column, and their x and y parts: geometry
        // (`J_level = v_z J_body + v_x J_x + v_y J_y`), each member with its sign in the merged
        // combination (the antenna lever arm enters negated).
        let c_apply = members.iter().find(|(q, _)| *q == apply).map_or(1.0, |(_, c)| *c);
        let (kx, ky) = if apply == level {
            (p.tan() / r.cos(), -r.tan())
        } else {
            (-p.sin(), p.cos() * r.sin())
        };
        let carried: Vec<(Param, f64)> = members
            .iter()
            .filter(|(q, _)| (*q == level) != (apply == level))
            .map(|(q, c)| (*q, c / c_apply))
            .collect();
        for (axis, k) in [(px, kx), (py, ky)] {
            // Below 1e-3 (0.06° of tilt) the part is under 0.1 % of the term: not worth a member.
            if k.abs() < 1e-3 {
                continue;
            }
            let Some(u) = unknowns
                .iter_mut()
                .find(|u| u.contains(axis) && !carried.iter().any(|(q, _)| u.contains(*q)))
            else {
                continue;
            };
            let c_partner = u.apply_coefficient();
            for (q, sign) in &carried {
                let c = k * sign * c_partner;
                u.absorb(&Unknown::single(*q), c, &why);
            }
            said.push(format!("{} (coefficient {:+.4})", u.name, k * c_partner));
        }
    }
    (!said.is_empty()).then(|| format!("{}: {why}", said.join(", ")))
}

/// Checks that the design determines every unknown; merges the level-flight pairs it cannot
/// separate. Returns the merge made (in words; call again until `None`) or the reason it cannot be
/// solved. `joint`: the random-effects estimator's covariance, when that estimator will be used.
pub(crate) fn check_design(
    lin: &NormalEquations,
    unknowns: &mut Vec<Unknown>,
    tv: Option<&TvModel>,
    settings: &Settings,
    joint: Option<&DMatrix<f64>>,
) -> Result<Option<String>, CalibError> {
    let columns = Columns::of(unknowns, tv);
    let sol = columns.solve(lin);
    // Level-flight pairs first: merge when the design cannot separate them.
    for pair in &LEVEL_FLIGHT_PAIRS {
        if let Some(said) = merge_level_flight_pair(lin, unknowns, &columns, &sol, settings, joint, pair) {
            return Ok(Some(said));
        }
    }
    let directions = undetermined(lin, unknowns.len(), &columns, &sol, tv, settings);
    if directions.is_empty() {
        return Ok(None);
    }
    Err(CalibError::Unobservable {
        advice: advice(&sol, &columns, &directions, tv),
        directions,
    })
}

/// Merges the level-flight pair `(pa, pb)` when both are estimated apart, the design does not
/// separate them, and geometrically they are the identity here; returns what was merged.
fn merge_level_flight_pair(
    lin: &NormalEquations,
    unknowns: &mut Vec<Unknown>,
    columns: &Columns,
    sol: &Solution,
    settings: &Settings,
    joint: Option<&DMatrix<f64>>,
    pair: &LevelFlightPair,
) -> Option<String> {
    let (pa, pb, why) = (pair.body, pair.level, pair.reason);
    let k = lin.k;
    let (names, typ) = (&columns.names, &columns.typical);
    // Already one unknown. (Then another unknown may still carry `pb` as a tilt part, e.g.
    // roll with −sin p̄ · ins_attitude.d: that is not the pair.)
    if unknowns.iter().any(|u| u.contains(pa) && u.contains(pb)) {
        return None;
    }
    let (Some(ia), Some(ib)) = (
        unknowns.iter().position(|u| u.contains(pa)),
        unknowns.iter().position(|u| u.contains(pb)),
    ) else {
        return None;
    };
    if ia == ib {
        return None;
    }
    let (saa, sbb, sab) = (lin.s[ia * k + ia], lin.s[ib * k + ib], lin.s[ia * k + ib]);
    // Judged with the covariance of the estimator that will be used: the joint one when the
    // navigation errors are random effects (there the heading's random effects leave the
    // constant pair to the roll and pitch motion alone), least squares' otherwise.
    let cov = joint.unwrap_or(&sol.inverse);
    let sigs: Vec<f64> = (0..k).map(|i| cov[(i, i)].max(0.0).sqrt() / typ[i]).collect();
    let sig = |i: usize| sigs[i];
    let cos = if saa > 0.0 && sbb > 0.0 {
        sab / (saa * sbb).sqrt()
    } else {
        1.0
    };
    let (iaa, ibb, iab) = (cov[(ia, ia)], cov[(ib, ib)], cov[(ia, ib)]);
    let r_est = if iaa > 0.0 && ibb > 0.0 {
        iab / (iaa * ibb).sqrt()
    } else {
        1.0
    };
    let weak = r_est.abs() > LEVEL_FLIGHT_CORRELATION
        || sol.absorbed.contains(&ia)
        || sol.absorbed.contains(&ib)
        || sig(ia) > settings.max_sigma_ratio
        || sig(ib) > settings.max_sigma_ratio
        || sol.null.iter().any(|n| {
            n.parameters.iter().any(|(m, _)| *m == names[ia]) && n.parameters.iter().any(|(m, _)| *m == names[ib])
        });
    // Is the pair the level-flight identity here? Geometrically the local-level member's column
    // is the body member's plus the mean tilt's parts along the body x and y partners
    // ([`attach_level_flight_tilt`]): the design's multiple correlation of the local-level
    // column with those columns (the 2° pitch trim alone takes the pairwise cosine to 0.91 on
    // the default scenario).
    let span: Vec<usize> = {
        let mut v = vec![ia];
        {
            for q in pair.body_partners {
                if let Some(i) = unknowns.iter().position(|u| u.contains(q)) {
                    if i != ib && !v.contains(&i) {
                        v.push(i);
                    }
                }
            }
        }
        v
    };
    let fit = {
        let m = span.len();
        let sa = DMatrix::from_fn(m, m, |i, j| lin.s[span[i] * k + span[j]]);
        let sb = nalgebra::DVector::from_fn(m, |i, _| lin.s[span[i] * k + ib]);
        match sa.cholesky() {
            Some(c) if sbb > 0.0 => (sb.dot(&c.solve(&sb)) / sbb).clamp(0.0, 1.0).sqrt(),
            _ => cos.abs(),
        }
    };
    if weak && fit > 0.9 {
        // The combination is the geometric one of docs/model.md section 7, coefficient ±1 (the same
        // rotation about the vertical; the same vertical offset), not the pairwise regression
        // `sab/saa` of the design's columns, which also carries their correlation with the
        // other unknowns (it gave 0.85 on the default scenario, where the noise-free estimate
        // agrees with 1 to 0.00002° and is 43σ from the 0.85 combination).
        let kappa = if sab < 0.0 { -1.0 } else { 1.0 };
        let other = unknowns[ib].clone();
        let before = unknowns[ia].name.clone();
        unknowns[ia].absorb(&other, kappa, why);
        unknowns.remove(ib);
        return Some(format!(
            "{before} and {} merged into {} (separately: σ {:.2} and {:.2} × typical, correlation {:.4}): {why}",
            other.name,
            unknowns[if ib < ia { ia - 1 } else { ia }].name,
            sig(ia),
            sig(ib),
            r_est
        ));
    }
    None
}

/// The directions the observations cannot see: near-null eigenvectors, unknowns the planes absorb,
/// unknowns far weaker than their typical size and, with per-strip corrections, per-strip terms
/// that cannot be told apart from another unknown.
fn undetermined(
    lin: &NormalEquations,
    ks: usize,
    columns: &Columns,
    sol: &Solution,
    tv: Option<&TvModel>,
    settings: &Settings,
) -> Vec<NullDirection> {
    let k = lin.k;
    let (names, typ) = (&columns.names, &columns.typical);
    let mut directions = sol.null.clone();
    for &i in &sol.absorbed {
        directions.push(NullDirection {
            singular_value: 0.0,
            parameters: vec![(names[i].clone(), 1.0)],
        });
    }
    if directions.is_empty() {
        // Weakly determined: σ far above the typical size (with unit a-priori variance).
        for (i, (name, t)) in names.iter().zip(typ).enumerate() {
            let ratio = sol.inverse[(i, i)].max(0.0).sqrt() / t;
            if ratio > settings.unobservable_sigma_ratio {
                directions.push(NullDirection {
                    singular_value: 1.0 / (ratio * ratio),
                    parameters: vec![(name.clone(), 1.0)],
                });
            }
        }
    }
    if directions.is_empty() && tv.is_some() {
        // Per-strip terms that the design cannot tell apart from another unknown: correlated beyond
        // the level-flight limit (variance inflation over 10) with one of the two not determined
        // (σ above max_sigma_ratio × typical): the rule by which level-flight pairs are merged, here
        // reported (a strip's INS rotation about its cross-track axis and its along-track GNSS bias
        // are one horizontal shift over flat ground).
        let sd: Vec<f64> = (0..k).map(|i| sol.inverse[(i, i)].max(0.0).sqrt()).collect();
        for j in ks..k {
            for i in 0..j {
                if sd[i] == 0.0 || sd[j] == 0.0 {
                    continue;
                }
                let r = sol.inverse[(i, j)] / (sd[i] * sd[j]);
                let weak = sd[i] / typ[i] > settings.max_sigma_ratio || sd[j] / typ[j] > settings.max_sigma_ratio;
                if r.abs() > LEVEL_FLIGHT_CORRELATION && weak {
                    let w = std::f64::consts::FRAC_1_SQRT_2;
                    directions.push(NullDirection {
                        singular_value: 1.0 - r.abs(),
                        parameters: vec![(names[i].clone(), w), (names[j].clone(), -w * r.signum())],
                    });
                }
            }
        }
    }
    directions
}

/// What to do about undetermined directions, in words.
fn advice(sol: &Solution, columns: &Columns, directions: &[NullDirection], tv: Option<&TvModel>) -> String {
    let names = &columns.names;
    let absorbed: Vec<String> = sol.absorbed.iter().map(|&i| names[i].clone()).collect();
    let mut advice = String::new();
    if !absorbed.is_empty() {
        advice.push_str(&format!(
            "{} do not change the strip-to-strip discrepancies (a common shift or tilt of all strips is absorbed by the plane unknowns): add control points or leave them out. ",
            absorbed.join(", ")
        ));
    }
    advice.push_str(
        "Directions that the observations cannot see are listed with their weights; to separate them fly strips in \
         opposite and crossing directions, a second altitude, and include sloped surfaces (roofs) under the overlaps.",
    );
    if tv.is_some()
        && directions
            .iter()
            .flat_map(|d| &d.parameters)
            .any(|(n, _)| n.starts_with("strip"))
    {
        advice.push_str(
            " Per-strip corrections in a direction: a strip's rotation about its cross-track axis and its along-track \
             GNSS bias are one horizontal shift over flat ground, and per-strip constants beside global ins_attitude are \
             a tilt of the whole block; estimate fewer per-strip terms (e.g. --time-varying ins_attitude:rate,gnss_bias:constant) \
             or add control.",
        );
    }

    advice
}

#[cfg(test)]
mod tests {
    use super::*;
    use alscal_model::system::SystemModel;
    use nalgebra::{Matrix3, Vector3};

    #[test]
    fn level_flight_merges_leave_their_tilted_parts_to_the_x_and_y_terms() {
        use alscal_model::georef::Measurement;
        use alscal_model::trajectory::{Trajectory, TrajectorySample};
        // A body pitched 2° nose up, rolled 0.5°: the vertical's body-frame direction is
        // (−sin p, cos p sin r, cos p cos r), so δD is carried by roll with −sin 2° and by pitch
        // with cos 2° sin 0.5°. Checked against the rotation itself: R_NGᵀ·ẑ at that attitude.
        let (p, r) = (2f64.to_radians(), 0.5f64.to_radians());
        let samples = (0..3)
            .map(|i| TrajectorySample {
                time: i as f64,
                lat: 0.8 + i as f64 * 1e-5,
                lon: 0.15,
                height: 800.0,
                roll: r,
                pitch: p,
                heading: 0.3,
            })
            .collect();
        let trajectory = Trajectory::new(samples).unwrap();
        let ms: Vec<_> = (0..100)
            .map(|i| Measurement::in_plane(0.1 + 0.018 * i as f64, 800.0, 0.1))
            .collect();
        let survey = Survey::new(trajectory.clone(), ms, vec![1; 100], &SystemModel::default()).unwrap();
        let mut yaw = Unknown::single(Param::BoresightYaw);
        yaw.absorb(&Unknown::single(Param::InsAttitudeD), 1.0, "level flight");
        let mut unknowns = vec![
            Unknown::single(Param::BoresightRoll),
            Unknown::single(Param::BoresightPitch),
            yaw,
        ];
        // The vertical pair merged the other way round: the column is the GNSS bias's, so the
        // body-frame lever arm leaves its x and y parts to the horizontal lever arms.
        let mut vertical = Unknown::single(Param::GnssBiasD);
        vertical.absorb(&Unknown::single(Param::LeverArmScannerZ), 1.0, "level flight");
        vertical.absorb(&Unknown::single(Param::LeverArmAntennaZ), -1.0, "identity");
        unknowns.extend([
            Unknown::single(Param::LeverArmScannerX),
            Unknown::single(Param::LeverArmScannerY),
            vertical,
        ]);
        let said = attach_level_flight_tilt(&mut unknowns, &survey).expect("recorded");
        assert!(said.contains("2.00°"), "{said}");
        let axis = trajectory.interpolate(1.0).unwrap().attitude.m.transpose() * Vector3::z();
        let coef = |u: &Unknown, q: Param| u.members.iter().find(|(m, _)| *m == q).unwrap().1;
        // Exact but for the mean of a constant attitude: 1e-12.
        let (cr, cp) = (
            coef(&unknowns[0], Param::InsAttitudeD),
            coef(&unknowns[1], Param::InsAttitudeD),
        );
        assert!((cr - axis.x).abs() < 1e-12, "{cr} vs {}", axis.x);
        assert!((cp - axis.y).abs() < 1e-12);
        assert!((axis.x + p.sin()).abs() < 1e-12);
        // Body z = a·(vertical) + b·x + c·y, solved from the attitude itself.
        let m = Matrix3::from_columns(&[axis, Vector3::x(), Vector3::y()]);
        let abc = m.lu().solve(&Vector3::z()).unwrap();
        let (cx, cy) = (
            coef(&unknowns[3], Param::LeverArmScannerZ),
            coef(&unknowns[4], Param::LeverArmScannerZ),
        );
        assert!(
            (cx - abc.y).abs() < 1e-12 && (cy - abc.z).abs() < 1e-12,
            "{cx} {cy} vs {abc:?}"
        );
        // The antenna lever arm enters negated, in the merged combination and in its parts.
        assert!((coef(&unknowns[3], Param::LeverArmAntennaZ) + abc.y).abs() < 1e-12);
        // A level body: nothing to record.
        let level: Vec<TrajectorySample> = trajectory
            .samples()
            .iter()
            .map(|s| TrajectorySample {
                roll: 0.0,
                pitch: 0.0,
                ..*s
            })
            .collect();
        let ms: Vec<_> = (0..10)
            .map(|i| Measurement::in_plane(0.1 + 0.1 * i as f64, 800.0, 0.1))
            .collect();
        let survey = Survey::new(
            Trajectory::new(level).unwrap(),
            ms,
            vec![1; 10],
            &SystemModel::default(),
        )
        .unwrap();
        let mut yaw = Unknown::single(Param::BoresightYaw);
        yaw.absorb(&Unknown::single(Param::InsAttitudeD), 1.0, "level flight");
        let mut unknowns = vec![Unknown::single(Param::BoresightRoll), yaw];
        assert!(attach_level_flight_tilt(&mut unknowns, &survey).is_none());
    }
}
