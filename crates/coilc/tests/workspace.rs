//! Workspace constraints (docs/workspace.md): the constrained point's
//! forward kinematics against Pinocchio's frame poses of the UR5 to 1e-12 m;
//! clearances against their closed forms; the reach bound
//! `‖p(q') − p(q)‖ ≤ Σ_j R_j·|q'_j − q_j|` over random configurations; the
//! stop time of a workspace crossing against a closed form, with the stop
//! row on the allowed side; and, over random arms, half-spaces and inputs,
//! no recorded sample of a COILC trial outside any constraint — and, with
//! the braking rule, the braked arm at rest outside every keep-out box.

mod common;

use coilc::ilc::{
    ConstraintBox, Halfspace, Keep, ModelUncertainty, Region, StopReason, StopRule, TrialRecord,
    Workspace, WorkspaceConstraint,
};
use coilc::sim::{ComputedTorque, SimConfig, Simulator};
use coilc::{DhConvention, DhRow, LinkSpec, Model, ModelBuilder, Reference, Signal, TimeGrid};
use common::Rng;
use serde_json::Value;

const REF: &str = include_str!("fixtures/ur5_pinocchio.json");

fn halfspace(name: &str, frame: &str, point: [f64; 3], n: [f64; 3], b: f64) -> WorkspaceConstraint {
    WorkspaceConstraint::new(
        name,
        frame,
        point,
        Region::Halfspaces(vec![Halfspace::new(n, b).unwrap()]),
    )
    .unwrap()
}

fn pose(v: &Value) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for (r, row) in v.as_array().unwrap().iter().enumerate() {
        for (c, x) in row.as_array().unwrap().iter().enumerate() {
            m[r][c] = x.as_f64().unwrap();
        }
    }
    m
}

fn apply(m: &[[f64; 4]; 4], p: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3])
}

#[test]
fn constrained_points_match_pinocchio_frames_to_1e_12() {
    let reference: Value = serde_json::from_str(REF).unwrap();
    let model = common::ur5();
    let offset = [0.031, -0.047, 0.112];
    // Two points per reference frame: its origin and an offset point; the
    // last link by name and as `link6`.
    let frames = ["ee_link", "tool0", "wrist_3_link"];
    let mut specs = Vec::new();
    for f in frames {
        specs.push(halfspace(
            &format!("{f}-o"),
            f,
            [0.0; 3],
            [0.0, 0.0, 1.0],
            10.0,
        ));
        specs.push(halfspace(
            &format!("{f}-p"),
            f,
            offset,
            [0.0, 0.0, 1.0],
            10.0,
        ));
    }
    specs.push(halfspace(
        "by-index",
        "link6",
        offset,
        [0.0, 0.0, 1.0],
        10.0,
    ));
    let ws = Workspace::new(&model, specs).unwrap();
    let order: Vec<String> = ws.constraints().map(|c| c.name().to_string()).collect();
    let mut points = vec![[0.0; 3]; ws.len()];
    let mut worst = 0.0f64;
    for state in reference["states"].as_array().unwrap() {
        let q: Vec<f64> = state["input"]["q"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        ws.points(&q, &mut points).unwrap();
        for (i, name) in order.iter().enumerate() {
            let (frame, which) = name.rsplit_once('-').unwrap();
            let frame = if frame == "by" { "wrist_3_link" } else { frame };
            let m = match frame {
                "wrist_3_link" => pose(&state["output"]["pose"]),
                f => pose(&state["frames"][f]),
            };
            let p = if which == "o" { [0.0; 3] } else { offset };
            let want = apply(&m, p);
            for a in 0..3 {
                let d = (points[i][a] - want[a]).abs();
                assert!(
                    d <= 1e-12,
                    "{name} axis {a}: {} vs {}",
                    points[i][a],
                    want[a]
                );
                worst = worst.max(d);
            }
        }
    }
    eprintln!("worst deviation from Pinocchio: {worst:.2e} m");
}

#[test]
fn clearances_match_their_closed_forms() {
    let mut rng = Rng::new(7);
    for _ in 0..2000 {
        let p = [0, 1, 2].map(|_| rng.uniform(-2.0, 2.0));
        // A half-space: signed distance to its plane, any normal scale.
        let n = [0, 1, 2].map(|_| rng.uniform(-3.0, 3.0));
        let b = rng.uniform(-1.0, 1.0);
        let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        let h = Region::Halfspaces(vec![Halfspace::new(n, b).unwrap()]);
        let want = (b - (n[0] * p[0] + n[1] * p[1] + n[2] * p[2])) / norm;
        approx::assert_abs_diff_eq!(h.clearance(&p), want, epsilon = 1e-12);
        // A box: inside, the depth; outside, the distance to the nearest
        // point of the box (p clamped into it).
        let lo = [0, 1, 2].map(|_| rng.uniform(-1.0, 0.0));
        let hi = lo.map(|x| x + rng.uniform(0.1, 1.5));
        let clamped = [0, 1, 2].map(|a| p[a].clamp(lo[a], hi[a]));
        let dist = (0..3)
            .map(|a| (p[a] - clamped[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        let depth = (0..3)
            .map(|a| (p[a] - lo[a]).min(hi[a] - p[a]))
            .fold(f64::INFINITY, f64::min);
        let inside = dist == 0.0;
        let keep_out = Region::Box {
            min: lo,
            max: hi,
            keep: Keep::Outside,
        };
        let keep_in = Region::Box {
            min: lo,
            max: hi,
            keep: Keep::Inside,
        };
        let (out, inn) = (keep_out.clearance(&p), keep_in.clearance(&p));
        if inside {
            approx::assert_abs_diff_eq!(out, -depth, epsilon = 1e-12);
            approx::assert_abs_diff_eq!(inn, depth, epsilon = 1e-12);
        } else {
            approx::assert_abs_diff_eq!(out, dist, epsilon = 1e-12);
            assert!(inn < 0.0 && inn >= -dist - 1e-12, "{inn} vs {dist}");
        }
    }
    // A NaN point is never allowed.
    let b = Region::Box {
        min: [0.0; 3],
        max: [1.0; 3],
        keep: Keep::Outside,
    };
    assert!(b.clearance(&[f64::NAN, 5.0, 5.0]).is_nan());
}

/// A random arm of 2–5 revolute links with a random tool frame
/// ([`common::random_limited_arm`]).
fn random_arm(rng: &mut Rng) -> Model {
    common::random_limited_arm(rng, "random-ws", 5, true)
}

#[test]
fn the_reach_bounds_how_far_a_point_moves() {
    let mut rng = Rng::new(11);
    let mut models = vec![common::ur5(), coilc::models::puma560()];
    for _ in 0..20 {
        models.push(random_arm(&mut rng));
    }
    for model in &models {
        let n = model.dof();
        let frame = if model.links()[0].name == "shoulder_link" {
            "tool0".to_string()
        } else {
            format!("link{}", 1 + (rng.next_u64() as usize) % n)
        };
        let point = [0, 1, 2].map(|_| rng.uniform(-0.2, 0.2));
        let ws = Workspace::new(
            model,
            vec![halfspace("c", &frame, point, [1.0, 0.0, 0.0], 5.0)],
        )
        .unwrap();
        let tip = Workspace::new(
            model,
            vec![halfspace("t", "tip", point, [1.0, 0.0, 0.0], 5.0)],
        )
        .unwrap();
        for w in [&ws, &tip] {
            let (mut p, mut p2) = ([[0.0; 3]], [[0.0; 3]]);
            for _ in 0..200 {
                let q = common::random_q(&mut rng, model);
                let scale = if rng.unit() < 0.5 { 1e-3 } else { 1.0 };
                let dq: Vec<f64> = (0..n).map(|_| scale * rng.uniform(-1.0, 1.0)).collect();
                let q2: Vec<f64> = q.iter().zip(&dq).map(|(a, b)| a + b).collect();
                w.points(&q, &mut p).unwrap();
                w.points(&q2, &mut p2).unwrap();
                let moved = (0..3)
                    .map(|a| (p2[0][a] - p[0][a]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let bound: f64 = w.reach(0).iter().zip(&dq).map(|(r, d)| r * d.abs()).sum();
                assert!(
                    moved <= bound * (1.0 + 1e-12) + 1e-15,
                    "{}: moved {moved} > bound {bound}",
                    model.name()
                );
                let l2 = dq.iter().map(|d| d * d).sum::<f64>().sqrt();
                assert!(moved <= w.sensitivity(0) * l2 * (1.0 + 1e-12) + 1e-15);
            }
        }
    }
}

#[test]
fn bad_constraints_are_refused_with_their_names() {
    let model = common::ur5();
    let err = Workspace::new(
        &model,
        vec![halfspace("table", "flange", [0.0; 3], [0.0, 0.0, 1.0], 0.0)],
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("table") && err.contains("flange") && err.contains("tool0"),
        "{err}"
    );
    let err = Workspace::new(
        &model,
        vec![halfspace("a", "link7", [0.0; 3], [0.0, 0.0, 1.0], 0.0)],
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("link7"), "{err}");
    let twice = vec![
        halfspace("t", "tool0", [0.0; 3], [0.0, 0.0, 1.0], 0.0),
        halfspace("t", "ee_link", [0.0; 3], [0.0, 0.0, 1.0], 0.0),
    ];
    assert!(Workspace::new(&model, twice)
        .unwrap_err()
        .to_string()
        .contains("distinct"));
    assert!(Halfspace::new([0.0; 3], 1.0).is_err());
    assert!(Halfspace::new([f64::NAN, 0.0, 1.0], 1.0).is_err());
    assert!(Halfspace::new([0.0, 0.0, 1.0], f64::INFINITY).is_err());
    let bad_box = Region::Box {
        min: [0.0, 0.0, 1.0],
        max: [1.0, 1.0, 1.0],
        keep: Keep::Outside,
    };
    let err = WorkspaceConstraint::new("fixture", "tool0", [0.0; 3], bad_box).unwrap_err();
    assert!(
        err.to_string().contains("fixture") && err.to_string().contains("axis z"),
        "{err}"
    );
    assert!(
        WorkspaceConstraint::new("a@b", "tool0", [0.0; 3], Region::Halfspaces(vec![])).is_err()
    );
    assert!(WorkspaceConstraint::new("a", "tool0", [0.0; 3], Region::Halfspaces(vec![])).is_err());
    let long = "x".repeat(60);
    assert!(WorkspaceConstraint::new(
        &long,
        "tool0",
        [0.0; 3],
        Region::Halfspaces(vec![Halfspace::new([0.0, 0.0, 1.0], 0.0).unwrap()])
    )
    .is_err());
    // A prismatic joint without limits before the point: its travel is unknown.
    let slider = ModelBuilder::new("s", DhConvention::Standard)
        .link(LinkSpec::prismatic("p", DhRow::default()).with_inertial(
            1.0,
            [0.0; 3],
            [[0.0; 3]; 3],
        ))
        .build()
        .unwrap();
    let err = Workspace::new(
        &slider,
        vec![halfspace("t", "tip", [0.0; 3], [0.0, 0.0, 1.0], 1.0)],
    );
    assert!(err.unwrap_err().to_string().contains("position limits"));
    // BEA has no constraint to stop on.
    let ws = Workspace::new(
        &model,
        vec![halfspace("t", "tool0", [0.0; 3], [0.0, 0.0, 1.0], 0.0)],
    )
    .unwrap();
    assert!(StopRule::ErrorBound { eps: 0.1 }
        .with_workspace(ws)
        .is_err());
}

#[test]
fn workspace_stop_reasons_round_trip() {
    let c = halfspace("table", "tool0", [0.0; 3], [0.0, 0.0, 1.0], 0.0);
    let r = StopReason::Workspace(c.tag());
    assert_eq!(r.to_string(), "workspace:table@tool0");
    assert_eq!("workspace:table@tool0".parse::<StopReason>().unwrap(), r);
    assert!("workspace:table".parse::<StopReason>().is_err());
    assert!("workspace:@tool0".parse::<StopReason>().is_err());
    assert_eq!(r.joint(), None);
}

/// Like tests/sim_events.rs for the joint box: a constant force `F` on a
/// slider of mass `m` from rest gives `z(t) = F t²/(2m)` (RK4 integrates a
/// quadratic exactly), so a plane `z ≤ Y` is reached at `t* = √(2mY/F)`.
#[test]
fn a_workspace_crossing_is_located_to_the_event_tolerance() {
    let (m, f, y): (f64, f64, f64) = (2.0, 3.0, 0.3337);
    let t_star = (2.0 * m * y / f).sqrt();
    assert!((t_star * 1e3).fract() > 0.01);
    let model = common::slider(m, Some((-10.0, 10.0)));
    let grid = TimeGrid::new(1e-3, 1000).unwrap();
    let zeros = || Signal::zeros(grid.samples(), 1);
    let reference = Reference::new(grid, zeros(), zeros(), zeros()).unwrap();
    let bounds = ConstraintBox::positions(vec![-5.0], vec![5.0]).unwrap();
    let ws = Workspace::new(
        &model,
        vec![halfspace("lid", "tip", [0.0; 3], [0.0, 0.0, 2.0], 2.0 * y)],
    )
    .unwrap();
    let rule = coilc::ilc::Method::Coilc
        .stop_rule(&bounds, 0.1)
        .unwrap()
        .with_workspace(ws.clone())
        .unwrap();
    for substeps in [1, 4] {
        let config = SimConfig {
            substeps,
            ..SimConfig::default()
        };
        let ctl = ComputedTorque {
            kp: vec![0.0],
            kd: vec![0.0],
        };
        let mut sim = Simulator::new(model.clone(), model.clone(), ctl, config).unwrap();
        let u = Signal::from_fn(grid.intervals(), 1, |_, r| r[0] = f);
        let mut rec = TrialRecord::new(grid, 1).unwrap();
        sim.run_trial(0, &reference, &u, &rule, &mut rec).unwrap();
        assert_eq!(rec.reason().to_string(), "workspace:lid@tip");
        assert!(
            (rec.stop_time() - t_star).abs() <= 1e-9,
            "S = {} vs t* = {t_star}",
            rec.stop_time()
        );
        let last = rec.len() - 1;
        let mut c = [0.0];
        ws.clearances(rec.q().sample(last), &mut c).unwrap();
        assert!(c[0] >= 0.0 && c[0] < 1e-8, "stop row clearance {}", c[0]);
        assert_eq!(rec.grid_rows(), 668);
    }
}

/// One random case: an arm resting at a random pose (the reference holds
/// it), a random constant torque pushing it, a half-space and a keep-out
/// box placed near the tip's start. Returns whether a workspace constraint
/// stopped the trial.
fn random_case(rng: &mut Rng, braking: bool) -> bool {
    let model = random_arm(rng);
    let n = model.dof();
    let q0 = rng.vec(n, -1.0, 1.0);
    let grid = TimeGrid::new(1e-3, 800).unwrap();
    let hold = Signal::from_fn(grid.samples(), n, |_, r| r.copy_from_slice(&q0));
    let zeros = || Signal::zeros(grid.samples(), n);
    let reference = Reference::new(grid, hold, zeros(), zeros()).unwrap();
    // Far bounds for COILC; for the braking rule a box around the start
    // with the arm's velocity limits (its deceleration bound needs them).
    let bounds = if braking {
        let v: Vec<f64> = model.velocity_limits().iter().map(|v| v.unwrap()).collect();
        ConstraintBox::new(
            q0.iter().map(|x| x - 1.2).collect(),
            q0.iter().map(|x| x + 1.2).collect(),
            Some(v.iter().map(|x| -x).collect()),
            Some(v),
        )
        .unwrap()
    } else {
        ConstraintBox::positions(vec![-10.0; n], vec![10.0; n]).unwrap()
    };
    let frame = format!("link{}", 1 + (rng.next_u64() as usize) % n);
    let point = [0, 1, 2].map(|_| rng.uniform(-0.1, 0.1));
    let probe = Workspace::new(
        &model,
        vec![halfspace("p", &frame, point, [1.0, 0.0, 0.0], 9.0)],
    )
    .unwrap();
    let mut p0 = [[0.0; 3]];
    probe.points(&q0, &mut p0).unwrap();
    let p0 = p0[0];
    let dir = [0, 1, 2].map(|_| rng.uniform(-1.0, 1.0));
    let dn = (dir.iter().map(|x| x * x).sum::<f64>()).sqrt();
    let nrm = dir.map(|x| x / dn);
    let gap = rng.uniform(0.01, 0.1);
    let b = nrm.iter().zip(&p0).map(|(a, p)| a * p).sum::<f64>() + gap;
    // A keep-out box beside the start, on another side.
    let side = (rng.next_u64() % 3) as usize;
    let mut lo = p0.map(|x| x - 0.3);
    let mut hi = p0.map(|x| x + 0.3);
    lo[side] = p0[side] + rng.uniform(0.02, 0.1);
    hi[side] = lo[side] + 0.5;
    let specs = vec![
        halfspace("plane", &frame, point, nrm, b),
        WorkspaceConstraint::new(
            "fixture",
            &frame,
            point,
            Region::Box {
                min: lo,
                max: hi,
                keep: Keep::Outside,
            },
        )
        .unwrap(),
    ];
    let ws = Workspace::new(&model, specs).unwrap();
    let margin = 1e-3;
    let uncertainty = ModelUncertainty::new([0.0, 0.0], [[0.0; 3], [0.0; 3]], vec![]).unwrap();
    let rule = if braking {
        match StopRule::braking_for(&model, &uncertainty, &bounds, margin, None) {
            Ok(r) => r,
            // Too weak to hold itself over the box: no braking rule, not a case.
            Err(_) => return false,
        }
    } else {
        coilc::ilc::Method::Coilc.stop_rule(&bounds, 0.1).unwrap()
    }
    .with_workspace(ws.clone())
    .unwrap();
    let ctl = ComputedTorque {
        kp: vec![0.0; n],
        kd: vec![0.0; n],
    };
    let mut sim = Simulator::new(
        model.clone(),
        model.clone(),
        ctl.clone(),
        SimConfig::default(),
    )
    .unwrap();
    let push = rng.vec(n, -20.0, 20.0);
    let u = Signal::from_fn(grid.intervals(), n, |_, r| r.copy_from_slice(&push));
    let mut rec = TrialRecord::new(grid, n).unwrap();
    let mut c = [0.0; 2];
    ws.clearances(&q0, &mut c).unwrap();
    if c.iter().any(|x| *x <= 0.0) {
        return false; // the keep-out box may swallow the start: not a case
    }
    sim.run_trial(0, &reference, &u, &rule, &mut rec).unwrap();
    for k in 0..rec.len() {
        ws.clearances(rec.q().sample(k), &mut c).unwrap();
        assert!(
            c.iter().all(|x| *x >= 0.0),
            "{} ({n} links, {frame}): row {k} of {} outside: {c:?} ({})",
            model.name(),
            rec.len(),
            rec.reason()
        );
    }
    let stopped_by_ws = matches!(rec.reason(), StopReason::Workspace(_));
    if braking && stopped_by_ws {
        let StopRule::Braking { a_max, .. } = &rule else {
            unreachable!()
        };
        let last = rec.len() - 1;
        let (q, v) = (
            rec.q().sample(last).to_vec(),
            rec.qd().sample(last).to_vec(),
        );
        let t_stop = (0..n).map(|j| v[j].abs() / a_max[j]).fold(0.0, f64::max);
        let mut brake = Simulator::new(model.clone(), model, ctl, SimConfig::default()).unwrap();
        let out = brake
            .brake(&q, &v, a_max, &bounds, 1e-3, t_stop + 1.0)
            .unwrap();
        assert!(out.at_rest);
        ws.clearances(brake.state().0, &mut c).unwrap();
        assert!(
            c.iter().all(|x| *x >= 0.0),
            "braked to rest outside the region: {c:?}"
        );
    }
    stopped_by_ws
}

#[test]
fn coilc_never_records_a_sample_outside_a_workspace_constraint() {
    let mut rng = Rng::new(2027);
    let stops = (0..60).filter(|_| random_case(&mut rng, false)).count();
    // The property is about stopped trials: most cases must exercise it.
    assert!(
        stops >= 30,
        "only {stops} of 60 cases stopped on the workspace"
    );
}

#[test]
fn braked_arms_come_to_rest_outside_every_keep_out_region() {
    let mut rng = Rng::new(4049);
    // Many draws are too weak to hold themselves over the box (no braking
    // rule) or stop on a joint bound first: draw enough for 30 stops.
    let stops = (0..200).filter(|_| random_case(&mut rng, true)).count();
    assert!(
        stops >= 30,
        "only {stops} of 200 cases stopped on the workspace"
    );
}
