//! How a real robot's 1 kHz control loop uses coilc without the simulator.
//!
//! The "robot" here is a stand-in — a planar two-link arm integrated by the
//! example itself (semi-implicit Euler, 1 ms) — because what matters is the
//! shape of the loop: every sample the driver reads `(q, q̇)`, asks the
//! [`StopMonitor`] whether to go on, computes its torque, and appends the
//! sample to a preallocated [`TrialRecord`]; between trials the
//! [`LearningLaw`] turns the record into the next feedforward, and the
//! driver persists the learned input as a [`LearningState`], written
//! atomically (temporary name, fsync, rename) after every update; after
//! trial 3 the example "restarts" from that file alone. Run:
//! `cargo run --release -p coilc --example robot_loop`.

use coilc::ilc::{
    ConstraintBox, LawWorkspace, LearningLaw, LearningSignal, LearningState, StopMonitor,
    StopReason, StopRule, TrialRecord, Verdict, Weighting,
};
use coilc::models::planar_2r;
use coilc::trajectory::Waypoints;
use coilc::{Data, Signal, TimeGrid};

fn main() -> coilc::Result<()> {
    let robot = planar_2r(0.6, 0.5, 2.5, 1.5); // the real arm (unknown to the controller)
    let model = planar_2r(0.6, 0.5, 2.0, 1.0); // the controller's estimate
    let grid = TimeGrid::new(1e-3, 1500)?;
    let reference = Waypoints {
        times: vec![0.0, 0.75, 1.5],
        positions: vec![vec![-0.5, 0.3], vec![0.6, 1.1], vec![-0.2, 0.5]],
    }
    .sample(grid)?;
    let bounds = ConstraintBox::positions(vec![-1.0, -0.2], vec![0.75, 1.16])?;
    let monitor = StopMonitor::new(&StopRule::OutputConstraint { bounds }, &reference)?;
    let (kp, kd) = (36.0, 12.0);
    // L = M̂(q)·(Kp e + Kd ė): the learned torque is what the feedback
    // would have added, one sample ahead (lead 1).
    let mut law = LearningLaw::new(LearningSignal::Pd {
        gp: vec![kp; 2],
        gd: vec![kd; 2],
    });
    law.weighting = Weighting::ModelBased;
    let mut ws = LawWorkspace::with_estimate(&law, &reference, &model)?;

    let mut record = TrialRecord::new(grid, 2)?;
    let u0 = Signal::zeros(grid.intervals(), 2);
    let mut u = u0.clone();
    let mut state = LearningState::new(0, &u, &law, grid)?;
    let state_file =
        std::env::temp_dir().join(format!("coilc-robot-loop-{}.json", std::process::id()));
    let (mut d_robot, mut d_model) = (Data::new(&robot), Data::new(&model));
    for trial in 0..8 {
        record.clear();
        let mut q = [0.0; 2];
        let mut qd = [0.0; 2];
        q.copy_from_slice(reference.q().sample(0));
        qd.copy_from_slice(reference.qd().sample(0));
        // Per-sample buffers live on the stack: the loop below allocates nothing.
        let (mut tau, mut e, mut acc, mut qdd) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
        let mut stop = (grid.duration(), StopReason::Completed);
        for k in 0..=grid.intervals() {
            // 1. Read the sample and ask the monitor (allocation-free).
            if let Verdict::Stop(why) = monitor.check(k, &q, &qd)? {
                stop = (grid.time(k), why);
                break;
            }
            // 2. Feedback on the estimate plus the learned feedforward.
            let (qd_des, qdd_des) = (reference.qd().sample(k), reference.qdd().sample(k));
            for j in 0..2 {
                e[j] = reference.q().get(k, j) - q[j];
                acc[j] = qdd_des[j] + kd * (qd_des[j] - qd[j]) + kp * e[j];
            }
            let uk = u.sample(k.min(grid.intervals() - 1));
            let fb = coilc::rnea(&model, &mut d_model, &q, &qd, &acc)?;
            for j in 0..2 {
                tau[j] = fb[j] + uk[j];
            }
            // 3. The robot moves for one sample (stand-in for the hardware).
            qdd.copy_from_slice(coilc::aba(&robot, &mut d_robot, &q, &qd, &tau)?);
            record.push(grid.time(k), true, &q, &qd, &qdd, &tau, uk, &e)?;
            for j in 0..2 {
                qd[j] += grid.h() * qdd[j];
                q[j] += grid.h() * qd[j];
            }
        }
        record.finish(stop.0, stop.1)?;
        println!(
            "trial {trial}: S = {:.3} s ({}), max |e| = {:.4} rad",
            record.stop_time(),
            record.reason(),
            record.max_error_norm()
        );
        // 4. Between trials: learn from what was executed, then persist
        //    atomically (a crash leaves the previous file or the new one).
        law.update(&record, &reference, &u0, &mut u, &mut ws)?;
        state.set_input(trial + 1, &u)?;
        state.record_trial(record.stop_time(), record.reason(), record.max_error_norm());
        save_atomically(&state_file, &state.to_json()).map_err(io_error)?;
        // 5. A restart after trial 3: the controller process comes back
        //    with nothing but the file, refuses a state that is not its
        //    own, and continues with the saved input.
        if trial == 3 {
            let text = std::fs::read_to_string(&state_file).map_err(io_error)?;
            let restored = LearningState::from_json(&text)?;
            restored.check_compatible(&law, grid, 2)?;
            assert_eq!(restored.trial(), trial + 1);
            u = restored.input()?;
            state = restored;
            println!(
                "restarted from {} at trial {}",
                state_file.display(),
                state.trial()
            );
        }
    }
    let _ = std::fs::remove_file(&state_file);
    Ok(())
}

/// Writes `text` to `path` through a temporary file in the same directory,
/// flushed to disk, then renamed over `path` (atomic on POSIX file systems).
fn save_atomically(path: &std::path::Path, text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let tmp = path.with_extension(format!("tmp-{}", std::process::id()));
    let mut f = std::fs::File::create(&tmp)?;
    f.write_all(text.as_bytes())?;
    f.sync_all()?;
    std::fs::rename(&tmp, path)
}

/// The example's I/O failures as the library's error type.
fn io_error(e: std::io::Error) -> coilc::Error {
    coilc::Error::Hook {
        hook: "state file",
        trial: 0,
        message: e.to_string(),
    }
}
