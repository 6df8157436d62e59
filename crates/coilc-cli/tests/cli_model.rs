//! Black-box tests of `coilc model …`: they run the built binary and compare
//! what it prints with the library (called directly here) and with the
//! Robotics Toolbox reference fixture (agreement ≤ 1e-9, docs/discrete-time.md).

use std::process::{Command, Output};

use coilc::{models, Data, Model};
use serde_json::Value;

const FIXTURE: &str = include_str!("../../coilc/tests/fixtures/puma560_rtb.json");

/// A state with every velocity non-zero (so every Coulomb term is active).
const Q: &str = "0.1,-0.4,0.3,0.5,-0.6,0.7";
const QD: &str = "0.3,-0.2,0.5,-1.1,0.8,-0.4";
const QDD: &str = "-0.5,0.9,0.2,1.5,-1.2,0.3";
const TAU: &str = "5,30,-2,0.4,-0.1,0.05";

fn coilc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args(args)
        .output()
        .expect("the coilc binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("stdout is UTF-8")
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("stderr is UTF-8")
}

/// Runs a command that must succeed and returns its stdout.
fn ok(args: &[&str]) -> String {
    let o = coilc(args);
    assert!(o.status.success(), "coilc {args:?} failed: {}", stderr(&o));
    stdout(&o)
}

/// Runs `model eval … --json` and parses the single JSON object.
fn eval_json(args: &[&str]) -> Value {
    let mut all = vec!["model", "eval"];
    all.extend_from_slice(args);
    all.push("--json");
    let text = ok(&all);
    assert_eq!(
        text.trim().lines().count(),
        1,
        "one JSON object on one line"
    );
    serde_json::from_str(&text).expect("eval --json prints JSON")
}

/// Runs a command that must fail the ripgrep way: exit code 2, a message on
/// stderr, no panic. Returns stderr.
fn fails(args: &[&str]) -> String {
    let o = coilc(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "coilc {args:?}: {err}");
    assert!(!err.contains("panicked"), "coilc {args:?} panicked: {err}");
    assert!(o.stdout.is_empty(), "coilc {args:?} printed to stdout");
    err
}

fn parse(s: &str) -> Vec<f64> {
    s.split(',').map(|x| x.parse().unwrap()).collect()
}

fn vec(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("{v} is not an array"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Row-major flattening of a nested-array matrix.
fn mat(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().flat_map(vec).collect()
}

/// The relative deviation (docs/discrete-time.md, Conventions) of `a` from reference `b`: `max|a − b| / max(1, max|b|)`.
fn dev(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

/// The CLI prints shortest round-trip floats; serde_json's default parser
/// may land one ulp off, so "equal" means equal to a few ulps.
fn assert_same(what: &str, a: &[f64], b: &[f64]) {
    let d = dev(a, b);
    assert!(d <= 1e-14, "{what}: {a:?} vs {b:?} (deviation {d:e})");
}

fn library_values(model: &Model, q: &[f64], qd: &[f64], qdd: &[f64], tau: &[f64]) -> Value {
    let n = model.dof();
    let mut d = Data::new(model);
    let t = coilc::rnea(model, &mut d, q, qd, qdd).unwrap().to_vec();
    let m = coilc::crba(model, &mut d, q).unwrap();
    let m: Vec<Vec<f64>> = (0..n)
        .map(|r| (0..n).map(|c| m[(r, c)]).collect())
        .collect();
    let g = coilc::gravity(model, &mut d, q).unwrap().to_vec();
    let c = coilc::coriolis(model, &mut d, q, qd).unwrap().to_vec();
    let a = coilc::aba(model, &mut d, q, qd, tau).unwrap().to_vec();
    let p = coilc::forward_kinematics(model, &mut d, q).unwrap();
    let p: Vec<Vec<f64>> = (0..4)
        .map(|r| (0..4).map(|c| p[(r, c)]).collect())
        .collect();
    serde_json::json!({
        "tau": t, "mass_matrix": m, "gravity": g, "coriolis": c, "qdd": a, "pose": p,
    })
}

const FIELDS: [&str; 6] = ["tau", "mass_matrix", "gravity", "coriolis", "qdd", "pose"];

fn flat(v: &Value) -> Vec<f64> {
    if v[0].is_array() {
        mat(v)
    } else {
        vec(v)
    }
}

#[test]
fn eval_json_equals_the_library() {
    let (q, qd, qdd, tau) = (parse(Q), parse(QD), parse(QDD), parse(TAU));
    for rigid in [false, true] {
        let mut args = vec!["puma560", "--q", Q, "--qd", QD, "--qdd", QDD, "--tau", TAU];
        let mut model = models::puma560();
        if rigid {
            args.push("--rigid");
            model = model.with_friction(false).with_armature(false);
        }
        let out = eval_json(&args);
        let lib = library_values(&model, &q, &qd, &qdd, &tau);
        assert_eq!(out["model"], "puma560");
        assert_eq!(out["rigid"], rigid);
        for f in FIELDS {
            assert_same(
                &format!("{f} (rigid {rigid})"),
                &flat(&out[f]),
                &flat(&lib[f]),
            );
        }
        assert_eq!(out["mass_matrix"].as_array().unwrap().len(), 6);
        assert_eq!(out["pose"].as_array().unwrap().len(), 4);
        assert_same("input.q", &vec(&out["input"]["q"]), &q);
        assert_same("input.tau", &vec(&out["input"]["tau"]), &tau);
        let mut f = vec![0.0; 6];
        coilc::joint_friction(&model, &qd, &mut f);
        assert_same("friction_torque", &vec(&out["friction_torque"]), &f);
    }
}

#[test]
fn eval_json_matches_the_toolbox_reference_state_0() {
    let fixture: Value = serde_json::from_str(FIXTURE).unwrap();
    let s = &fixture["states"][0];
    let csv = |v: &Value| -> String {
        vec(v)
            .iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    for (variant, rigid) in [("toolbox_default", false), ("rigid_body", true)] {
        let r = &s[variant];
        let (q, qd, qdd, tau) = (
            csv(&s["q"]),
            csv(&s["qd"]),
            csv(&s["qdd"]),
            csv(&r["tau_test"]),
        );
        let mut args = vec![
            "puma560", "--q", &q, "--qd", &qd, "--qdd", &qdd, "--tau", &tau,
        ];
        if rigid {
            args.push("--rigid");
        }
        let out = eval_json(&args);
        for (ours, theirs) in [
            ("tau", &r["tau_rne"]),
            ("mass_matrix", &r["M"]),
            ("gravity", &r["g"]),
            ("coriolis", &r["C_qd"]),
            ("qdd", &r["qdd_accel"]),
            ("pose", &s["fkine"]),
        ] {
            let d = dev(&flat(&out[ours]), &flat(theirs));
            assert!(d <= 1e-9, "{variant}: {ours} deviates by {d:e}");
        }
    }
}

#[test]
fn missing_velocity_and_acceleration_mean_zero() {
    let zeros = "0,0,0,0,0,0";
    let implicit = eval_json(&["puma560", "--q", Q]);
    let explicit = eval_json(&["puma560", "--q", Q, "--qd", zeros, "--qdd", zeros]);
    assert_eq!(implicit, explicit);
    assert_eq!(vec(&implicit["input"]["qd"]), vec![0.0; 6]);
    // At rest τ = g(q) and the Coriolis vector vanishes.
    assert_same(
        "tau at rest",
        &vec(&implicit["tau"]),
        &vec(&implicit["gravity"]),
    );
    assert_eq!(vec(&implicit["coriolis"]), vec![0.0; 6]);
    // Without --tau there is no forward dynamics: `qdd` is null.
    assert!(implicit["qdd"].is_null(), "{}", implicit["qdd"]);
    assert!(implicit["input"]["tau"].is_null());

    let with_qd = eval_json(&["puma560", "--q", Q, "--qd", QD]);
    let explicit = eval_json(&["puma560", "--q", Q, "--qd", QD, "--qdd", zeros]);
    assert_eq!(with_qd, explicit);
}

#[test]
fn rigid_removes_exactly_friction_and_armature() {
    let (qd, qdd) = (parse(QD), parse(QDD));
    let full = eval_json(&["puma560", "--q", Q, "--qd", QD, "--qdd", QDD]);
    let rigid = eval_json(&["puma560", "--q", Q, "--qd", QD, "--qdd", QDD, "--rigid"]);
    assert_eq!(full["rigid"], false);
    assert_eq!(rigid["rigid"], true);
    let model = models::puma560();
    let mut friction = vec![0.0; 6];
    coilc::joint_friction(&model, &qd, &mut friction);
    let armature = model.armature();
    let expected: Vec<f64> = (0..6).map(|i| armature[i] * qdd[i] + friction[i]).collect();
    let diff: Vec<f64> = vec(&full["tau"])
        .iter()
        .zip(vec(&rigid["tau"]))
        .map(|(a, b)| a - b)
        .collect();
    assert!(
        expected.iter().all(|x| x.abs() > 0.05),
        "every joint has a motor term at this state: {expected:?}"
    );
    let d = dev(&diff, &expected);
    assert!(d <= 1e-12, "τ − τ_rigid = {diff:?}, expected {expected:?}");
    // The rigid-body parts are untouched: gravity and Coriolis agree, the
    // mass matrices differ by diag(G²·Jm), rigid friction is zero.
    assert_same("gravity", &vec(&full["gravity"]), &vec(&rigid["gravity"]));
    assert_same(
        "coriolis",
        &vec(&full["coriolis"]),
        &vec(&rigid["coriolis"]),
    );
    assert_eq!(vec(&rigid["friction_torque"]), vec![0.0; 6]);
    let (mf, mr) = (mat(&full["mass_matrix"]), mat(&rigid["mass_matrix"]));
    for r in 0..6 {
        for c in 0..6 {
            let extra = if r == c { armature[r] } else { 0.0 };
            assert!((mf[r * 6 + c] - mr[r * 6 + c] - extra).abs() < 1e-12);
        }
    }
}

#[test]
fn negative_first_entries_are_values_not_flags() {
    let out = eval_json(&["puma560", "--q", "-0.1,0,0,0,0,0", "--qd", "-1,0,0,0,0,0"]);
    assert_eq!(vec(&out["input"]["q"])[0], -0.1);
    assert_eq!(vec(&out["input"]["qd"])[0], -1.0);
    // Spaces after commas are accepted too.
    let spaced = eval_json(&[
        "puma560",
        "--q",
        "-0.1, 0, 0, 0, 0, 0",
        "--qd",
        "-1,0,0,0,0,0",
    ]);
    assert_eq!(out, spaced);
}

#[test]
fn bad_vectors_name_the_flag_and_the_entry() {
    let full = ["--q", Q];
    let cases: [(&[&str], &str); 8] = [
        (
            &["--q", "0.1,0.2,0.3,0,0"],
            "--q has 5 entries, puma560 has 6 joints",
        ),
        (
            &["--q", "0,0,0,0,0,0,0"],
            "--q has 7 entries, puma560 has 6 joints",
        ),
        (
            &[&full[..], &["--qd", "0,0,abc,0,0,0"]].concat(),
            "--qd entry 3 'abc' is not a number",
        ),
        (
            &[&full[..], &["--qdd", "0,0,0,0,0"]].concat(),
            "--qdd has 5 entries",
        ),
        (&["--q", "0,,0,0,0,0"], "--q entry 2 '' is not a number"),
        (
            &[&full[..], &["--qd", "0,NaN,0,0,0,0"]].concat(),
            "--qd entry 2 'NaN' is not finite",
        ),
        (
            &[&full[..], &["--qdd", "0,0,0,0,0,inf"]].concat(),
            "--qdd entry 6 'inf' is not finite",
        ),
        (
            &[&full[..], &["--tau", "-inf,0,0,0,0,0"]].concat(),
            "--tau entry 1 '-inf' is not finite",
        ),
    ];
    for (args, message) in cases {
        let mut all = vec!["model", "eval", "puma560"];
        all.extend_from_slice(args);
        let err = fails(&all);
        assert!(
            err.contains(message),
            "{all:?}: expected '{message}' in: {err}"
        );
    }
    // The same with --json: errors never go to stdout.
    let err = fails(&["model", "eval", "puma560", "--q", "nan,0,0,0,0,0", "--json"]);
    assert!(err.contains("--q entry 1 'nan' is not finite"), "{err}");
    // Joint counts come from the model.
    let err = fails(&["model", "eval", "planar2r", "--q", Q]);
    assert!(
        err.contains("--q has 6 entries, planar2r has 2 joints"),
        "{err}"
    );
}

#[test]
fn unknown_models_are_refused_with_the_valid_names() {
    for args in [
        &["model", "show", "puma561"][..],
        &["model", "eval", "puma561", "--q", Q],
    ] {
        let err = fails(args);
        assert!(err.contains("unknown model 'puma561'"), "{err}");
        for name in models::NAMES {
            assert!(err.contains(name), "{name} missing from: {err}");
        }
    }
    // A missing required flag is a clap usage error: also exit code 2.
    let err = fails(&["model", "eval", "puma560"]);
    assert!(err.contains("--q"), "{err}");
}

#[test]
fn show_puma560_lists_links_masses_and_warnings() {
    let text = ok(&["model", "show", "puma560"]);
    assert!(text.contains("model: puma560"), "{text}");
    assert!(text.contains("standard DH"), "{text}");
    assert!(text.contains("gravity (m/s²): [0, 0, -9.81]"), "{text}");
    for i in 1..=6 {
        assert!(
            text.contains(&format!("link{i}")),
            "link{i} missing:\n{text}"
        );
    }
    assert!(text.contains("mass (kg)"), "{text}");
    let link2_masses = text
        .lines()
        .skip_while(|l| !l.contains("mass (kg)"))
        .find(|l| l.trim_start().starts_with("2 "))
        .expect("a mass row for joint 2");
    assert!(link2_masses.contains("17.4"), "{link2_masses}");
    // Motor terms and limits, with units.
    for s in [
        "G²·Jm (kg·m²)",
        "-62.6111",
        "position (deg)",
        "[-160, 160]",
        "torque (N·m)",
    ] {
        assert!(text.contains(s), "'{s}' missing:\n{text}");
    }
    assert!(
        text.contains("friction") && text.contains("armature"),
        "{text}"
    );
    // Consistency findings of links 1 and 3 are warnings, and only those.
    let warnings: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("warning: link"))
        .collect();
    assert!(warnings.iter().any(|l| l.contains("link 1:")), "{text}");
    assert!(warnings.iter().any(|l| l.contains("link 3:")), "{text}");
    assert!(warnings
        .iter()
        .all(|l| l.contains("link 1:") || l.contains("link 3:")));
    assert_eq!(warnings.len(), models::puma560().warnings().len());
}

#[test]
fn show_puma560_akb_says_modified_dh() {
    let text = ok(&["model", "show", "puma560-akb"]);
    assert!(text.contains("modified DH"), "{text}");
    assert!(
        text.contains("a_(i-1) (m)") && text.contains("α_(i-1) (rad)"),
        "{text}"
    );
    let std = ok(&["model", "show", "puma560"]);
    assert!(
        !std.contains("modified DH") && !std.contains("a_(i-1)"),
        "{std}"
    );
}

#[test]
fn every_builtin_model_is_listed_shown_and_evaluated() {
    let list = ok(&["model", "list"]);
    for name in models::NAMES {
        let line = list
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("{name} not listed:\n{list}"));
        assert!(
            line.split_whitespace().count() > 4,
            "no description: {line}"
        );
        ok(&["model", "show", name]);
        let n = models::by_name(name).unwrap().dof();
        let q = vec!["0.1"; n].join(",");
        let out = eval_json(&[name, "--q", &q, "--tau", &vec!["1"; n].join(",")]);
        assert_eq!(out["model"], name);
        assert_eq!(vec(&out["qdd"]).len(), n);
    }
}

#[test]
fn eval_text_renders_the_same_quantities() {
    let text = ok(&[
        "model", "eval", "puma560", "--q", Q, "--qd", QD, "--tau", TAU,
    ]);
    for s in [
        "τ (N·m)",
        "g(q) (N·m)",
        "C(q,q̇)q̇ (N·m)",
        "mass matrix M(q) (kg·m²)",
        "tool pose",
        "q̈ out (rad/s²)",
    ] {
        assert!(text.contains(s), "'{s}' missing:\n{text}");
    }
    let json = eval_json(&["puma560", "--q", Q, "--qd", QD, "--tau", TAU]);
    let tau2 = format!("{:.6}", vec(&json["tau"])[1]);
    assert!(text.contains(&tau2), "τ₂ = {tau2} missing:\n{text}");
    let rigid = ok(&["model", "eval", "puma560", "--q", Q, "--rigid"]);
    assert!(rigid.contains("rigid body"), "{rigid}");
}

#[test]
fn help_and_version() {
    let help = ok(&["--help"]);
    assert!(help.contains("model"), "{help}");
    let version = ok(&["--version"]);
    assert_eq!(
        version.trim(),
        format!("coilc {}", env!("CARGO_PKG_VERSION"))
    );
    let eval_help = ok(&["model", "eval", "--help"]);
    for flag in ["--q", "--qd", "--qdd", "--tau", "--rigid", "--json"] {
        assert!(eval_help.contains(flag), "{flag} missing:\n{eval_help}");
    }
}

/// Finite but huge torques overflow forward dynamics: an error naming the
/// quantity, never `null` or NaN in the output.
#[test]
fn overflowing_forward_dynamics_is_an_error() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_coilc"))
        .args(["model", "eval", "puma560", "--q", "0,0,0,0,0,0", "--json"])
        .args(["--tau", "1.7e308,1.7e308,1.7e308,1.7e308,1.7e308,1.7e308"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("forward dynamics is not finite"), "{err}");
    assert!(out.stdout.is_empty());
}

// ------------------------------------------------------------- URDF ----

const UR5: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../coilc/tests/fixtures/ur5.urdf"
);
const PANDA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../coilc/tests/fixtures/panda_like.urdf"
);
const UR5_REF: &str = include_str!("../../coilc/tests/fixtures/ur5_pinocchio.json");

fn join(v: &Value) -> String {
    vec(v)
        .iter()
        .map(|x| format!("{x:e}"))
        .collect::<Vec<_>>()
        .join(",")
}

#[test]
fn show_a_urdf_file_lists_joints_frames_and_limits() {
    let text = ok(&["model", "show", UR5]);
    for needle in [
        "model: ur5",
        "joints: 6",
        "general joint origins (URDF)",
        "wrist_3_link",
        "[0, 0.13585, 0]",
        "tool0",
        "ee_link",
        "3.15",
    ] {
        assert!(text.contains(needle), "`{needle}` missing: {text}");
    }
}

#[test]
fn eval_a_urdf_file_matches_pinocchio() {
    let r: Value = serde_json::from_str(UR5_REF).unwrap();
    for s in r["states"].as_array().unwrap().iter().take(3) {
        let i = &s["input"];
        let (q, qd, qdd, tau) = (
            join(&i["q"]),
            join(&i["qd"]),
            join(&i["qdd"]),
            join(&i["tau"]),
        );
        let base = [
            "--q", &q, "--qd", &qd, "--qdd", &qdd, "--tau", &tau, "--rigid",
        ];
        let mut args = vec![UR5];
        args.extend_from_slice(&base);
        let v = eval_json(&args);
        let o = &s["output"];
        for k in ["tau", "gravity", "coriolis", "qdd"] {
            assert!(dev(&vec(&v[k]), &vec(&o[k])) <= 1e-9, "{k}");
        }
        for k in ["mass_matrix", "pose"] {
            assert!(dev(&mat(&v[k]), &mat(&o[k])) <= 1e-9, "{k}");
        }
        for frame in ["tool0", "ee_link"] {
            let mut a = args.clone();
            a.extend_from_slice(&["--frame", frame]);
            let v = eval_json(&a);
            assert!(
                dev(&mat(&v["pose"]), &mat(&s["frames"][frame])) <= 1e-9,
                "{frame}"
            );
        }
    }
}

#[test]
fn tip_picks_the_chain_of_a_branching_file() {
    // Two fingers: two chains, so the tip must be named; the error lists them.
    let err = fails(&["model", "show", PANDA]);
    assert!(err.contains("panda_leftfinger, panda_rightfinger"), "{err}");
    assert!(err.contains("--tip"), "{err}");
    let text = ok(&["model", "show", PANDA, "--tip", "panda_hand"]);
    assert!(text.contains("joints: 7"), "{text}");
    // The pose is the tip's; --frame gives another link's.
    let q = "0.1,-0.3,0.2,-1.5,0.4,1.2,-0.6";
    let hand = eval_json(&[PANDA, "--q", q, "--tip", "panda_hand"]);
    let same = eval_json(&[
        PANDA,
        "--q",
        q,
        "--tip",
        "panda_hand",
        "--frame",
        "panda_hand",
    ]);
    let link7 = eval_json(&[
        PANDA,
        "--q",
        q,
        "--tip",
        "panda_hand",
        "--frame",
        "panda_link7",
    ]);
    assert_eq!(mat(&hand["pose"]), mat(&same["pose"]));
    let d = dev(&mat(&hand["pose"]), &mat(&link7["pose"]));
    assert!(d > 0.05, "the hand is 0.107 m beyond link 7: {d}");
    // Tip at a finger: 8 joints (the other finger, a mimic, stays locked).
    let text = ok(&["model", "show", PANDA, "--tip", "panda_leftfinger"]);
    assert!(text.contains("joints: 8"), "{text}");
    let err = fails(&["model", "show", PANDA, "--tip", "panda_rightfinger"]);
    assert!(err.contains("mimics joint `panda_finger_joint1`"), "{err}");
    let err = fails(&["model", "eval", PANDA, "--q", q, "--tip", "hand"]);
    assert!(
        err.contains("tip `hand`") && err.contains("not a link"),
        "{err}"
    );
    let err = fails(&[
        "model",
        "eval",
        UR5,
        "--q",
        "0,0,0,0,0,0",
        "--frame",
        "nowhere",
    ]);
    assert!(
        err.contains("--frame 'nowhere'") && err.contains("tool0"),
        "{err}"
    );
    let err = fails(&["model", "show", "puma560", "--tip", "link6"]);
    assert!(err.contains("--tip applies to URDF files only"), "{err}");
}

#[test]
fn bad_urdf_files_exit_2_naming_the_file_and_element() {
    let dir = std::env::temp_dir().join(format!("coilc-cli-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.urdf");
    let text = std::fs::read_to_string(UR5)
        .unwrap()
        .replace(r#"<mass value="8.393"/>"#, r#"<mass value="-8.393"/>"#);
    std::fs::write(&file, text).unwrap();
    let path = file.to_str().unwrap();
    let err = fails(&["model", "show", path]);
    assert!(err.contains(path), "{err}");
    assert!(err.contains("<link name=\"upper_arm_link\">"), "{err}");
    assert!(err.contains("negative"), "{err}");
    let err = fails(&["model", "show", "/nonexistent/arm.urdf"]);
    assert!(
        err.contains("/nonexistent/arm.urdf") && err.contains("cannot be read"),
        "{err}"
    );
    // A triangle-inequality breach is a warning: on stderr, JSON intact.
    let text = std::fs::read_to_string(UR5)
        .unwrap()
        .replace(r#"izz="0.033822""#, r#"izz="0.05""#);
    std::fs::write(&file, text).unwrap();
    let o = coilc(&["model", "eval", path, "--q", "0,0,0,0,0,0", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning:") && stderr(&o).contains("triangle"),
        "{}",
        stderr(&o)
    );
    let v: Value = serde_json::from_str(&stdout(&o)).expect("stdout is only JSON");
    assert_eq!(vec(&v["tau"]).len(), 6);
    std::fs::remove_dir_all(&dir).unwrap();
}
