//! An experiment whose arm is a URDF file (relative to the experiment
//! file): the plan's models are the URDF loader's, its box defaults to the
//! URDF's `<limit>`s, and COILC and BEA stay inside it.

use std::path::Path;

use coilc::experiment::{build, parse, run_plan, RunOptions};
use coilc::ilc::Method;
use coilc::urdf::{load_file, UrdfOptions};

const FILE: &str = r#"
name = "ur5"
[arm]
urdf = "ur5.urdf"
payload = { mass_kg = 3.0, position_m = [0.0, 0.0, 0.1] }
[limits]
position_min_rad = [-3.0, -3.0, -2.0, -3.0, -3.0, -3.0]
position_max_rad = [3.0, 0.0, 2.0, 3.0, 3.0, 3.0]
[trajectory]
start_rad = [0.0, -1.2, 1.0, -1.0, 0.0, 0.0]
segment = [{ to_rad = [0.5, -0.3, 0.5, -0.5, 0.4, 0.3], duration_s = 1.0 },
           { to_rad = [0.0, -1.2, 1.0, -1.0, 0.0, 0.0], duration_s = 1.0 }]
[accuracy]
mu_rad = 0.02
delta_rad = 0.02
[feedback]
omega_n_rad_s = 8.0
[law]
signal = "pd"
gp_over_kp = 1.0
gd_over_kd = 1.0
[run]
trials = 4
"#;

#[test]
fn a_urdf_arm_runs_from_an_experiment_file() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
    let (exp, src) = parse("ur5-experiment.toml", FILE, &[]).unwrap();
    let plan = build(&exp, &src, &fixtures).unwrap();
    // The estimate is the URDF arm itself (no payload): the loader's model.
    // (`arm.armature` defaults to on; the URDF has no armature to switch.)
    let ur5 = load_file(fixtures.join("ur5.urdf"), &UrdfOptions::default())
        .unwrap()
        .with_armature(true);
    assert!(plan.estimate == ur5, "the estimate is the loader's model");
    assert_eq!(plan.dof(), 6);
    // Torque limits (saturation) come from the URDF's effort limits.
    assert_eq!(plan.torque_limits[0], Some(150.0));
    assert_eq!(plan.torque_limits[5], Some(28.0));
    let out = run_plan(&plan, &RunOptions::default(), |_, _| {}).unwrap();
    for r in &out.runs {
        if r.method != Method::Standard {
            let v: usize = r.outcome.trials.iter().map(|m| m.samples_outside).sum();
            assert_eq!(v, 0, "{}", r.method);
        }
    }
    // A missing URDF, and a tip on a non-URDF arm, are problems with keys.
    let (exp, src) = parse("x.toml", &FILE.replace("ur5.urdf", "nope.urdf"), &[]).unwrap();
    let e = build(&exp, &src, &fixtures).unwrap_err().to_string();
    assert!(e.contains("`arm.urdf`") && e.contains("nope.urdf"), "{e}");
    let (exp, src) = parse(
        "x.toml",
        &FILE.replace("urdf = \"ur5.urdf\"", "model = \"puma560\"\ntip = \"x\""),
        &[],
    )
    .unwrap();
    let e = build(&exp, &src, &fixtures).unwrap_err().to_string();
    assert!(e.contains("`arm.tip`"), "{e}");
}
