//! An arm written as data: a DH or modified-DH table with per-link inertial
//! parameters, motors and limits, as an experiment file carries it
//! (`[arm.table]`), read by one loader ([`ArmTable::to_model`]).
//!
//! ```toml
//! [arm.table]
//! name = "two-link"
//! convention = "standard"          # or "modified" (Craig)
//! gravity_m_s2 = [0.0, -9.81, 0.0]
//!
//! [[arm.table.link]]
//! a_m = 0.6
//! mass_kg = 2.0
//! com_m = [-0.3, 0.0, 0.0]
//! inertia_kg_m2 = [[0.0, 0.0, 0.0], [0.0, 0.06, 0.0], [0.0, 0.0, 0.06]]
//! limits = { position_rad = [-1.5, 1.5], velocity_rad_s = 3.0, torque_nm = 40.0 }
//! ```
//!
//! Every quantity carries its unit in its key (SI, rad). Keys that are
//! absent take the documented default (zero offsets, no motor, no limits).
//!
//! A link may give a general joint instead of its DH row, as URDF does:
//! `origin = { xyz_m = [0, 0.13585, 0], rpy_rad = [0, 1.5708, 0] }` and
//! `axis = [0, 1, 0]`.

use nalgebra::{Matrix4, Rotation3, Translation3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::{
    DhConvention, DhRow, JointLimits, JointOrigin, JointType, LinkSpec, Model, ModelBuilder, Motor,
};

/// Which DH convention a table uses (see [`DhConvention`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Convention {
    /// Standard DH: `Rz(θ)·Tz(d)·Tx(a)·Rx(α)`.
    Standard,
    /// Modified DH (Craig): `Rx(α_{i−1})·Tx(a_{i−1})·Rz(θ)·Tz(d)`.
    Modified,
}

impl From<Convention> for DhConvention {
    fn from(c: Convention) -> Self {
        match c {
            Convention::Standard => DhConvention::Standard,
            Convention::Modified => DhConvention::Modified,
        }
    }
}

/// Kind of a joint in a table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Rotation, rad (default).
    #[default]
    Revolute,
    /// Translation, m.
    Prismatic,
}

/// A rigid placement: translation `xyz_m` (m) after the rotation
/// `Rz(yaw)·Ry(pitch)·Rx(roll)` of `rpy_rad` (rad) — URDF's `<origin>`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    /// Translation, m.
    #[serde(default)]
    pub xyz_m: [f64; 3],
    /// Roll, pitch, yaw, rad.
    #[serde(default)]
    pub rpy_rad: [f64; 3],
}

impl Placement {
    /// The homogeneous 4×4 transform `T(xyz)·Rz(y)·Ry(p)·Rx(r)`.
    pub fn to_matrix(&self) -> Matrix4<f64> {
        let [r, p, y] = self.rpy_rad;
        Translation3::new(self.xyz_m[0], self.xyz_m[1], self.xyz_m[2]).to_homogeneous()
            * Rotation3::from_euler_angles(r, p, y).to_homogeneous()
    }
}

/// The motor and transmission of a joint, motor-side values (link-side
/// terms: armature `G²·Jm`, viscous `G²·B`, Coulomb `|G|·Tc±`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorRow {
    /// Gear ratio `G` (motor turns per joint turn; may be negative).
    #[serde(default)]
    pub gear_ratio: f64,
    /// Rotor inertia `Jm`, kg·m².
    #[serde(default)]
    pub inertia_kg_m2: f64,
    /// Viscous friction `B`, N·m·s/rad.
    #[serde(default)]
    pub viscous_nm_s_rad: f64,
    /// Coulomb friction `[Tc⁺, Tc⁻]`, N·m (`Tc⁻` normally ≤ 0).
    #[serde(default)]
    pub coulomb_nm: [f64; 2],
}

/// Limits of a joint; an absent key is unlimited.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsRow {
    /// `[min, max]` position, rad (m for a prismatic joint).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_rad: Option<[f64; 2]>,
    /// Symmetric velocity bound, rad/s (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_rad_s: Option<f64>,
    /// Symmetric actuator torque bound at the link, N·m (N).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_nm: Option<f64>,
}

/// One link of a table: its DH row, the joint that moves it, inertial
/// parameters in the DH link frame, motor and limits.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkRow {
    /// Name for messages (default `linkN`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Revolute (default) or prismatic.
    #[serde(default)]
    pub joint: JointKind,
    /// Link length `a`, m.
    #[serde(default)]
    pub a_m: f64,
    /// Link twist `α`, rad.
    #[serde(default)]
    pub alpha_rad: f64,
    /// Link offset `d`, m (the constant part for a revolute joint).
    #[serde(default)]
    pub d_m: f64,
    /// Joint angle `θ`, rad (the constant part for a prismatic joint).
    #[serde(default)]
    pub theta_rad: f64,
    /// Joint-variable offset: the DH variable is `q + offset` (rad or m).
    #[serde(default)]
    pub offset: f64,
    /// Mass, kg.
    #[serde(default)]
    pub mass_kg: f64,
    /// Centre of mass in the DH link frame, m.
    #[serde(default)]
    pub com_m: [f64; 3],
    /// Inertia tensor about the centre of mass, link-frame axes, kg·m².
    #[serde(default)]
    pub inertia_kg_m2: [[f64; 3]; 3],
    /// Motor and transmission (default: an ideal joint).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor: Option<MotorRow>,
    /// Joint limits (default: none).
    #[serde(default)]
    pub limits: LimitsRow,
    /// A general joint instead of the DH row (URDF's `<origin>`): the joint
    /// frame's placement in the previous link's frame; the DH keys must
    /// then be absent (zero), and `com_m`/`inertia_kg_m2` are in the frame
    /// the joint moves (see [`crate::JointOrigin`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<Placement>,
    /// With `origin`: the joint axis in the joint frame, any non-zero
    /// length (URDF's `<axis>`; default `[0, 0, 1]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
}

/// A whole arm as a table (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmTable {
    /// The arm's name.
    pub name: String,
    /// DH convention of every row.
    pub convention: Convention,
    /// World-frame gravity acceleration, m/s² (default `[0, 0, −9.81]`).
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: [f64; 3],
    /// World → frame 0 (default identity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<Placement>,
    /// Last frame → tool (default identity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tool: Option<Placement>,
    /// The links, base to tip (at least one).
    pub link: Vec<LinkRow>,
}

fn default_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

impl ArmTable {
    /// Builds the [`Model`] the table describes. Errors name the link
    /// (1-based) and the key: a NaN, a negative mass, an inverted position
    /// range, an empty table.
    pub fn to_model(&self) -> Result<Model> {
        if self.link.is_empty() {
            return Err(Error::InvalidModel {
                link: None,
                what: format!("arm `{}` has no links (`link` is empty)", self.name),
            });
        }
        let mut b =
            ModelBuilder::new(self.name.clone(), self.convention.into()).gravity(self.gravity_m_s2);
        if let Some(p) = &self.base {
            b = b.base(p.to_matrix());
        }
        if let Some(p) = &self.tool {
            b = b.tool(p.to_matrix());
        }
        for (i, row) in self.link.iter().enumerate() {
            let spec = row.to_spec(i)?;
            b = match (&row.origin, row.axis) {
                (Some(o), axis) => {
                    let dh = [row.a_m, row.alpha_rad, row.d_m, row.theta_rad, row.offset];
                    if dh.iter().any(|&v| v != 0.0) {
                        return Err(Error::InvalidModel {
                            link: Some(i),
                            what: "`origin` places the joint: the DH keys a_m, alpha_rad, d_m, theta_rad and offset must be absent".into(),
                        });
                    }
                    let axis = axis.unwrap_or([0.0, 0.0, 1.0]);
                    b.joint_link(spec, JointOrigin::from_xyz_rpy(o.xyz_m, o.rpy_rad, axis))
                }
                (None, Some(_)) => {
                    return Err(Error::InvalidModel {
                        link: Some(i),
                        what: "`axis` needs `origin` (a DH joint moves about z)".into(),
                    })
                }
                (None, None) => b.link(spec),
            };
        }
        b.build()
    }
}

impl LinkRow {
    fn to_spec(&self, i: usize) -> Result<LinkSpec> {
        let bad = |key: &str, what: String| Error::InvalidModel {
            link: Some(i),
            what: format!("`{key}` {what}"),
        };
        let scalars = [
            ("a_m", self.a_m),
            ("alpha_rad", self.alpha_rad),
            ("d_m", self.d_m),
            ("theta_rad", self.theta_rad),
            ("offset", self.offset),
            ("mass_kg", self.mass_kg),
        ];
        for (key, v) in scalars {
            if !v.is_finite() {
                return Err(bad(key, format!("must be finite, got {v}")));
            }
        }
        if self
            .com_m
            .iter()
            .chain(self.inertia_kg_m2.iter().flatten())
            .any(|v| !v.is_finite())
        {
            return Err(bad("com_m/inertia_kg_m2", "must be finite".into()));
        }
        if let Some([lo, hi]) = self.limits.position_rad {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(bad(
                    "limits.position_rad",
                    format!("must be [min, max] with min < max, got [{lo}, {hi}]"),
                ));
            }
        }
        for (key, v) in [
            ("limits.velocity_rad_s", self.limits.velocity_rad_s),
            ("limits.torque_nm", self.limits.torque_nm),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(bad(key, format!("must be positive and finite, got {v}")));
                }
            }
        }
        let m = self.motor.unwrap_or_default();
        let motor_values = [
            m.gear_ratio,
            m.inertia_kg_m2,
            m.viscous_nm_s_rad,
            m.coulomb_nm[0],
            m.coulomb_nm[1],
        ];
        if motor_values.iter().any(|v| !v.is_finite()) {
            return Err(bad("motor", "values must be finite".into()));
        }
        let dh = DhRow {
            a: self.a_m,
            alpha: self.alpha_rad,
            d: self.d_m,
            theta: self.theta_rad,
            offset: self.offset,
        };
        let name = self
            .name
            .clone()
            .unwrap_or_else(|| format!("link{}", i + 1));
        let spec = match self.joint {
            JointKind::Revolute => LinkSpec::revolute(name, dh),
            JointKind::Prismatic => LinkSpec::prismatic(name, dh),
        };
        Ok(spec
            .with_inertial(self.mass_kg, self.com_m, self.inertia_kg_m2)
            .with_motor(Motor {
                gear_ratio: m.gear_ratio,
                inertia: m.inertia_kg_m2,
                viscous: m.viscous_nm_s_rad,
                coulomb: m.coulomb_nm,
            })
            .with_limits(JointLimits {
                position: self.limits.position_rad.map(|[a, b]| (a, b)),
                velocity: self.limits.velocity_rad_s,
                torque: self.limits.torque_nm,
            }))
    }

    /// The row that describes `spec` (the inverse of the loader).
    pub fn from_spec(spec: &LinkSpec) -> Self {
        let motor = (spec.motor != Motor::default()).then_some(MotorRow {
            gear_ratio: spec.motor.gear_ratio,
            inertia_kg_m2: spec.motor.inertia,
            viscous_nm_s_rad: spec.motor.viscous,
            coulomb_nm: spec.motor.coulomb,
        });
        Self {
            name: Some(spec.name.clone()),
            joint: match spec.joint {
                JointType::Revolute => JointKind::Revolute,
                JointType::Prismatic => JointKind::Prismatic,
            },
            a_m: spec.dh.a,
            alpha_rad: spec.dh.alpha,
            d_m: spec.dh.d,
            theta_rad: spec.dh.theta,
            offset: spec.dh.offset,
            mass_kg: spec.mass,
            com_m: spec.com,
            inertia_kg_m2: spec.inertia,
            motor,
            limits: LimitsRow {
                position_rad: spec.limits.position.map(|(a, b)| [a, b]),
                velocity_rad_s: spec.limits.velocity,
                torque_nm: spec.limits.torque,
            },
            origin: None,
            axis: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models;

    #[test]
    fn a_table_rebuilds_the_builtin_puma560() {
        let m = models::puma560();
        let table = ArmTable {
            name: "puma560".into(),
            convention: Convention::Standard,
            gravity_m_s2: m.gravity_vector(),
            base: None,
            tool: None,
            link: m.links().iter().map(LinkRow::from_spec).collect(),
        };
        let text = toml::to_string(&table).unwrap();
        let back: ArmTable = toml::from_str(&text).unwrap();
        assert_eq!(back, table, "TOML round trip");
        let rebuilt = back.to_model().unwrap();
        let q = [0.1, 0.2, -0.3, 0.4, 0.5, -0.6];
        let qd = [0.3, -0.2, 0.1, 0.5, -0.4, 0.2];
        let qdd = [1.0, -0.5, 0.25, 2.0, -1.0, 0.5];
        let a = m.inverse_dynamics(&q, &qd, &qdd).unwrap();
        let b = rebuilt.inverse_dynamics(&q, &qd, &qdd).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(1.0), "{x} vs {y}");
        }
    }

    #[test]
    fn bad_rows_name_link_and_key() {
        let mut row = LinkRow {
            a_m: 1.0,
            mass_kg: 1.0,
            ..LinkRow::default()
        };
        row.limits.position_rad = Some([1.0, -1.0]);
        let t = ArmTable {
            name: "x".into(),
            convention: Convention::Standard,
            gravity_m_s2: default_gravity(),
            base: None,
            tool: None,
            link: vec![LinkRow::default(), row],
        };
        let e = t.to_model().unwrap_err().to_string();
        assert!(
            e.contains("link 2") && e.contains("limits.position_rad"),
            "{e}"
        );
        let empty = ArmTable { link: vec![], ..t };
        assert!(empty
            .to_model()
            .unwrap_err()
            .to_string()
            .contains("no links"));
    }
}
