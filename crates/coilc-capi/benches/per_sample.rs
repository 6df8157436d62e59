//! The C ABI's real-time figures on a PUMA-sized arm (6 joints, 1 kHz):
//!
//! - `per_sample/check_push`: `coilc_session_check` + `coilc_session_push`
//!   for one sample (target ≤ 100 ns), and `check_input_push` with the
//!   `coilc_session_input_at` read a controller also makes — COILC on
//!   Table 1's position and velocity box, along the paper trajectory;
//! - `per_sample/library_check_push`: the same two steps through the
//!   library's Rust API, the baseline the ABI layer adds to;
//! - `between_trials/update_5s`: `coilc_session_update` after a completed
//!   5 s trial (5001 samples), D-type law weighted by the PUMA 560 mass
//!   matrix (one CRBA per sample), torque clamp.
//!
//! The per-sample functions are called through `extern "C"` function
//! pointers hidden behind `black_box`, so the benchmark profile's LTO cannot
//! inline them into the loop: each is a real call through the C ABI, as
//! from a C program linked against the static library.
//!
//! Run: `cargo bench -p coilc-capi --bench per_sample`.

// The benchmark calls the `unsafe extern "C"` entry points.
#![allow(unsafe_code)]

use std::hint::black_box;
use std::os::raw::c_int;
use std::ptr;

use coilc::paper::PaperExperiment;
use coilc_capi::ffi::*;
use coilc_capi::session::*;
use coilc_capi::status::COILC_OK;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};

const DOF: usize = 6;

/// A session on `(q, qd, qdd)` (sample-major, `n + 1` samples) with COILC on
/// `bounds` and the paper's model-based D law.
fn session(
    n: usize,
    h: f64,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    exp: &PaperExperiment,
) -> *mut coilc_session {
    let b = exp.table.full_box().unwrap();
    let mut s = ptr::null_mut();
    let gd = [30.0; DOF];
    let lim = exp.table.torque;
    // SAFETY: arrays of the stated lengths; `s` is a live session after new.
    unsafe {
        assert_eq!(
            coilc_session_new(
                DOF,
                n,
                h,
                q.as_ptr(),
                qd.as_ptr(),
                qdd.as_ptr(),
                q.len(),
                &mut s
            ),
            COILC_OK
        );
        let (vlo, vhi) = (b.qd_min().unwrap(), b.qd_max().unwrap());
        assert_eq!(
            coilc_session_set_monitor(
                s,
                COILC_METHOD_COILC,
                b.q_min().as_ptr(),
                b.q_max().as_ptr(),
                vlo.as_ptr(),
                vhi.as_ptr(),
                DOF,
                0.0
            ),
            COILC_OK
        );
        assert_eq!(
            coilc_session_set_law(
                s,
                COILC_SIGNAL_D,
                ptr::null(),
                gd.as_ptr(),
                DOF,
                1,
                0.0,
                c"puma560-akb-mapped".as_ptr(),
                lim.as_ptr()
            ),
            COILC_OK
        );
    }
    s
}

fn per_sample(c: &mut Criterion) {
    let exp = PaperExperiment::default();
    let r = exp.reference().unwrap();
    let n = r.grid().intervals();
    let s = session(
        n,
        r.grid().h(),
        r.q().as_slice(),
        r.qd().as_slice(),
        r.qdd().as_slice(),
        &exp,
    );
    let (tau, qdd) = ([1.0; DOF], [0.5; DOF]);
    let mut u = [0.0; DOF];
    let mut k = 0usize;
    // SAFETY (all calls): live session, 6-long buffers.
    unsafe { assert_eq!(coilc_session_begin_trial(s), COILC_OK) };
    let mut g = c.benchmark_group("per_sample");
    // Opaque function pointers: no inlining across the ABI.
    let check: unsafe extern "C" fn(
        *mut coilc_session,
        usize,
        *const f64,
        *const f64,
        usize,
        *mut CoilcVerdict,
    ) -> c_int = black_box(coilc_session_check);
    let push: unsafe extern "C" fn(
        *mut coilc_session,
        usize,
        *const f64,
        *const f64,
        *const f64,
        *const f64,
        usize,
    ) -> c_int = black_box(coilc_session_push);
    let input_at: unsafe extern "C" fn(*mut coilc_session, usize, *mut f64, usize) -> c_int =
        black_box(coilc_session_input_at);
    let mut next_sample = |with_input: bool| {
        if k > n {
            // A new trial every N + 1 samples (two calls per 3201 samples).
            unsafe {
                assert_eq!(coilc_session_abort_trial(s), COILC_OK);
                assert_eq!(coilc_session_begin_trial(s), COILC_OK);
            }
            k = 0;
        }
        let (q, qd) = (r.q().sample(k), r.qd().sample(k));
        let mut v = CoilcVerdict::default();
        unsafe {
            let rc = check(s, k, q.as_ptr(), qd.as_ptr(), DOF, &mut v);
            debug_assert!(rc == COILC_OK && v.stop == 0);
            if with_input {
                input_at(s, k, u.as_mut_ptr(), DOF);
            }
            let rc = push(
                s,
                k,
                q.as_ptr(),
                qd.as_ptr(),
                qdd.as_ptr(),
                tau.as_ptr(),
                DOF,
            );
            debug_assert_eq!(rc, COILC_OK);
            black_box(rc);
        }
        k += 1;
    };
    g.bench_function("check_push", |b| b.iter(|| next_sample(false)));
    g.bench_function("check_input_push", |b| b.iter(|| next_sample(true)));
    // The same work through the library's Rust API (no ABI layer), for the
    // ABI's share of the figure above.
    let bounds = exp.table.full_box().unwrap();
    let rule = coilc::ilc::Method::Coilc
        .stop_rule(&bounds, exp.eps())
        .unwrap();
    let monitor = coilc::ilc::StopMonitor::new(&rule, &r).unwrap();
    let mut record = coilc::ilc::TrialRecord::new(r.grid(), DOF).unwrap();
    let (uk, mut e) = ([0.0; DOF], [0.0; DOF]);
    let mut j = 0usize;
    g.bench_function("library_check_push", |b| {
        b.iter(|| {
            if j > n {
                record.clear();
                j = 0;
            }
            let (q, qd) = (r.q().sample(j), r.qd().sample(j));
            let v = monitor.check(j, q, qd).unwrap();
            for ((e, yd), y) in e.iter_mut().zip(r.q().sample(j)).zip(q) {
                *e = yd - y;
            }
            let t = r.grid().time(j);
            record.push(t, true, q, qd, &qdd, &tau, &uk, &e).unwrap();
            j += 1;
            black_box(v)
        })
    });
    g.finish();
    black_box(u);
    let mut s = s;
    // SAFETY: live session.
    unsafe { coilc_session_free(&mut s) };
}

fn between_trials(c: &mut Criterion) {
    let exp = PaperExperiment::default();
    let (n, h) = (5000, 1e-3);
    // A 5 s trajectory well inside Table 1's box: the start pose of the
    // paper trajectory plus slow sinusoids.
    let r = exp.reference().unwrap();
    let start = r.q().sample(0).to_vec();
    let (mut q, mut qd, mut qdd) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..=n {
        let t = k as f64 * h;
        for j in 0..DOF {
            let w = 0.5 + 0.1 * j as f64;
            q.push(start[j] + 0.05 * (w * t).sin());
            qd.push(0.05 * w * (w * t).cos());
            qdd.push(-0.05 * w * w * (w * t).sin());
        }
    }
    let s = session(n, h, &q, &qd, &qdd, &exp);
    let tau = [1.0; DOF];
    let mut g = c.benchmark_group("between_trials");
    g.sample_size(30);
    g.bench_function("update_5s_6dof_model_based", |b| {
        b.iter_batched(
            || {
                // One completed trial, measured 1 mrad and 1 mrad/s off.
                // SAFETY (all calls): live session, 6-long buffers.
                unsafe {
                    assert_eq!(coilc_session_begin_trial(s), COILC_OK);
                    for k in 0..=n {
                        let m: Vec<f64> = q[k * DOF..][..DOF].iter().map(|x| x - 1e-3).collect();
                        let v: Vec<f64> = qd[k * DOF..][..DOF].iter().map(|x| x - 1e-3).collect();
                        let mut verdict = CoilcVerdict::default();
                        assert_eq!(
                            coilc_session_check(s, k, m.as_ptr(), v.as_ptr(), DOF, &mut verdict),
                            COILC_OK
                        );
                        assert_eq!(verdict.stop, 0);
                        assert_eq!(
                            coilc_session_push(
                                s,
                                k,
                                m.as_ptr(),
                                v.as_ptr(),
                                ptr::null(),
                                tau.as_ptr(),
                                DOF
                            ),
                            COILC_OK
                        );
                    }
                }
            },
            // SAFETY: live session with a completed trial.
            |()| unsafe { assert_eq!(coilc_session_update(s), COILC_OK) },
            BatchSize::PerIteration,
        )
    });
    g.finish();
    let mut s = s;
    // SAFETY: live session.
    unsafe { coilc_session_free(&mut s) };
}

criterion_group!(benches, per_sample, between_trials);
criterion_main!(benches);
