//! Built-in arms with published parameters.
//!
//! - [`puma560`]: the Corke & Armstrong-Hélouvry 1994 consensus set, standard
//!   DH with the 0.67183 m pedestal, as Robotics Toolbox for Python 1.5.0
//!   ships it (`rtb.models.DH.Puma560`), with armature and friction.
//! - [`puma560_akb`]: the Armstrong, Khatib & Burdick 1986 set, modified DH,
//!   armature, no friction (unknown in the source), in its own joint
//!   coordinates (MATLAB RTB `mdl_puma560akb.m`).
//! - [`puma560_akb_mapped`]: the AKB set in the joint coordinates of
//!   [`puma560`]: `q_akb = q + [0, π, π, 0, 0, π]`, base
//!   `Tz(0.67183 m)·Rz(π)` (SPEC §5). The paper experiment's controller uses
//!   it as its estimate of the consensus robot.
//! - [`planar_2r`]: a two-link planar arm (for examples and closed-form
//!   tests).
//!
//! The published inertias are not all physically consistent (link 1 has zero
//! mass and a degenerate inertia; link 3 of the consensus set breaks the
//! triangle inequality); these models carry [`crate::ModelWarning`]s.

// The tables hold the published values as printed (1.5707963267948966 is
// the toolbox's π/2); they are data, not approximations of constants.
#![allow(clippy::approx_constant)]

use std::f64::consts::PI;

use nalgebra::{Matrix4, Rotation3, Translation3, Vector3};

use crate::model::{
    DhConvention, DhRow, JointLimits, JointType, LinkSpec, Model, ModelBuilder, Motor,
};

/// Names accepted by [`by_name`].
pub const NAMES: [&str; 4] = ["puma560", "puma560-akb", "puma560-akb-mapped", "planar2r"];

/// A built-in model by name (see [`NAMES`]).
pub fn by_name(name: &str) -> Option<Model> {
    match name {
        "puma560" => Some(puma560()),
        "puma560-akb" => Some(puma560_akb()),
        "puma560-akb-mapped" => Some(puma560_akb_mapped()),
        "planar2r" => Some(planar_2r(1.0, 1.0, 1.0, 1.0)),
        _ => None,
    }
}

/// PUMA 560, Corke & Armstrong-Hélouvry 1994 consensus parameters, standard
/// DH, pedestal `d1 = 0.67183 m`, armature and friction on, published joint
/// ranges as position limits.
pub fn puma560() -> Model {
    let mut b = ModelBuilder::new("puma560", DhConvention::Standard);
    for l in puma560_links() {
        b = b.link(l);
    }
    b.build()
        .expect("the built-in puma560 parameters are valid")
}

/// PUMA 560, Armstrong, Khatib & Burdick 1986 parameters, modified DH, in
/// their own joint coordinates (no pedestal), armature on, no friction, no
/// joint limits (none in the source).
pub fn puma560_akb() -> Model {
    let mut b = ModelBuilder::new("puma560-akb", DhConvention::Modified);
    for l in puma560_akb_links() {
        b = b.link(l);
    }
    b.build()
        .expect("the built-in puma560-akb parameters are valid")
}

/// The AKB set expressed in the joint coordinates of [`puma560`]:
/// `q_akb = q + [0, π, π, 0, 0, π]` as DH offsets and the AKB base at
/// `Tz(0.67183 m)·Rz(π)`. Forward kinematics agree with [`puma560`] to the
/// 1.3 mm `d4` difference (0.4331 vs 0.4318 m). Position limits are copied
/// from [`puma560`] (same coordinates).
pub fn puma560_akb_mapped() -> Model {
    let offsets = [0.0, PI, PI, 0.0, 0.0, PI];
    let limits = puma560_links();
    let mut b = ModelBuilder::new("puma560-akb-mapped", DhConvention::Modified).base(akb_base());
    for ((mut l, o), lim) in puma560_akb_links().into_iter().zip(offsets).zip(limits) {
        l.dh.offset = o;
        l.limits = lim.limits;
        b = b.link(l);
    }
    b.build()
        .expect("the built-in puma560-akb-mapped parameters are valid")
}

/// `Tz(0.67183 m)·Rz(π)`: the consensus model's pedestal, then a half turn.
fn akb_base() -> Matrix4<f64> {
    Translation3::new(0.0, 0.0, 0.67183).to_homogeneous()
        * Rotation3::from_axis_angle(&Vector3::z_axis(), PI).to_homogeneous()
}

/// A planar two-link arm moving in the vertical x–y plane of frame 0
/// (standard DH, `a = [l1, l2]`, `α = 0`), gravity along −y of frame 0, point
/// masses `m1`, `m2` (kg) at the link tips, no motors, no limits.
pub fn planar_2r(l1: f64, l2: f64, m1: f64, m2: f64) -> Model {
    ModelBuilder::new("planar2r", DhConvention::Standard)
        .gravity([0.0, -9.81, 0.0])
        .link(
            LinkSpec::revolute(
                "link1",
                DhRow {
                    a: l1,
                    ..DhRow::default()
                },
            )
            .with_inertial(m1, [0.0; 3], [[0.0; 3]; 3]),
        )
        .link(
            LinkSpec::revolute(
                "link2",
                DhRow {
                    a: l2,
                    ..DhRow::default()
                },
            )
            .with_inertial(m2, [0.0; 3], [[0.0; 3]; 3]),
        )
        .build()
        .expect("planar 2R parameters are valid")
}

/// Link table of `Puma560 (rtb.models.DH.Puma560)`.
/// Source: roboticstoolbox-python 1.5.0, roboticstoolbox/models/DH/Puma560.py; parameters from Corke & Armstrong-Helouvry, 'A search for consensus among model parameters reported for the PUMA 560 robot', ICRA 1994.
fn puma560_links() -> Vec<LinkSpec> {
    vec![
        LinkSpec {
            name: "link1".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.0,
                alpha: 1.5707963267948966,
                d: 0.6718299999999999,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 0.0,
            com: [0.0, 0.0, 0.0],
            inertia: [[0.0, 0.0, 0.0], [0.0, 0.35, 0.0], [0.0, 0.0, 0.0]],
            motor: Motor {
                gear_ratio: -62.6111,
                inertia: 0.0002,
                viscous: 0.00148,
                coulomb: [0.395, -0.435],
            },
            limits: JointLimits {
                position: Some((-2.792526803190927, 2.792526803190927)),
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link2".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.4318,
                alpha: 0.0,
                d: 0.0,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 17.4,
            com: [-0.3638, 0.006, 0.2275],
            inertia: [[0.13, 0.0, 0.0], [0.0, 0.524, 0.0], [0.0, 0.0, 0.539]],
            motor: Motor {
                gear_ratio: 107.815,
                inertia: 0.0002,
                viscous: 0.000817,
                coulomb: [0.126, -0.071],
            },
            limits: JointLimits {
                position: Some((-0.7853981633974483, 3.9269908169872414)),
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link3".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.0203,
                alpha: -1.5707963267948966,
                d: 0.15005,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 4.8,
            com: [-0.0203, -0.0141, 0.07],
            inertia: [[0.066, 0.0, 0.0], [0.0, 0.086, 0.0], [0.0, 0.0, 0.0125]],
            motor: Motor {
                gear_ratio: -53.7063,
                inertia: 0.0002,
                viscous: 0.00138,
                coulomb: [0.132, -0.105],
            },
            limits: JointLimits {
                position: Some((-3.9269908169872414, 0.7853981633974483)),
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link4".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.0,
                alpha: 1.5707963267948966,
                d: 0.4318,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 0.82,
            com: [0.0, 0.019, 0.0],
            inertia: [[0.0018, 0.0, 0.0], [0.0, 0.0013, 0.0], [0.0, 0.0, 0.0018]],
            motor: Motor {
                gear_ratio: 76.0364,
                inertia: 3.3e-05,
                viscous: 7.12e-05,
                coulomb: [0.0112, -0.0169],
            },
            limits: JointLimits {
                position: Some((-1.9198621771937625, 2.9670597283903604)),
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link5".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.0,
                alpha: -1.5707963267948966,
                d: 0.0,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 0.34,
            com: [0.0, 0.0, 0.0],
            inertia: [[0.0003, 0.0, 0.0], [0.0, 0.0004, 0.0], [0.0, 0.0, 0.0003]],
            motor: Motor {
                gear_ratio: 71.923,
                inertia: 3.3e-05,
                viscous: 8.26e-05,
                coulomb: [0.00926, -0.0145],
            },
            limits: JointLimits {
                position: Some((-1.7453292519943295, 1.7453292519943295)),
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link6".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.0,
                alpha: 0.0,
                d: 0.0,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 0.09,
            com: [0.0, 0.0, 0.032],
            inertia: [[0.00015, 0.0, 0.0], [0.0, 0.00015, 0.0], [0.0, 0.0, 4e-05]],
            motor: Motor {
                gear_ratio: 76.686,
                inertia: 3.3e-05,
                viscous: 3.67e-05,
                coulomb: [0.00396, -0.0105],
            },
            limits: JointLimits {
                position: Some((-4.642575810304916, 4.642575810304916)),
                velocity: None,
                torque: None,
            },
        },
    ]
}

/// Link table of `Puma560-AKB (Armstrong, Khatib, Burdick 1986; modified DH)`.
/// Source: NOT shipped in roboticstoolbox-python 1.5.0 (no Puma560akb class). Transcribed from MATLAB Robotics Toolbox mdl_puma560akb.m (repo petercorke/robotics-toolbox-matlab, commit 26ae66cf14fd6bfd5053148a5cc52deaf0ed389a); reference: 'The Explicit Dynamic Model and Inertial Parameters of the Puma 560 Arm', Armstrong, Khatib & Burdick, ICRA 1986. Built here as an RTB DHRobot of RevoluteMDH links..
fn puma560_akb_links() -> Vec<LinkSpec> {
    vec![
        LinkSpec {
            name: "link1".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.0,
                alpha: 0.0,
                d: 0.0,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 0.0,
            com: [0.0, 0.0, 0.0],
            inertia: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.35]],
            motor: Motor {
                gear_ratio: -62.6111,
                inertia: 0.000291,
                viscous: 0.0,
                coulomb: [0.0, 0.0],
            },
            limits: JointLimits {
                position: None,
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link2".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.0,
                alpha: -1.5707963267948966,
                d: 0.2435,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 17.4,
            com: [0.068, 0.006, -0.016],
            inertia: [[0.13, 0.0, 0.0], [0.0, 0.524, 0.0], [0.0, 0.0, 0.539]],
            motor: Motor {
                gear_ratio: 107.815,
                inertia: 0.000409,
                viscous: 0.0,
                coulomb: [0.0, 0.0],
            },
            limits: JointLimits {
                position: None,
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link3".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.4318,
                alpha: 0.0,
                d: -0.0934,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 4.8,
            com: [0.0, -0.07, 0.014],
            inertia: [[0.066, 0.0, 0.0], [0.0, 0.0125, 0.0], [0.0, 0.0, 0.066]],
            motor: Motor {
                gear_ratio: -53.7063,
                inertia: 0.000299,
                viscous: 0.0,
                coulomb: [0.0, 0.0],
            },
            limits: JointLimits {
                position: None,
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link4".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: -0.0203,
                alpha: 1.5707963267948966,
                d: 0.4331,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 0.82,
            com: [0.0, 0.0, -0.019],
            inertia: [[0.0018, 0.0, 0.0], [0.0, 0.0018, 0.0], [0.0, 0.0, 0.0013]],
            motor: Motor {
                gear_ratio: 76.0364,
                inertia: 3.5e-05,
                viscous: 0.0,
                coulomb: [0.0, 0.0],
            },
            limits: JointLimits {
                position: None,
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link5".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.0,
                alpha: -1.5707963267948966,
                d: 0.0,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 0.34,
            com: [0.0, 0.0, 0.0],
            inertia: [[0.0003, 0.0, 0.0], [0.0, 0.0003, 0.0], [0.0, 0.0, 0.0004]],
            motor: Motor {
                gear_ratio: 71.923,
                inertia: 3.5e-05,
                viscous: 0.0,
                coulomb: [0.0, 0.0],
            },
            limits: JointLimits {
                position: None,
                velocity: None,
                torque: None,
            },
        },
        LinkSpec {
            name: "link6".into(),
            joint: JointType::Revolute,
            dh: DhRow {
                a: 0.0,
                alpha: 1.5707963267948966,
                d: 0.0,
                theta: 0.0,
                offset: 0.0,
            },
            mass: 0.09,
            com: [0.0, 0.0, 0.032],
            inertia: [[0.00015, 0.0, 0.0], [0.0, 0.00015, 0.0], [0.0, 0.0, 4e-05]],
            motor: Motor {
                gear_ratio: 76.686,
                inertia: 3.5e-05,
                viscous: 0.0,
                coulomb: [0.0, 0.0],
            },
            limits: JointLimits {
                position: None,
                velocity: None,
                torque: None,
            },
        },
    ]
}
