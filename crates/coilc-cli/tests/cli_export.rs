//! Black-box tests of `coilc model export … --mjcf`: the binary writes
//! exactly the library's MJCF (a built-in model, with the switches; an
//! experiment file: its arm with the payload body and the experiment's h),
//! to stdout or atomically to `--out`, and refuses bad arguments by name.

mod common;

use std::path::Path;

use coilc::mjcf::{experiment_mjcf, to_mjcf, MjcfIntegrator, MjcfOptions};
use common::{coilc, ok, tmp};

const PAPER: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../coilc/experiments/paper.toml"
);

#[test]
fn a_builtin_model_exports_as_the_library_writes_it() {
    let out = ok(&coilc(&["model", "export", "puma560", "--mjcf"]));
    let lib = to_mjcf(&coilc::models::puma560(), &MjcfOptions::default()).unwrap();
    assert_eq!(out, lib);
    let out = ok(&coilc(&[
        "model",
        "export",
        "puma560",
        "--mjcf",
        "--rigid",
        "--no-ranges",
        "--no-torque-limits",
        "--no-dry-friction",
        "--no-visual",
        "--timestep",
        "0.002",
        "--integrator",
        "rk4",
    ]));
    let m = coilc::models::puma560()
        .with_friction(false)
        .with_armature(false);
    let opts = MjcfOptions {
        timestep: 0.002,
        integrator: MjcfIntegrator::Rk4,
        joint_ranges: false,
        torque_limits: false,
        dry_friction: false,
        payload: None,
        visual: false,
    };
    assert_eq!(out, to_mjcf(&m, &opts).unwrap());
    let doc = roxmltree::Document::parse(&out).unwrap();
    let opt = doc
        .descendants()
        .find(|n| n.has_tag_name("option"))
        .unwrap();
    assert_eq!(opt.attribute("integrator"), Some("RK4"));
    assert_eq!(opt.attribute("timestep"), Some("0.002"));
}

#[test]
fn an_experiment_exports_its_arm_with_the_payload_to_a_file() {
    let dir = tmp("export", "paper");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("paper.xml");
    ok(&coilc(&[
        "model",
        "export",
        PAPER,
        "--mjcf",
        "--out",
        file.to_str().unwrap(),
    ]));
    let text = std::fs::read_to_string(&file).unwrap();
    let plan = coilc::experiment::prepare(Path::new(PAPER), &[]).unwrap();
    assert_eq!(
        text,
        experiment_mjcf(&plan, &MjcfOptions::default()).unwrap()
    );
    let doc = roxmltree::Document::parse(&text).unwrap();
    let payload = doc
        .descendants()
        .find(|n| n.attribute("name") == Some("payload"))
        .expect("the payload is a body");
    assert_eq!(payload.parent().unwrap().attribute("name"), Some("link6"));
    // Only the file was written (no temporary left beside it).
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_arguments_are_refused_by_name() {
    let o = coilc(&["model", "export", "puma560", "--mjcf", "--timestep", "-1"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("timestep"));
    let o = coilc(&["model", "export", PAPER, "--mjcf", "--timestep", "0.002"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("experiment's h"));
    let o = coilc(&["model", "export", "nosuch", "--mjcf"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown model 'nosuch'"));
    // Without a format nothing is written.
    let o = coilc(&["model", "export", "puma560"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--mjcf"));
}
