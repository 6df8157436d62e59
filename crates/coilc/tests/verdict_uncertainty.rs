//! The convergence verdict is the worst over the simulated arm and the
//! extreme draws of the file's `[uncertainty]`: never better than on the
//! simulated arm alone, and, where a draw is the worst, exactly the verdict
//! of an arm that carries that draw's payload.

use std::path::Path;

use coilc::experiment::{build, parse};
use coilc::ilc::convergence::ConvergenceVerdict;

const TWO_LINK: &str = r#"
name = "two-link"
[arm]
model = "planar2r"
payload = { mass_kg = 0.5, position_m = [0.0, 0.0, 0.0] }
[limits]
position_min_rad = [-1.0, -0.5]
position_max_rad = [1.2, 1.15]
torque_nm = [100.0, 60.0]
[trajectory]
start_rad = [0.0, 0.2]
segment = [{ to_rad = [0.8, 1.1], duration_s = 2.0 }, { to_rad = [0.0, 0.2], duration_s = 2.0 }]
[accuracy]
mu_rad = 0.02
delta_rad = 0.02
[feedback]
omega_n_rad_s = 8.0
[law]
signal = "d"
gd_over_kd = 1.9
[run]
trials = 15
"#;

fn verdict(text: &str) -> ConvergenceVerdict {
    let (exp, src) = parse("two-link.toml", text, &[]).unwrap();
    let plan = build(&exp, &src, Path::new(".")).unwrap();
    plan.parts[0]
        .diagnostic
        .verdict
        .clone()
        .expect("a D law has a verdict")
}

fn key(v: &ConvergenceVerdict) -> (coilc::ilc::convergence::VerdictKind, f64) {
    (v.kind, v.growth)
}

#[test]
fn the_verdict_is_the_worst_over_the_uncertainty_draws() {
    let alone = verdict(TWO_LINK);
    assert_eq!(alone.plant, "the simulated arm");
    let uncertain = format!(
        "{TWO_LINK}[uncertainty]\npayload_mass_kg = [0.0, 2.0]\npayload_position_m = [0.0, 0.0, 0.0]\n"
    );
    let worst = verdict(&uncertain);
    assert!(key(&worst) >= key(&alone), "{worst:?} vs {alone:?}");
    // The heaviest draw is the unloaded arm with 2 kg at the tip: the same
    // arm as a file whose payload is 2 kg.
    let heavy = verdict(&TWO_LINK.replace("mass_kg = 0.5", "mass_kg = 2.0"));
    assert!(key(&worst) >= key(&heavy), "{worst:?} vs {heavy:?}");
    if worst.plant.contains("2 kg") {
        assert_eq!(worst.kind, heavy.kind);
        assert!((worst.growth - heavy.growth).abs() <= 1e-9 * heavy.growth.abs().max(1.0));
        assert!(worst.plant.contains("[uncertainty]"), "{}", worst.plant);
    } else {
        assert!(
            worst.plant == "the simulated arm" || worst.plant.contains("0 kg"),
            "{}",
            worst.plant
        );
    }
    // The lightest draw (no payload) is a plant too: the worst is at least
    // its verdict.
    let light = verdict(&TWO_LINK.replace("mass_kg = 0.5", "mass_kg = 0.0"));
    assert!(key(&worst) >= key(&light), "{worst:?} vs {light:?}");
}
