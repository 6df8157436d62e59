//! The convergence verdict is the worst over the simulated arm and the
//! extreme draws of the file's `[uncertainty]`: never better than on the
//! simulated arm alone, and, where a draw is the worst, exactly the verdict
//! of an arm that carries that draw's payload.

use std::path::Path;

use coilc::experiment::{build, parse};
use coilc::ilc::convergence::ConvergenceVerdict;

/// The shared two-link file (`tests/fixtures/two-link-d.toml`) with roomy
/// torque limits and a D law just below the `2 K_d` of monotone
/// convergence on the simulated arm.
fn two_link() -> String {
    let mut text = include_str!("fixtures/two-link-d.toml").to_string();
    for (from, to) in [
        ("torque_nm = [60.0, 30.0]", "torque_nm = [100.0, 60.0]"),
        ("gd_over_kd = 3.0", "gd_over_kd = 1.9"),
    ] {
        assert!(text.contains(from), "the fixture lost `{from}`");
        text = text.replace(from, to);
    }
    text
}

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
    let two_link = two_link();
    let alone = verdict(&two_link);
    assert_eq!(alone.plant, "the simulated arm");
    let uncertain = format!(
        "{two_link}[uncertainty]\npayload_mass_kg = [0.0, 2.0]\npayload_position_m = [0.0, 0.0, 0.0]\n"
    );
    let worst = verdict(&uncertain);
    assert!(key(&worst) >= key(&alone), "{worst:?} vs {alone:?}");
    // The heaviest draw is the unloaded arm with 2 kg at the tip: the same
    // arm as a file whose payload is 2 kg.
    let heavy = verdict(&two_link.replace("mass_kg = 0.5", "mass_kg = 2.0"));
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
    let light = verdict(&two_link.replace("mass_kg = 0.5", "mass_kg = 0.0"));
    assert!(key(&worst) >= key(&light), "{worst:?} vs {light:?}");
}
