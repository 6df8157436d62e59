//! How a real robot's 1 kHz control loop uses coilc without the simulator.
//!
//! The "robot" here is a stand-in — a planar two-link arm integrated by the
//! example itself (semi-implicit Euler, 1 ms) — because what matters is the
//! shape of the loop, driven through [`coilc::robot::Session`] (the same
//! state machine as the C `coilc_session` and the Python `Learner`): every
//! sample the driver reads `(q, q̇)`, asks `check` whether to go on (the
//! first stop is latched; COILC stops one sample ahead, so no measured
//! sample leaves the box), takes the learned feedforward from `input_at`,
//! computes its torque and `push`es the sample (refused unless checked);
//! between trials `finish` and `update` learn (once per trial, rolled back
//! on any error) and the state is saved atomically; after trial 3 the
//! example "restarts" from that file alone, which the new session accepts
//! only for the same arm, grid, law, stop rule and trajectory. Run:
//! `cargo run --release -p coilc --example robot_loop`.

use coilc::ilc::{ConstraintBox, LearningLaw, LearningSignal, StopRule, Verdict, Weighting};
use coilc::models::planar_2r;
use coilc::robot::{Session, SessionError};
use coilc::trajectory::Waypoints;
use coilc::{Data, Model, Reference, TimeGrid};

/// A session for the example's law and rule on `reference`.
fn session(reference: &Reference, model: &Model) -> Result<Session, SessionError> {
    let bounds = ConstraintBox::positions(vec![-1.0, -0.2], vec![0.75, 1.16])?;
    // L = M̂(q)·(Kp e + Kd ė): the learned torque is what the feedback
    // would have added, one sample ahead (lead 1).
    let mut law = LearningLaw::new(LearningSignal::Pd {
        gp: vec![KP; 2],
        gd: vec![KD; 2],
    });
    law.weighting = Weighting::ModelBased;
    let mut s = Session::new(reference.clone())?;
    s.set_rule(StopRule::OutputConstraint {
        bounds,
        workspace: coilc::ilc::Workspace::none(),
    })?;
    s.set_law(law, Some(model))?;
    Ok(s)
}

const KP: f64 = 36.0;
const KD: f64 = 12.0;

fn main() -> Result<(), SessionError> {
    let robot = planar_2r(0.6, 0.5, 2.5, 1.5); // the real arm (unknown to the controller)
    let model = planar_2r(0.6, 0.5, 2.0, 1.0); // the controller's estimate
    let grid = TimeGrid::new(1e-3, 1500)?;
    let reference = Waypoints {
        times: vec![0.0, 0.75, 1.5],
        positions: vec![vec![-0.5, 0.3], vec![0.6, 1.1], vec![-0.2, 0.5]],
    }
    .sample(grid)?;
    let mut s = session(&reference, &model)?;
    let state_file =
        std::env::temp_dir().join(format!("coilc-robot-loop-{}.json", std::process::id()));
    let (mut d_robot, mut d_model) = (Data::new(&robot), Data::new(&model));
    for trial in 0..8 {
        s.begin_trial()?;
        let mut q = [0.0; 2];
        let mut qd = [0.0; 2];
        q.copy_from_slice(reference.q().sample(0));
        qd.copy_from_slice(reference.qd().sample(0));
        // Per-sample buffers live on the stack: the loop below allocates nothing.
        let (mut tau, mut u, mut acc, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
        for k in 0..=grid.intervals() {
            // 1. Read the sample and ask the session (allocation-free).
            if let Verdict::Stop(_) = s.check(k, &q, &qd)? {
                break;
            }
            // 2. Feedback on the estimate plus the learned feedforward.
            let (qd_des, qdd_des) = (reference.qd().sample(k), reference.qdd().sample(k));
            for j in 0..2 {
                let e = reference.q().get(k, j) - q[j];
                acc[j] = qdd_des[j] + KD * (qd_des[j] - qd[j]) + KP * e;
            }
            s.input_at(k, &mut u)?;
            let fb = coilc::rnea(&model, &mut d_model, &q, &qd, &acc)?;
            for j in 0..2 {
                tau[j] = fb[j] + u[j];
            }
            // 3. The robot moves for one sample (stand-in for the hardware).
            qdd.copy_from_slice(coilc::aba(&robot, &mut d_robot, &q, &qd, &tau)?);
            s.push(k, &q, &qd, Some(&qdd), &tau)?;
            for j in 0..2 {
                qd[j] += grid.h() * qdd[j];
                q[j] += grid.h() * qd[j];
            }
        }
        let t = s.finish()?;
        println!(
            "trial {trial}: S = {:.3} s ({}), max |e| = {:.4} rad",
            t.stop_time_s, t.reason, t.max_error_rad
        );
        // 4. Between trials: learn from what was executed, then persist
        //    atomically (a crash leaves the previous file or the new one).
        s.update()?;
        s.save(&state_file)?;
        // 5. A restart after trial 3: the controller process comes back
        //    with nothing but the file; the new session refuses a state
        //    that is not its own and continues with the saved input.
        if trial == 3 {
            let mut restored = session(&reference, &model)?;
            restored.load(&state_file)?;
            assert_eq!(restored.trial(), trial + 1);
            assert_eq!(restored.input(), s.input());
            s = restored;
            println!(
                "restarted from {} at trial {}",
                state_file.display(),
                s.trial()
            );
        }
    }
    let _ = std::fs::remove_file(&state_file);
    Ok(())
}
