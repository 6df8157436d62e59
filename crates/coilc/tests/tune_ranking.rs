//! The objective of `coilc tune` as an order on results, without a
//! simulation: a law that reaches μ and then loses it ranks below every law
//! that keeps it, whatever its trial count; within a class, fewer trials to
//! μ and then less robot time win; a candidate scores as its worst plant.

use coilc::experiment::tune::{
    candidates, ranking, score_cmp, Grade, PlantRun, Runs, Trial, Tried,
};
use coilc::experiment::{parse, MethodRow};

/// A row that reached μ at `first` (or never), lost it at `lost`.
fn row(first: Option<usize>, lost: Option<usize>, robot_time: f64) -> MethodRow {
    MethodRow {
        first_accurate_trial: first,
        accuracy_lost_at_trial: lost,
        robot_time_s: first.map(|_| robot_time),
        final_max_error_rad: Some(0.01),
        ..MethodRow::failed("coilc", "ok".to_string())
    }
}

fn runs(rows: Vec<MethodRow>) -> Runs {
    let plants = rows
        .into_iter()
        .enumerate()
        .map(|(i, row)| PlantRun {
            plant: format!("plant {i}"),
            row,
        })
        .collect();
    Runs::new(plants).unwrap()
}

fn tried(rows: Vec<MethodRow>) -> Tried {
    let (exp, _) = parse("f.toml", include_str!("fixtures/two-link-d.toml"), &[]).unwrap();
    Tried {
        candidate: candidates(&exp, false).remove(0),
        verdict: "monotone".to_string(),
        trial: Trial::Ran(runs(rows)),
    }
}

#[test]
fn a_law_that_loses_accuracy_ranks_below_every_law_that_keeps_it() {
    let lost_fast = row(Some(2), Some(3), 4.0);
    let kept_slow = row(Some(12), None, 30.0);
    assert_eq!(Grade::of(&lost_fast), Grade::Lost);
    assert_eq!(Grade::of(&kept_slow), Grade::Holds);
    assert!(score_cmp(&kept_slow, &lost_fast).is_lt());
    // Both reach μ: a lost law is still a success (exit 0) when it is all
    // there is, but never above a kept one.
    assert!(Grade::Lost.reaches_mu() && !Grade::Never.reaches_mu());
    let never = row(None, None, 0.0);
    assert!(score_cmp(&lost_fast, &never).is_lt());
    let t = vec![
        tried(vec![lost_fast.clone()]),
        tried(vec![kept_slow.clone()]),
    ];
    assert_eq!(ranking(&t), vec![1, 0]);
}

#[test]
fn within_a_class_fewer_trials_then_less_robot_time_win() {
    let a = row(Some(5), None, 20.0);
    let b = row(Some(5), None, 19.0);
    let c = row(Some(4), None, 25.0);
    assert!(score_cmp(&b, &a).is_lt());
    assert!(score_cmp(&c, &b).is_lt());
    let outside = MethodRow {
        violations: 3,
        ..row(Some(1), None, 1.0)
    };
    let diverged = MethodRow {
        status: "diverged at trial 4: the simulated state became non-finite".into(),
        ..row(None, None, 0.0)
    };
    // A law that drives a point through a workspace constraint is as
    // disqualified as one that leaves the joint box.
    let through_the_table = MethodRow {
        workspace_violations: 7,
        ..row(Some(1), None, 1.0)
    };
    assert_eq!(Grade::of(&outside), Grade::Violates);
    assert_eq!(Grade::of(&through_the_table), Grade::Violates);
    assert!(score_cmp(&row(Some(9), None, 30.0), &through_the_table).is_lt());
    assert!(coilc::experiment::tune::limitation_of(&through_the_table).contains("workspace"));
    assert_eq!(Grade::of(&diverged), Grade::Failed);
    assert!(score_cmp(&row(None, None, 0.0), &outside).is_lt());
    assert!(score_cmp(&outside, &diverged).is_lt());
}

#[test]
fn a_candidate_scores_as_its_worst_plant() {
    // Nominal fast, a heavier draw slower, a lighter draw as fast.
    let r = runs(vec![
        row(Some(3), None, 10.0),
        row(Some(6), None, 20.0),
        row(Some(3), None, 10.0),
    ]);
    assert_eq!(r.worst(), 1);
    assert_eq!(r.worst_plant(), "plant 1");
    assert_eq!(r.row().first_accurate_trial, Some(6));
    // A draw that loses accuracy is worse than a slower one that keeps it.
    let r = runs(vec![row(Some(3), Some(5), 10.0), row(Some(9), None, 30.0)]);
    assert_eq!(r.worst(), 0);
    // Ties go to the first plant (the simulated arm).
    assert_eq!(runs(vec![row(Some(3), None, 10.0); 2]).worst(), 0);
    assert!(Runs::new(Vec::new()).is_none());
    // Ranked by the worst plant: a candidate fast on the nominal arm but
    // slow on a draw ranks below one that is steady on both.
    let t = vec![
        tried(vec![row(Some(2), None, 5.0), row(Some(8), None, 25.0)]),
        tried(vec![row(Some(4), None, 12.0), row(Some(5), None, 15.0)]),
    ];
    assert_eq!(ranking(&t), vec![1, 0]);
}
