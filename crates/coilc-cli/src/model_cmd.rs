//! `coilc model list | show | eval | export`: inspecting the built-in
//! models and URDF files, and writing them for other tools (MJCF).
//!
//! Every command writes to the `out` it is given (stdout in the binary) and
//! returns errors instead of printing them; `main.rs` prints the chain.

use std::io::Write;

use anyhow::{anyhow, bail, Context, Result};
use coilc::{models, CoulombLaw, Data, DhConvention, JointType, Model};
use nalgebra::Matrix4;
use serde::Serialize;

use crate::cli::{EvalArgs, ExportArgs, ModelArgs, ModelCommand};

/// Runs one `model` sub-command.
pub fn run(args: ModelArgs, out: &mut dyn Write) -> Result<()> {
    match args.command {
        ModelCommand::List => list(out),
        ModelCommand::Show { name, tip } => {
            let model = load_with(&name, tip.as_deref())?;
            show(&model, out)
        }
        ModelCommand::Eval(eval_args) => eval(&eval_args, out),
        ModelCommand::Export(a) => export(&a, out),
    }
}

/// `coilc model export … --mjcf`: the MJCF text to `--out` (atomically) or
/// to `out`.
fn export(a: &ExportArgs, out: &mut dyn Write) -> Result<()> {
    use coilc::mjcf::{MjcfIntegrator as I, MjcfOptions};
    let integrator = match a.integrator.as_str() {
        "implicitfast" => I::ImplicitFast,
        "implicit" => I::Implicit,
        "rk4" => I::Rk4,
        _ => I::Euler,
    };
    let opts = MjcfOptions {
        timestep: a.timestep.unwrap_or(1e-3),
        integrator,
        joint_ranges: !a.no_ranges,
        torque_limits: !a.no_torque_limits,
        dry_friction: !a.no_dry_friction,
        payload: None,
        visual: !a.no_visual,
    };
    let rigid = |m: Model| {
        if a.rigid {
            m.with_friction(false).with_armature(false)
        } else {
            m
        }
    };
    let xml = if a.name.to_ascii_lowercase().ends_with(".toml") {
        if a.tip.is_some() {
            bail!(
                "--tip applies to URDF files only; '{}' is an experiment file",
                a.name
            );
        }
        if a.timestep.is_some() {
            bail!("--timestep does not apply to an experiment file: its time step is the experiment's h");
        }
        let mut plan = coilc::experiment::prepare(std::path::Path::new(&a.name), &[])
            .map_err(|p| anyhow!("{p}"))?;
        plan.unloaded_truth = rigid(plan.unloaded_truth);
        coilc::mjcf::experiment_mjcf(&plan, &opts)
            .with_context(|| format!("exporting the simulated arm of {}", a.name))?
    } else {
        let model = rigid(load_with(&a.name, a.tip.as_deref())?);
        coilc::mjcf::to_mjcf(&model, &opts).with_context(|| format!("exporting {}", a.name))?
    };
    match &a.out {
        Some(path) => coilc::persist::write_atomic(path, xml.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?,
        None => out.write_all(xml.as_bytes())?,
    }
    Ok(())
}

/// A built-in model by name; the error lists the valid names.
pub fn load(name: &str) -> Result<Model> {
    models::by_name(name).ok_or_else(|| {
        anyhow!(
            "unknown model '{name}'; valid names: {}, or the path of a URDF file (*.urdf)",
            models::NAMES.join(", ")
        )
    })
}

/// Whether a model argument names a URDF file rather than a built-in
/// model: it ends in `.urdf` (any case).
pub fn is_urdf_path(name: &str) -> bool {
    name.to_ascii_lowercase().ends_with(".urdf")
}

/// A built-in model, or a URDF file loaded with `tip` (see
/// [`coilc::urdf::load_file`]); `tip` is refused for built-in models.
pub fn load_with(name: &str, tip: Option<&str>) -> Result<Model> {
    if is_urdf_path(name) {
        let options = coilc::urdf::UrdfOptions {
            tip: tip.map(str::to_string),
            rigid: false,
        };
        Ok(coilc::urdf::load_file(name, &options)?)
    } else if tip.is_some() {
        bail!("--tip applies to URDF files only; '{name}' is a built-in model")
    } else {
        load(name)
    }
}

/// One line about a built-in model (empty for a name this table lacks).
fn description(name: &str) -> &'static str {
    match name {
        "puma560" => {
            "PUMA 560, Corke & Armstrong-Hélouvry 1994 consensus set (RTB Puma560), \
             pedestal, armature and friction"
        }
        "puma560-akb" => {
            "PUMA 560, Armstrong, Khatib & Burdick 1986 set in its own joint coordinates, \
             armature, no friction"
        }
        "puma560-akb-mapped" => {
            "the AKB set in puma560's joint coordinates (q_akb = q + [0, π, π, 0, 0, π]), \
             on the pedestal"
        }
        "planar2r" => "two-link planar arm in the vertical x–y plane, 1 m links, 1 kg tip masses",
        _ => "",
    }
}

fn convention_word(c: DhConvention) -> &'static str {
    match c {
        DhConvention::Standard => "standard",
        DhConvention::Modified => "modified",
    }
}

fn list(out: &mut dyn Write) -> Result<()> {
    let rows = models::NAMES
        .iter()
        .map(|&name| {
            let m = load(name)?;
            Ok(vec![
                name.to_string(),
                m.dof().to_string(),
                format!("{} DH", convention_word(m.convention())),
                description(name).to_string(),
            ])
        })
        .collect::<Result<Vec<_>>>()?;
    write_table(
        out,
        &["name", "joints", "kinematics", "description"],
        &rows,
        4,
    )
}

// ---------------------------------------------------------------- show ----

fn show(model: &Model, out: &mut dyn Write) -> Result<()> {
    let links = model.links();
    let modified = model.convention() == DhConvention::Modified;
    writeln!(out, "model: {}", model.name())?;
    writeln!(out, "joints: {}", model.dof())?;
    if !model.is_dh() {
        return show_general(model, out);
    }
    match model.convention() {
        DhConvention::Standard => writeln!(
            out,
            "convention: standard DH, T(i-1,i) = Rz(θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i); \
             joint i moves about z_(i-1)"
        )?,
        DhConvention::Modified => writeln!(
            out,
            "convention: modified DH (Craig), T(i-1,i) = Rx(α_(i-1))·Tx(a_(i-1))·Rz(θ_i)·Tz(d_i); \
             joint i moves about z_i; row i holds a_(i-1) and α_(i-1)"
        )?,
    }
    writeln!(out, "gravity (m/s²): {}", num_list(&model.gravity_vector()))?;
    write_transform(out, "base transform (world ← frame 0, m)", model.base())?;
    write_transform(
        out,
        "tool transform (last link frame ← tool, m)",
        model.tool(),
    )?;
    let all_friction_zero = links
        .iter()
        .all(|l| l.motor.viscous == 0.0 && l.motor.coulomb == [0.0, 0.0]);
    let law = match model.coulomb_law() {
        CoulombLaw::Discontinuous => "discontinuous Coulomb law".to_string(),
        CoulombLaw::Tanh { v_s } => format!("tanh Coulomb law, v_s = {} rad/s", num(v_s)),
        CoulombLaw::TanhSymmetric { v_s } => {
            format!("symmetric tanh Coulomb law, v_s = {} rad/s", num(v_s))
        }
    };
    writeln!(
        out,
        "friction (link side G²·B·q̇ + |G|·Tc±): {}",
        match (model.friction_enabled(), all_friction_zero) {
            (false, _) => "off".to_string(),
            (true, true) => "on (all coefficients are zero)".to_string(),
            (true, false) => format!("on, {law}"),
        }
    )?;
    writeln!(
        out,
        "armature (link side G²·Jm): {}",
        if model.armature_enabled() {
            "on"
        } else {
            "off"
        }
    )?;

    // Kinematic table.
    writeln!(out)?;
    let (a_head, alpha_head) = if modified {
        ("a_(i-1) (m)", "α_(i-1) (rad)")
    } else {
        ("a (m)", "α (rad)")
    };
    writeln!(
        out,
        "kinematics ({} DH; revolute θ = q + offset, prismatic d = q + offset{}):",
        convention_word(model.convention()),
        if modified {
            "; a and α are a_(i-1), α_(i-1)"
        } else {
            ""
        }
    )?;
    let rows: Vec<Vec<String>> = links
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let (kind, d, theta) = match l.joint {
                JointType::Revolute => ("revolute", num(l.dh.d), variable(l.dh.offset)),
                JointType::Prismatic => ("prismatic", variable(l.dh.offset), num(l.dh.theta)),
            };
            vec![
                (i + 1).to_string(),
                l.name.clone(),
                kind.to_string(),
                num(l.dh.a),
                num(l.dh.alpha),
                d,
                theta,
            ]
        })
        .collect();
    write_table(
        out,
        &[
            "joint", "name", "type", a_head, alpha_head, "d (m)", "θ (rad)",
        ],
        &rows,
        3,
    )?;

    show_inertial_and_limits(model, out)
}

/// `show` for a model with general joint origins (a URDF file): the origin
/// and axis of every joint instead of a DH table, and the fixed frames.
fn show_general(model: &Model, out: &mut dyn Write) -> Result<()> {
    writeln!(
        out,
        "kinematics: general joint origins (URDF): T(i-1,i) = Trans(xyz)·Rz(yaw)·Ry(pitch)·Rx(roll), \
         then a rotation about (revolute) or a translation along (prismatic) the axis"
    )?;
    writeln!(out, "gravity (m/s²): {}", num_list(&model.gravity_vector()))?;
    write_transform(
        out,
        "tool transform (last link frame ← tip, m)",
        model.tool(),
    )?;
    writeln!(
        out,
        "friction (viscous d·q̇ + Coulomb f·sign(q̇)): {}",
        on_off(model.friction_enabled())
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "joints (origin in the parent link frame; each joint moves the link named):"
    )?;
    let rows: Vec<Vec<String>> = model
        .links()
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let (xyz, rpy, axis) = match model.joint_origin(i) {
                Some(o) => (
                    num_list(&o.translation),
                    num_list(&o.rpy()),
                    num_list(&o.axis),
                ),
                None => ("DH".to_string(), String::new(), String::new()),
            };
            let kind = match l.joint {
                JointType::Revolute => "revolute",
                JointType::Prismatic => "prismatic",
            };
            vec![
                (i + 1).to_string(),
                l.name.clone(),
                kind.to_string(),
                xyz,
                rpy,
                axis,
            ]
        })
        .collect();
    write_table(
        out,
        &["joint", "link", "type", "xyz (m)", "rpy (rad)", "axis"],
        &rows,
        3,
    )?;
    writeln!(out)?;
    if model.frames().is_empty() {
        writeln!(out, "fixed frames: none")?;
    } else {
        writeln!(
            out,
            "fixed frames (links merged rigidly into a moving link or the world):"
        )?;
        let rows: Vec<Vec<String>> = model
            .frames()
            .iter()
            .map(|f| {
                let t = f.transform();
                vec![
                    f.name().to_string(),
                    f.parent()
                        .map_or_else(|| "world".to_string(), |p| model.links()[p].name.clone()),
                    num_list(&[t[(0, 3)], t[(1, 3)], t[(2, 3)]]),
                ]
            })
            .collect();
        write_table(out, &["frame", "fixed to", "position (m)"], &rows, 2)?;
    }
    show_inertial_and_limits(model, out)
}

/// The parts of `show` common to DH and general models.
fn show_inertial_and_limits(model: &Model, out: &mut dyn Write) -> Result<()> {
    let links = model.links();
    // Inertial parameters.
    writeln!(out)?;
    writeln!(
        out,
        "mass and centre of mass (link frame; inertia about the centre of mass, link-frame axes):"
    )?;
    let rows: Vec<Vec<String>> = links
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let mut r = vec![(i + 1).to_string(), num(l.mass)];
            r.extend(l.com.iter().map(|&c| num(c)));
            r.extend(l.inertia.iter().map(|row| num_list(row)));
            r
        })
        .collect();
    write_table(
        out,
        &[
            "joint",
            "mass (kg)",
            "com x (m)",
            "com y (m)",
            "com z (m)",
            "inertia row 1 (kg·m²)",
            "row 2",
            "row 3",
        ],
        &rows,
        1,
    )?;

    // Motors.
    writeln!(out)?;
    writeln!(
        out,
        "motors (motor side: gear ratio G, rotor inertia Jm, viscous B, Coulomb Tc±; link-side armature G²·Jm):"
    )?;
    let rows: Vec<Vec<String>> = links
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let m = &l.motor;
            vec![
                (i + 1).to_string(),
                num(m.gear_ratio),
                num(m.inertia),
                num(m.viscous),
                num(m.coulomb[0]),
                num(m.coulomb[1]),
                num(m.gear_ratio * m.gear_ratio * m.inertia),
            ]
        })
        .collect();
    write_table(
        out,
        &[
            "joint",
            "G",
            "Jm (kg·m²)",
            "B (N·m·s/rad)",
            "Tc+ (N·m)",
            "Tc- (N·m)",
            "G²·Jm (kg·m²)",
        ],
        &rows,
        1,
    )?;

    // Limits.
    writeln!(out)?;
    writeln!(
        out,
        "limits (prismatic joints: m, m/s, N; \"none\" = unlimited):"
    )?;
    let none = || "none".to_string();
    let rows: Vec<Vec<String>> = links
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let lim = &l.limits;
            let deg = match (l.joint, lim.position) {
                (JointType::Revolute, Some((lo, hi))) => {
                    format!("[{}, {}]", num(lo.to_degrees()), num(hi.to_degrees()))
                }
                (JointType::Prismatic, Some(_)) => "n/a".to_string(),
                (_, None) => none(),
            };
            vec![
                (i + 1).to_string(),
                lim.position
                    .map_or_else(none, |(lo, hi)| format!("[{}, {}]", num(lo), num(hi))),
                deg,
                lim.velocity.map_or_else(none, num),
                lim.torque.map_or_else(none, num),
            ]
        })
        .collect();
    write_table(
        out,
        &[
            "joint",
            "position (rad)",
            "position (deg)",
            "velocity (rad/s)",
            "torque (N·m)",
        ],
        &rows,
        1,
    )?;

    // Consistency findings: reported, never fatal.
    writeln!(out)?;
    if model.warnings().is_empty() {
        writeln!(out, "consistency warnings: none")?;
    } else {
        writeln!(
            out,
            "consistency warnings ({}; accepted when the model was built, not errors):",
            model.warnings().len()
        )?;
        for w in model.warnings() {
            writeln!(out, "  warning: {w}")?;
        }
    }
    Ok(())
}

/// `q`, `q + 3.14159` or `q - 1.5`: a DH variable with its offset.
fn variable(offset: f64) -> String {
    if offset == 0.0 {
        "q".to_string()
    } else if offset > 0.0 {
        format!("q + {}", num(offset))
    } else {
        format!("q - {}", num(-offset))
    }
}

fn write_transform(out: &mut dyn Write, what: &str, t: &Matrix4<f64>) -> Result<()> {
    if *t == Matrix4::identity() {
        writeln!(out, "{what}: identity")?;
    } else {
        writeln!(out, "{what}:")?;
        for r in 0..4 {
            let row: Vec<String> = (0..4).map(|c| format!("{:>12}", num(t[(r, c)]))).collect();
            writeln!(out, "  {}", row.join(" "))?;
        }
    }
    Ok(())
}

// ---------------------------------------------------------------- eval ----

/// The JSON output of `coilc model eval --json`: one object, matrices as
/// nested row-major arrays, SI units (rad, rad/s, rad/s², N·m, kg·m², m).
#[derive(Debug, Serialize)]
struct EvalReport {
    /// The model's name.
    model: String,
    /// Whether friction and armature were switched off (`--rigid`).
    rigid: bool,
    /// The state as evaluated (missing `--qd`/`--qdd` as zeros; `tau` null
    /// without `--tau`).
    input: EvalInput,
    /// Inverse dynamics `τ = M q̈ + C q̇ + g + τ_f` at (q, q̇, q̈), N·m.
    tau: Vec<f64>,
    /// `M(q)` (with armature unless rigid), kg·m².
    mass_matrix: Vec<Vec<f64>>,
    /// `g(q)`, the torque that holds the arm still, N·m.
    gravity: Vec<f64>,
    /// `C(q, q̇)·q̇`, N·m (no friction).
    coriolis: Vec<f64>,
    /// Joint friction `τ_f(q̇)`, N·m (zero when rigid).
    friction_torque: Vec<f64>,
    /// Forward dynamics at (q, q̇, `--tau`), rad/s²; null without `--tau`.
    qdd: Option<Vec<f64>>,
    /// Tool pose, world ← tool, homogeneous 4×4 (m).
    pose: Vec<Vec<f64>>,
}

#[derive(Debug, Serialize)]
struct EvalInput {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    tau: Option<Vec<f64>>,
}

fn eval(args: &EvalArgs, out: &mut dyn Write) -> Result<()> {
    let model = load_with(&args.name, args.tip.as_deref())?;
    if is_urdf_path(&args.name) {
        // Warnings go to stderr, so that `--json` output stays pure JSON.
        for w in model.warnings() {
            eprintln!("warning: {}: {w}", args.name);
        }
    }
    let model = if args.rigid {
        model.with_friction(false).with_armature(false)
    } else {
        model
    };
    let n = model.dof();
    let q = parse_vector("--q", &args.q, &model)?;
    let optional = |flag: &str, text: &Option<String>| -> Result<Option<Vec<f64>>> {
        text.as_deref()
            .map(|t| parse_vector(flag, t, &model))
            .transpose()
    };
    let qd = optional("--qd", &args.qd)?.unwrap_or_else(|| vec![0.0; n]);
    let qdd = optional("--qdd", &args.qdd)?.unwrap_or_else(|| vec![0.0; n]);
    let tau_in = optional("--tau", &args.tau)?;

    let mut data = Data::new(&model);
    let tau = coilc::rnea(&model, &mut data, &q, &qd, &qdd)
        .context("inverse dynamics (RNEA)")?
        .to_vec();
    let m = coilc::crba(&model, &mut data, &q).context("mass matrix (CRBA)")?;
    let mass_matrix: Vec<Vec<f64>> = (0..n)
        .map(|r| (0..n).map(|c| m[(r, c)]).collect())
        .collect();
    let gravity = coilc::gravity(&model, &mut data, &q)
        .context("gravity torque")?
        .to_vec();
    let coriolis = coilc::coriolis(&model, &mut data, &q, &qd)
        .context("Coriolis vector")?
        .to_vec();
    let mut friction_torque = vec![0.0; n];
    coilc::joint_friction(&model, &qd, &mut friction_torque);
    let qdd_fd = match &tau_in {
        Some(t) => Some(
            coilc::aba(&model, &mut data, &q, &qd, t)
                .context("forward dynamics (ABA)")?
                .to_vec(),
        ),
        None => None,
    };
    let mut p = *coilc::forward_kinematics(&model, &mut data, &q).context("forward kinematics")?;
    if let Some(f) = &args.frame {
        p = model.frame_pose(&data, f).ok_or_else(|| {
            let mut names: Vec<&str> = model.links().iter().map(|l| l.name.as_str()).collect();
            names.extend(model.frames().iter().map(|f| f.name()));
            anyhow!(
                "--frame '{f}' is not a link or frame of {}; valid names: {}",
                model.name(),
                names.join(", ")
            )
        })?;
    }
    let pose = (0..4)
        .map(|r| (0..4).map(|c| p[(r, c)]).collect())
        .collect();

    // Finite inputs can still overflow (e.g. --tau 1e308): refuse rather
    // than print NaN or null.
    let flat_m: Vec<f64> = mass_matrix.iter().flatten().copied().collect();
    let results: [(&str, &[f64]); 5] = [
        ("mass matrix", &flat_m),
        ("inverse dynamics", &tau),
        ("gravity", &gravity),
        ("Coriolis vector", &coriolis),
        ("forward dynamics", qdd_fd.as_deref().unwrap_or(&[])),
    ];
    for (what, v) in results {
        if let Some(j) = v.iter().position(|x| !x.is_finite()) {
            anyhow::bail!(
                "{what} is not finite (entry {}): the input is out of range for {}",
                j + 1,
                model.name()
            );
        }
    }
    let report = EvalReport {
        model: model.name().to_string(),
        rigid: args.rigid,
        input: EvalInput {
            q,
            qd,
            qdd,
            tau: tau_in,
        },
        tau,
        mass_matrix,
        gravity,
        coriolis,
        friction_torque,
        qdd: qdd_fd,
        pose,
    };
    if args.json {
        serde_json::to_writer(&mut *out, &report)?;
        writeln!(out)?;
        Ok(())
    } else {
        write_eval_text(&model, &report, out)
    }
}

/// Parses a comma-separated vector of `model.dof()` finite numbers; errors
/// name the flag and the entry (counted from 1).
fn parse_vector(flag: &str, text: &str, model: &Model) -> Result<Vec<f64>> {
    let entries: Vec<&str> = text.split(',').map(str::trim).collect();
    let values = entries
        .iter()
        .enumerate()
        .map(|(i, s)| {
            s.parse::<f64>()
                .map_err(|_| anyhow!("{flag} entry {} '{s}' is not a number", i + 1))
        })
        .collect::<Result<Vec<f64>>>()?;
    if values.len() != model.dof() {
        bail!(
            "{flag} has {} entries, {} has {} joints",
            values.len(),
            model.name(),
            model.dof()
        );
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        bail!(
            "{flag} entry {} '{}' is not finite (NaN and ±inf are refused)",
            i + 1,
            entries[i]
        );
    }
    Ok(values)
}

fn write_eval_text(model: &Model, r: &EvalReport, out: &mut dyn Write) -> Result<()> {
    let terms = if r.rigid {
        "rigid body: friction and armature off".to_string()
    } else {
        format!(
            "friction {}, armature {}",
            on_off(model.friction_enabled()),
            on_off(model.armature_enabled())
        )
    };
    writeln!(out, "model: {} ({terms})", r.model)?;
    writeln!(out)?;
    let mut header = vec![
        "joint",
        "q (rad)",
        "q̇ (rad/s)",
        "q̈ (rad/s²)",
        "τ (N·m)",
        "g(q) (N·m)",
        "C(q,q̇)q̇ (N·m)",
        "τ_f(q̇) (N·m)",
    ];
    if r.qdd.is_some() {
        header.extend(["τ in (N·m)", "q̈ out (rad/s²)"]);
    }
    let fixed = |x: f64| unsigned_zero(format!("{x:.6}"));
    let rows: Vec<Vec<String>> = (0..r.tau.len())
        .map(|i| {
            let mut row = vec![(i + 1).to_string()];
            row.extend(
                [
                    r.input.q[i],
                    r.input.qd[i],
                    r.input.qdd[i],
                    r.tau[i],
                    r.gravity[i],
                    r.coriolis[i],
                    r.friction_torque[i],
                ]
                .map(fixed),
            );
            if let (Some(t), Some(a)) = (&r.input.tau, &r.qdd) {
                row.extend([fixed(t[i]), fixed(a[i])]);
            }
            row
        })
        .collect();
    writeln!(
        out,
        "inverse dynamics τ = M(q)q̈ + C(q,q̇)q̇ + g(q) + τ_f(q̇){}:",
        if r.qdd.is_some() {
            "; forward dynamics q̈ out at τ in"
        } else {
            " (no --tau: no forward dynamics)"
        }
    )?;
    write_table(out, &header, &rows, 1)?;
    writeln!(out)?;
    writeln!(out, "mass matrix M(q) (kg·m²):")?;
    write_matrix(out, &r.mass_matrix)?;
    writeln!(out)?;
    writeln!(out, "tool pose (world ← tool; rotation, translation in m):")?;
    write_matrix(out, &r.pose)?;
    Ok(())
}

fn on_off(on: bool) -> &'static str {
    if on {
        "on"
    } else {
        "off"
    }
}

fn write_matrix(out: &mut dyn Write, m: &[Vec<f64>]) -> Result<()> {
    for row in m {
        let cells: Vec<String> = row
            .iter()
            .map(|x| format!("{:>12}", unsigned_zero(format!("{x:.6}"))))
            .collect();
        writeln!(out, "  {}", cells.join(" "))?;
    }
    Ok(())
}

// ----------------------------------------------------------- formatting ----

/// A number for people: six significant digits, trailing zeros dropped,
/// exponent form outside [1e-3, 1e6).
fn num(x: f64) -> String {
    fn trim(s: &str) -> &str {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.')
        } else {
            s
        }
    }
    if x == 0.0 {
        return "0".to_string();
    }
    if !x.is_finite() {
        return x.to_string();
    }
    let a = x.abs();
    if (1e-3..1e6).contains(&a) {
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        trim(&format!("{x:.decimals$}")).to_string()
    } else {
        let s = format!("{x:.5e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        format!("{}e{exponent}", trim(mantissa))
    }
}

/// `-0.000000` → `0.000000`: a sign that rounding left on a zero.
fn unsigned_zero(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// `[a, b, c]` with [`num`].
fn num_list(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|&x| num(x)).collect();
    format!("[{}]", parts.join(", "))
}

/// Writes an aligned table: the first `left` columns left-aligned, the rest
/// right-aligned, two spaces between columns.
fn write_table(
    out: &mut dyn Write,
    header: &[&str],
    rows: &[Vec<String>],
    left: usize,
) -> Result<()> {
    let width = |s: &str| s.chars().count();
    let mut widths: Vec<usize> = header.iter().map(|h| width(h)).collect();
    for row in rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(width(cell));
        }
    }
    let mut line = |cells: &mut dyn Iterator<Item = &str>| -> std::io::Result<()> {
        let mut s = String::new();
        for (i, (cell, &w)) in cells.zip(&widths).enumerate() {
            if i > 0 {
                s.push_str("  ");
            }
            let pad = " ".repeat(w - width(cell));
            if i < left {
                s.push_str(cell);
                s.push_str(&pad);
            } else {
                s.push_str(&pad);
                s.push_str(cell);
            }
        }
        writeln!(out, "  {}", s.trim_end())
    };
    line(&mut header.iter().copied())?;
    for row in rows {
        line(&mut row.iter().map(String::as_str))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_well() {
        assert_eq!(num(17.4), "17.4");
        assert_eq!(num(0.6718299999999999), "0.67183");
        assert_eq!(num(-62.6111), "-62.6111");
        assert_eq!(num(0.0002), "2e-4");
        assert_eq!(num(7.12e-5), "7.12e-5");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(-160.00000000000003), "-160");
    }

    #[test]
    fn every_builtin_model_has_a_description() {
        for name in models::NAMES {
            assert!(!description(name).is_empty(), "{name}");
        }
    }
}
