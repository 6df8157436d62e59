//! Helpers shared by the dynamics test binaries: a seeded xorshift RNG (the
//! crate has no `rand`), random states, a random physically consistent arm
//! mixing revolute and prismatic joints, and small vector/matrix utilities.
//! Each test binary uses a subset, hence the `dead_code` allowance.
#![allow(dead_code)]

use coilc::{Consistency, DhConvention, DhRow, JointType, LinkSpec, Model, ModelBuilder, Motor};
use nalgebra::{DVector, Matrix3, Matrix4, Rotation3, Translation3, Unit, Vector3};

/// xorshift64* — tiny, seeded, good enough to spread test states.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        // Avoid the all-zero state; mix the seed a little.
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }

    /// A random rotation (axis uniform on the sphere by rejection, angle
    /// uniform in [−π, π)).
    pub fn rotation(&mut self) -> Rotation3<f64> {
        loop {
            let v = Vector3::new(
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                let angle = self.uniform(-std::f64::consts::PI, std::f64::consts::PI);
                return Rotation3::from_axis_angle(&Unit::new_normalize(v), angle);
            }
        }
    }

    /// A random rigid transform with translation in [−0.3, 0.3]³ m.
    pub fn transform(&mut self) -> Matrix4<f64> {
        let t = Translation3::new(
            self.uniform(-0.3, 0.3),
            self.uniform(-0.3, 0.3),
            self.uniform(-0.3, 0.3),
        );
        t.to_homogeneous() * self.rotation().to_homogeneous()
    }

    /// A random physically consistent rotational inertia about the centre
    /// of mass of a body of mass `m` (kg): principal moments built from
    /// non-negative second moments `sᵢ` of the mass distribution,
    /// `Iₓ = m(s_y + s_z)` etc., so the triangle inequality holds by
    /// construction; principal axes randomly rotated.
    pub fn inertia(&mut self, m: f64) -> [[f64; 3]; 3] {
        let s = [
            self.uniform(0.001, 0.05),
            self.uniform(0.001, 0.05),
            self.uniform(0.001, 0.05),
        ];
        let d = Matrix3::from_diagonal(&Vector3::new(
            m * (s[1] + s[2]),
            m * (s[0] + s[2]),
            m * (s[0] + s[1]),
        ));
        let r = self.rotation();
        let i = r.matrix() * d * r.matrix().transpose();
        let i = (i + i.transpose()) * 0.5;
        [
            [i[(0, 0)], i[(0, 1)], i[(0, 2)]],
            [i[(1, 0)], i[(1, 1)], i[(1, 2)]],
            [i[(2, 0)], i[(2, 1)], i[(2, 2)]],
        ]
    }
}

/// A random 7-link arm in the given DH convention, joint types random but
/// with at least two prismatic and two revolute joints, random DH rows,
/// random physical inertias, random motors (armature, viscous and Coulomb
/// friction), random base and tool, and a gravity vector that is *not*
/// vertical (so no axis-alignment hides a frame error). Strict
/// consistency: the builder must accept it without findings.
pub fn random_arm(rng: &mut Rng, convention: DhConvention) -> Model {
    use std::f64::consts::PI;
    let n = 7;
    let mut types: Vec<JointType> = (0..n)
        .map(|_| {
            if rng.unit() < 0.35 {
                JointType::Prismatic
            } else {
                JointType::Revolute
            }
        })
        .collect();
    // Guarantee the mix whatever the draw.
    types[1] = JointType::Prismatic;
    types[4] = JointType::Prismatic;
    types[0] = JointType::Revolute;
    types[5] = JointType::Revolute;
    let mut b = ModelBuilder::new(format!("random7-{convention:?}"), convention)
        .gravity([1.3, -2.1, -9.4])
        .base(rng.transform())
        .tool(rng.transform())
        .consistency(Consistency::Strict);
    for (i, &t) in types.iter().enumerate() {
        let dh = DhRow {
            a: rng.uniform(-0.5, 0.5),
            alpha: rng.uniform(-PI, PI),
            d: rng.uniform(-0.3, 0.3),
            theta: rng.uniform(-PI, PI),
            offset: match t {
                JointType::Revolute => rng.uniform(-PI, PI),
                JointType::Prismatic => rng.uniform(0.0, 0.5),
            },
        };
        let mass = rng.uniform(0.2, 5.0);
        let com = [
            rng.uniform(-0.2, 0.2),
            rng.uniform(-0.2, 0.2),
            rng.uniform(-0.2, 0.2),
        ];
        let inertia = rng.inertia(mass);
        let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
        let motor = Motor {
            gear_ratio: sign * rng.uniform(10.0, 100.0),
            inertia: rng.uniform(1e-5, 1e-4),
            viscous: rng.uniform(0.0, 1e-3),
            coulomb: [rng.uniform(0.01, 0.1), -rng.uniform(0.01, 0.1)],
        };
        let name = format!("j{}", i + 1);
        let spec = match t {
            JointType::Revolute => LinkSpec::revolute(name, dh),
            JointType::Prismatic => LinkSpec::prismatic(name, dh),
        };
        b = b.link(spec.with_inertial(mass, com, inertia).with_motor(motor));
    }
    b.build()
        .expect("a random physical arm builds under Strict")
}

/// A random joint position: angles in [−π, π) for revolute joints, lengths
/// in [−0.3, 0.3) m for prismatic joints.
pub fn random_q(rng: &mut Rng, model: &Model) -> Vec<f64> {
    use std::f64::consts::PI;
    model
        .links()
        .iter()
        .map(|l| match l.joint {
            JointType::Revolute => rng.uniform(-PI, PI),
            JointType::Prismatic => rng.uniform(-0.3, 0.3),
        })
        .collect()
}

/// `n` numbers in [−s, s), none of them zero (so Coulomb friction sees a
/// definite sign).
pub fn random_nonzero(rng: &mut Rng, n: usize, s: f64) -> Vec<f64> {
    (0..n)
        .map(|_| {
            let x = rng.uniform(0.05 * s, s);
            if rng.unit() < 0.5 {
                -x
            } else {
                x
            }
        })
        .collect()
}

/// The models every property is checked on.
pub fn test_models() -> Vec<Model> {
    let mut rng = Rng::new(0xC011C);
    vec![
        coilc::models::puma560(),
        coilc::models::puma560()
            .with_friction(false)
            .with_armature(false)
            .renamed("puma560-rigid"),
        coilc::models::puma560_akb(),
        coilc::models::puma560_akb_mapped(),
        random_arm(&mut rng, DhConvention::Standard),
        random_arm(&mut rng, DhConvention::Modified),
        ur5(),
        hand_arm_model(7, false).1,
    ]
}

pub fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// `max|a − b|`.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The relative deviation `max|a − b| / max(1, max|b|)`.
pub fn rel_dev(a: &[f64], b: &[f64]) -> f64 {
    max_diff(a, b) / max_abs(b).max(1.0)
}

pub fn dvec(x: &[f64]) -> DVector<f64> {
    DVector::from_column_slice(x)
}

pub fn col3(m: &Matrix4<f64>) -> Vector3<f64> {
    Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)])
}

pub fn rot3(m: &Matrix4<f64>) -> Matrix3<f64> {
    m.fixed_view::<3, 3>(0, 0).into_owned()
}

// ------------------------------------------------------ URDF test arms ----

/// `(mass, inertial xyz, inertial rpy, [ixx, ixy, ixz, iyy, iyz, izz])`.
pub type HandInertial = (f64, [f64; 3], [f64; 3], [f64; 6]);

/// One `<link>` of a generated URDF arm, with or without `<inertial>`.
pub struct HandLink {
    pub name: String,
    pub inertial: Option<HandInertial>,
}

/// One `<joint>` of a generated URDF arm.
pub struct HandJoint {
    pub name: String,
    /// `revolute`, `continuous`, `prismatic` or `fixed`.
    pub kind: &'static str,
    pub parent: usize,
    pub child: usize,
    pub xyz: [f64; 3],
    pub rpy: [f64; 3],
    /// Any non-zero length (the loader normalises it).
    pub axis: [f64; 3],
    pub damping: f64,
    pub friction: f64,
    /// Whether the joint is a coordinate of the loaded model (on the chain
    /// to the tip and movable); the others are locked at 0.
    pub coordinate: bool,
}

/// A URDF arm known term by term, so that tests can compute its kinematics
/// and mass properties independently of the loader ([`HandArm::poses`]).
pub struct HandArm {
    pub links: Vec<HandLink>,
    pub joints: Vec<HandJoint>,
    pub tip: &'static str,
}

/// `Rz(y)·Ry(p)·Rx(r)` from nalgebra's own rotations (not the loader's code).
pub fn rpy(r: [f64; 3]) -> Matrix3<f64> {
    (Rotation3::from_axis_angle(&Vector3::z_axis(), r[2])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), r[1])
        * Rotation3::from_axis_angle(&Vector3::x_axis(), r[0]))
    .into_inner()
}

fn hom(r: &Matrix3<f64>, t: &Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(t);
    m
}

impl HandArm {
    /// The URDF text, with the decorations a real file has (visual and
    /// collision with `package://` meshes, gazebo, transmission, unused
    /// attributes) so that the loader must ignore them.
    pub fn urdf(&self) -> String {
        let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"hand-arm\">\n  <gazebo><plugin name=\"x\" filename=\"libx.so\"/></gazebo>\n");
        for l in &self.links {
            s += &format!("  <link name=\"{}\">\n", l.name);
            s += "    <visual><geometry><mesh filename=\"package://nowhere/meshes/a.dae\"/></geometry></visual>\n";
            s += "    <collision><geometry><box size=\"0.1 0.1 0.1\"/></geometry></collision>\n";
            if let Some((m, xyz, r, i)) = &l.inertial {
                s += &format!(
                    "    <inertial>\n      <origin xyz=\"{:e} {:e} {:e}\" rpy=\"{:e} {:e} {:e}\"/>\n      <mass value=\"{m:e}\"/>\n      <inertia ixx=\"{:e}\" ixy=\"{:e}\" ixz=\"{:e}\" iyy=\"{:e}\" iyz=\"{:e}\" izz=\"{:e}\"/>\n    </inertial>\n",
                    xyz[0], xyz[1], xyz[2], r[0], r[1], r[2], i[0], i[1], i[2], i[3], i[4], i[5]
                );
            }
            s += "  </link>\n";
        }
        for j in &self.joints {
            s += &format!(
                "  <joint name=\"{}\" type=\"{}\">\n    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n    <origin xyz=\"{:e} {:e} {:e}\" rpy=\"{:e} {:e} {:e}\"/>\n    <axis xyz=\"{:e} {:e} {:e}\"/>\n",
                j.name, j.kind, self.links[j.parent].name, self.links[j.child].name,
                j.xyz[0], j.xyz[1], j.xyz[2], j.rpy[0], j.rpy[1], j.rpy[2], j.axis[0], j.axis[1], j.axis[2]
            );
            if j.kind != "fixed" {
                s += "    <limit lower=\"-2.5\" upper=\"2.5\" effort=\"50\" velocity=\"2\"/>\n";
                s += &format!(
                    "    <dynamics damping=\"{:e}\" friction=\"{:e}\" spring_stiffness=\"3\"/>\n",
                    j.damping, j.friction
                );
            }
            s += "  </joint>\n";
        }
        s += "  <transmission name=\"t1\"><type>SimpleTransmission</type></transmission>\n</robot>\n";
        s
    }

    /// World pose of every link at coordinates `q` (one per coordinate
    /// joint, in file order, which is root-to-tip here); joints that are
    /// not coordinates at 0. Links are listed parents first.
    pub fn poses(&self, q: &[f64]) -> Vec<Matrix4<f64>> {
        let mut p = vec![Matrix4::identity(); self.links.len()];
        let mut k = 0;
        for j in &self.joints {
            let x = if j.coordinate {
                k += 1;
                q[k - 1]
            } else {
                0.0
            };
            let a = Vector3::from(j.axis).normalize();
            let motion = match j.kind {
                "revolute" | "continuous" => hom(
                    Rotation3::from_axis_angle(&Unit::new_normalize(a), x).matrix(),
                    &Vector3::zeros(),
                ),
                "prismatic" => hom(&Matrix3::identity(), &(a * x)),
                _ => Matrix4::identity(),
            };
            p[j.child] = p[j.parent] * hom(&rpy(j.rpy), &Vector3::from(j.xyz)) * motion;
        }
        p
    }

    /// `(mass, world centre of mass, world inertia about it)` of every link
    /// with an `<inertial>`, at `q`.
    pub fn bodies(&self, q: &[f64]) -> Vec<(f64, Vector3<f64>, Matrix3<f64>)> {
        let poses = self.poses(q);
        self.links
            .iter()
            .zip(&poses)
            .filter_map(|(l, t)| {
                let (m, xyz, r, i) = l.inertial?;
                let rl = rot3(t) * rpy(r);
                let il = Matrix3::new(i[0], i[1], i[2], i[1], i[3], i[4], i[2], i[4], i[5]);
                Some((
                    m,
                    rot3(t) * Vector3::from(xyz) + col3(t),
                    rl * il * rl.transpose(),
                ))
            })
            .collect()
    }
}

/// A seeded random 6-coordinate URDF arm: a `world` root fixed to `base`,
/// revolute, prismatic, continuous joints about random non-unit axes with
/// random `rpy` origins, a fixed joint to a massive link in mid-chain, a
/// fixed massless `tool0` without `<inertial>` at the tip, and an off-chain
/// prismatic "finger" (a branch, so the tip must be named: `tool0`). Every
/// inertial frame is rotated; damping and friction are non-zero.
pub fn hand_arm(rng: &mut Rng) -> HandArm {
    use std::f64::consts::PI;
    let mut links = Vec::new();
    let mut add_link = |rng: &mut Rng, name: &str, massive: bool| {
        let inertial = if massive {
            let m = rng.uniform(0.3, 4.0);
            let i = rng.inertia(m);
            Some((
                m,
                [
                    rng.uniform(-0.1, 0.1),
                    rng.uniform(-0.1, 0.1),
                    rng.uniform(-0.1, 0.2),
                ],
                [
                    rng.uniform(-PI, PI),
                    rng.uniform(-1.5, 1.5),
                    rng.uniform(-PI, PI),
                ],
                [i[0][0], i[0][1], i[0][2], i[1][1], i[1][2], i[2][2]],
            ))
        } else {
            None
        };
        links.push(HandLink {
            name: name.to_string(),
            inertial,
        });
        links.len() - 1
    };
    let world = add_link(rng, "world", false);
    let base = add_link(rng, "base", true);
    let l1 = add_link(rng, "l1", true);
    let l2 = add_link(rng, "l2", true);
    let l2b = add_link(rng, "l2_mount", true);
    let l3 = add_link(rng, "l3", true);
    let l4 = add_link(rng, "l4", true);
    let l5 = add_link(rng, "l5", true);
    let l6 = add_link(rng, "l6", true);
    let finger = add_link(rng, "finger", true);
    let tool0 = add_link(rng, "tool0", false);
    let mut joints = Vec::new();
    let mut j = |rng: &mut Rng, name: &str, kind: &'static str, parent, child, coordinate| {
        let mut axis = [
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
        ];
        let s = rng.uniform(0.5, 2.0);
        axis.iter_mut().for_each(|a| *a *= s);
        joints.push(HandJoint {
            name: name.to_string(),
            kind,
            parent,
            child,
            xyz: [
                rng.uniform(-0.2, 0.2),
                rng.uniform(-0.2, 0.2),
                rng.uniform(0.0, 0.3),
            ],
            rpy: [
                rng.uniform(-PI, PI),
                rng.uniform(-1.5, 1.5),
                rng.uniform(-PI, PI),
            ],
            axis,
            damping: rng.uniform(0.1, 1.0),
            friction: rng.uniform(0.05, 0.5),
            coordinate,
        });
    };
    j(rng, "world_joint", "fixed", world, base, false);
    j(rng, "j1", "revolute", base, l1, true);
    j(rng, "j2", "prismatic", l1, l2, true);
    j(rng, "mount", "fixed", l2, l2b, false);
    j(rng, "j3", "continuous", l2b, l3, true);
    j(rng, "j4", "revolute", l3, l4, true);
    j(rng, "j5", "prismatic", l4, l5, true);
    j(rng, "finger_joint", "prismatic", l4, finger, false);
    j(rng, "j6", "revolute", l5, l6, true);
    j(rng, "tool_joint", "fixed", l6, tool0, false);
    HandArm {
        links,
        joints,
        tip: "tool0",
    }
}

/// [`hand_arm`] loaded through the URDF loader (tip `tool0`).
pub fn hand_arm_model(seed: u64, rigid: bool) -> (HandArm, Model) {
    let arm = hand_arm(&mut Rng::new(seed));
    let model = coilc::urdf::load_str(
        &arm.urdf(),
        "hand-arm.urdf",
        &coilc::urdf::UrdfOptions {
            tip: Some(arm.tip.to_string()),
            rigid,
        },
    )
    .expect("the generated URDF arm loads");
    (arm, model)
}

/// The UR5 of `fixtures/ur5.urdf`.
pub fn ur5() -> Model {
    coilc::urdf::load_str(
        include_str!("../fixtures/ur5.urdf"),
        "ur5.urdf",
        &coilc::urdf::UrdfOptions::default(),
    )
    .expect("the UR5 URDF loads")
}

/// A random arm of 2 … `max_links` revolute links (DH rows, masses and
/// inertias at random; torque limits of 60–200 N·m, velocity limits of
/// 1–3 rad/s), with a random tool transform when `tool`: the shape the
/// braking and workspace property tests draw.
pub fn random_limited_arm(rng: &mut Rng, name: &str, max_links: usize, tool: bool) -> Model {
    let n = 2 + (rng.next_u64() % (max_links as u64 - 1)) as usize;
    let mut b = ModelBuilder::new(name, DhConvention::Standard);
    for i in 0..n {
        let dh = DhRow {
            a: rng.uniform(0.05, 0.5),
            alpha: rng.uniform(-1.6, 1.6),
            d: rng.uniform(-0.2, 0.2),
            ..DhRow::default()
        };
        let m = rng.uniform(0.3, 4.0);
        let com = [
            rng.uniform(-0.2, 0.0),
            rng.uniform(-0.05, 0.05),
            rng.uniform(-0.05, 0.05),
        ];
        let inertia = rng.inertia(m);
        b = b.link(
            LinkSpec::revolute(format!("l{i}"), dh)
                .with_inertial(m, com, inertia)
                .with_limits(coilc::JointLimits {
                    position: None,
                    velocity: Some(rng.uniform(1.0, 3.0)),
                    torque: Some(rng.uniform(60.0, 200.0)),
                }),
        );
    }
    if tool {
        b = b.tool(rng.transform());
    }
    b.build().unwrap()
}

/// One prismatic joint of `mass` kg along the base z axis, no gravity, no
/// friction, with position limits `limits` (m) if given.
pub fn slider(mass: f64, limits: Option<(f64, f64)>) -> Model {
    ModelBuilder::new("slider", DhConvention::Standard)
        .gravity([0.0, 0.0, 0.0])
        .link(
            LinkSpec::prismatic("slide", DhRow::default())
                .with_inertial(mass, [0.0; 3], [[0.0; 3]; 3])
                .with_limits(coilc::JointLimits {
                    position: limits,
                    velocity: None,
                    torque: None,
                }),
        )
        .build()
        .unwrap()
}
