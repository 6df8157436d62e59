//! Feasibility checks against closed forms and against the simulator:
//! the torque a path needs (a pendulum held horizontal), the start pose's
//! sag under an unmodelled load (the arm held still by computed torque,
//! simulated), and what `build` does with an infeasible file.

use std::path::Path;

use coilc::experiment::feasibility::{start_sag, torque_peak};
use coilc::experiment::{build, parse, run_plan, RunOptions};
use coilc::models::planar_2r;
use coilc::{Reference, Signal, TimeGrid};

fn constant_reference(q: &[f64], intervals: usize) -> Reference {
    let grid = TimeGrid::new(0.001, intervals).unwrap();
    let n = grid.samples();
    let dof = q.len();
    let q_sig = Signal::from_fn(n, dof, |_, row| row.copy_from_slice(q));
    Reference::new(grid, q_sig, Signal::zeros(n, dof), Signal::zeros(n, dof)).unwrap()
}

#[test]
fn a_horizontal_two_link_arm_needs_its_static_moment() {
    // Point masses m1 at l1 and m2 at l1 + l2, arm straight out
    // (q = 0 is along x, gravity along −y): τ1 = g (m1 l1 + m2 (l1 + l2)),
    // τ2 = g m2 l2.
    let (l1, l2, m1, m2) = (0.7, 0.5, 2.0, 1.5);
    let arm = planar_2r(l1, l2, m1, m2);
    let r = constant_reference(&[0.0, 0.0], 10);
    let g = 9.81;
    let tau1 = g * (m1 * l1 + m2 * (l1 + l2));
    let tau2 = g * m2 * l2;
    // Joint 1 at 80 % of a limit, joint 2 at 50 %: joint 1's is the peak.
    let p = torque_peak(&arm, &r, &[Some(tau1 / 0.8), Some(tau2 / 0.5)]).unwrap();
    assert_eq!(p.joint, 0);
    assert!((p.needed.abs() - tau1).abs() <= 1e-9 * tau1, "{p:?}");
    assert!((p.fraction() - 0.8).abs() <= 1e-9, "{p:?}");
    // Only joint 2 limited: its torque is the peak, past its limit.
    let p = torque_peak(&arm, &r, &[None, Some(0.5 * tau2)]).unwrap();
    assert_eq!(p.joint, 1);
    assert!((p.fraction() - 2.0).abs() <= 1e-9, "{p:?}");
    assert!(torque_peak(&arm, &r, &[None, None]).is_none());
}

const HOLD_STILL: &str = r#"
name = "hold"
[arm]
model = "planar2r"
payload = { mass_kg = 0.05, position_m = [0.0, 0.0, 0.0] }
[limits]
position_min_rad = [-1.5, -1.5]
position_max_rad = [1.5, 1.5]
torque_nm = [100.0, 100.0]
[trajectory]
start_rad = [0.3, 0.4]
segment = [{ to_rad = [0.3, 0.4], duration_s = 3.0 }]
[accuracy]
mu_rad = 0.001
delta_rad = 0.5
[feedback]
omega_n_rad_s = 6.0
[law]
signal = "pd"
gp_over_kp = 1.0
gd_over_kd = 1.0
[[part]]
key = "main"
methods = ["standard"]
[run]
trials = 1
"#;

#[test]
fn the_predicted_start_sag_is_where_the_simulated_arm_settles() {
    let (exp, src) = parse("hold.toml", HOLD_STILL, &[]).unwrap();
    let plan = build(&exp, &src, Path::new(".")).unwrap();
    let q0 = plan.reference.q().sample(0).to_vec();
    let sag = start_sag(&plan.truth, &plan.estimate, &plan.controller.kp, &q0).unwrap();
    // The plan warns of it (it is above μ).
    assert!(
        plan.warnings.iter().any(|w| w.contains("sag of")),
        "{:?}",
        plan.warnings
    );
    let out = run_plan(&plan, &RunOptions::default(), |_, _| {}).unwrap();
    let rec = &out.runs[0].kept[0].record;
    let last = rec.grid_rows() - 1;
    let settled: Vec<f64> = (0..2)
        .map(|j| plan.reference.q().get(last, j) - rec.q().get(last, j))
        .collect();
    // The formula evaluated where the arm settles, q = q_d − e, is the
    // exact equilibrium of computed torque (which evaluates its model at
    // the measured q): a fixed point the simulation must match closely.
    let mut exact = sag.clone();
    for _ in 0..20 {
        let q: Vec<f64> = q0.iter().zip(&exact).map(|(a, e)| a - e).collect();
        let e = start_sag(&plan.truth, &plan.estimate, &plan.controller.kp, &q).unwrap();
        exact = e;
    }
    for j in 0..2 {
        assert!(
            (settled[j] - exact[j]).abs() <= 1e-4 * exact[j].abs().max(1e-6),
            "joint {}: simulated {} vs equilibrium {}",
            j + 1,
            settled[j],
            exact[j]
        );
        // At q_d (what `check` reports) it is first order in the sag: a few
        // per cent off here, where the sag is 5 mrad.
        assert!(
            (settled[j] - sag[j]).abs() <= 0.05 * sag[j].abs().max(1e-6),
            "joint {}: simulated {} vs predicted {}",
            j + 1,
            settled[j],
            sag[j]
        );
    }
    assert!(sag.iter().any(|e| e.abs() > 1e-3), "{sag:?}");
}

#[test]
fn a_path_the_motors_cannot_drive_is_refused_naming_joint_time_and_torque() {
    let text = HOLD_STILL.replace("torque_nm = [100.0, 100.0]", "torque_nm = [10.0, 100.0]");
    let (exp, src) = parse("weak.toml", &text, &[]).unwrap();
    let err = build(&exp, &src, Path::new(".")).unwrap_err().to_string();
    assert!(
        err.contains("`trajectory` needs")
            && err.contains("on joint 1 at t = 0.000 s")
            && err.contains("`limits.torque_nm` 10.0 N·m"),
        "{err}"
    );
    // Between 90 % and 100 %: a warning, the plan builds.
    let needed = planar_2r(1.0, 1.0, 1.0, 1.0)
        .with_payload(0.05, [0.0; 3])
        .unwrap()
        .gravity_torque(&[0.3, 0.4])
        .unwrap()[0]
        .abs();
    let lim = needed / 0.95;
    let text = HOLD_STILL.replace(
        "torque_nm = [100.0, 100.0]",
        &format!("torque_nm = [{lim}, 100.0]"),
    );
    let (exp, src) = parse("tight.toml", &text, &[]).unwrap();
    let plan = build(&exp, &src, Path::new(".")).unwrap();
    assert!(
        plan.warnings
            .iter()
            .any(|w| w.contains("95 % of `limits.torque_nm`")),
        "{:?}",
        plan.warnings
    );
}
