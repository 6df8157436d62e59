//! Built-in arms with published parameters.
//!
//! The PUMA 560 sets are data, not Rust: arm tables in the experiment file's
//! format ([`crate::arm::ArmTable`], TOML) embedded in the library
//! (`crates/coilc/data/arms/`) and read by the same loader a user's table
//! goes through; [`source`] returns the text.
//!
//! - [`puma560`]: the Corke & Armstrong-Hélouvry 1994 consensus set, standard
//!   DH with the 0.67183 m pedestal, as Robotics Toolbox for Python 1.5.0
//!   ships it (`rtb.models.DH.Puma560`), with armature and friction
//!   (`puma560.toml`).
//! - [`puma560_akb`]: the Armstrong, Khatib & Burdick 1986 set, modified DH,
//!   armature, no friction (unknown in the source), in its own joint
//!   coordinates (MATLAB RTB `mdl_puma560akb.m`; `puma560_akb.toml`).
//! - [`puma560_akb_mapped`]: the AKB set in the joint coordinates of
//!   [`puma560`]: `q_akb = q + [0, π, π, 0, 0, π]`, base
//!   `Tz(0.67183 m)·Rz(π)` (`puma560_akb_mapped.toml`). The paper
//!   experiment's controller uses it as its estimate of the consensus robot.
//! - [`PUMA560_URDF`]: the consensus set's rigid-body data as a URDF file,
//!   for other tools (motor inertia and asymmetric Coulomb friction cannot
//!   be written in URDF and are omitted).
//! - [`planar_2r`]: a two-link planar arm (for examples and closed-form
//!   tests).
//!
//! The published inertias are not all physically consistent (link 1 has zero
//! mass and a degenerate inertia; link 3 of the consensus set breaks the
//! triangle inequality); these models carry [`crate::ModelWarning`]s.

use crate::arm::ArmTable;
use crate::model::{DhConvention, DhRow, LinkSpec, Model, ModelBuilder};

/// Names accepted by [`by_name`].
pub const NAMES: [&str; 4] = ["puma560", "puma560-akb", "puma560-akb-mapped", "planar2r"];

const PUMA560: &str = include_str!("../data/arms/puma560.toml");
const PUMA560_AKB: &str = include_str!("../data/arms/puma560_akb.toml");
const PUMA560_AKB_MAPPED: &str = include_str!("../data/arms/puma560_akb_mapped.toml");

/// The consensus PUMA 560 ([`puma560`]) as a URDF document: rigid-body
/// data and position limits. Load it with [`crate::urdf::load_str`] (tip
/// `flange`, the DH frame 6); it omits the motor terms (armature, viscous
/// and asymmetric Coulomb friction), so it matches
/// `puma560().with_friction(false).with_armature(false)`.
pub const PUMA560_URDF: &str = include_str!("../data/arms/puma560.urdf");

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

/// The embedded arm table (TOML, [`ArmTable`]) of a built-in PUMA 560 model
/// by name; `None` for other names (`planar2r` is built from its
/// arguments).
pub fn source(name: &str) -> Option<&'static str> {
    match name {
        "puma560" => Some(PUMA560),
        "puma560-akb" => Some(PUMA560_AKB),
        "puma560-akb-mapped" => Some(PUMA560_AKB_MAPPED),
        _ => None,
    }
}

/// An embedded table through the user's loader. The tables are tested
/// (`tests/builtin_data.rs`), so a failure here is a build defect.
fn from_table(name: &str, text: &str) -> Model {
    let table: ArmTable = toml::from_str(text)
        .unwrap_or_else(|e| panic!("the built-in {name} table is valid TOML: {e}"));
    table
        .to_model()
        .unwrap_or_else(|e| panic!("the built-in {name} parameters are valid: {e}"))
}

/// PUMA 560, Corke & Armstrong-Hélouvry 1994 consensus parameters, standard
/// DH, pedestal `d1 = 0.67183 m`, armature and friction on, published joint
/// ranges as position limits.
pub fn puma560() -> Model {
    from_table("puma560", PUMA560)
}

/// PUMA 560, Armstrong, Khatib & Burdick 1986 parameters, modified DH, in
/// their own joint coordinates (no pedestal), armature on, no friction, no
/// joint limits (none in the source).
pub fn puma560_akb() -> Model {
    from_table("puma560-akb", PUMA560_AKB)
}

/// The AKB set expressed in the joint coordinates of [`puma560`]:
/// `q_akb = q + [0, π, π, 0, 0, π]` as DH offsets and the AKB base at
/// `Tz(0.67183 m)·Rz(π)`. Forward kinematics agree with [`puma560`] to the
/// 1.3 mm `d4` difference (0.4331 vs 0.4318 m). Position limits are
/// [`puma560`]'s (same coordinates).
pub fn puma560_akb_mapped() -> Model {
    from_table("puma560-akb-mapped", PUMA560_AKB_MAPPED)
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
