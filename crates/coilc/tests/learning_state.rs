//! The learning state survives a restart: its JSON reads back bit for bit,
//! and a state that does not belong to the run (other arm size, grid or
//! law), of another version, of a bad shape or with non-finite values is
//! refused with a message naming what is wrong.

use coilc::ilc::{
    LearningLaw, LearningSignal, LearningState, QFilter, StopReason, Weighting,
    LEARNING_STATE_VERSION,
};
use coilc::{Signal, TimeGrid};
use proptest::prelude::*;

fn law(dof: usize) -> LearningLaw {
    let mut law = LearningLaw::new(LearningSignal::Pd {
        gp: vec![100.0; dof],
        gd: vec![20.0; dof],
    });
    law.weighting = Weighting::ModelBased;
    law.q_filter = Some(QFilter { cutoff_hz: 25.0 });
    law
}

fn state(dof: usize, n: usize, values: &[f64]) -> LearningState {
    let grid = TimeGrid::new(1e-3, n).unwrap();
    let u = Signal::from_fn(n, dof, |k, r| {
        for (j, v) in r.iter_mut().enumerate() {
            *v = values[(k * dof + j) % values.len()];
        }
    });
    let mut s = LearningState::new(3, &u, &law(dof), grid).unwrap();
    s.record_trial(0.25, StopReason::PositionMax(4), 0.1);
    s.record_trial(0.5, StopReason::Braking(0), 0.05);
    s.record_trial(1e-3 * n as f64, StopReason::Completed, 0.01);
    s
}

proptest! {
    #[test]
    fn json_round_trip_is_bit_exact(
        values in prop::collection::vec(prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO, 1..50),
        dof in 1usize..7,
        n in 1usize..40,
    ) {
        let s = state(dof, n, &values);
        let back = LearningState::from_json(&s.to_json()).unwrap();
        prop_assert_eq!(&back, &s);
        let (a, b) = (back.input().unwrap(), s.input().unwrap());
        for (x, y) in a.as_slice().iter().zip(b.as_slice()) {
            prop_assert_eq!(x.to_bits(), y.to_bits());
        }
    }

    /// Any text is an error or a valid state, never a panic.
    #[test]
    fn from_json_never_panics(text in ".{0,200}") {
        let _ = LearningState::from_json(&text);
    }
}

#[test]
fn the_file_says_what_it_is() {
    let s = state(2, 4, &[0.5, -1.25]);
    let v: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
    assert_eq!(v["format"], "coilc-learning-state");
    assert_eq!(v["version"], LEARNING_STATE_VERSION);
    assert_eq!(v["trial"], 3);
    assert_eq!(v["dof"], 2);
    assert_eq!(v["intervals"], 4);
    assert_eq!(v["law"]["signal"]["kind"], "pd");
    assert_eq!(v["law"]["weighting"], "model_based");
    assert_eq!(v["u"].as_array().unwrap().len(), 8);
    assert_eq!(v["history"][0]["stop_reason"], "position_max:5");
    assert_eq!(v["history"][1]["stop_reason"], "braking:1");
    let back = LearningState::from_json(&s.to_json()).unwrap();
    assert_eq!(back.history().len(), 3);
    assert_eq!(back.history()[0].stop_reason(), StopReason::PositionMax(4));
    assert_eq!(back.history()[1].stop_time_s(), 0.5);
}

fn edit(s: &LearningState, f: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
    f(&mut v);
    v.to_string()
}

#[test]
fn bad_files_are_refused_by_what_is_wrong() {
    let s = state(2, 4, &[0.5, -1.25]);
    let cases: Vec<(String, &str)> = vec![
        (edit(&s, |v| v["version"] = 2.into()), "version 2"),
        (edit(&s, |v| v["format"] = "other".into()), "format"),
        (
            edit(&s, |v| {
                v["u"].as_array_mut().unwrap().pop().map(|_| ()).unwrap()
            }),
            "learning state u",
        ),
        (
            edit(&s, |v| v["u"][5] = serde_json::Value::Null),
            "invalid type: null",
        ),
        (edit(&s, |v| v["h"] = 0.0.into()), "sample step"),
        (edit(&s, |v| v["intervals"] = 0.into()), "interval"),
        (edit(&s, |v| v["dof"] = 0.into()), "dof"),
        (edit(&s, |v| v["law"]["gamma"] = 1.5.into()), "gamma"),
        (
            edit(&s, |v| v["law"]["signal"]["gp"] = serde_json::json!([1.0])),
            "gp",
        ),
        (
            edit(&s, |v| v["history"][1]["stop_reason"] = "sideways".into()),
            "sideways",
        ),
        (edit(&s, |v| v["extra"] = 1.into()), "extra"),
        (
            edit(&s, |v| v["intervals"] = serde_json::json!(u64::MAX)),
            "learning state",
        ),
        (
            s.to_json().replacen("\"u\":[", "\"u\":[1e400,", 1),
            "learning state",
        ),
        ("[]".to_string(), "learning-state"),
        ("{".to_string(), "learning-state"),
    ];
    for (text, needle) in cases {
        let e = LearningState::from_json(&text).unwrap_err().to_string();
        assert!(e.contains(needle), "`{needle}` not in: {e}");
    }
}

#[test]
fn non_finite_input_names_sample_and_joint() {
    let grid = TimeGrid::new(1e-3, 3).unwrap();
    let mut u = Signal::zeros(3, 2);
    u.sample_mut(2)[1] = f64::NAN;
    let e = LearningState::new(0, &u, &law(2), grid).unwrap_err();
    assert!(e.to_string().contains("sample 2 joint 2"), "{e}");
    let mut s = state(2, 3, &[1.0]);
    let e = s.set_input(1, &u).unwrap_err();
    assert!(e.to_string().contains("sample 2 joint 2"), "{e}");
    // A non-finite history value is written, and refused on reading.
    s.record_trial(f64::NAN, StopReason::Completed, 0.0);
    let e = LearningState::from_json(&s.to_json()).unwrap_err();
    assert!(e.to_string().contains("null"), "{e}");
}

#[test]
fn another_arm_grid_or_law_is_refused_naming_the_difference() {
    let s = state(2, 4, &[0.5]);
    let grid = s.grid();
    assert!(s.check_compatible(&law(2), grid, 2).is_ok());
    let e = s
        .check_compatible(&law(3), grid, 3)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("dof") && e.contains("is 2") && e.contains("is 3"),
        "{e}"
    );
    let e = s
        .check_compatible(&law(2), TimeGrid::new(2e-3, 4).unwrap(), 2)
        .unwrap_err()
        .to_string();
    assert!(e.contains("grid step h") && e.contains("0.002"), "{e}");
    let e = s
        .check_compatible(&law(2), TimeGrid::new(1e-3, 5).unwrap(), 2)
        .unwrap_err()
        .to_string();
    assert!(e.contains("grid intervals") && e.contains('5'), "{e}");
    let variants: Vec<(LearningLaw, &str)> = vec![
        (
            {
                let mut l = law(2);
                l.signal = LearningSignal::D { gd: vec![20.0; 2] };
                l
            },
            "law's signal",
        ),
        (
            {
                let mut l = law(2);
                l.signal = LearningSignal::Pd {
                    gp: vec![100.0, 90.0],
                    gd: vec![20.0; 2],
                };
                l
            },
            "law's gp",
        ),
        (
            {
                let mut l = law(2);
                l.signal = LearningSignal::Pd {
                    gp: vec![100.0; 2],
                    gd: vec![20.0, 1.0],
                };
                l
            },
            "law's gd",
        ),
        (
            {
                let mut l = law(2);
                l.weighting = Weighting::Constant;
                l
            },
            "law's weighting",
        ),
        (
            {
                let mut l = law(2);
                l.gamma = 0.1;
                l
            },
            "law's gamma",
        ),
        (
            {
                let mut l = law(2);
                l.lead = 2;
                l
            },
            "law's lead",
        ),
        (
            {
                let mut l = law(2);
                l.q_filter = None;
                l
            },
            "law's q_filter",
        ),
        (
            {
                let mut l = law(2);
                l.torque_limit = Some(vec![5.0; 2]);
                l
            },
            "law's torque_limit",
        ),
    ];
    for (l, needle) in variants {
        let e = s.check_compatible(&l, grid, 2).unwrap_err().to_string();
        assert!(e.contains(needle), "`{needle}` not in: {e}");
    }
}
