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

/// SPEC §7's relative deviation `max|a − b| / max(1, max|b|)`.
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
