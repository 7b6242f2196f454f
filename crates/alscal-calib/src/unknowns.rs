//! The unknowns of the adjustment: system parameters, with the identities of docs/model.md section 7
//! merged into combined parameters that are estimated once.
//!
//! A combined parameter `C = Σ c_m · p_m` has members `p_m` (components of [`Param`]) with
//! coefficients `c_m`, e.g. `boresight.roll − scan_angle_offset` for an aligned scanner (the
//! two rotate the beam about the same axis with opposite sign: `Rx(ω)·(0, sin α, cos α) =
//! (0, sin(α−ω), cos(α−ω))`). Only `C` is estimated; its change is applied to one member
//! (`apply_to`, the first one the user asked for), the others keep their input values. So the
//! calibrated system reproduces the estimated geometry exactly, and no split between the members
//! is invented.

use crate::error::CalibError;
use alscal_model::identities;
use alscal_model::params::{ErrorParams, Param};
use alscal_model::system::SystemModel;
use serde::Serialize;

/// One unknown of the adjustment: a component or an exact combination of components.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Unknown {
    /// Its name: the members joined by `+`/`-` (`boresight.roll-scan_angle_offset`).
    pub name: String,
    /// Members and their coefficients in the combination.
    #[serde(serialize_with = "ser_members")]
    pub members: Vec<(Param, f64)>,
    /// The member whose value the estimate moves.
    #[serde(serialize_with = "ser_param")]
    pub apply_to: Param,
    /// Why members were merged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub merged_because: Option<String>,
}

pub(crate) fn ser_members<S: serde::Serializer>(m: &[(Param, f64)], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(m.len()))?;
    for (p, c) in m {
        seq.serialize_element(&(p.name(), c))?;
    }
    seq.end()
}
pub(crate) fn ser_param<S: serde::Serializer>(p: &Param, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(p.name())
}

impl Unknown {
    /// A single component.
    pub fn single(p: Param) -> Self {
        Self {
            name: p.name().to_string(),
            members: vec![(p, 1.0)],
            apply_to: p,
            merged_because: None,
        }
    }
    /// The coefficient of `apply_to` in the combination.
    pub fn apply_coefficient(&self) -> f64 {
        self.members
            .iter()
            .find(|(p, _)| *p == self.apply_to)
            .map(|(_, c)| *c)
            .unwrap_or(1.0)
    }
    /// The combination's value for these errors, in the members' unit.
    pub fn value(&self, e: &ErrorParams) -> f64 {
        self.members.iter().map(|(p, c)| c * e[*p]).sum()
    }
    /// Changes the combination by `delta` (moving `apply_to`).
    pub fn add(&self, e: &mut ErrorParams, delta: f64) {
        e[self.apply_to] += delta / self.apply_coefficient();
    }
    /// Typical size: root sum of squares of the members' typical values.
    pub fn typical(&self) -> f64 {
        self.members
            .iter()
            .map(|(p, c)| (c * p.typical()).powi(2))
            .sum::<f64>()
            .sqrt()
    }
    /// The unit symbol (the members share it).
    pub fn unit(&self) -> &'static str {
        self.apply_to.unit().symbol()
    }
    /// True if `p` is a member.
    pub fn contains(&self, p: Param) -> bool {
        self.members.iter().any(|(q, _)| *q == p)
    }
    /// Merges `other` into `self` with `C_new = C_self + kappa · C_other` (the other's column is
    /// `kappa` times this one's), renaming and recording why.
    pub fn absorb(&mut self, other: &Unknown, kappa: f64, because: &str) {
        for (p, c) in &other.members {
            self.members.push((*p, c * kappa));
        }
        self.name = identities::combined_name(&self.members);
        self.merged_because = Some(match &self.merged_because {
            Some(w) => format!("{w}; {because}"),
            None => because.to_string(),
        });
    }
}

/// Which parameters to estimate.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamChoice {
    /// The sensitivity analysis's recommendation for this design.
    Auto,
    /// Components and groups by name (`boresight`, `range_bias`, `lever_arm_scanner.x`).
    List(Vec<String>),
}

impl ParamChoice {
    /// Parses `auto` or a comma-separated list.
    pub fn parse(s: &str) -> Result<Self, CalibError> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("auto") {
            return Ok(ParamChoice::Auto);
        }
        let names: Vec<String> = s
            .split(',')
            .map(|x| x.trim().to_string())
            .filter(|x| !x.is_empty())
            .collect();
        if names.is_empty() {
            return Err(CalibError::UnknownParameter { name: s.to_string() });
        }
        for n in &names {
            if Param::components_of(n).is_none() {
                return Err(CalibError::UnknownParameter { name: n.clone() });
            }
        }
        Ok(ParamChoice::List(names))
    }
}

/// The exact identities of docs/model.md section 7 for this system
/// ([`alscal_model::identities::exact_groups`]), as unknowns over every component (each component
/// belongs to exactly one). `along_track`: some pulse has an along-track angle (a Palmer scanner),
/// so boresight roll and the scan-angle offset are not identical.
pub fn exact_groups(system: &SystemModel, along_track: bool) -> Vec<Unknown> {
    identities::exact_groups(system, along_track)
        .into_iter()
        .map(|g| Unknown {
            name: g.name.clone(),
            apply_to: g.representative(),
            members: g.members,
            merged_because: g.merged_because.map(str::to_string),
        })
        .collect()
}

/// The unknowns for a list of names: groups expand to their components, and components that
/// the equations make identical are merged (the estimate is applied to the first one requested).
pub fn resolve_list(names: &[String], system: &SystemModel, along_track: bool) -> Result<Vec<Unknown>, CalibError> {
    let groups = exact_groups(system, along_track);
    let mut out: Vec<Unknown> = Vec::new();
    for n in names {
        let comps = Param::components_of(n).ok_or_else(|| CalibError::UnknownParameter { name: n.clone() })?;
        for p in comps {
            let g = groups
                .iter()
                .find(|g| g.contains(*p))
                .expect("every component in a group");
            if out.iter().any(|u| u.name == g.name) {
                continue;
            }
            let mut u = g.clone();
            u.apply_to = *p;
            out.push(u);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_expand_and_identities_merge() {
        let sys = SystemModel::default();
        let u = resolve_list(
            &[
                "boresight".into(),
                "scan_angle_offset".into(),
                "lever_arm_antenna".into(),
            ],
            &sys,
            false,
        )
        .unwrap();
        // roll+offset merged, pitch+tilt merged (tilt not asked: still one unknown), yaw, 3 lever arms.
        assert_eq!(u.len(), 6);
        assert_eq!(u[0].name, "boresight.roll-scan_angle_offset");
        assert_eq!(u[0].apply_to, Param::BoresightRoll);
        assert_eq!(u[3].apply_to, Param::LeverArmAntennaX);
        // Moving the antenna lever arm by +1 cm is moving the combination Δa_L − Δa_G by −1 cm.
        let mut e = ErrorParams::zero();
        u[3].add(&mut e, 0.01);
        assert!((e[Param::LeverArmAntennaX] + 0.01).abs() < 1e-15);
        assert!((u[3].value(&e) - 0.01).abs() < 1e-15);
    }

    #[test]
    fn unknown_names_are_errors() {
        assert!(matches!(
            ParamChoice::parse("boresight,bogus"),
            Err(CalibError::UnknownParameter { .. })
        ));
        assert_eq!(ParamChoice::parse(" auto ").unwrap(), ParamChoice::Auto);
    }
}
