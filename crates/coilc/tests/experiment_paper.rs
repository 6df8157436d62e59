//! The shipped `paper` experiment file describes exactly the hand-built
//! `PaperExperiment`: the same models, trajectory, box and laws give
//! bit-identical trials. This is what keeps the default run's numbers
//! (standard 9 / BEA 23 / COILC 12) unchanged now that the default is a
//! file.

use std::path::Path;

use coilc::experiment::{build, example, parse};
use coilc::ilc::Method;
use coilc::paper::PaperExperiment;
use coilc::sim::run_ilc;

#[test]
fn the_paper_file_reproduces_the_built_in_experiment_bit_for_bit() {
    let ex = example("paper").expect("the paper example ships");
    let trials = 4;
    let (exp, src) = parse("paper.toml", ex.toml, &[format!("run.trials={trials}")]).unwrap();
    let plan = build(&exp, &src, Path::new(".")).unwrap();
    let old = PaperExperiment {
        trials,
        ..PaperExperiment::default()
    };
    let reference = old.reference().unwrap();
    assert_eq!(plan.reference, reference, "desired trajectory");
    assert_eq!(plan.bounds, old.table.full_box().unwrap(), "constraint box");
    // One job per (part, method) of the main and transient-growth parts.
    for (part, aggressive) in [("main", false), ("transient_growth", true)] {
        for method in Method::ALL {
            let job = plan
                .jobs
                .iter()
                .find(|j| plan.parts[j.part].key == part && j.method == method)
                .unwrap();
            let settings = old.settings(method, aggressive).unwrap();
            assert_eq!(&job.settings, &settings, "{part} {method}");
            let mut sim_old = old.simulator().unwrap();
            let a = run_ilc(
                &mut sim_old,
                &reference,
                &settings,
                &old.u0().unwrap(),
                |_, _, _, _| {},
            )
            .unwrap();
            let mut sim_new = coilc::sim::Simulator::new(
                plan.truth.clone(),
                plan.estimate.clone(),
                plan.controller.clone(),
                plan.sim.clone(),
            )
            .unwrap();
            let b = run_ilc(
                &mut sim_new,
                &plan.reference,
                &job.settings,
                &plan.u0,
                |_, _, _, _| {},
            )
            .unwrap();
            assert_eq!(a.trials, b.trials, "{part} {method}: trial metrics");
            assert_eq!(a.u, b.u, "{part} {method}: learned input");
        }
    }
    // The ε study: BEA at three margins, ending at the first accurate trial.
    let deltas: Vec<f64> = plan
        .jobs
        .iter()
        .filter(|j| plan.parts[j.part].key == "epsilon_study")
        .map(|j| j.delta)
        .collect();
    assert_eq!(deltas, vec![0.01, 0.02, 0.035]);
}

/// `coilc_braking` in a file builds the same rule as the hand-built
/// experiment: the deceleration bound from the controller's model (the
/// estimate with Table 1's limits) and the file's `[uncertainty]` (the
/// hand-built `paper_uncertainty`), the default margin — and the rule does
/// not move when only the simulated arm's payload changes.
#[test]
fn coilc_braking_in_the_paper_file_is_the_built_in_rule() {
    let ex = example("paper").unwrap();
    let set = [
        "run.trials=2".to_string(),
        r#"part[0].methods=["coilc", "coilc_braking"]"#.to_string(),
    ];
    let (exp, src) = parse("paper.toml", ex.toml, &set).unwrap();
    let plan = build(&exp, &src, Path::new(".")).unwrap();
    let job = plan
        .jobs
        .iter()
        .find(|j| j.method == Method::CoilcBraking)
        .unwrap();
    let old = PaperExperiment {
        trials: 2,
        ..PaperExperiment::default()
    };
    assert_eq!(
        &job.settings,
        &old.settings(Method::CoilcBraking, false).unwrap()
    );
    // The simulated arm's payload is not what the controller knows.
    let heavier = [
        set[0].clone(),
        set[1].clone(),
        "arm.payload.mass_kg=5.5".to_string(),
    ];
    let (exp, src) = parse("paper.toml", ex.toml, &heavier).unwrap();
    let plan2 = build(&exp, &src, Path::new(".")).unwrap();
    let job2 = plan2
        .jobs
        .iter()
        .find(|j| j.method == Method::CoilcBraking)
        .unwrap();
    assert_ne!(plan2.truth, plan.truth);
    assert_eq!(job2.settings.rule(), job.settings.rule());
    // The stated uncertainty does move it: a narrower payload range gives
    // every joint at least the deceleration of the wider one.
    let narrower = [
        set[0].clone(),
        set[1].clone(),
        "uncertainty.payload_mass_kg=[0.0, 1.5]".to_string(),
    ];
    let (exp, src) = parse("paper.toml", ex.toml, &narrower).unwrap();
    let plan3 = build(&exp, &src, Path::new(".")).unwrap();
    let job3 = plan3
        .jobs
        .iter()
        .find(|j| j.method == Method::CoilcBraking)
        .unwrap();
    let a = |r: &coilc::ilc::StopRule| match r {
        coilc::ilc::StopRule::Braking { a_max, .. } => a_max.clone(),
        _ => panic!("not a braking rule"),
    };
    let (wide, narrow) = (a(job.settings.rule()), a(job3.settings.rule()));
    assert!(
        wide.iter().zip(&narrow).all(|(w, n)| n >= w) && narrow != wide,
        "wide {wide:?} narrow {narrow:?}"
    );
}

/// The `[uncertainty]` section: unknown keys, a mass without a position and
/// a bad range are problems naming the key.
#[test]
fn uncertainty_problems_name_the_key() {
    let ex = example("paper").unwrap();
    for (set, key) in [
        ("uncertainty.payload_mass=[0, 1]", "uncertainty"),
        (
            "uncertainty.payload_mass_kg=[2.0, 1.0]",
            "uncertainty.payload_mass_kg",
        ),
        (
            "uncertainty.payload_mass_kg=[-1.0, 1.0]",
            "uncertainty.payload_mass_kg",
        ),
        (
            "uncertainty.payload_position_m={min=[0,0,0], max=[0,0]}",
            "uncertainty.payload_position_m",
        ),
        (
            "uncertainty.link_mass_scale=[1.1, 0.9]",
            "uncertainty.link_mass_scale",
        ),
        (
            "uncertainty.link_mass_scale={min=[0.9], max=[1.1]}",
            "uncertainty.link_mass_scale.min",
        ),
    ] {
        let msg = match parse("paper.toml", ex.toml, &[set.to_string()]) {
            Err(p) => p.to_string(),
            Ok((exp, src)) => build(&exp, &src, Path::new("."))
                .err()
                .map(|p| p.to_string())
                .unwrap_or_default(),
        };
        assert!(msg.contains(key), "{set}: {msg}");
    }
    // A mass range without a position is refused, naming the missing key.
    let doc = ex.toml.replace(
        "payload_position_m = { min = [-0.01, -0.01, 0.0], max = [0.01, 0.01, 0.2] }\n",
        "",
    );
    assert_ne!(doc, ex.toml);
    let (exp, src) = parse("paper.toml", &doc, &[]).unwrap();
    let msg = build(&exp, &src, Path::new(".")).unwrap_err().to_string();
    assert!(msg.contains("uncertainty.payload_position_m"), "{msg}");
    // A point position and per-link scales are accepted, and round-trip.
    let set = [
        "uncertainty.payload_position_m=[0.0, 0.0, 0.1]".to_string(),
        "uncertainty.link_mass_scale={min=[1,1,0.9,1,1,1], max=[1,1,1.1,1,1,1]}".to_string(),
    ];
    let (exp, src) = parse("paper.toml", ex.toml, &set).unwrap();
    build(&exp, &src, Path::new(".")).unwrap();
    let text = toml::to_string(&exp).unwrap();
    let (again, _) = parse("resolved.toml", &text, &[]).unwrap();
    assert_eq!(again.uncertainty, exp.uncertainty);
}
