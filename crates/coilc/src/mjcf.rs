//! MJCF export: a [`Model`] as a MuJoCo model (XML text), so that another
//! physics engine — its own integrator, its own dry-friction model — can
//! serve as the plant a learner is tested on.
//!
//! # What is written
//! One `<body>` per link, nested as the chain is, each in its *joint frame*
//! (`z` = joint axis, see [`crate::Model`]): `pos`/`quat` is the fixed
//! placement in the parent's joint frame, the joint is a `hinge` (revolute)
//! or `slide` (prismatic) about `0 0 1` at the body origin, so MuJoCo's
//! `qpos[i]` is coilc's `q[i]` (rad or m). The `<inertial>` gives the mass
//! (kg), the centre of mass and the full inertia tensor about it
//! (`fullinertia`, kg·m², joint-frame axes). Per joint, from the model's
//! motor data (link side, as coilc's dynamics use them; zero when the
//! model has them switched off):
//! - `armature = G²·Jm` (kg·m²), which MuJoCo adds to the diagonal of `M`
//!   exactly as coilc does;
//! - `damping = G²·B` (N·m·s/rad), MuJoCo's viscous passive torque `−G²B·q̇`;
//! - `frictionloss = |G|·(Tc⁺ − Tc⁻)/2` (N·m). MuJoCo's dry friction is
//!   symmetric (a friction-cone constraint on the joint), coilc's Coulomb
//!   term is `|G|·Tc⁺` for `q̇ > 0` and `|G|·Tc⁻` for `q̇ < 0`. Writing
//!   `Tc± = ±a + b` with `a = (Tc⁺ − Tc⁻)/2`, `b = (Tc⁺ + Tc⁻)/2`, the
//!   export keeps the symmetric level `|G|·a` and drops the offset `|G|·b`
//!   (zero for symmetric friction); each joint's dropped offset is stated
//!   in an XML comment.
//!
//! Position limits become `range` (rad or m, `limited="true"`) when
//! [`MjcfOptions::joint_ranges`]; torque limits become the `ctrlrange`
//! (N·m) of one `<motor>` per joint (gear 1, so `ctrl` is the joint
//! torque) when [`MjcfOptions::torque_limits`], else the motor is
//! unlimited. Gravity is the model's world gravity, the time step
//! [`MjcfOptions::timestep`]; no geometry collides (contacts are disabled;
//! the optional visual capsules have `contype = conaffinity = 0` and no
//! mass: `inertiafromgeom="false"`).
//!
//! # A payload as a body
//! [`MjcfOptions::payload`] adds a body welded to the last link (mass,
//! position in the last *DH link frame*, inertia about its own centre) —
//! the same data as an experiment's `[arm] payload`, which coilc merges
//! into the last link ([`Model::with_payload`]); MuJoCo composes it itself.
//!
//! # Inertias MuJoCo refuses
//! MuJoCo's compiler refuses a moving body with zero mass, or whose inertia
//! about its centre of mass is not positive definite or breaks the triangle
//! inequality; published parameter sets have such links (the PUMA 560
//! consensus set: link 1 has no mass, only `I_yy`; link 3's moments
//! 0.066 + 0.0125 < 0.086 kg·m²). Two changes that move no joint torque
//! (the joint-space dynamics are those of the same Lagrangian) make them
//! writable, and only links that need them get them, each with an XML
//! comment:
//! - **A rod borrowed from the parent.** A massless inertia
//!   `J·(1 − e_z e_zᵀ)` about joint `i`'s axis (a thin rod along it) is
//!   invariant under the joint's rotation and gives `Ī·e_z = 0`, so it
//!   moves identically whether fixed to link `i` or to its parent: a link
//!   that breaks the triangle inequality gets the smallest such rod (plus
//!   1 %) and its parent gives it up (expressed in the parent's frame).
//! - **The first link's equivalent body.** The first joint's axis is fixed
//!   in the world, so a revolute first link acts on the joints only
//!   through `Ī_zz` (about the axis at the joint origin) and its first
//!   moment across the axis, `(m·c_x, m·c_y)`; everything else only
//!   changes the reaction at the base. A first link that MuJoCo still
//!   refuses is written with those kept, the mass raised to
//!   [`FIRST_LINK_MIN_MASS`] if below it and an isotropic inertia about
//!   its centre of mass.
//!
//! The Python test `test_mujoco.py` compares MuJoCo's inverse dynamics and
//! mass matrix with coilc's at random states to 1e-9. Any other link
//! MuJoCo cannot take (a point mass, a massless link past the first) is an
//! [`Error::InvalidModel`] naming it.

use std::fmt::Write as _;

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::error::{Error, Result};
use crate::experiment::Plan;
use crate::model::{Body, JointType, Model};

/// Mass given to a revolute first link that has less (kg); see the module
/// docs: it changes no joint torque.
pub const FIRST_LINK_MIN_MASS: f64 = 1e-3;

/// MuJoCo's `mjMINVAL`: masses and principal moments must exceed it.
const MJ_MINVAL: f64 = 1e-15;

/// MuJoCo's integrators (`<option integrator=…>`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MjcfIntegrator {
    /// Semi-implicit Euler (MuJoCo's default; damping implicit).
    #[default]
    Euler,
    /// Implicit in velocity, without the Coriolis derivatives.
    ImplicitFast,
    /// Fully implicit in velocity.
    Implicit,
    /// Fourth-order Runge–Kutta.
    Rk4,
}

impl MjcfIntegrator {
    fn mjcf_name(self) -> &'static str {
        match self {
            MjcfIntegrator::Euler => "Euler",
            MjcfIntegrator::ImplicitFast => "implicitfast",
            MjcfIntegrator::Implicit => "implicit",
            MjcfIntegrator::Rk4 => "RK4",
        }
    }
}

/// A rigid payload welded to the last link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MjcfPayload {
    /// Mass, kg (> 0).
    pub mass: f64,
    /// Centre of mass in the last DH link frame, m.
    pub position: [f64; 3],
    /// Inertia about its own centre of mass, last-link-frame axes, kg·m²
    /// (zeros: a point mass).
    pub inertia: [[f64; 3]; 3],
}

/// What [`to_mjcf`] writes besides the model itself.
#[derive(Debug, Clone, PartialEq)]
pub struct MjcfOptions {
    /// `<option timestep>`, s (> 0): a robot loop steps MuJoCo once per
    /// sample, so this is the sample period h.
    pub timestep: f64,
    /// `<option integrator>`.
    pub integrator: MjcfIntegrator,
    /// Write position limits as joint `range`s (MuJoCo then enforces them
    /// as constraints).
    pub joint_ranges: bool,
    /// Write torque limits as the motors' `ctrlrange` (MuJoCo clamps
    /// `ctrl`); otherwise the motors are unlimited.
    pub torque_limits: bool,
    /// Write dry friction (`frictionloss`); viscous damping follows the
    /// model's friction switch alone.
    pub dry_friction: bool,
    /// A payload body on the last link.
    pub payload: Option<MjcfPayload>,
    /// Visual capsules along the links (no mass, no contacts).
    pub visual: bool,
}

impl Default for MjcfOptions {
    /// 1 ms, Euler, ranges, torque limits, dry friction and visuals on, no
    /// payload.
    fn default() -> Self {
        Self {
            timestep: 1e-3,
            integrator: MjcfIntegrator::Euler,
            joint_ranges: true,
            torque_limits: true,
            dry_friction: true,
            payload: None,
            visual: true,
        }
    }
}

/// The MJCF text of `model` (see the module docs for every element).
/// Errors: a non-positive or non-finite time step, an invalid payload, or a
/// link MuJoCo cannot represent (named).
pub fn to_mjcf(model: &Model, opts: &MjcfOptions) -> Result<String> {
    if !(opts.timestep.is_finite() && opts.timestep > 0.0) {
        return Err(Error::InvalidParameter {
            name: "timestep".into(),
            reason: format!("must be a positive time in s, got {}", opts.timestep),
        });
    }
    if let Some(p) = &opts.payload {
        let finite = p.mass.is_finite()
            && p.position
                .iter()
                .chain(p.inertia.iter().flatten())
                .all(|v| v.is_finite());
        let own = Matrix3::from_fn(|r, c| p.inertia[r][c]);
        let point = own.iter().all(|v| *v == 0.0);
        if let (true, false, Err(why)) = (finite, point, mujoco_accepts(p.mass.max(1.0), &own)) {
            return Err(Error::InvalidParameter {
                name: "payload.inertia".into(),
                reason: format!("MuJoCo cannot take the payload's own inertia: {why}"),
            });
        }
        if !(finite && p.mass > 0.0) {
            return Err(Error::InvalidParameter {
                name: "payload".into(),
                reason: format!(
                    "mass {} kg at {:?} m needs a positive finite mass and finite values",
                    p.mass, p.position
                ),
            });
        }
    }
    let inertials = inertials(model)?;
    let names = body_names(model);
    let mut x = String::new();
    let g = model.gravity_vector();
    let _ = writeln!(
        x,
        "<mujoco model=\"{}\">\n  <!-- written by coilc {} from coilc's model data; \
         qpos[i] is coilc's q[i] -->",
        esc(model.name()),
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        x,
        "  <compiler angle=\"radian\" inertiafromgeom=\"false\" autolimits=\"false\"/>\n  \
         <option timestep=\"{}\" integrator=\"{}\" gravity=\"{}\">\n    \
         <flag contact=\"disable\"/>\n  </option>\n  <worldbody>",
        n(opts.timestep),
        opts.integrator.mjcf_name(),
        v3(&g)
    );
    let root = model.root_rot;
    let dof = model.dof();
    for (i, b) in model.bodies.iter().enumerate() {
        let ind = "  ".repeat(i + 2);
        // The first placement is in the root frame of the recursions,
        // which is turned by `root_rot` in the world.
        let (rot, trans) = if i == 0 {
            (root * b.rot, root * b.trans)
        } else {
            (b.rot, b.trans)
        };
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
        let _ = writeln!(
            x,
            "{ind}<body name=\"{}\" pos=\"{}\" quat=\"{} {} {} {}\">",
            esc(&names[i]),
            v3(&[trans.x, trans.y, trans.z]),
            n(q.w),
            n(q.i),
            n(q.j),
            n(q.k)
        );
        let it = &inertials[i];
        if let Some(note) = &it.note {
            let _ = writeln!(x, "{ind}  <!-- {} -->", esc(note));
        }
        let ic = &it.inertia_com;
        let _ = writeln!(
            x,
            "{ind}  <inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{} {} {} {} {} {}\"/>",
            v3(&it.com),
            n(it.mass),
            n(ic[(0, 0)]),
            n(ic[(1, 1)]),
            n(ic[(2, 2)]),
            n(ic[(0, 1)]),
            n(ic[(0, 2)]),
            n(ic[(1, 2)])
        );
        write_joint(&mut x, &ind, model, i, b, opts);
        if opts.visual {
            write_visual(&mut x, &ind, model, i);
        }
        if i + 1 == dof {
            if let Some(p) = &opts.payload {
                write_payload(&mut x, &ind, b, p);
            }
        }
    }
    for i in (0..dof).rev() {
        let _ = writeln!(x, "{}</body>", "  ".repeat(i + 2));
    }
    let _ = writeln!(x, "  </worldbody>\n  <actuator>");
    for (i, t) in model.torque_limits().iter().enumerate() {
        let range = match (opts.torque_limits, t) {
            (true, Some(t)) => format!("ctrllimited=\"true\" ctrlrange=\"{} {}\"", n(-t), n(*t)),
            _ => "ctrllimited=\"false\"".to_string(),
        };
        let _ = writeln!(
            x,
            "    <motor name=\"motor{}\" joint=\"joint{}\" gear=\"1\" {range}/>",
            i + 1,
            i + 1
        );
    }
    let _ = writeln!(x, "  </actuator>\n</mujoco>");
    Ok(x)
}

/// The MJCF text of an experiment's simulated arm: [`Plan::unloaded_truth`]
/// with the experiment's payload (`[arm] payload`, when its mass is
/// positive) as a body, and the time step set to the experiment's sample
/// period `h`; every other option from `opts` (whose `timestep` and
/// `payload` are replaced).
pub fn experiment_mjcf(plan: &Plan, opts: &MjcfOptions) -> Result<String> {
    let payload = plan
        .resolved
        .arm
        .payload
        .as_ref()
        .filter(|p| p.mass_kg > 0.0)
        .map(|p| MjcfPayload {
            mass: p.mass_kg,
            position: p.position_m,
            inertia: p.inertia_kg_m2.unwrap_or([[0.0; 3]; 3]),
        });
    let opts = MjcfOptions {
        timestep: plan.reference.grid().h(),
        payload,
        ..opts.clone()
    };
    to_mjcf(&plan.unloaded_truth, &opts)
}

/// A body's inertial as MuJoCo gets it.
struct Inertial {
    mass: f64,
    /// Centre of mass in the joint frame, m.
    com: [f64; 3],
    /// Inertia about the centre of mass, joint-frame axes, kg·m².
    inertia_com: Matrix3<f64>,
    /// Why it differs from coilc's link, if it does.
    note: Option<String>,
}

/// Whether MuJoCo's compiler accepts a body with this mass and inertia
/// about its centre (positive mass, positive principal moments obeying
/// the triangle inequality); `Err` says what fails.
fn mujoco_accepts(mass: f64, ic: &Matrix3<f64>) -> std::result::Result<(), String> {
    if mass <= MJ_MINVAL {
        return Err(format!("its mass {mass} kg is not positive"));
    }
    let e = ic.symmetric_eigenvalues();
    if e.iter().any(|&v| v <= MJ_MINVAL) {
        return Err(format!(
            "its principal moments {:.4e}, {:.4e}, {:.4e} kg·m² are not all positive",
            e[0], e[1], e[2]
        ));
    }
    let tol = 1e-12 * e.amax();
    if e[0] + e[1] < e[2] - tol || e[1] + e[2] < e[0] - tol || e[0] + e[2] < e[1] - tol {
        return Err(format!(
            "its principal moments {:.4e}, {:.4e}, {:.4e} kg·m² break the triangle inequality",
            e[0], e[1], e[2]
        ));
    }
    Ok(())
}

/// Inertia about the centre of mass `c = h/m` from the inertia about the
/// frame origin.
fn about_com(m: f64, h: &Vector3<f64>, ibar: &Matrix3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
    let c = if m > 0.0 { h / m } else { Vector3::zeros() };
    let ic = ibar - m * (Matrix3::identity() * c.dot(&c) - c * c.transpose());
    (c, (ic + ic.transpose()) * 0.5)
}

/// Whether principal moments obey the triangle inequality (to rounding).
fn triangle_ok(ic: &Matrix3<f64>) -> bool {
    let e = ic.symmetric_eigenvalues();
    let tol = 1e-12 * e.amax();
    e[0] + e[1] >= e[2] - tol && e[1] + e[2] >= e[0] - tol && e[0] + e[2] >= e[1] - tol
}

/// Every body's inertial as MuJoCo gets it (module docs, "Inertias
/// MuJoCo refuses"): the model's own where MuJoCo accepts it; a link whose
/// principal moments break the triangle inequality borrows a massless
/// "rod" `J·(1 − e_z e_zᵀ)` about its joint axis from its parent; a first
/// link that still cannot be written becomes its equivalent body.
fn inertials(model: &Model) -> Result<Vec<Inertial>> {
    let bs = &model.bodies;
    let mut ibar: Vec<Matrix3<f64>> = bs.iter().map(|b| b.ibar).collect();
    let mut notes: Vec<Vec<String>> = vec![Vec::new(); bs.len()];
    let rod = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
    for i in (1..bs.len()).rev() {
        let (_, ic) = about_com(bs[i].mass, &bs[i].h, &ibar[i]);
        if bs[i].mass <= MJ_MINVAL || triangle_ok(&ic) {
            continue;
        }
        // The smallest rod that restores the inequality (bisection; it
        // holds for a large enough rod), then 1 % more so that MuJoCo's
        // own eigen-decomposition agrees.
        let mut hi = ic.symmetric_eigenvalues().amax().max(1e-12);
        while !triangle_ok(&(ic + rod * hi)) {
            hi *= 2.0;
        }
        let mut lo = 0.0;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if triangle_ok(&(ic + rod * mid)) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let j = hi * 1.01;
        let r = &bs[i].rot;
        ibar[i] += rod * j;
        ibar[i - 1] -= r * rod * r.transpose() * j;
        let link = &model.links()[i].name;
        let parent = &model.links()[i - 1].name;
        notes[i].push(format!(
            "coilc's link `{link}` breaks the triangle inequality; it borrows a massless rod of \
             {} kg m^2 about its joint axis from `{parent}` (moving it changes no joint torque)",
            n(j)
        ));
        notes[i - 1].push(format!("lends a rod of {} kg m^2 to `{link}`", n(j)));
    }
    let mut out = Vec::with_capacity(bs.len());
    for (i, b) in bs.iter().enumerate() {
        let mut it = inertial(model, i, b, &ibar[i])?;
        if let Some(n) = it.note.take() {
            notes[i].push(n);
        }
        if !notes[i].is_empty() {
            it.note = Some(notes[i].join("; "));
        }
        out.push(it);
    }
    Ok(out)
}

fn inertial(model: &Model, i: usize, b: &Body, ibar: &Matrix3<f64>) -> Result<Inertial> {
    let m = b.mass;
    let (c, ic) = about_com(m, &b.h, ibar);
    let why = match mujoco_accepts(m, &ic) {
        Ok(()) => {
            return Ok(Inertial {
                mass: m,
                com: [c.x, c.y, c.z],
                inertia_com: ic,
                note: None,
            })
        }
        Err(why) => why,
    };
    let link = &model.links()[i].name;
    if i != 0 || b.joint != JointType::Revolute {
        return Err(Error::InvalidModel {
            link: Some(i),
            what: format!("MuJoCo cannot represent link `{link}`: {why}"),
        });
    }
    // First revolute link: keep Ī_zz and (h_x, h_y) (module docs).
    let m2 = m.max(FIRST_LINK_MIN_MASS);
    let c2 = Vector3::new(b.h.x / m2, b.h.y / m2, if m > 0.0 { c.z } else { 0.0 });
    let k = ibar[(2, 2)] - m2 * (c2.x * c2.x + c2.y * c2.y);
    let ic2 = Matrix3::identity() * k;
    if let Err(why2) = mujoco_accepts(m2, &ic2) {
        return Err(Error::InvalidModel {
            link: Some(i),
            what: format!(
                "MuJoCo cannot represent link `{link}`: {why}, and no equivalent body exists ({why2})"
            ),
        });
    }
    Ok(Inertial {
        mass: m2,
        com: [c2.x, c2.y, c2.z],
        inertia_com: ic2,
        note: Some(format!(
            "coilc's link `{link}` ({why}) written as a dynamically equivalent body: the first \
             joint's axis is fixed, so only the moment about it ({} kg m^2) and the first moment \
             across it act on the joints; mass {m2} kg, isotropic inertia",
            n(ibar[(2, 2)])
        )),
    })
}

fn write_joint(x: &mut String, ind: &str, model: &Model, i: usize, b: &Body, o: &MjcfOptions) {
    let kind = match b.joint {
        JointType::Revolute => "hinge",
        JointType::Prismatic => "slide",
    };
    let range = match (o.joint_ranges, model.links()[i].limits.position) {
        (true, Some((lo, hi))) => format!("limited=\"true\" range=\"{} {}\"", n(lo), n(hi)),
        _ => "limited=\"false\"".to_string(),
    };
    let [cp, cm] = b.coulomb;
    let (loss, offset) = if o.dry_friction {
        (0.5 * (cp - cm), 0.5 * (cp + cm))
    } else {
        (0.0, 0.0)
    };
    if offset != 0.0 {
        let _ = writeln!(
            x,
            "{ind}  <!-- joint{}: coilc's Coulomb levels {} / {} N m; MuJoCo's dry friction is \
             symmetric: frictionloss {} N m, offset {} N m not represented -->",
            i + 1,
            n(cp),
            n(cm),
            n(loss),
            n(offset)
        );
    }
    let _ = writeln!(
        x,
        "{ind}  <joint name=\"joint{}\" type=\"{kind}\" pos=\"0 0 0\" axis=\"0 0 1\" {range} \
         armature=\"{}\" damping=\"{}\" frictionloss=\"{}\"/>",
        i + 1,
        n(b.armature),
        n(b.viscous),
        n(loss.max(0.0))
    );
}

/// A capsule from the body origin to the next joint's origin (or a sphere
/// when they coincide), for looking at the arm only.
fn write_visual(x: &mut String, ind: &str, model: &Model, i: usize) {
    let next = model
        .bodies
        .get(i + 1)
        .map(|b| b.trans)
        .unwrap_or_else(|| model.tail_trans);
    let attrs = "contype=\"0\" conaffinity=\"0\" group=\"1\" rgba=\"0.7 0.7 0.75 1\"";
    if next.norm() > 1e-6 {
        let _ = writeln!(
            x,
            "{ind}  <geom type=\"capsule\" size=\"0.03\" fromto=\"0 0 0 {}\" {attrs}/>",
            v3(&[next.x, next.y, next.z])
        );
    } else {
        let _ = writeln!(x, "{ind}  <geom type=\"sphere\" size=\"0.04\" {attrs}/>");
    }
}

fn write_payload(x: &mut String, ind: &str, b: &Body, p: &MjcfPayload) {
    // The payload is given in the DH link frame; the body is in the joint
    // frame: p_joint = to_link_rot·p + to_link_trans, and the inertia
    // turns with to_link_rot.
    let pos = b.to_link_rot * Vector3::from(p.position) + b.to_link_trans;
    let r = b.to_link_rot;
    let i = r * Matrix3::from_fn(|a, c| p.inertia[a][c]) * r.transpose();
    let i = (i + i.transpose()) * 0.5;
    // A point mass: MuJoCo takes zero moments only as `diaginertia` (a
    // welded body need not have inertia of its own).
    let inertia = if i.iter().all(|v| *v == 0.0) {
        "diaginertia=\"0 0 0\"".to_string()
    } else {
        format!(
            "fullinertia=\"{} {} {} {} {} {}\"",
            n(i[(0, 0)]),
            n(i[(1, 1)]),
            n(i[(2, 2)]),
            n(i[(0, 1)]),
            n(i[(0, 2)]),
            n(i[(1, 2)])
        )
    };
    let _ = writeln!(
        x,
        "{ind}  <body name=\"payload\" pos=\"{}\">\n{ind}    <inertial pos=\"0 0 0\" mass=\"{}\" \
         {inertia}/>\n{ind}  </body>",
        v3(&[pos.x, pos.y, pos.z]),
        n(p.mass),
    );
}

/// Link names as body names when they are unique, non-empty and not
/// `payload`; otherwise `link1` … `linkN` for all.
fn body_names(model: &Model) -> Vec<String> {
    let given: Vec<String> = model.links().iter().map(|l| l.name.clone()).collect();
    let unique = given
        .iter()
        .enumerate()
        .all(|(i, s)| !s.is_empty() && s != "payload" && !given[..i].contains(s));
    if unique {
        given
    } else {
        (1..=given.len()).map(|i| format!("link{i}")).collect()
    }
}

/// A number that reads back to the same `f64` (shortest round-trip form).
fn n(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v:?}")
    }
}

fn v3(v: &[f64; 3]) -> String {
    format!("{} {} {}", n(v[0]), n(v[1]), n(v[2]))
}

/// XML text escaping for attribute values and comments (`--` cannot
/// appear in a comment).
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace("--", "- -")
}

#[cfg(test)]
mod tests {
    //! The export read back with an XML parser: every number MuJoCo gets is
    //! compared with coilc's own model, and the body chain composed from
    //! the written `pos`/`quat` and hinge motions reproduces coilc's
    //! forward kinematics.
    use super::*;
    use crate::{forward_kinematics, models, Data};
    use approx::assert_relative_eq;
    use nalgebra::{Matrix4, Quaternion};

    fn nums(node: roxmltree::Node, attr: &str) -> Vec<f64> {
        node.attribute(attr)
            .unwrap_or_else(|| panic!("{} has no `{attr}`", node.tag_name().name()))
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect()
    }

    fn bodies<'a>(doc: &'a roxmltree::Document) -> Vec<roxmltree::Node<'a, 'a>> {
        doc.descendants()
            .filter(|n| n.has_tag_name("body") && n.attribute("name") != Some("payload"))
            .collect()
    }

    fn child<'a>(n: roxmltree::Node<'a, 'a>, tag: &str) -> roxmltree::Node<'a, 'a> {
        n.children().find(|c| c.has_tag_name(tag)).unwrap()
    }

    /// Mass, first moment and inertia about the joint-frame origin of a
    /// written body.
    fn read_inertial(b: roxmltree::Node) -> (f64, Vector3<f64>, Matrix3<f64>) {
        let i = child(b, "inertial");
        let m = nums(i, "mass")[0];
        let c = Vector3::from_column_slice(&nums(i, "pos"));
        let f = nums(i, "fullinertia");
        let ic = Matrix3::new(f[0], f[3], f[4], f[3], f[1], f[5], f[4], f[5], f[2]);
        let ibar = ic + m * (Matrix3::identity() * c.dot(&c) - c * c.transpose());
        (m, c * m, ibar)
    }

    #[test]
    fn masses_inertias_motors_and_limits_are_coilcs() {
        let model = models::puma560();
        let xml = to_mjcf(&model, &MjcfOptions::default()).unwrap();
        let doc = roxmltree::Document::parse(&xml).expect("the MJCF is well-formed XML");
        let bs = bodies(&doc);
        assert_eq!(bs.len(), 6);
        let tl = model.torque_limits();
        let motors: Vec<_> = doc
            .descendants()
            .filter(|n| n.has_tag_name("motor"))
            .collect();
        assert_eq!(motors.len(), 6);
        // Walking from the tip: what each link differs from coilc's by,
        // after adding back what it lent its child, is a massless rod
        // J·(1 − e_z e_zᵀ) about its own axis (J ≥ 0), the only change the
        // export may make (it moves no joint torque).
        let mut lent = Matrix3::zeros();
        let mut rods = 0;
        for i in (0..6).rev() {
            let (m, h, ibar) = read_inertial(bs[i]);
            let body = &model.bodies[i];
            let d = ibar - body.ibar + lent;
            if i == 0 {
                // The PUMA's link 1 has no mass: the equivalent body keeps
                // what acts on the joints.
                assert_eq!(body.mass, 0.0);
                assert_relative_eq!(m, FIRST_LINK_MIN_MASS);
                assert_relative_eq!(d[(2, 2)], 0.0, epsilon = 1e-14);
                assert_relative_eq!(h.x, body.h.x, epsilon = 1e-15);
                assert_relative_eq!(h.y, body.h.y, epsilon = 1e-15);
                break;
            }
            assert_relative_eq!(m, body.mass, max_relative = 1e-15);
            assert_relative_eq!(h, body.h, epsilon = 1e-14);
            let j = d[(0, 0)];
            let rod = Matrix3::new(j, 0.0, 0.0, 0.0, j, 0.0, 0.0, 0.0, 0.0);
            assert!(j >= -1e-15, "link {}: {d}", i + 1);
            assert_relative_eq!(d, rod, epsilon = 1e-13);
            rods += usize::from(j > 1e-12);
            lent = body.rot * rod * body.rot.transpose();
        }
        // The consensus set's link 3 breaks the triangle inequality
        // (0.066 + 0.0125 < 0.086 kg·m²): exactly one rod.
        assert_eq!(rods, 1);
        assert!(xml.contains("`link3` breaks the triangle inequality"));
        for (i, b) in bs.iter().enumerate() {
            let j = child(*b, "joint");
            assert_eq!(j.attribute("type"), Some("hinge"));
            assert_eq!(nums(j, "axis"), vec![0.0, 0.0, 1.0]);
            let g = model.links()[i].motor.gear_ratio;
            let mo = model.links()[i].motor;
            assert_relative_eq!(
                nums(j, "armature")[0],
                g * g * mo.inertia,
                max_relative = 1e-14
            );
            assert_relative_eq!(
                nums(j, "damping")[0],
                g * g * mo.viscous,
                max_relative = 1e-14
            );
            assert_relative_eq!(
                nums(j, "frictionloss")[0],
                g.abs() * (mo.coulomb[0] - mo.coulomb[1]) / 2.0,
                max_relative = 1e-14
            );
            let (lo, hi) = model.links()[i].limits.position.unwrap();
            assert_eq!(nums(j, "range"), vec![lo, hi]);
            assert_eq!(motors[i].attribute("joint"), j.attribute("name"));
            match tl[i] {
                Some(t) => assert_eq!(nums(motors[i], "ctrlrange"), vec![-t, t]),
                None => assert_eq!(motors[i].attribute("ctrllimited"), Some("false")),
            }
        }
        let opt = doc
            .descendants()
            .find(|n| n.has_tag_name("option"))
            .unwrap();
        assert_eq!(nums(opt, "timestep"), vec![1e-3]);
        assert_eq!(nums(opt, "gravity"), model.gravity_vector().to_vec());
    }

    #[test]
    fn switches_off_write_zeros_and_unlimited_joints() {
        let model = models::puma560().with_friction(false).with_armature(false);
        let opts = MjcfOptions {
            joint_ranges: false,
            torque_limits: false,
            visual: false,
            ..MjcfOptions::default()
        };
        let xml = to_mjcf(&model, &opts).unwrap();
        let doc = roxmltree::Document::parse(&xml).unwrap();
        for j in doc.descendants().filter(|n| n.has_tag_name("joint")) {
            for a in ["armature", "damping", "frictionloss"] {
                assert_eq!(nums(j, a), vec![0.0], "{a}");
            }
            assert_eq!(j.attribute("limited"), Some("false"));
        }
        assert!(doc.descendants().all(|n| !n.has_tag_name("geom")));
        for m in doc.descendants().filter(|n| n.has_tag_name("motor")) {
            assert_eq!(m.attribute("ctrllimited"), Some("false"));
        }
    }

    /// World pose of every written body at `q`: the chain of `pos`, `quat`
    /// and `Rz(q)` (hinge about the body's z).
    fn chain(doc: &roxmltree::Document, q: &[f64]) -> Vec<Matrix4<f64>> {
        let mut t = Matrix4::identity();
        bodies(doc)
            .iter()
            .zip(q)
            .map(|(b, &qi)| {
                let p = nums(*b, "pos");
                let w = nums(*b, "quat");
                let r = UnitQuaternion::from_quaternion(Quaternion::new(w[0], w[1], w[2], w[3]));
                let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), qi);
                let m = r.to_rotation_matrix() * rz;
                t *= crate::model::homogeneous(m.matrix(), &Vector3::new(p[0], p[1], p[2]));
                t
            })
            .collect()
    }

    #[test]
    fn the_written_chain_reproduces_forward_kinematics() {
        // A DH arm and a URDF arm (general joints, turned root frame).
        let urdf = crate::urdf::load_str(
            include_str!("../data/arms/puma560.urdf"),
            "puma560.urdf",
            &crate::urdf::UrdfOptions::default(),
        )
        .unwrap();
        for model in [models::puma560(), urdf] {
            let xml = to_mjcf(&model, &MjcfOptions::default()).unwrap();
            let doc = roxmltree::Document::parse(&xml).unwrap();
            let mut data = Data::new(&model);
            for q in [
                [0.0; 6],
                [0.3, -1.1, 2.0, 0.7, -0.4, 1.9],
                [-2.0, 0.5, -0.3, 3.0, 1.2, -0.8],
            ] {
                forward_kinematics(&model, &mut data, &q).unwrap();
                for (i, t) in chain(&doc, &q).iter().enumerate() {
                    let b = &model.bodies[i];
                    let to_link = crate::model::homogeneous(&b.to_link_rot, &b.to_link_trans);
                    assert_relative_eq!(t * to_link, data.link_poses()[i], epsilon = 1e-12);
                }
            }
        }
    }

    #[test]
    fn a_payload_becomes_a_body_in_the_joint_frame() {
        let model = models::puma560();
        let p = MjcfPayload {
            mass: 2.5,
            position: [0.01, -0.02, 0.2],
            inertia: [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.03]],
        };
        let xml = to_mjcf(
            &model,
            &MjcfOptions {
                payload: Some(p),
                ..MjcfOptions::default()
            },
        )
        .unwrap();
        let doc = roxmltree::Document::parse(&xml).unwrap();
        let pb = doc
            .descendants()
            .find(|n| n.attribute("name") == Some("payload"))
            .unwrap();
        assert_eq!(pb.parent().unwrap().attribute("name"), Some("link6"));
        // The payload body plus link 6 is coilc's link 6 with the payload
        // merged (`with_payload` adds the point mass; the own inertia is
        // added by hand as an experiment does).
        let (m6, h6, i6) = read_inertial(pb.parent().unwrap());
        let (mp, hp_local, ip_local) = read_inertial(pb);
        let pos = Vector3::from_column_slice(&nums(pb, "pos"));
        let hp = hp_local + mp * pos;
        let ip = ip_local + mp * (Matrix3::identity() * pos.dot(&pos) - pos * pos.transpose());
        let mut b = model.with_payload(p.mass, p.position).unwrap().to_builder();
        let l = b.link_mut(5).unwrap();
        for r in 0..3 {
            for c in 0..3 {
                l.inertia[r][c] += p.inertia[r][c];
            }
        }
        let merged = b.build().unwrap();
        let want = &merged.bodies[5];
        assert_relative_eq!(m6 + mp, want.mass, max_relative = 1e-14);
        assert_relative_eq!(h6 + hp, want.h, epsilon = 1e-13);
        assert_relative_eq!(i6 + ip, want.ibar, epsilon = 1e-13);
    }

    #[test]
    fn experiment_export_takes_h_and_the_payload() {
        let ex = crate::experiment::example("paper").unwrap();
        let (exp, src) = crate::experiment::parse("paper", ex.toml, &[]).unwrap();
        let plan = crate::experiment::build(&exp, &src, std::path::Path::new(".")).unwrap();
        let xml = experiment_mjcf(&plan, &MjcfOptions::default()).unwrap();
        let doc = roxmltree::Document::parse(&xml).unwrap();
        let opt = doc
            .descendants()
            .find(|n| n.has_tag_name("option"))
            .unwrap();
        assert_eq!(nums(opt, "timestep"), vec![plan.reference.grid().h()]);
        let pb = doc
            .descendants()
            .find(|n| n.attribute("name") == Some("payload"))
            .unwrap();
        let pay = plan.resolved.arm.payload.as_ref().unwrap();
        assert_eq!(nums(child(pb, "inertial"), "mass"), vec![pay.mass_kg]);
        // A point mass (the paper's payload has no inertia of its own).
        assert_eq!(nums(child(pb, "inertial"), "diaginertia"), vec![0.0; 3]);
        // The unloaded truth plus the payload is the truth.
        let again = plan
            .unloaded_truth
            .with_payload(pay.mass_kg, pay.position_m)
            .unwrap();
        assert_relative_eq!(
            again.bodies[5].ibar,
            plan.truth.bodies[5].ibar,
            epsilon = 1e-15
        );
        assert_eq!(again.bodies[5].mass, plan.truth.bodies[5].mass);
        // Torque limits are the experiment's (Table 1), not the model's.
        let motors: Vec<_> = doc
            .descendants()
            .filter(|n| n.has_tag_name("motor"))
            .collect();
        assert_eq!(nums(motors[1], "ctrlrange"), vec![-180.0, 180.0]);
    }

    #[test]
    fn unrepresentable_links_and_bad_options_are_refused_by_name() {
        // A point mass on link 3: no positive principal moment.
        let mut b = models::puma560().to_builder();
        b.link_mut(2).unwrap().inertia = [[0.0; 3]; 3];
        let m = b.build().unwrap();
        let e = to_mjcf(&m, &MjcfOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("link3") && e.contains("principal moments"),
            "{e}"
        );
        let e = to_mjcf(
            &models::puma560(),
            &MjcfOptions {
                timestep: 0.0,
                ..MjcfOptions::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("timestep"), "{e}");
        let e = to_mjcf(
            &models::puma560(),
            &MjcfOptions {
                payload: Some(MjcfPayload {
                    mass: f64::NAN,
                    position: [0.0; 3],
                    inertia: [[0.0; 3]; 3],
                }),
                ..MjcfOptions::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("payload"), "{e}");
    }

    #[test]
    fn names_are_escaped() {
        let m = models::puma560().renamed("a<b & \"c\" -- d");
        let xml = to_mjcf(&m, &MjcfOptions::default()).unwrap();
        let doc = roxmltree::Document::parse(&xml).unwrap();
        assert_eq!(
            doc.root_element().attribute("model"),
            Some("a<b & \"c\" - - d")
        );
    }
}
