//! The immutable description of a serial arm, and its builder.
//!
//! A [`Model`] holds no state that depends on `q` (Pinocchio's Model/Data
//! split): every algorithm takes `&Model` plus a [`crate::Data`] workspace.
//!
//! # Frames
//! Users describe an arm by a standard or modified (Craig) DH table, a base
//! and a tool transform, and per-link inertial parameters in the DH link
//! frame. At build time every joint is re-expressed in a *joint frame* whose
//! `z` axis is the joint axis: the parent-to-joint transform is then a fixed
//! placement followed by `Rz(q)` (revolute) or `Tz(q)` (prismatic). This is
//! what lets the algorithms apply each joint motion with one sine/cosine
//! pair instead of general 6×6 spatial transforms, and treats both DH
//! conventions with one code path.
//!
//! A link may instead carry a general [`JointOrigin`] (URDF's `<origin>`
//! and `<axis>`): any fixed rotation and translation from the parent link
//! frame, then a motion about any unit axis. DH rows and general origins are
//! two ways of producing the same fixed placements; the builder picks a
//! joint frame with `z` along the axis (folding the constant rotation into
//! the placement, and its inverse into the body's inertia and its children's
//! placements), so the algorithms never see the difference.
//!
//! # Motor terms (link side, the Robotics Toolbox convention)
//! With gear ratio `G`, motor inertia `Jm`, motor viscous friction `B` and
//! Coulomb friction `Tc = [Tc⁺, Tc⁻]` (motor side), the joint torque is
//! `τ = τ_rigid + G²·Jm·q̈ + G²·B·q̇ + |G|·Tc±`, with `Tc⁺` used when `q̇ > 0`
//! and `Tc⁻` (normally negative) when `q̇ < 0`, zero at `q̇ = 0`.

use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3};

use crate::error::{Error, Result};

/// Kind of a joint. Closed set: the algorithms `match` on it, no vtable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    /// Rotation about the joint axis; the variable is an angle, rad.
    Revolute,
    /// Translation along the joint axis; the variable is a length, m.
    Prismatic,
}

/// Which Denavit–Hartenberg convention a table uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DhConvention {
    /// Standard DH: `ᵢ₋₁Tᵢ = Rz(θᵢ)·Tz(dᵢ)·Tx(aᵢ)·Rx(αᵢ)`; joint `i` moves
    /// about `z_{i-1}`.
    Standard,
    /// Modified DH (Craig): `ᵢ₋₁Tᵢ = Rx(α_{i-1})·Tx(a_{i-1})·Rz(θᵢ)·Tz(dᵢ)`;
    /// joint `i` moves about `zᵢ`. Row `i` holds `a_{i-1}` and `α_{i-1}`.
    Modified,
}

/// One row of a DH table. For a revolute joint `θ = q + offset` (the
/// `theta` field is ignored); for a prismatic joint `d = q + offset` (the
/// `d` field is ignored).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DhRow {
    /// Link length `a`, m.
    pub a: f64,
    /// Link twist `α`, rad.
    pub alpha: f64,
    /// Link offset `d`, m (constant part for revolute joints).
    pub d: f64,
    /// Joint angle `θ`, rad (constant part for prismatic joints).
    pub theta: f64,
    /// Joint-variable offset: the DH variable is `q + offset`.
    pub offset: f64,
}

/// Motor and transmission of one joint, motor-side values.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motor {
    /// Gear ratio `G` (may be negative), motor turns per joint turn.
    pub gear_ratio: f64,
    /// Motor rotor inertia `Jm`, kg·m².
    pub inertia: f64,
    /// Motor viscous friction `B`, N·m·s/rad.
    pub viscous: f64,
    /// Coulomb friction `[Tc⁺, Tc⁻]`, N·m: `Tc⁺` applies for `q̇ > 0`,
    /// `Tc⁻` (normally ≤ 0) for `q̇ < 0`.
    pub coulomb: [f64; 2],
}

/// Limits of one joint. `None` means unlimited.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointLimits {
    /// `(min, max)` position, rad or m.
    pub position: Option<(f64, f64)>,
    /// Symmetric velocity bound `|q̇| ≤ v`, rad/s or m/s.
    pub velocity: Option<f64>,
    /// Symmetric actuator torque bound `|τ| ≤ τ_max`, N·m (or N), link side.
    pub torque: Option<f64>,
}

/// Everything the builder needs about one link and the joint that moves it.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkSpec {
    /// A name for messages and reports.
    pub name: String,
    /// Revolute or prismatic.
    pub joint: JointType,
    /// The DH row of this link (convention chosen on the builder).
    pub dh: DhRow,
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the DH link frame, m.
    pub com: [f64; 3],
    /// Inertia tensor about the centre of mass, DH link-frame axes, kg·m².
    pub inertia: [[f64; 3]; 3],
    /// Motor and transmission (zero for an ideal joint).
    pub motor: Motor,
    /// Joint limits.
    pub limits: JointLimits,
}

impl LinkSpec {
    /// A revolute link with the given DH row, no mass, no motor, no limits.
    pub fn revolute(name: impl Into<String>, dh: DhRow) -> Self {
        Self {
            name: name.into(),
            joint: JointType::Revolute,
            dh,
            mass: 0.0,
            com: [0.0; 3],
            inertia: [[0.0; 3]; 3],
            motor: Motor::default(),
            limits: JointLimits::default(),
        }
    }

    /// A prismatic link with the given DH row, no mass, no motor, no limits.
    pub fn prismatic(name: impl Into<String>, dh: DhRow) -> Self {
        Self {
            joint: JointType::Prismatic,
            ..Self::revolute(name, dh)
        }
    }

    /// Sets mass (kg), centre of mass (m, link frame) and inertia about the
    /// centre of mass (kg·m², link-frame axes).
    pub fn with_inertial(mut self, mass: f64, com: [f64; 3], inertia: [[f64; 3]; 3]) -> Self {
        self.mass = mass;
        self.com = com;
        self.inertia = inertia;
        self
    }

    /// Sets the motor and transmission.
    pub fn with_motor(mut self, motor: Motor) -> Self {
        self.motor = motor;
        self
    }

    /// Sets the joint limits.
    pub fn with_limits(mut self, limits: JointLimits) -> Self {
        self.limits = limits;
        self
    }
}

/// A general joint placement (URDF's `<origin xyz rpy>` and `<axis>`): the
/// joint frame at `q = 0` is `rotation`, `translation` in the parent link's
/// frame, and the joint then turns about (revolute) or slides along
/// (prismatic) `axis`, given in that joint frame. The child link's frame is
/// the joint frame after the motion, so the link's centre of mass and
/// inertia ([`LinkSpec::com`], [`LinkSpec::inertia`]) are in it; the
/// link's DH row is ignored.
///
/// Validated by [`ModelBuilder::build`]: finite, `rotation` proper
/// orthonormal, `axis` non-zero (it is normalised).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointOrigin {
    /// Rotation parent link frame ← joint frame, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Joint-frame origin in the parent link frame, m.
    pub translation: [f64; 3],
    /// Motion axis in the joint frame (any non-zero length).
    pub axis: [f64; 3],
}

impl JointOrigin {
    /// From URDF's `xyz` (m), `rpy` (rad; `R = Rz(yaw)·Ry(pitch)·Rx(roll)`,
    /// fixed axes) and `axis`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3], axis: [f64; 3]) -> Self {
        let r = rpy_matrix(rpy);
        Self {
            rotation: to_rows(&r),
            translation: xyz,
            axis,
        }
    }

    /// The fixed placement as a homogeneous 4×4 (parent link ← joint frame).
    pub fn transform(&self) -> Matrix4<f64> {
        homogeneous(
            &Matrix3::from_fn(|r, c| self.rotation[r][c]),
            &Vector3::from(self.translation),
        )
    }

    /// Roll, pitch, yaw (rad) of [`JointOrigin::rotation`], the inverse of
    /// [`JointOrigin::from_xyz_rpy`] (pitch in `[−π/2, π/2]`).
    pub fn rpy(&self) -> [f64; 3] {
        matrix_rpy(&Matrix3::from_fn(|r, c| self.rotation[r][c]))
    }
}

/// `Rz(yaw)·Ry(pitch)·Rx(roll)`, URDF's fixed-axis roll–pitch–yaw.
pub(crate) fn rpy_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    // Written out (not a product of three rotations) so that zero angles
    // give exact zeros and ones.
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

/// Roll, pitch, yaw of a rotation matrix (inverse of [`rpy_matrix`]).
pub(crate) fn matrix_rpy(r: &Matrix3<f64>) -> [f64; 3] {
    let pitch = (-r[(2, 0)]).atan2(r[(0, 0)].hypot(r[(1, 0)]));
    if r[(0, 0)].hypot(r[(1, 0)]) < 1e-12 {
        // Gimbal lock: only roll − yaw (or roll + yaw) is defined; put it
        // all in roll.
        return [(-r[(1, 2)]).atan2(r[(1, 1)]), pitch, 0.0];
    }
    [
        r[(2, 1)].atan2(r[(2, 2)]),
        pitch,
        r[(1, 0)].atan2(r[(0, 0)]),
    ]
}

pub(crate) fn to_rows(r: &Matrix3<f64>) -> [[f64; 3]; 3] {
    [
        [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
        [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
        [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
    ]
}

/// A named frame rigidly attached to a link (or to the world): a URDF link
/// that a fixed joint merged into its parent (`tool0`, `ee_link`, a camera
/// mount), kept so that its pose can still be asked for. Built by
/// [`ModelBuilder::frame`], which validates it.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    name: String,
    parent: Option<usize>,
    transform: Matrix4<f64>,
}

impl Frame {
    /// The frame's name (a URDF link name).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// 0-based index of the link it is fixed to; `None` for the world.
    pub fn parent(&self) -> Option<usize> {
        self.parent
    }

    /// Its pose in the parent link frame (or world), homogeneous 4×4.
    pub fn transform(&self) -> &Matrix4<f64> {
        &self.transform
    }
}

/// How the builder treats physically inconsistent inertias (published
/// parameter sets often contain them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Consistency {
    /// Record findings as [`ModelWarning`]s and build anyway (default).
    #[default]
    Warn,
    /// Refuse any finding as an error.
    Strict,
    /// Do not check physical consistency (hard errors are still refused).
    Off,
}

/// A physical-consistency finding that did not stop the build.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelWarning {
    /// 0-based link index.
    pub link: usize,
    /// What was found, in words.
    pub what: String,
}

impl std::fmt::Display for ModelWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "link {}: {}", self.link + 1, self.what)
    }
}

/// How Coulomb friction is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum CoulombLaw {
    /// As published: `Tc⁺` for `q̇ > 0`, `Tc⁻` for `q̇ < 0`, 0 at `q̇ = 0`
    /// (discontinuous; what the reference values use).
    #[default]
    Discontinuous,
    /// Smoothed for integration: with `s = tanh(q̇ / v_s)`, the Coulomb term
    /// is `|G|·(max(s,0)·Tc⁺ + max(−s,0)·Tc⁻)`; `v_s` in rad/s (or m/s).
    Tanh {
        /// Smoothing velocity `v_s > 0`.
        v_s: f64,
    },
    /// Smoothed symmetrically, as other tools do: with `s = tanh(q̇/v_s)`,
    /// `|G|·((Tc⁺ − Tc⁻)/2·s + (Tc⁺ + Tc⁻)/2·s²)` — `Tc⁺` as `q̇ → +∞`,
    /// `Tc⁻` as `q̇ → −∞`, and odd in `q̇` when `Tc⁻ = −Tc⁺`.
    TanhSymmetric {
        /// Smoothing velocity `v_s > 0`.
        v_s: f64,
    },
}

/// One body in joint-frame form (derived at build time).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Body {
    /// Fixed rotation from the parent's joint frame to this joint's frame at
    /// `q = 0`.
    pub rot: Matrix3<f64>,
    /// Fixed translation of this joint frame's origin in the parent's joint
    /// frame, m.
    pub trans: Vector3<f64>,
    pub joint: JointType,
    /// Mass, kg.
    pub mass: f64,
    /// First moment `m·c` in the joint frame, kg·m.
    pub h: Vector3<f64>,
    /// Rotational inertia about the joint-frame origin, kg·m².
    pub ibar: Matrix3<f64>,
    /// Link-side armature `G²·Jm`, kg·m².
    pub armature: f64,
    /// Link-side viscous coefficient `G²·B`, N·m·s/rad.
    pub viscous: f64,
    /// Link-side Coulomb levels `|G|·Tc⁺`, `|G|·Tc⁻`, N·m.
    pub coulomb: [f64; 2],
    /// Transform from this joint frame to the DH link frame (rotation,
    /// translation).
    pub to_link_rot: Matrix3<f64>,
    pub to_link_trans: Vector3<f64>,
    /// The fast form of a revolute joint (see [`RxForm`]); meaningful only
    /// when `rx_ok` (a plain field, not an `Option`, so that the hot loops
    /// read it without a check per use).
    pub rx: RxForm,
    /// Whether the joint is revolute and its fixed rotation is
    /// `Rx(α)·Rz(φ)` (then `rx` describes it).
    pub rx_ok: bool,
}

/// A revolute joint whose fixed rotation factors as `Rx(α)·Rz(φ)` — every
/// DH joint does (φ is the DH offset; for the first joint also a base
/// rotation about z) — so that `E(q) = Rx(α)·Rz(q + φ)`. The algorithms in
/// `dynamics::revolute` apply `E`, `Eᵀ` and inertia sandwiches `E·I·Eᵀ` as
/// two planar rotations instead of 3×3 products; the ±1/0 structure of a
/// rotation about a coordinate axis is what makes them cheap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RxForm {
    /// `cos α`, `sin α`.
    pub ca: f64,
    pub sa: f64,
    /// `cos 2α`, `sin 2α` (for the symmetric sandwich, see `Sym3::rot_x`).
    pub c2a: f64,
    pub s2a: f64,
    /// Joint-angle offset `φ`, rad: `θ = q + φ`.
    pub offset: f64,
}

impl RxForm {
    /// Factors `r = Rx(α)·Rz(φ)` when it has that form to `tol` (entrywise);
    /// `Rx(α)·Rz(φ)` has first row `(cos φ, −sin φ, 0)` and last column
    /// `(0, −sin α, cos α)`.
    fn factor(r: &Matrix3<f64>, tol: f64) -> Option<Self> {
        let alpha = (-r[(1, 2)]).atan2(r[(2, 2)]);
        let phi = (-r[(0, 1)]).atan2(r[(0, 0)]);
        let rebuilt = Rotation3::from_axis_angle(&Vector3::x_axis(), alpha)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), phi);
        if (rebuilt.matrix() - r).abs().max() > tol {
            return None;
        }
        let (sa, ca) = alpha.sin_cos();
        let (s2a, c2a) = (2.0 * alpha).sin_cos();
        Some(Self {
            ca,
            sa,
            c2a,
            s2a,
            offset: phi,
        })
    }
}

/// An immutable serial-arm model. Build with [`ModelBuilder`] or take one
/// from [`crate::models`].
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    name: String,
    convention: DhConvention,
    specs: Vec<LinkSpec>,
    origins: Vec<Option<JointOrigin>>,
    frames: Vec<Frame>,
    pub(crate) bodies: Vec<Body>,
    /// Gravity acceleration in the root frame of the recursions, m/s²
    /// (`root_rotᵀ·g_world`).
    pub(crate) gravity: Vector3<f64>,
    world_gravity: [f64; 3],
    /// World ← root frame of the recursions: identity for DH arms; a
    /// rotation about the first joint's twist for general joints, chosen
    /// so that every revolute placement takes the fast form.
    pub(crate) root_rot: Matrix3<f64>,
    base: Matrix4<f64>,
    tool: Matrix4<f64>,
    /// From the last joint frame to the tool frame.
    pub(crate) tail_rot: Matrix3<f64>,
    pub(crate) tail_trans: Vector3<f64>,
    warnings: Vec<ModelWarning>,
    friction_on: bool,
    armature_on: bool,
    pub(crate) coulomb_law: CoulombLaw,
}

impl Model {
    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of joints (degrees of freedom).
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }

    /// The DH convention of the table the model was built from (the
    /// builder's; it says nothing about links with a general joint, see
    /// [`Model::is_dh`]).
    pub fn convention(&self) -> DhConvention {
        self.convention
    }

    /// The links as described by the user (DH rows, inertial parameters in
    /// the link frames, motors, limits). A link with a general joint (see
    /// [`Model::joint_origin`]) has its DH row ignored.
    pub fn links(&self) -> &[LinkSpec] {
        &self.specs
    }

    /// The general placement of joint `i` (0-based), or `None` when the
    /// joint comes from its DH row (or `i` is out of range).
    pub fn joint_origin(&self, i: usize) -> Option<&JointOrigin> {
        self.origins.get(i).and_then(Option::as_ref)
    }

    /// Whether every joint comes from a DH row (no general origins).
    pub fn is_dh(&self) -> bool {
        self.origins.iter().all(Option::is_none)
    }

    /// Named frames fixed to links or to the world (see [`Frame`]).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// World pose of the link or frame called `name` after
    /// [`crate::forward_kinematics`] filled `data`: a link's frame
    /// ([`Data::link_poses`](crate::Data::link_poses)) or a [`Frame`]'s,
    /// homogeneous 4×4 (m). `None` for an unknown name.
    pub fn frame_pose(&self, data: &crate::Data, name: &str) -> Option<Matrix4<f64>> {
        if let Some(i) = self.specs.iter().position(|s| s.name == name) {
            return data.link_poses.get(i).copied();
        }
        let f = self.frames.iter().find(|f| f.name == name)?;
        match f.parent {
            None => Some(f.transform),
            Some(i) => data.link_poses.get(i).map(|p| p * f.transform),
        }
    }

    /// World-frame gravity acceleration, m/s² (for example `[0, 0, −9.81]`).
    pub fn gravity_vector(&self) -> [f64; 3] {
        self.world_gravity
    }

    /// Base transform (world → frame 0), homogeneous 4×4.
    pub fn base(&self) -> &Matrix4<f64> {
        &self.base
    }

    /// Tool transform (last link frame → tool), homogeneous 4×4; for a
    /// URDF model the tip link's pose in the last moving link's frame.
    pub fn tool(&self) -> &Matrix4<f64> {
        &self.tool
    }

    /// Physical-consistency findings accepted at build time. The library
    /// never prints them; callers decide.
    pub fn warnings(&self) -> &[ModelWarning] {
        &self.warnings
    }

    /// Whether joint friction (viscous and Coulomb) is included.
    pub fn friction_enabled(&self) -> bool {
        self.friction_on
    }

    /// Whether motor armature `G²·Jm` is included.
    pub fn armature_enabled(&self) -> bool {
        self.armature_on
    }

    /// How Coulomb friction is evaluated.
    pub fn coulomb_law(&self) -> CoulombLaw {
        self.coulomb_law
    }

    /// Link-side armature `G²·Jm` of each joint, kg·m² (0 when disabled).
    pub fn armature(&self) -> Vec<f64> {
        self.bodies.iter().map(|b| b.armature).collect()
    }

    /// Position limits `(min, max)` per joint.
    pub fn position_limits(&self) -> Vec<Option<(f64, f64)>> {
        self.specs.iter().map(|s| s.limits.position).collect()
    }

    /// Torque limits per joint, N·m.
    pub fn torque_limits(&self) -> Vec<Option<f64>> {
        self.specs.iter().map(|s| s.limits.torque).collect()
    }

    /// Velocity limits per joint, rad/s.
    pub fn velocity_limits(&self) -> Vec<Option<f64>> {
        self.specs.iter().map(|s| s.limits.velocity).collect()
    }

    /// A copy with friction switched on or off.
    pub fn with_friction(&self, on: bool) -> Model {
        self.rebuild(|b| b.friction = on)
    }

    /// A copy with armature switched on or off.
    pub fn with_armature(&self, on: bool) -> Model {
        self.rebuild(|b| b.armature = on)
    }

    /// A copy with the given Coulomb friction law (the simulator needs a
    /// smooth one; docs/discrete-time.md). Refuses `v_s ≤ 0`.
    pub fn with_coulomb_law(&self, law: CoulombLaw) -> Result<Model> {
        if let CoulombLaw::Tanh { v_s } | CoulombLaw::TanhSymmetric { v_s } = law {
            if !(v_s.is_finite() && v_s > 0.0) {
                return Err(Error::InvalidParameter {
                    name: "v_s".into(),
                    reason: format!("the Coulomb smoothing velocity must be positive, got {v_s}"),
                });
            }
        }
        let mut m = self.clone();
        m.coulomb_law = law;
        Ok(m)
    }

    /// A copy with per-joint limits replaced (lengths must match).
    pub fn with_limits(&self, limits: &[JointLimits]) -> Result<Model> {
        if limits.len() != self.dof() {
            return Err(Error::DimensionMismatch {
                argument: "limits",
                expected: self.dof(),
                found: limits.len(),
            });
        }
        let mut specs = self.specs.clone();
        for (s, l) in specs.iter_mut().zip(limits) {
            s.limits = *l;
        }
        let mut b = self.to_builder();
        b.links = specs;
        b.build()
    }

    /// A copy with a point mass (kg) rigidly attached at `offset` (m, in the
    /// last DH link frame) — a payload at the flange. The mass is added to
    /// the last link's inertial parameters (parallel-axis theorem).
    pub fn with_payload(&self, mass: f64, offset: [f64; 3]) -> Result<Model> {
        if !(mass.is_finite() && mass >= 0.0) || offset.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "payload".into(),
                reason: format!(
                    "mass {mass} kg at {offset:?} m is not a finite, non-negative mass"
                ),
            });
        }
        let mut b = self.to_builder();
        let last = b.links.last_mut().ok_or_else(|| Error::InvalidModel {
            link: None,
            what: "a model without links cannot carry a payload".into(),
        })?;
        let m0 = last.mass;
        let c0 = Vector3::from(last.com);
        let p = Vector3::from(offset);
        let m1 = m0 + mass;
        let c1 = if m1 > 0.0 {
            (c0 * m0 + p * mass) / m1
        } else {
            c0
        };
        // Inertias about the new centre: each part's own inertia about c1.
        let shift =
            |m: f64, d: Vector3<f64>| m * (Matrix3::identity() * d.dot(&d) - d * d.transpose());
        let i0 = Matrix3::from_fn(|r, c| last.inertia[r][c]);
        let i1 = i0 + shift(m0, c0 - c1) + shift(mass, p - c1);
        last.mass = m1;
        last.com = [c1.x, c1.y, c1.z];
        last.inertia = [
            [i1[(0, 0)], i1[(0, 1)], i1[(0, 2)]],
            [i1[(1, 0)], i1[(1, 1)], i1[(1, 2)]],
            [i1[(2, 0)], i1[(2, 1)], i1[(2, 2)]],
        ];
        b.name = format!("{}+payload{mass}kg", self.name);
        b.build()
    }

    /// A copy with a new name.
    pub fn renamed(&self, name: impl Into<String>) -> Model {
        let mut m = self.clone();
        m.name = name.into();
        m
    }

    /// The builder that reproduces this model.
    pub fn to_builder(&self) -> ModelBuilder {
        ModelBuilder {
            name: self.name.clone(),
            convention: self.convention,
            gravity: self.gravity_vector(),
            base: self.base,
            tool: self.tool,
            links: self.specs.clone(),
            origins: self.origins.clone(),
            frames: self.frames.clone(),
            consistency: Consistency::Warn,
            friction: self.friction_on,
            armature: self.armature_on,
            coulomb_law: self.coulomb_law,
        }
    }

    fn rebuild(&self, f: impl FnOnce(&mut ModelBuilder)) -> Model {
        let mut b = self.to_builder();
        f(&mut b);
        // The description was valid when built and only a switch changed.
        b.build_unchecked()
    }
}

/// Builds a [`Model`], validating every field.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelBuilder {
    name: String,
    convention: DhConvention,
    gravity: [f64; 3],
    base: Matrix4<f64>,
    tool: Matrix4<f64>,
    links: Vec<LinkSpec>,
    /// Parallel to `links`: a general placement, or `None` for the DH row.
    origins: Vec<Option<JointOrigin>>,
    frames: Vec<Frame>,
    consistency: Consistency,
    friction: bool,
    armature: bool,
    coulomb_law: CoulombLaw,
}

impl ModelBuilder {
    /// An empty arm with gravity `[0, 0, −9.81]` m/s², identity base and
    /// tool, friction and armature on, consistency findings as warnings.
    pub fn new(name: impl Into<String>, convention: DhConvention) -> Self {
        Self {
            name: name.into(),
            convention,
            gravity: [0.0, 0.0, -9.81],
            base: Matrix4::identity(),
            tool: Matrix4::identity(),
            links: Vec::new(),
            origins: Vec::new(),
            frames: Vec::new(),
            consistency: Consistency::Warn,
            friction: true,
            armature: true,
            coulomb_law: CoulombLaw::Discontinuous,
        }
    }

    /// Adds revolute links from the columns of a DH table; the columns must
    /// have equal lengths (the error names the column that differs).
    pub fn dh_table(mut self, a: &[f64], alpha: &[f64], d: &[f64], offset: &[f64]) -> Result<Self> {
        let n = a.len();
        for (name, col) in [("alpha", alpha), ("d", d), ("offset", offset)] {
            if col.len() != n {
                return Err(Error::InvalidModel {
                    link: None,
                    what: format!(
                        "DH table column `{name}` has {} rows, column `a` has {n}",
                        col.len()
                    ),
                });
            }
        }
        let start = self.links.len();
        for i in 0..n {
            self.links.push(LinkSpec::revolute(
                format!("link{}", start + i + 1),
                DhRow {
                    a: a[i],
                    alpha: alpha[i],
                    d: d[i],
                    theta: 0.0,
                    offset: offset[i],
                },
            ));
            self.origins.push(None);
        }
        Ok(self)
    }

    /// Appends one link placed by its DH row.
    pub fn link(mut self, spec: LinkSpec) -> Self {
        self.links.push(spec);
        self.origins.push(None);
        self
    }

    /// Appends one link placed by a general joint origin (its DH row is
    /// ignored; its centre of mass and inertia are in the child link frame
    /// of `origin`).
    pub fn joint_link(mut self, spec: LinkSpec, origin: JointOrigin) -> Self {
        self.links.push(spec);
        self.origins.push(Some(origin));
        self
    }

    /// Adds a named frame fixed to link `parent` (0-based; `None`: the
    /// world) at `transform` (parent link frame ← frame). Names must not
    /// repeat a link's or another frame's (checked by `build`).
    pub fn frame(
        mut self,
        name: impl Into<String>,
        parent: Option<usize>,
        transform: Matrix4<f64>,
    ) -> Self {
        self.frames.push(Frame {
            name: name.into(),
            parent,
            transform,
        });
        self
    }

    /// Mutable access to link `i` (0-based) already added, for example to
    /// set inertial parameters after [`ModelBuilder::dh_table`].
    pub fn link_mut(&mut self, i: usize) -> Option<&mut LinkSpec> {
        self.links.get_mut(i)
    }

    /// World-frame gravity, m/s².
    pub fn gravity(mut self, g: [f64; 3]) -> Self {
        self.gravity = g;
        self
    }

    /// Base transform (world → frame 0).
    pub fn base(mut self, t: Matrix4<f64>) -> Self {
        self.base = t;
        self
    }

    /// Tool transform (last DH frame → tool).
    pub fn tool(mut self, t: Matrix4<f64>) -> Self {
        self.tool = t;
        self
    }

    /// How physical-consistency findings are treated.
    pub fn consistency(mut self, c: Consistency) -> Self {
        self.consistency = c;
        self
    }

    /// Include joint friction (default on).
    pub fn friction(mut self, on: bool) -> Self {
        self.friction = on;
        self
    }

    /// Include motor armature (default on).
    pub fn armature(mut self, on: bool) -> Self {
        self.armature = on;
        self
    }

    /// Validates and builds.
    pub fn build(self) -> Result<Model> {
        let warnings = self.validate()?;
        let mut m = self.build_unchecked();
        m.warnings = warnings;
        Ok(m)
    }

    fn validate(&self) -> Result<Vec<ModelWarning>> {
        if self.links.is_empty() {
            return Err(Error::InvalidModel {
                link: None,
                what: "the model has no links".into(),
            });
        }
        if self.gravity.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidModel {
                link: None,
                what: format!("gravity {:?} is not finite", self.gravity),
            });
        }
        for (what, t) in [("base", &self.base), ("tool", &self.tool)] {
            check_transform(what, t)?;
        }
        if self.origins.len() != self.links.len() {
            // Only `link_mut` could break this, and it cannot add links.
            return Err(Error::InvalidModel {
                link: None,
                what: "internal: joint origins and links differ in number".into(),
            });
        }
        self.validate_frames()?;
        let mut warnings = Vec::new();
        for (i, l) in self.links.iter().enumerate() {
            self.validate_link(i, l, &mut warnings)?;
        }
        Ok(warnings)
    }

    /// Every named frame fixed to an existing link, a rigid transform, and
    /// no name used twice (links included).
    fn validate_frames(&self) -> Result<()> {
        // Names seen so far (links first): a set, so that a model with many
        // named frames (a long URDF chain of fixed links) is checked in
        // linear time rather than by comparing every pair.
        let mut names: std::collections::HashSet<&str> =
            self.links.iter().map(|l| l.name.as_str()).collect();
        for f in &self.frames {
            if let Some(p) = f.parent {
                if p >= self.links.len() {
                    return Err(Error::InvalidModel {
                        link: None,
                        what: format!(
                            "frame `{}` is fixed to link {}, but the model has {} links",
                            f.name,
                            p + 1,
                            self.links.len()
                        ),
                    });
                }
            }
            check_transform(&format!("frame `{}`", f.name), &f.transform)?;
            if !names.insert(f.name.as_str()) {
                return Err(Error::InvalidModel {
                    link: None,
                    what: format!("frame name `{}` is used twice", f.name),
                });
            }
        }
        Ok(())
    }

    /// Link `i`'s DH row or joint origin, inertial parameters, motor and
    /// limits; physical-consistency findings go to `warnings` (or are
    /// errors under [`Consistency::Strict`]).
    fn validate_link(
        &self,
        i: usize,
        l: &LinkSpec,
        warnings: &mut Vec<ModelWarning>,
    ) -> Result<()> {
        let bad = |what: String| Error::InvalidModel {
            link: Some(i),
            what,
        };
        let dh = [l.dh.a, l.dh.alpha, l.dh.d, l.dh.theta, l.dh.offset];
        if dh.iter().any(|v| !v.is_finite()) {
            return Err(bad(format!("DH row {dh:?} is not finite")));
        }
        if let Some(o) = &self.origins[i] {
            let r = Matrix3::from_fn(|r, c| o.rotation[r][c]);
            let t = homogeneous(&r, &Vector3::from(o.translation));
            check_transform(&format!("joint origin of `{}`", l.name), &t).map_err(|e| {
                bad(match e {
                    Error::InvalidModel { what, .. } => what,
                    other => other.to_string(),
                })
            })?;
            let a = Vector3::from(o.axis);
            if a.iter().any(|v| !v.is_finite()) || a.norm() < 1e-12 {
                return Err(bad(format!(
                    "joint axis {:?} of `{}` must be finite and non-zero",
                    o.axis, l.name
                )));
            }
        }
        if !(l.mass.is_finite() && l.mass >= 0.0) {
            return Err(bad(format!("mass {} kg is negative or not finite", l.mass)));
        }
        if l.com.iter().any(|v| !v.is_finite()) {
            return Err(bad(format!("centre of mass {:?} is not finite", l.com)));
        }
        let it = &l.inertia;
        if it.iter().flatten().any(|v| !v.is_finite()) {
            return Err(bad("inertia is not finite".into()));
        }
        let scale = it
            .iter()
            .flatten()
            .fold(0.0f64, |a, v| a.max(v.abs()))
            .max(1e-12);
        for (r, c) in [(0, 1), (0, 2), (1, 2)] {
            if (it[r][c] - it[c][r]).abs() > 1e-9 * scale {
                return Err(bad(format!(
                    "inertia is not symmetric: I[{r}][{c}] = {} but I[{c}][{r}] = {}",
                    it[r][c], it[c][r]
                )));
            }
        }
        let im = Matrix3::from_fn(|r, c| it[r][c]);
        let eig = im.symmetric_eigenvalues();
        if eig.iter().any(|&e| e < -1e-12 * scale) {
            return Err(bad(format!(
                "inertia about the centre of mass is not positive semi-definite (eigenvalues {:.3e}, {:.3e}, {:.3e})",
                eig[0], eig[1], eig[2]
            )));
        }
        let mo = &l.motor;
        if [
            mo.gear_ratio,
            mo.inertia,
            mo.viscous,
            mo.coulomb[0],
            mo.coulomb[1],
        ]
        .iter()
        .any(|v| !v.is_finite())
        {
            return Err(bad("motor parameters are not finite".into()));
        }
        if mo.inertia < 0.0 || mo.viscous < 0.0 {
            return Err(bad(format!(
                "motor inertia {} and viscous friction {} must not be negative",
                mo.inertia, mo.viscous
            )));
        }
        if let Some((lo, hi)) = l.limits.position {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(bad(format!(
                    "position limits ({lo}, {hi}) need min < max, both finite"
                )));
            }
        }
        for (what, v) in [("velocity", l.limits.velocity), ("torque", l.limits.torque)] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(bad(format!("{what} limit {v} must be positive and finite")));
                }
            }
        }
        if self.consistency == Consistency::Off {
            return Ok(());
        }
        // Physical consistency: principal moments obey the triangle
        // inequality, and a massless link carries no inertia.
        let mut findings = Vec::new();
        let (a, b, c) = (eig[0], eig[1], eig[2]);
        let tol = 1e-9 * scale;
        if a + b < c - tol || b + c < a - tol || a + c < b - tol {
            findings.push(format!(
                "principal moments {a:.4e}, {b:.4e}, {c:.4e} kg·m² break the triangle inequality (no rigid body has them)"
            ));
        }
        if l.mass == 0.0 && eig.iter().any(|&e| e > 0.0) {
            findings.push(
                "zero mass but non-zero inertia (only possible as an effective, lumped parameter)"
                    .into(),
            );
        }
        for what in findings {
            if self.consistency == Consistency::Strict {
                return Err(bad(what));
            }
            warnings.push(ModelWarning { link: i, what });
        }
        Ok(())
    }

    fn build_unchecked(self) -> Model {
        let conv = self.convention;
        let (base_rot, base_trans) = split(&self.base);
        let (tool_rot, tool_trans) = split(&self.tool);
        let mut bodies: Vec<Body> = Vec::with_capacity(self.links.len());
        // Standard DH: the transform that follows the previous joint frame
        // (its Tz(d)·Tx(a)·Rx(α) part) precedes the next joint.
        let mut pending_rot = base_rot;
        let mut pending_trans = base_trans;
        for (l, origin) in self.links.iter().zip(&self.origins) {
            let dh = &l.dh;
            // Fixed placement of the joint frame, and the transform from the
            // joint frame to the DH link frame.
            let (pre_r, pre_t, post_r, post_t) = match (origin, conv, l.joint) {
                (Some(o), _, _) => {
                    // Joint frame = origin · R_a with R_a·e_z = axis; the
                    // link frame is the joint frame times R_aᵀ (so a
                    // motion Rz(q) in the joint frame is the URDF motion
                    // R_a·Rz(q)·R_aᵀ about the axis).
                    let ra = axis_frame(&Vector3::from(o.axis));
                    (
                        Matrix3::from_fn(|r, c| o.rotation[r][c]) * ra,
                        Vector3::from(o.translation),
                        ra.transpose(),
                        Vector3::zeros(),
                    )
                }
                (None, conv, joint) => match (conv, joint) {
                    (DhConvention::Standard, JointType::Revolute) => {
                        let (r, t) = rz(dh.offset);
                        let (pr, pt) = tz_tx_rx(dh.d, dh.a, dh.alpha);
                        (r, t, pr, pt)
                    }
                    (DhConvention::Standard, JointType::Prismatic) => {
                        let (r1, _) = rz(dh.theta);
                        let t = Vector3::new(0.0, 0.0, dh.offset);
                        let (pr, pt) = tz_tx_rx(0.0, dh.a, dh.alpha);
                        (r1, r1 * t, pr, pt)
                    }
                    (DhConvention::Modified, JointType::Revolute) => {
                        let (r, t) = rx_tx(dh.alpha, dh.a);
                        let (rzr, _) = rz(dh.offset);
                        (
                            r * rzr,
                            t + r * Vector3::new(0.0, 0.0, dh.d),
                            Matrix3::identity(),
                            Vector3::zeros(),
                        )
                    }
                    (DhConvention::Modified, JointType::Prismatic) => {
                        let (r, t) = rx_tx(dh.alpha, dh.a);
                        let (rzr, _) = rz(dh.theta);
                        let rr = r * rzr;
                        (
                            rr,
                            t + rr * Vector3::new(0.0, 0.0, dh.offset),
                            Matrix3::identity(),
                            Vector3::zeros(),
                        )
                    }
                },
            };
            let rot = pending_rot * pre_r;
            let trans = pending_trans + pending_rot * pre_t;
            pending_rot = post_r;
            pending_trans = post_t;

            // Inertia: from the DH link frame (COM frame axes) to the joint
            // frame, about the joint-frame origin.
            let c = post_r * Vector3::from(l.com) + post_t;
            let ic = post_r * Matrix3::from_fn(|r, cc| l.inertia[r][cc]) * post_r.transpose();
            let m = l.mass;
            let ibar = ic + m * (Matrix3::identity() * c.dot(&c) - c * c.transpose());
            let g = l.motor.gear_ratio;
            let (armature, viscous, coulomb) = (
                if self.armature {
                    g * g * l.motor.inertia
                } else {
                    0.0
                },
                if self.friction {
                    g * g * l.motor.viscous
                } else {
                    0.0
                },
                if self.friction {
                    [g.abs() * l.motor.coulomb[0], g.abs() * l.motor.coulomb[1]]
                } else {
                    [0.0, 0.0]
                },
            );
            let rx = match l.joint {
                JointType::Revolute => RxForm::factor(&rot, 1e-14),
                JointType::Prismatic => None,
            };
            bodies.push(Body {
                rot,
                trans,
                joint: l.joint,
                mass: m,
                h: c * m,
                ibar: (ibar + ibar.transpose()) * 0.5,
                armature,
                viscous,
                coulomb,
                to_link_rot: post_r,
                to_link_trans: post_t,
                // A few ulps of the unit-norm entries: the factored form then
                // agrees with `rot` to rounding.
                rx: rx.unwrap_or(RxForm {
                    ca: 1.0,
                    sa: 0.0,
                    c2a: 1.0,
                    s2a: 0.0,
                    offset: 0.0,
                }),
                rx_ok: rx.is_some(),
            });
        }
        let tail_rot = pending_rot * tool_rot;
        let tail_trans = pending_trans + pending_rot * tool_trans;
        let root_rot = if self.origins.iter().any(Option::is_some) {
            fast_form(&mut bodies)
        } else {
            // DH arms factor as they are (unchanged since before general
            // joints existed).
            Matrix3::identity()
        };
        Model {
            name: self.name,
            convention: conv,
            specs: self.links,
            origins: self.origins,
            frames: self.frames,
            bodies,
            gravity: root_rot.transpose() * Vector3::from(self.gravity),
            world_gravity: self.gravity,
            root_rot,
            base: self.base,
            tool: self.tool,
            tail_rot,
            tail_trans,
            warnings: Vec::new(),
            friction_on: self.friction,
            armature_on: self.armature,
            coulomb_law: self.coulomb_law,
        }
    }
}

fn check_transform(what: &str, t: &Matrix4<f64>) -> Result<()> {
    let bad = |why: &str| Error::InvalidModel {
        link: None,
        what: format!("{what} transform {why}"),
    };
    if t.iter().any(|v| !v.is_finite()) {
        return Err(bad("is not finite"));
    }
    let (r, _) = split(t);
    if (r.transpose() * r - Matrix3::identity()).abs().max() > 1e-9
        || (r.determinant() - 1.0).abs() > 1e-9
    {
        return Err(bad("does not hold a proper rotation"));
    }
    if (t.fixed_view::<1, 4>(3, 0) - nalgebra::RowVector4::new(0.0, 0.0, 0.0, 1.0))
        .abs()
        .max()
        > 1e-12
    {
        return Err(bad("has a last row other than [0, 0, 0, 1]"));
    }
    Ok(())
}

pub(crate) fn split(t: &Matrix4<f64>) -> (Matrix3<f64>, Vector3<f64>) {
    (
        t.fixed_view::<3, 3>(0, 0).into_owned(),
        t.fixed_view::<3, 1>(0, 3).into_owned(),
    )
}

fn rz(theta: f64) -> (Matrix3<f64>, Vector3<f64>) {
    (
        *Rotation3::from_axis_angle(&Vector3::z_axis(), theta).matrix(),
        Vector3::zeros(),
    )
}

/// `Tz(d)·Tx(a)·Rx(α)` as (rotation, translation).
fn tz_tx_rx(d: f64, a: f64, alpha: f64) -> (Matrix3<f64>, Vector3<f64>) {
    (
        *Rotation3::from_axis_angle(&Vector3::x_axis(), alpha).matrix(),
        Vector3::new(a, 0.0, d),
    )
}

/// `Rx(α)·Tx(a)` as (rotation, translation).
fn rx_tx(alpha: f64, a: f64) -> (Matrix3<f64>, Vector3<f64>) {
    (
        *Rotation3::from_axis_angle(&Vector3::x_axis(), alpha).matrix(),
        Vector3::new(a, 0.0, 0.0),
    )
}

/// Homogeneous transform from rotation and translation.
pub(crate) fn homogeneous(r: &Matrix3<f64>, t: &Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(t);
    m
}

/// A rotation whose third column is the unit vector along `axis` (non-zero):
/// the joint frame of a general joint. Built from coordinate vectors, so a
/// coordinate axis (URDF's usual `0 1 0`) gives a matrix of exact 0 and ±1.
fn axis_frame(axis: &Vector3<f64>) -> Matrix3<f64> {
    let z = axis.normalize();
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = (helper - z * helper.dot(&z)).normalize();
    let y = z.cross(&x);
    Matrix3::from_columns(&[x, y, z])
}

/// `r = Rz(γ)·Rx(α)·Rz(φ)` (z–x–z Euler angles), as `(γ, α, φ)`.
fn zxz(r: &Matrix3<f64>) -> (f64, f64, f64) {
    let s = r[(0, 2)].hypot(r[(1, 2)]);
    if s < 1e-12 {
        // Parallel axes: only γ + φ (or φ − γ) is defined; put it in φ.
        if r[(2, 2)] > 0.0 {
            (0.0, 0.0, r[(1, 0)].atan2(r[(0, 0)]))
        } else {
            (0.0, std::f64::consts::PI, (-r[(1, 0)]).atan2(r[(0, 0)]))
        }
    } else {
        (
            r[(0, 2)].atan2(-r[(1, 2)]),
            s.atan2(r[(2, 2)]),
            r[(2, 0)].atan2(r[(2, 1)]),
        )
    }
}

/// Puts an all-revolute chain of general joints into the fast form of
/// [`RxForm`]: each joint frame may be turned about its own axis by a
/// constant `β` without changing the motion, and with `rotᵢ =
/// Rz(γᵢ)·Rx(αᵢ)·Rz(φᵢ)` the choice `β₍ᵢ₋₁₎ = γᵢ` (the root frame turned by
/// `γ₀`) leaves every placement as `Rx(αᵢ)·Rz(φᵢ + γᵢ₊₁)`. The bodies'
/// inertias, link frames and the tail are re-expressed in the turned frames.
/// Returns the root rotation (world ← root frame); leaves the bodies as
/// they were (identity root) for chains with a prismatic joint, or when the
/// rebuilt chain would differ from the original by more than rounding.
fn fast_form(bodies: &mut [Body]) -> Matrix3<f64> {
    let ident = Matrix3::identity();
    if bodies.iter().any(|b| b.joint != JointType::Revolute) || bodies.iter().all(|b| b.rx_ok) {
        return ident;
    }
    let rz = |a: f64| *Rotation3::from_axis_angle(&Vector3::z_axis(), a).matrix();
    let rx = |a: f64| *Rotation3::from_axis_angle(&Vector3::x_axis(), a).matrix();
    let angles: Vec<(f64, f64, f64)> = bodies.iter().map(|b| zxz(&b.rot)).collect();
    let n = bodies.len();
    let mut out = bodies.to_vec();
    for i in 0..n {
        let (gamma, alpha, phi) = angles[i];
        let next = if i + 1 < n { angles[i + 1].0 } else { 0.0 };
        let twist = rz(next);
        let rot = rx(alpha) * rz(phi + next);
        // The rebuilt placement, seen from the untwisted frames, must be
        // the original one.
        if (rz(gamma) * rot * twist.transpose() - bodies[i].rot)
            .abs()
            .max()
            > 1e-13
        {
            return ident;
        }
        let Some(form) = RxForm::factor(&rot, 1e-14) else {
            return ident;
        };
        let b = &mut out[i];
        b.rot = rot;
        b.trans = rz(gamma).transpose() * bodies[i].trans;
        b.h = twist.transpose() * bodies[i].h;
        let ib = twist.transpose() * bodies[i].ibar * twist;
        b.ibar = (ib + ib.transpose()) * 0.5;
        b.to_link_rot = twist.transpose() * bodies[i].to_link_rot;
        b.to_link_trans = twist.transpose() * bodies[i].to_link_trans;
        b.rx = form;
        b.rx_ok = true;
    }
    // The last frame is not turned (β = 0), so the tail stays as it is.
    bodies.clone_from_slice(&out);
    rz(angles[0].0)
}
