//! Helpers shared by the C-ABI tests: a desired trajectory, a session set
//! up through the C entry points, and a deterministic stand-in for an arm.
#![allow(dead_code, unsafe_code)]

use std::ffi::{c_int, CStr};
use std::ptr;

use coilc_capi::ffi::*;
use coilc_capi::session::*;
use coilc_capi::status::*;

/// `q_d,j(t) = 0.5 sin(2t + j)`, its derivatives; `(N + 1)·dof` each.
pub fn trajectory(dof: usize, n: usize, h: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut q = Vec::new();
    let mut v = Vec::new();
    let mut a = Vec::new();
    for k in 0..=n {
        let t = k as f64 * h;
        for j in 0..dof {
            let p = 2.0 * t + j as f64;
            q.push(0.5 * p.sin());
            v.push(p.cos());
            a.push(-2.0 * p.sin());
        }
    }
    (q, v, a)
}

/// The position box of the tests, rad.
pub const BOX: f64 = 0.55;

/// A session on [`trajectory`] with COILC on `±BOX` (no velocity bounds)
/// and a constant-weighting PD law (`gp = 0.4`, `gd = 2`, lead 1).
pub fn new_session(dof: usize, n: usize, h: f64) -> *mut coilc_session {
    let (q, v, a) = trajectory(dof, n, h);
    let mut s = ptr::null_mut();
    // SAFETY: the arrays have (n + 1)·dof values; `s` is writable.
    let rc = unsafe {
        coilc_session_new(
            dof,
            n,
            h,
            q.as_ptr(),
            v.as_ptr(),
            a.as_ptr(),
            q.len(),
            &mut s,
        )
    };
    assert_eq!(rc, COILC_OK, "{}", last());
    let (lo, hi) = (vec![-BOX; dof], vec![BOX; dof]);
    // SAFETY: live session; dof-long arrays.
    let rc = unsafe {
        coilc_session_set_monitor(
            s,
            COILC_METHOD_COILC,
            lo.as_ptr(),
            hi.as_ptr(),
            ptr::null(),
            ptr::null(),
            dof,
            0.0,
        )
    };
    assert_eq!(rc, COILC_OK, "{}", last());
    let (gp, gd) = (vec![0.4; dof], vec![2.0; dof]);
    // SAFETY: live session; dof-long arrays; NULL model and limit.
    let rc = unsafe {
        coilc_session_set_law(
            s,
            COILC_SIGNAL_PD,
            gp.as_ptr(),
            gd.as_ptr(),
            dof,
            1,
            0.0,
            ptr::null(),
            ptr::null(),
        )
    };
    assert_eq!(rc, COILC_OK, "{}", last());
    s
}

/// The thread's last error message, through the C entry point.
pub fn last() -> String {
    // SAFETY: the library returns a valid NUL-terminated thread-local string.
    unsafe { CStr::from_ptr(coilc_last_error_message()) }
        .to_string_lossy()
        .into_owned()
}

/// A stand-in arm: the measured state at sample `k` of `n`, given the input
/// `u_prev` applied on the previous interval (zeros at `k = 0`) and the
/// arm's memory `p` (zeros at the start of a trial): `p ← 0.3·p +
/// 0.5·u_prev`, drift `d = w_k + p`, `q = q_d + d`, `q̇ = q̇_d + 0.3·d`,
/// with `w_k = 0.1·sin²(πk/n)` pushing joint 1 past its bound `BOX` in the
/// first trials. The PD law of [`new_session`] learns `u ← u − d` one
/// sample ahead, a contraction (‖I − G‖∞ ≈ 0.71 for this `G`).
pub fn arm(
    k: usize,
    n: usize,
    h: f64,
    u_prev: &[f64],
    p: &mut [f64],
    q: &mut [f64],
    qd: &mut [f64],
) {
    let dof = q.len();
    let (qr, vr, _) = point(k, h, dof);
    let w = 0.1 * (std::f64::consts::PI * k as f64 / n as f64).sin().powi(2);
    for j in 0..dof {
        p[j] = 0.3 * p[j] + 0.5 * u_prev[j];
        let d = w + p[j];
        q[j] = qr[j] + d;
        qd[j] = vr[j] + 0.3 * d;
    }
}

fn point(k: usize, h: f64, dof: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let t = k as f64 * h;
    let p = |j: usize| 2.0 * t + j as f64;
    (
        (0..dof).map(|j| 0.5 * p(j).sin()).collect(),
        (0..dof).map(|j| p(j).cos()).collect(),
        (0..dof).map(|j| -2.0 * p(j).sin()).collect(),
    )
}

/// Runs one trial of [`arm`] through the C entry points: check, input,
/// push per sample, then update. Returns the stop sample, if any.
pub fn run_trial(s: *mut coilc_session, dof: usize, n: usize, h: f64) -> Option<usize> {
    let (mut q, mut qd, mut u) = (vec![0.0; dof], vec![0.0; dof], vec![0.0; dof]);
    let (mut u_prev, mut p) = (vec![0.0; dof], vec![0.0; dof]);
    let tau = vec![1.0; dof];
    // SAFETY (all calls below): live session, dof-long buffers.
    assert_eq!(
        unsafe { coilc_session_begin_trial(s) },
        COILC_OK,
        "{}",
        last()
    );
    let mut stop = None;
    for k in 0..=n {
        arm(k, n, h, &u_prev, &mut p, &mut q, &mut qd);
        let mut v = CoilcVerdict::default();
        let rc = unsafe { coilc_session_check(s, k, q.as_ptr(), qd.as_ptr(), dof, &mut v) };
        assert_eq!(rc, COILC_OK, "{}", last());
        if v.stop == 1 {
            stop = Some(k);
            break;
        }
        assert_eq!(
            unsafe { coilc_session_input_at(s, k, u.as_mut_ptr(), dof) },
            COILC_OK
        );
        let rc = push(s, k, &q, &qd, &tau);
        assert_eq!(rc, COILC_OK, "{}", last());
        u_prev.copy_from_slice(&u);
    }
    assert_eq!(unsafe { coilc_session_update(s) }, COILC_OK, "{}", last());
    stop
}

/// `coilc_session_push(s, k, q, qd, NULL, tau, q.len())`: one sample
/// without a measured acceleration (`qd` and `tau` as long as `q`).
pub fn push(s: *mut coilc_session, k: usize, q: &[f64], qd: &[f64], tau: &[f64]) -> c_int {
    assert!(
        qd.len() == q.len() && tau.len() == q.len(),
        "push: buffers of unequal length"
    );
    // SAFETY: the library checks `s` (NULL, stale or live); each buffer
    // holds `q.len()` values.
    unsafe {
        coilc_session_push(
            s,
            k,
            q.as_ptr(),
            qd.as_ptr(),
            ptr::null(),
            tau.as_ptr(),
            q.len(),
        )
    }
}

/// The whole learned input.
pub fn input(s: *mut coilc_session, dof: usize, n: usize) -> Vec<f64> {
    let mut u = vec![0.0; dof * n];
    // SAFETY: live session; buffer of n·dof values.
    let rc = unsafe { coilc_session_get_input(s, u.as_mut_ptr(), u.len()) };
    assert_eq!(rc, COILC_OK, "{}", last());
    u
}

/// Frees a session, asserting success.
pub fn free(mut s: *mut coilc_session) {
    // SAFETY: `s` is a live session from `new_session`.
    assert_eq!(unsafe { coilc_session_free(&mut s) }, COILC_OK);
    assert!(s.is_null());
}
