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
/// experiment: the deceleration bound from the simulated arm's model and
/// torque limits, the default margin.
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
}
