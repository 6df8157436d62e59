//! The C entry points against the library called directly: a session driven
//! through `coilc_session_*` learns bit for bit the input that
//! `StopMonitor` + `TrialRecord` + `LearningLaw::update` learn from the same
//! samples; a saved state loads back to the same input, trial and history,
//! and a state of another law or grid is refused naming the difference; the
//! call order is enforced.

// The tests call the `extern "C"` functions, which are `unsafe fn`s.
#![allow(unsafe_code)]

mod common;

use std::ffi::CString;
use std::ptr;

use coilc::ilc::{
    ConstraintBox, LawWorkspace, LearningLaw, LearningSignal, StopMonitor, StopRule, TrialRecord,
    Verdict,
};
use coilc::{Reference, Signal, TimeGrid};
use coilc_capi::ffi::*;
use coilc_capi::session::*;
use coilc_capi::status::*;
use common::*;

const DOF: usize = 2;
const N: usize = 300;
const H: f64 = 0.01;
const TRIALS: usize = 15;

fn cpath(p: &std::path::Path) -> CString {
    CString::new(p.to_str().unwrap()).unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("session")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The same trials through the library's own types.
fn library_trials(trials: usize) -> (Vec<f64>, Vec<Option<usize>>) {
    let grid = TimeGrid::new(H, N).unwrap();
    let (q, v, a) = trajectory(DOF, N, H);
    let sig = |x: Vec<f64>| Signal::from_vec(DOF, x).unwrap();
    let reference = Reference::new(grid, sig(q), sig(v), sig(a)).unwrap();
    let bounds = ConstraintBox::positions(vec![-BOX; DOF], vec![BOX; DOF]).unwrap();
    let monitor = StopMonitor::new(
        &StopRule::OutputConstraint {
            bounds,
            workspace: coilc::ilc::Workspace::none(),
        },
        &reference,
    )
    .unwrap();
    let law = LearningLaw::new(LearningSignal::Pd {
        gp: vec![0.4; DOF],
        gd: vec![2.0; DOF],
    });
    let mut ws = LawWorkspace::new(&law, &reference).unwrap();
    let u0 = Signal::zeros(N, DOF);
    let mut u = u0.clone();
    let mut record = TrialRecord::new(grid, DOF).unwrap();
    let mut stops = Vec::new();
    let (mut qm, mut qdm, zero, tau) = ([0.0; DOF], [0.0; DOF], [0.0; DOF], [1.0; DOF]);
    for _ in 0..trials {
        record.clear();
        let mut stop = None;
        let (mut u_prev, mut p) = (vec![0.0; DOF], vec![0.0; DOF]);
        for k in 0..=N {
            arm(k, N, H, &u_prev, &mut p, &mut qm, &mut qdm);
            let uk = u.sample(k.min(N - 1)).to_vec();
            if let Verdict::Stop(why) = monitor.check(k, &qm, &qdm).unwrap() {
                record.finish(grid.time(k), why).unwrap();
                stop = Some(k);
                break;
            }
            let e: Vec<f64> = (0..DOF).map(|j| reference.q().get(k, j) - qm[j]).collect();
            record
                .push(grid.time(k), true, &qm, &qdm, &zero, &tau, &uk, &e)
                .unwrap();
            u_prev = uk;
        }
        if stop.is_none() {
            record
                .finish(grid.duration(), coilc::ilc::StopReason::Completed)
                .unwrap();
        }
        law.update(&record, &reference, &u0, &mut u, &mut ws)
            .unwrap();
        stops.push(stop);
    }
    (u.as_slice().to_vec(), stops)
}

#[test]
fn the_c_entry_points_learn_what_the_library_learns() {
    let s = new_session(DOF, N, H);
    // The hand-wired library loop below decides at the measured sample.
    // SAFETY: live session.
    assert_eq!(unsafe { coilc_session_set_predictive(s, 0) }, COILC_OK);
    let stops: Vec<Option<usize>> = (0..TRIALS).map(|_| run_trial(s, DOF, N, H)).collect();
    eprintln!("stops: {stops:?}");
    let (u_lib, stops_lib) = library_trials(TRIALS);
    assert_eq!(stops, stops_lib);
    assert!(
        stops[0].is_some(),
        "trial 0 must stop at the box: {stops:?}"
    );
    assert!(
        stops[TRIALS - 1].is_none(),
        "learning removes the error: {stops:?}"
    );
    assert!(
        stops
            .windows(2)
            .all(|w| w[1].unwrap_or(N + 1) >= w[0].unwrap_or(N + 1)),
        "trials get longer: {stops:?}"
    );
    assert_eq!(
        input(s, DOF, N),
        u_lib,
        "learned input differs from the library's"
    );
    let mut info = CoilcTrialInfo::default();
    // SAFETY: live session, writable out.
    assert_eq!(
        unsafe { coilc_session_trial_info(s, 0, &mut info) },
        COILC_OK
    );
    assert_eq!(info.trial, 0);
    assert_eq!(info.stop_time_s, stops[0].unwrap() as f64 * H);
    assert_eq!((info.reason, info.joint), (COILC_REASON_POSITION_MAX, 1));
    // Trial 0 ran with u = 0: e_k = −(w_k, w_k), so the largest recorded
    // error is √2·w at the last pushed sample K = stop − 1 (w grows there).
    let k = (stops[0].unwrap() - 1) as f64;
    let closed = 2f64.sqrt() * 0.1 * (std::f64::consts::PI * k / N as f64).sin().powi(2);
    assert!(
        (info.max_error_rad - closed).abs() < 1e-12,
        "{} vs {closed}",
        info.max_error_rad
    );
    // SAFETY: as above.
    assert_eq!(
        unsafe { coilc_session_trial_info(s, TRIALS - 1, &mut info) },
        COILC_OK
    );
    assert_eq!(info.reason, COILC_REASON_COMPLETED);
    assert_eq!(info.stop_time_s, N as f64 * H);
    assert_eq!(
        unsafe { coilc_session_trial_info(s, TRIALS, &mut info) },
        COILC_ERR_LENGTH
    );
    free(s);
}

#[test]
fn save_then_load_restores_input_trial_and_history() {
    let dir = tmp("roundtrip");
    let file = dir.join("state.json");
    let s = new_session(DOF, N, H);
    for _ in 0..3 {
        run_trial(s, DOF, N, H);
    }
    // SAFETY (all calls): live sessions, valid paths and buffers.
    assert_eq!(
        unsafe { coilc_session_save(s, cpath(&file).as_ptr()) },
        COILC_OK,
        "{}",
        last()
    );
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        leftovers,
        vec![std::ffi::OsString::from("state.json")],
        "no temporary file is left"
    );

    let r = new_session(DOF, N, H);
    assert_eq!(
        unsafe { coilc_session_load(r, cpath(&file).as_ptr()) },
        COILC_OK,
        "{}",
        last()
    );
    let mut t = 0;
    assert_eq!(unsafe { coilc_session_trial(r, &mut t) }, COILC_OK);
    assert_eq!(t, 3);
    assert_eq!(input(r, DOF, N), input(s, DOF, N), "bit-identical input");
    for l in 0..3 {
        let (mut a, mut b) = (CoilcTrialInfo::default(), CoilcTrialInfo::default());
        assert_eq!(unsafe { coilc_session_trial_info(s, l, &mut a) }, COILC_OK);
        assert_eq!(unsafe { coilc_session_trial_info(r, l, &mut b) }, COILC_OK);
        assert_eq!(a, b);
    }
    // Continuing from the loaded state is continuing the original session.
    assert_eq!(run_trial(r, DOF, N, H), run_trial(s, DOF, N, H));
    assert_eq!(input(r, DOF, N), input(s, DOF, N));
    free(s);
    free(r);
}

#[test]
fn a_state_of_another_law_or_grid_or_garbage_is_refused() {
    let dir = tmp("refuse");
    let file = dir.join("state.json");
    let s = new_session(DOF, N, H);
    run_trial(s, DOF, N, H);
    // SAFETY (all calls): live sessions, valid paths and buffers.
    assert_eq!(
        unsafe { coilc_session_save(s, cpath(&file).as_ptr()) },
        COILC_OK
    );

    // Another gain.
    let other = new_session(DOF, N, H);
    let (gp, gd) = ([0.4; DOF], [3.0; DOF]);
    let rc = unsafe {
        coilc_session_set_law(
            other,
            COILC_SIGNAL_PD,
            gp.as_ptr(),
            gd.as_ptr(),
            DOF,
            1,
            0.0,
            ptr::null(),
            ptr::null(),
        )
    };
    assert_eq!(rc, COILC_OK);
    let before = input(other, DOF, N);
    assert_eq!(
        unsafe { coilc_session_load(other, cpath(&file).as_ptr()) },
        COILC_ERR_INCOMPATIBLE
    );
    let msg = last();
    assert!(
        msg.starts_with("coilc_session_load: ") && msg.contains("gd"),
        "{msg}"
    );
    assert_eq!(
        input(other, DOF, N),
        before,
        "a refused load changes nothing"
    );
    // Another grid.
    let longer = new_session(DOF, N + 1, H);
    assert_eq!(
        unsafe { coilc_session_load(longer, cpath(&file).as_ptr()) },
        COILC_ERR_INCOMPATIBLE
    );
    assert!(last().contains("intervals"), "{}", last());
    // Another arm size.
    let wider = new_session(DOF + 1, N, H);
    assert_eq!(
        unsafe { coilc_session_load(wider, cpath(&file).as_ptr()) },
        COILC_ERR_INCOMPATIBLE
    );
    assert!(last().contains("dof"), "{}", last());
    // A truncated file, a missing one, a directory.
    let text = std::fs::read_to_string(&file).unwrap();
    let cut = dir.join("cut.json");
    std::fs::write(&cut, &text[..text.len() / 2]).unwrap();
    assert_eq!(
        unsafe { coilc_session_load(s, cpath(&cut).as_ptr()) },
        COILC_ERR_INCOMPATIBLE
    );
    let binary = dir.join("binary.json");
    std::fs::write(&binary, [0xff, 0xfe, 0x00, 0x7b]).unwrap();
    assert_eq!(
        unsafe { coilc_session_load(s, cpath(&binary).as_ptr()) },
        COILC_ERR_INCOMPATIBLE
    );
    assert!(last().contains("not UTF-8"), "{}", last());
    let missing = dir.join("missing.json");
    assert_eq!(
        unsafe { coilc_session_load(s, cpath(&missing).as_ptr()) },
        COILC_ERR_IO
    );
    assert!(last().contains("missing.json"), "{}", last());
    // Saving into a missing folder fails and names the file.
    let nowhere = dir.join("no/such/dir/state.json");
    assert_eq!(
        unsafe { coilc_session_save(s, cpath(&nowhere).as_ptr()) },
        COILC_ERR_IO
    );
    assert!(last().contains("no/such/dir/state.json"), "{}", last());
    assert_eq!(
        unsafe { coilc_session_save(s, cpath(&dir).as_ptr()) },
        COILC_ERR_IO
    );
    for p in [s, other, longer, wider] {
        free(p);
    }
}

#[test]
fn the_call_order_is_enforced() {
    let s = new_session(DOF, N, H);
    let (q, qd, tau) = ([0.0; DOF], [0.0; DOF], [0.0; DOF]);
    let mut v = CoilcVerdict::default();
    // SAFETY (all calls): live session, DOF-long buffers.
    unsafe {
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), qd.as_ptr(), DOF, &mut v),
            COILC_ERR_STATE
        );
        assert_eq!(v.stop, 1, "a failed check says stop");
        assert!(
            last().starts_with("coilc_session_check: no trial"),
            "{}",
            last()
        );
        assert_eq!(push(s, 0, &q, &qd, &tau), COILC_ERR_STATE);
        assert_eq!(coilc_session_update(s), COILC_ERR_STATE);
        assert_eq!(coilc_session_abort_trial(s), COILC_ERR_STATE);
        assert_eq!(coilc_session_begin_trial(s), COILC_OK);
        assert_eq!(coilc_session_begin_trial(s), COILC_ERR_STATE);
        assert_eq!(coilc_session_load(s, c"x".as_ptr()), COILC_ERR_STATE);
        // Samples in order only.
        assert_eq!(
            coilc_session_check(s, 1, q.as_ptr(), qd.as_ptr(), DOF, &mut v),
            COILC_ERR_STATE
        );
        assert_eq!(push(s, 1, &q, &qd, &tau), COILC_ERR_STATE);
        // A push needs a check of its sample that said go on.
        assert_eq!(push(s, 0, &q, &qd, &tau), COILC_ERR_STATE);
        assert!(last().contains("not checked"), "{}", last());
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), qd.as_ptr(), DOF, &mut v),
            COILC_OK
        );
        assert_eq!(v.stop, 0);
        assert_eq!(push(s, 0, &q, &qd, &tau), COILC_OK);
        // A trial the driver cuts short without a stop ends at its last
        // pushed sample, is not accurate, and is learned once.
        let mut info = CoilcTrialInfo::default();
        assert_eq!(coilc_session_finish(s, &mut info), COILC_OK);
        assert_eq!(
            (info.reason, info.stop_time_s),
            (COILC_REASON_ENDED_BY_DRIVER, 0.0)
        );
        assert_eq!(coilc_session_update(s), COILC_OK, "{}", last());
        assert_eq!(coilc_session_update(s), COILC_ERR_STATE);
        assert!(last().contains("already learned"), "{}", last());
        let mut t = 9;
        assert_eq!(coilc_session_trial(s, &mut t), COILC_OK);
        assert_eq!(t, 1, "the cut-short trial was learned once");
        // An aborted trial is not counted.
        assert_eq!(coilc_session_begin_trial(s), COILC_OK);
        assert_eq!(coilc_session_abort_trial(s), COILC_OK);
        assert_eq!(coilc_session_trial(s, &mut t), COILC_OK);
        assert_eq!(t, 1, "an aborted trial is not counted");
        // After a stop: checks repeat it, pushes are refused.
        assert_eq!(coilc_session_begin_trial(s), COILC_OK);
        let out = [0.0, 0.9];
        assert_eq!(
            coilc_session_check(s, 0, out.as_ptr(), qd.as_ptr(), DOF, &mut v),
            COILC_OK
        );
        assert_eq!(
            (v.stop, v.reason, v.joint),
            (1, COILC_REASON_POSITION_MAX, 2)
        );
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), qd.as_ptr(), DOF, &mut v),
            COILC_OK
        );
        assert_eq!(v.stop, 1);
        assert_eq!(push(s, 0, &q, &qd, &tau), COILC_ERR_STATE);
        // Stopped at the first sample: nothing to learn.
        assert_eq!(coilc_session_update(s), COILC_ERR_STATE);
        assert!(last().contains("no sample was pushed"), "{}", last());
        assert_eq!(coilc_session_abort_trial(s), COILC_OK);
        // NaN in a push names the sample and joint.
        assert_eq!(coilc_session_begin_trial(s), COILC_OK);
        let nan = [0.0, f64::NAN];
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), qd.as_ptr(), DOF, &mut v),
            COILC_OK
        );
        assert_eq!(push(s, 0, &q, &nan, &tau), COILC_ERR_NON_FINITE);
        assert_eq!(
            last(),
            "coilc_session_push: qd is not finite at sample 0 joint 2: NaN"
        );
        // A NaN state stops the arm.
        assert_eq!(
            coilc_session_check(s, 0, nan.as_ptr(), qd.as_ptr(), DOF, &mut v),
            COILC_OK
        );
        assert_eq!(v.stop, 1);
    }
    free(s);
}

#[test]
fn model_based_weighting_by_built_in_name() {
    let s = new_session(2, 50, 0.01);
    let gd = [2.0, 2.0];
    let name = c"planar2r";
    // SAFETY: live session; 2-long gains; NUL-terminated names.
    unsafe {
        let rc = coilc_session_set_law(
            s,
            COILC_SIGNAL_D,
            ptr::null(),
            gd.as_ptr(),
            2,
            1,
            0.0,
            name.as_ptr(),
            ptr::null(),
        );
        assert_eq!(rc, COILC_OK, "{}", last());
        let rc = coilc_session_set_law(
            s,
            COILC_SIGNAL_D,
            ptr::null(),
            gd.as_ptr(),
            2,
            1,
            0.0,
            c"puma560".as_ptr(),
            ptr::null(),
        );
        assert_eq!(
            rc, COILC_ERR_LENGTH,
            "a 6-joint model for a 2-joint session"
        );
        let rc = coilc_session_set_law(
            s,
            COILC_SIGNAL_D,
            ptr::null(),
            gd.as_ptr(),
            2,
            1,
            0.0,
            c"kuka".as_ptr(),
            ptr::null(),
        );
        assert_eq!(rc, COILC_ERR_INVALID);
        assert!(
            last().contains("puma560-akb-mapped"),
            "lists the names: {}",
            last()
        );
    }
    free(s);
}

#[test]
fn sessions_move_between_threads_and_run_in_parallel() {
    // The reference: two sessions run one after the other on this thread.
    let (a, b) = (new_session(DOF, N, H), new_session(DOF, N, H));
    for _ in 0..3 {
        run_trial(a, DOF, N, H);
    }
    let expected = input(a, DOF, N);
    free(a);
    // A session created here, used on another thread (handed over by
    // `join`), and freed here; meanwhile a second one runs on a third thread.
    let addr = b as usize;
    let other = new_session(DOF, N, H) as usize;
    let t1 = std::thread::spawn(move || {
        let s = addr as *mut coilc_session;
        for _ in 0..3 {
            run_trial(s, DOF, N, H);
        }
        input(s, DOF, N)
    });
    let t2 = std::thread::spawn(move || {
        let s = other as *mut coilc_session;
        for _ in 0..3 {
            run_trial(s, DOF, N, H);
        }
        let u = input(s, DOF, N);
        free(s);
        u
    });
    let (u1, u2) = (t1.join().unwrap(), t2.join().unwrap());
    assert_eq!(u1, expected);
    assert_eq!(u2, expected);
    free(addr as *mut coilc_session);
}

#[test]
fn the_braking_rule_stops_where_braking_still_ends_inside_the_box() {
    let (a_max, margin) = (2.0, 0.005);
    let coilc = new_session(DOF, N, H);
    let braking = new_session(DOF, N, H);
    let (lo, hi, a) = ([-BOX; DOF], [BOX; DOF], [a_max; DOF]);
    // SAFETY: live session; DOF-long arrays.
    let rc = unsafe {
        coilc_session_set_braking(
            braking,
            lo.as_ptr(),
            hi.as_ptr(),
            ptr::null(),
            ptr::null(),
            a.as_ptr(),
            DOF,
            margin,
        )
    };
    assert_eq!(rc, COILC_OK, "{}", last());
    // The closed form below is the rule at the measured sample: without
    // the one-sample-ahead prediction.
    for s in [coilc, braking] {
        // SAFETY: live session.
        assert_eq!(unsafe { coilc_session_set_predictive(s, 0) }, COILC_OK);
    }
    let (kc, kb) = (
        run_trial(coilc, DOF, N, H).unwrap(),
        run_trial(braking, DOF, N, H).unwrap(),
    );
    assert!(kb < kc, "braking stops before the bound: {kb} vs {kc}");
    let mut info = CoilcTrialInfo::default();
    // SAFETY: live session, writable out.
    assert_eq!(
        unsafe { coilc_session_trial_info(braking, 0, &mut info) },
        COILC_OK
    );
    assert_eq!((info.reason, info.joint), (COILC_REASON_BRAKING, 1));
    // The rule's closed form on the stand-in arm (trial 0, u = 0): joint 1
    // moves toward q_max, d = BOX − q, braking distance v²/(2a) + margin.
    let need = |k: usize| {
        let (mut q, mut qd, mut p) = ([0.0; DOF], [0.0; DOF], [0.0; DOF]);
        for i in 0..=k {
            arm(i, N, H, &[0.0; DOF], &mut p, &mut q, &mut qd);
        }
        (BOX - q[0]) - qd[0].max(0.0).powi(2) / (2.0 * a_max) - margin
    };
    assert!(
        need(kb) <= 0.0 && need(kb - 1) > 0.0,
        "{} {}",
        need(kb),
        need(kb - 1)
    );
    // Refused: a_max ≤ 0, negative margin, and method code 3 in set_monitor.
    let bad = [0.0; DOF];
    // SAFETY: as above.
    unsafe {
        let rc = coilc_session_set_braking(
            braking,
            lo.as_ptr(),
            hi.as_ptr(),
            ptr::null(),
            ptr::null(),
            bad.as_ptr(),
            DOF,
            margin,
        );
        assert_eq!(rc, COILC_ERR_INVALID);
        assert!(last().contains("a_max"), "{}", last());
        let rc = coilc_session_set_braking(
            braking,
            lo.as_ptr(),
            hi.as_ptr(),
            ptr::null(),
            ptr::null(),
            a.as_ptr(),
            DOF,
            -1.0,
        );
        assert_eq!(rc, COILC_ERR_INVALID);
        let rc = coilc_session_set_monitor(
            braking,
            3,
            lo.as_ptr(),
            hi.as_ptr(),
            ptr::null(),
            ptr::null(),
            DOF,
            0.0,
        );
        assert_eq!(rc, COILC_ERR_INVALID);
        assert!(last().contains("coilc_session_set_braking"), "{}", last());
    }
    free(coilc);
    free(braking);
}
