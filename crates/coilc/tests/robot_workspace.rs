//! Workspace constraints on the robot side (`coilc::robot::Session`): the
//! `[[workspace]]` text sets them on the COILC and braking rules (refused
//! elsewhere, with errors naming the frame or key), the state file's key
//! covers them (a state saved with one table height is refused under
//! another), and the predictive stop keeps every measured sample of a
//! sampled plant on the allowed side of a workspace plane, where the
//! one-sample-late stop overshoots by at most one sample's travel.

use coilc::ilc::{
    ConstraintBox, LearningLaw, LearningSignal, StopReason, StopRule, Verdict, Workspace,
    WorkspaceConstraint,
};
use coilc::robot::{parse_workspace, ErrorKind, Session};
use coilc::{Model, Reference, Signal, TimeGrid};

const H: f64 = 0.002;
const N: usize = 400;

/// `q_j(t) = q0_j + v_j·t + ½·a_j·t²` on the grid: a plant whose motion
/// the one-step prediction `q + h·q̇ + ½h²·q̈` reproduces exactly (with
/// `q̈` from the backward difference of `q̇`, exact for linear `q̇`).
fn quadratic(q0: &[f64], v: &[f64], a: &[f64]) -> Reference {
    let dof = q0.len();
    let grid = TimeGrid::new(H, N).unwrap();
    let t = |k: usize| k as f64 * H;
    let q = Signal::from_fn(N + 1, dof, |k, r| {
        for j in 0..dof {
            r[j] = q0[j] + v[j] * t(k) + 0.5 * a[j] * t(k) * t(k);
        }
    });
    let qd = Signal::from_fn(N + 1, dof, |k, r| {
        for j in 0..dof {
            r[j] = v[j] + a[j] * t(k);
        }
    });
    let qdd = Signal::from_fn(N + 1, dof, |_, r| r.copy_from_slice(a));
    Reference::new(grid, q, qd, qdd).unwrap()
}

fn puma() -> Model {
    coilc::models::by_name("puma560").unwrap()
}

fn wide_coilc(dof: usize) -> StopRule {
    StopRule::OutputConstraint {
        bounds: ConstraintBox::positions(vec![-10.0; dof], vec![10.0; dof]).unwrap(),
        workspace: Workspace::none(),
    }
}

fn session(r: &Reference, rule: StopRule) -> Session {
    let mut s = Session::new(r.clone()).unwrap();
    s.set_rule(rule).unwrap();
    let dof = r.dof();
    s.set_law(
        LearningLaw::new(LearningSignal::D { gd: vec![1.0; dof] }),
        None,
    )
    .unwrap();
    s
}

/// A table top `z ≥ height` (m) under the tip, as `[[workspace]]` text.
fn table(height: f64) -> String {
    format!(
        "[[workspace]]\nname = \"table\"\nframe = \"tip\"\n\
         halfspace = [{{ normal = [0, 0, -1], offset_m = {} }}]\n",
        -height
    )
}

fn a_path() -> Reference {
    quadratic(
        &[0.0, -0.6, 0.4, 0.0, 0.3, 0.0],
        &[0.2, 0.4, -0.3, 0.1, 0.2, 0.0],
        &[0.0, 0.5, 0.4, 0.0, -0.2, 0.0],
    )
}

/// The experiment file's tables parse with the one parser; errors name the
/// table and key, an unknown key, or the missing table.
#[test]
fn workspace_text_parses_with_the_experiment_files_parser() {
    let text = format!(
        "{}\n[[workspace]]\nname = \"fixture\"\nframe = \"link3\"\npoint_m = [0.1, 0, 0]\n\
         box_min_m = [0.4, -0.1, 0.0]\nbox_max_m = [0.6, 0.1, 0.2]\nkeep = \"outside\"\n",
        table(0.1)
    );
    let c = parse_workspace(&text).unwrap();
    assert_eq!(c.len(), 2);
    assert_eq!(c[0].tag().as_str(), "table@tip");
    assert_eq!(c[1].tag().as_str(), "fixture@link3");
    assert_eq!(c[1].point_m(), [0.1, 0.0, 0.0]);
    let e = parse_workspace("").unwrap_err();
    assert!(e.to_string().contains("no [[workspace]] table"), "{e}");
    let e = parse_workspace(&text.replace("keep = \"outside\"", "")).unwrap_err();
    assert!(
        e.to_string().contains("workspace[2] ('fixture').keep"),
        "{e}"
    );
    let e = parse_workspace(&text.replace("point_m", "point")).unwrap_err();
    assert!(e.to_string().contains("point"), "{e}");
    assert_eq!(e.kind(), ErrorKind::Invalid);
    let e = parse_workspace("[arm]\nmodel = \"puma560\"\n").unwrap_err();
    assert!(e.to_string().contains("arm"), "{e}");
}

/// `set_workspace` applies to COILC and braking only, resolves frames on
/// the model (a missing one is named), needs a rule, is refused during a
/// trial, and changes nothing when it fails.
#[test]
fn set_workspace_is_checked_and_atomic() {
    let r = a_path();
    let m = puma();
    for rule in [StopRule::Never, StopRule::ErrorBound { eps: 0.1 }] {
        let mut s = session(&r, rule.clone());
        let e = s.set_workspace_toml(&m, &table(0.0)).unwrap_err();
        assert!(e.to_string().contains("coilc_braking"), "{e}");
        assert_eq!(s.rule(), Some(&rule), "unchanged");
    }
    let mut s = session(&r, wide_coilc(6));
    let e = s
        .set_workspace_toml(&m, &table(0.0).replace("\"tip\"", "\"tool9\""))
        .unwrap_err();
    assert!(e.to_string().contains("'tool9'"), "{e}");
    assert!(s.rule().unwrap().workspace().is_empty(), "unchanged");
    let e = s
        .set_workspace_toml(&coilc::models::planar_2r(1.0, 1.0, 1.0, 1.0), &table(0.0))
        .unwrap_err();
    assert!(e.to_string().contains("2 joints"), "{e}");

    s.set_workspace_toml(&m, &table(-5.0)).unwrap();
    let ws = s.rule().unwrap().workspace();
    assert_eq!(ws.len(), 1);
    assert_eq!(
        s.rule().unwrap().bounds(),
        wide_coilc(6).bounds(),
        "the joint box stays"
    );
    // Replaced, not added to.
    s.set_workspace_toml(&m, &table(-4.0)).unwrap();
    assert_eq!(s.rule().unwrap().workspace().len(), 1);

    s.begin_trial().unwrap();
    let e = s.set_workspace_toml(&m, &table(-3.0)).unwrap_err();
    assert_eq!(e.kind(), ErrorKind::State);

    let mut bare = Session::new(r.clone()).unwrap();
    let e = bare.set_workspace_toml(&m, &table(0.0)).unwrap_err();
    assert!(e.to_string().contains("no stop rule"), "{e}");
}

/// The state's key covers the workspace constraints: a state saved with a
/// table at 0.10 m loads under the same table and is refused under a table
/// at 0.12 m or without one (the message names the workspace), and the key
/// names the model by hash instead of holding its whole description.
#[test]
fn a_state_saved_under_one_table_height_is_refused_under_another() {
    let r = a_path();
    let m = puma();
    let with = |height: Option<f64>| {
        let mut s = session(&r, wide_coilc(6));
        if let Some(h) = height {
            s.set_workspace_toml(&m, &table(h)).unwrap();
        }
        s
    };
    let mut a = with(Some(0.10));
    a.begin_trial().unwrap();
    for k in 0..=3 {
        let (q, qd) = (r.q().sample(k), r.qd().sample(k));
        assert_eq!(a.check(k, q, qd).unwrap(), Verdict::Continue);
        a.push(k, q, qd, None, &[0.1; 6]).unwrap();
    }
    a.finish().unwrap();
    a.update().unwrap();
    let text = a.to_json().unwrap();
    let key = a.key().unwrap();
    assert!(key.workspace.contains("table@tip"), "{}", key.workspace);
    assert!(key.workspace.contains("sha256:"), "{}", key.workspace);
    assert!(key.workspace.len() < 1000, "{}", key.workspace.len());
    assert!(!key.rule.contains("Some("), "{}", key.rule);

    let mut same = with(Some(0.10));
    same.load_json(&text).unwrap();
    assert_eq!((same.trial(), same.input()), (1, a.input()));

    for other in [Some(0.12), None] {
        let mut s = with(other);
        let e = s.load_json(&text).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::Incompatible, "{e}");
        assert!(e.to_string().contains("workspace constraints"), "{e}");
        assert_eq!(s.trial(), 0, "nothing changed");
    }
    // The same table resolved on another model (its hash differs).
    let mut s = session(&r, wide_coilc(6));
    let akb = coilc::models::by_name("puma560-akb").unwrap();
    s.set_workspace_toml(&akb, &table(0.10)).unwrap();
    let e = s.load_json(&text).unwrap_err();
    assert!(e.to_string().contains("workspace constraints"), "{e}");

    // A state without workspace constraints has no `workspace` key at all
    // (files from before them load unchanged).
    let plain = with(None);
    assert!(plain.key().unwrap().workspace.is_empty());
    assert!(!plain.to_json().unwrap().contains("\"workspace\""));
}

/// Runs one trial of the quadratic plant `r` (the measured state is the
/// plant's sample) until the session stops; returns the stop sample and
/// reason and the clearance of every checked sample.
fn drive(s: &mut Session, r: &Reference, ws: &Workspace) -> (usize, StopReason, Vec<f64>) {
    s.begin_trial().unwrap();
    let mut c = vec![0.0; ws.len()];
    let mut seen = Vec::new();
    for k in 0..=N {
        let (q, qd) = (r.q().sample(k), r.qd().sample(k));
        ws.clearances(q, &mut c).unwrap();
        seen.push(c.iter().copied().fold(f64::INFINITY, f64::min));
        match s.check(k, q, qd).unwrap() {
            Verdict::Stop(why) => return (k, why, seen),
            Verdict::Continue => s.push(k, q, qd, None, &[0.0; 6]).unwrap(),
        }
    }
    panic!("the plant never reached the table");
}

/// The predictive stop keeps every measured sample of a sampled plant on
/// the allowed side of a workspace plane; the plain check stops one sample
/// late, outside by at most the sample's travel. Over random plane
/// heights, paths and frames (tip and link 3).
#[test]
fn the_predictive_stop_keeps_measured_samples_above_the_table() {
    let m = puma();
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut uniform = |lo: f64, hi: f64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        lo + (hi - lo) * (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut overshoots = 0;
    for case in 0..40 {
        let q0: Vec<f64> = (0..6).map(|_| uniform(-1.0, 1.0)).collect();
        let v: Vec<f64> = (0..6).map(|_| uniform(-1.0, 1.0)).collect();
        let a: Vec<f64> = (0..6).map(|_| uniform(-2.0, 2.0)).collect();
        let r = quadratic(&q0, &v, &a);
        let frame = if case % 2 == 0 { "tip" } else { "link3" };
        // The frame's height along the path; a table between the start
        // and the lowest point, so the path crosses it.
        let probe = Workspace::new(
            &m,
            vec![WorkspaceConstraint::new(
                "probe",
                frame,
                [0.0; 3],
                coilc::ilc::Region::Halfspaces(vec![coilc::ilc::Halfspace::new(
                    [0.0, 0.0, -1.0],
                    0.0,
                )
                .unwrap()]),
            )
            .unwrap()],
        )
        .unwrap();
        let mut p = [[0.0; 3]];
        let z: Vec<f64> = (0..=N)
            .map(|k| {
                probe.points(r.q().sample(k), &mut p).unwrap();
                p[0][2]
            })
            .collect();
        let lowest = z.iter().copied().fold(f64::INFINITY, f64::min);
        if z[0] - lowest < 0.02 {
            continue; // the frame hardly descends on this path
        }
        let height = lowest + uniform(0.2, 0.8) * (z[0] - lowest);
        let text = table(height).replace("\"tip\"", &format!("\"{frame}\""));
        let mut ws = None;
        let mut stops = Vec::new();
        for predictive in [true, false] {
            let mut s = session(&r, wide_coilc(6));
            s.set_workspace_toml(&m, &text).unwrap();
            s.set_predictive(predictive).unwrap();
            let w = ws.get_or_insert_with(|| s.rule().unwrap().workspace().clone());
            let (k, why, seen) = drive(&mut s, &r, &w.clone());
            assert_eq!(why.to_string(), format!("workspace:table@{frame}"));
            // Every pushed sample is inside either way.
            assert!(seen[..k].iter().all(|c| *c > 0.0), "case {case}");
            // Every pushed sample is recorded, and nothing after.
            assert_eq!(s.record().len(), k);
            stops.push((k, seen[k]));
            // The clearance is the height above the table (two paths:
            // `clearances` and the points' z).
            for (i, c) in seen.iter().enumerate() {
                assert!((c - (z[i] - height)).abs() < 1e-12, "case {case}");
            }
            let step = (z[k] - z[k.saturating_sub(1)]).abs();
            if predictive {
                assert!(
                    seen[k] > 0.0,
                    "case {case}: predictive stop sample outside: {}",
                    seen[k]
                );
                // The next sample (the plant's, z from the points) is
                // outside: the stop is not early.
                assert!(z[k + 1] - height <= 0.0, "case {case}: stopped early");
            } else {
                assert!(seen[k] <= 0.0, "case {case}: the plain check stops outside");
                // Outside by at most the last sample's descent (the plane
                // is horizontal: the clearance is the height above it).
                assert!(
                    -seen[k] <= step + 1e-12,
                    "case {case}: {} > {step}",
                    -seen[k]
                );
            }
        }
        assert_eq!(stops[1].0, stops[0].0 + 1, "case {case}: one sample apart");
        overshoots += (stops[1].1 < 0.0) as usize;
    }
    assert!(overshoots >= 10, "only {overshoots} cases overshot");
}
