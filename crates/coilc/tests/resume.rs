//! Learning survives a crash: a run that saves its learning state as JSON
//! after every update, is killed after trial k and resumed from the saved
//! text gives exactly the trials, learned input and summary of the
//! uninterrupted run (compared with `==` on every f64, so bit for bit). A
//! state from another arm, grid or law is refused naming the difference.

use coilc::ilc::{LearningLaw, LearningSignal, LearningState, Method};
use coilc::paper::PaperExperiment;
use coilc::sim::{run_ilc, run_ilc_with, IlcSettings, RunHooks};
use coilc::{Error, Signal, TimeGrid};

/// COILC on the paper experiment; its first seven trials stop at a link
/// limit, so a kill after trial 4 falls in the constrained phase.
const TRIALS: usize = 14;
const KILL_AFTER: usize = 4;

fn setup() -> (PaperExperiment, IlcSettings) {
    let exp = PaperExperiment {
        trials: TRIALS,
        ..PaperExperiment::default()
    };
    let s = exp.settings(Method::Coilc, false).unwrap();
    (exp, s)
}

#[test]
fn killed_after_trial_k_and_resumed_equals_uninterrupted() {
    let (exp, settings) = setup();
    let reference = exp.reference().unwrap();
    let u0 = exp.u0().unwrap();
    let full = run_ilc(
        &mut exp.simulator().unwrap(),
        &reference,
        &settings,
        &u0,
        |_, _, _, _| {},
    )
    .unwrap();
    assert!(full.trials[..KILL_AFTER + 1]
        .iter()
        .all(|m| !m.reason.is_completed()));

    // Save after every update; the "kill" is the hook failing right after
    // trial KILL_AFTER's state was saved (nothing after it runs).
    let mut saved: Vec<String> = Vec::new();
    let e = run_ilc_with(
        &mut exp.simulator().unwrap(),
        &reference,
        &settings,
        &u0,
        RunHooks::new().on_update(|state| {
            saved.push(state.to_json());
            if state.trial() == KILL_AFTER + 1 {
                Err("killed".into())
            } else {
                Ok(())
            }
        }),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            Error::Hook {
                trial: KILL_AFTER,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(saved.len(), KILL_AFTER + 1);
    for (i, text) in saved.iter().enumerate() {
        let s = LearningState::from_json(text).unwrap();
        assert_eq!(s.trial(), i + 1);
        assert_eq!(s.history().len(), i + 1);
        assert_eq!(s.history()[i].stop_time_s(), full.trials[i].stop_time);
        assert_eq!(s.history()[i].stop_reason(), full.trials[i].reason);
    }

    // Restart: a fresh simulator, the last saved text.
    let state = LearningState::from_json(saved.last().unwrap()).unwrap();
    let mut seen = Vec::new();
    let resumed = run_ilc_with(
        &mut exp.simulator().unwrap(),
        &reference,
        &settings,
        &u0,
        RunHooks::new()
            .observer(|l, _, _, _| seen.push(l))
            .resume(state),
    )
    .unwrap();
    assert_eq!(resumed.first_trial, KILL_AFTER + 1);
    assert_eq!(seen, (KILL_AFTER + 1..TRIALS).collect::<Vec<_>>());
    assert_eq!(resumed.trials, full.trials[KILL_AFTER + 1..]);
    assert_eq!(resumed.u, full.u);
    assert_eq!(resumed.summary, full.summary);
    assert!(full.summary.first_accurate_trial.is_some());
}

#[test]
fn the_update_hook_sees_the_learned_input_for_the_next_trial() {
    let (exp, settings) = setup();
    let settings = IlcSettings::new(
        settings.rule().clone(),
        settings.law().clone(),
        settings.bounds().clone(),
        settings.mu(),
        3,
    )
    .unwrap();
    let reference = exp.reference().unwrap();
    let u0 = exp.u0().unwrap();
    let mut ran: Vec<Signal> = Vec::new();
    let mut learned: Vec<Signal> = Vec::new();
    let out = run_ilc_with(
        &mut exp.simulator().unwrap(),
        &reference,
        &settings,
        &u0,
        RunHooks::new()
            .observer(|_, _, _, u| ran.push(u.clone()))
            .on_update(|s| {
                learned.push(s.input().map_err(|e| e.to_string())?);
                Ok(())
            }),
    )
    .unwrap();
    assert_eq!(ran.len(), 3);
    assert_eq!(learned.len(), 3);
    // The input saved after trial l is the one trial l + 1 ran.
    assert_eq!(learned[0], ran[1]);
    assert_eq!(learned[1], ran[2]);
    assert_eq!(learned[2], out.u);
    assert_ne!(learned[0], ran[0]);
}

#[test]
fn a_state_from_another_arm_grid_or_law_is_refused() {
    let (exp, settings) = setup();
    let reference = exp.reference().unwrap();
    let u0 = exp.u0().unwrap();
    let grid = reference.grid();
    let resume = |state: LearningState| {
        run_ilc_with(
            &mut exp.simulator().unwrap(),
            &reference,
            &settings,
            &u0,
            RunHooks::new().resume(state),
        )
        .unwrap_err()
        .to_string()
    };
    // Another arm: two joints.
    let two = LearningLaw::new(LearningSignal::D { gd: vec![1.0; 2] });
    let n = grid.intervals();
    let s = LearningState::new(1, &Signal::zeros(n, 2), &two, grid).unwrap();
    let e = resume(s);
    assert!(e.contains("dof"), "{e}");
    // Another grid: one interval more.
    let g2 = TimeGrid::new(grid.h(), n + 1).unwrap();
    let s = LearningState::new(1, &Signal::zeros(n + 1, 6), settings.law(), g2).unwrap();
    let e = resume(s);
    assert!(e.contains("grid intervals"), "{e}");
    // Another law: a different gamma.
    let mut law = settings.law().clone();
    law.gamma = 0.25;
    let s = LearningState::new(1, &u0, &law, grid).unwrap();
    let e = resume(s);
    assert!(e.contains("law's gamma"), "{e}");
    // A state without its history, or past the budget.
    let s = LearningState::new(1, &u0, settings.law(), grid).unwrap();
    let e = resume(s);
    assert!(e.contains("history"), "{e}");
    let mut s = LearningState::new(TRIALS, &u0, settings.law(), grid).unwrap();
    for _ in 0..TRIALS {
        s.record_trial(1.0, coilc::ilc::StopReason::Completed, 1.0);
    }
    let e = resume(s);
    assert!(e.contains("past the budget"), "{e}");
}

#[test]
fn a_non_finite_u0_names_sample_and_joint() {
    let (exp, settings) = setup();
    let reference = exp.reference().unwrap();
    let mut u0 = exp.u0().unwrap();
    u0.sample_mut(17)[4] = f64::NAN;
    let e = run_ilc(
        &mut exp.simulator().unwrap(),
        &reference,
        &settings,
        &u0,
        |_, _, _, _| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("u0") && e.contains("sample 17 joint 5"), "{e}");
}
