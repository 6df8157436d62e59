//! The per-sample C entry points — `coilc_session_check`,
//! `coilc_session_input_at`, `coilc_session_push` — allocate nothing, on a
//! whole PUMA-sized (6-joint, 1 kHz) trial with model-based weighting, and
//! neither do their error paths (wrong length, NaN, out of order, NULL,
//! stopped trial), whose messages go to a fixed thread-local buffer. A
//! counting `#[global_allocator]` (this test binary only) counts
//! allocations made on a thread whose flag is set; the counter is itself
//! tested.

// A `GlobalAlloc` impl is `unsafe`, and the tests call the `unsafe extern
// "C"` entry points. Every allocator method forwards to `System` unchanged.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;
use std::ptr;

use coilc_capi::ffi::*;
use coilc_capi::session::*;
use coilc_capi::status::*;
use common::*;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

struct CountingAlloc;

fn note() {
    if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    }
}

unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: forwarded with the caller's arguments.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded with the caller's arguments.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn allocations(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    COUNT.with(|c| c.get())
}

const DOF: usize = 6;
const N: usize = 5000; // 5 s at 1 kHz
const H: f64 = 1e-3;

/// A 6-joint session with a loose box, a PD law weighted by the PUMA 560's
/// mass matrix and a torque clamp.
fn puma_session() -> *mut coilc_session {
    let s = new_session(DOF, N, H);
    let (lo, hi) = ([-3.0; DOF], [3.0; DOF]);
    let (vlo, vhi) = ([-5.0; DOF], [5.0; DOF]);
    let (gp, gd, lim) = ([100.0; DOF], [20.0; DOF], [50.0; DOF]);
    // SAFETY: live session; 6-long arrays; NUL-terminated model name.
    unsafe {
        let rc = coilc_session_set_monitor(
            s,
            COILC_METHOD_COILC,
            lo.as_ptr(),
            hi.as_ptr(),
            vlo.as_ptr(),
            vhi.as_ptr(),
            DOF,
            0.0,
        );
        assert_eq!(rc, COILC_OK, "{}", last());
        let rc = coilc_session_set_law(
            s,
            COILC_SIGNAL_PD,
            gp.as_ptr(),
            gd.as_ptr(),
            DOF,
            1,
            0.0,
            c"puma560".as_ptr(),
            lim.as_ptr(),
        );
        assert_eq!(rc, COILC_OK, "{}", last());
    }
    s
}

#[test]
fn the_counter_counts() {
    assert_eq!(allocations(|| drop(black_box(vec![1u8; 16]))), 1);
    assert_eq!(
        allocations(|| {
            black_box([1u8; 16]);
        }),
        0
    );
}

#[test]
fn a_whole_trial_of_per_sample_calls_allocates_nothing() {
    let s = puma_session();
    let (q_d, v_d, _) = trajectory(DOF, N, H);
    let (mut u, tau, qdd) = ([0.0; DOF], [1.0; DOF], [0.5; DOF]);
    for trial in 0..2 {
        // SAFETY (all calls): live session, 6-long buffers.
        assert_eq!(unsafe { coilc_session_begin_trial(s) }, COILC_OK);
        let mut stops = 0;
        let n = allocations(|| {
            for k in 0..=N {
                let (q, qd) = (&q_d[k * DOF..][..DOF], &v_d[k * DOF..][..DOF]);
                let mut v = CoilcVerdict::default();
                let rc = unsafe { coilc_session_check(s, k, q.as_ptr(), qd.as_ptr(), DOF, &mut v) };
                assert_eq!(rc, COILC_OK);
                stops += v.stop;
                let rc = unsafe { coilc_session_input_at(s, k, u.as_mut_ptr(), DOF) };
                assert_eq!(rc, COILC_OK);
                let rc = unsafe {
                    coilc_session_push(
                        s,
                        k,
                        q.as_ptr(),
                        qd.as_ptr(),
                        qdd.as_ptr(),
                        tau.as_ptr(),
                        DOF,
                    )
                };
                assert_eq!(rc, COILC_OK);
            }
        });
        assert_eq!(n, 0, "trial {trial}: {n} allocations in {} samples", N + 1);
        assert_eq!(stops, 0, "the desired motion stays inside the box");
        assert_eq!(unsafe { coilc_session_update(s) }, COILC_OK, "{}", last());
    }
    free(s);
}

#[test]
fn the_error_paths_of_the_per_sample_calls_allocate_nothing() {
    let s = puma_session();
    let (q, tau, nan) = ([0.1; DOF], [0.0; DOF], [f64::NAN; DOF]);
    let mut u = [0.0; DOF];
    let mut v = CoilcVerdict::default();
    // SAFETY (all calls): live session or NULL; 6-long buffers.
    let n = allocations(|| unsafe {
        // No trial running.
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), q.as_ptr(), DOF, &mut v),
            COILC_ERR_STATE
        );
        assert_eq!(push(s, 0, &q, &q, &tau), COILC_ERR_STATE);
        // NULL handle and arguments, wrong lengths.
        assert_eq!(
            coilc_session_check(ptr::null_mut(), 0, q.as_ptr(), q.as_ptr(), DOF, &mut v),
            COILC_ERR_NULL
        );
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), q.as_ptr(), DOF, ptr::null_mut()),
            COILC_ERR_NULL
        );
        assert_eq!(
            coilc_session_push(
                s,
                0,
                ptr::null(),
                q.as_ptr(),
                ptr::null(),
                tau.as_ptr(),
                DOF
            ),
            COILC_ERR_NULL
        );
        assert_eq!(
            coilc_session_input_at(s, 0, u.as_mut_ptr(), DOF - 1),
            COILC_ERR_LENGTH
        );
        assert_eq!(
            coilc_session_input_at(s, N + 1, u.as_mut_ptr(), DOF),
            COILC_ERR_LENGTH
        );
        assert_eq!(
            coilc_session_input_at(s, 0, ptr::null_mut(), DOF),
            COILC_ERR_NULL
        );
    });
    assert_eq!(n, 0, "{n} allocations before the trial");
    // SAFETY: live session.
    assert_eq!(unsafe { coilc_session_begin_trial(s) }, COILC_OK);
    let n = allocations(|| unsafe {
        // Unchecked: refused; checked, then a NaN push names it.
        assert_eq!(push(s, 0, &q, &q, &tau), COILC_ERR_STATE);
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), q.as_ptr(), DOF, &mut v),
            COILC_OK
        );
        assert_eq!(push(s, 0, &q, &nan, &tau), COILC_ERR_NON_FINITE);
        assert_eq!(push(s, 3, &q, &q, &tau), COILC_ERR_STATE);
        assert_eq!(
            coilc_session_check(s, 7, q.as_ptr(), q.as_ptr(), DOF, &mut v),
            COILC_ERR_STATE
        );
        assert_eq!(
            coilc_session_check(s, N + 9, q.as_ptr(), q.as_ptr(), DOF, &mut v),
            COILC_ERR_LENGTH
        );
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), q.as_ptr(), 99, &mut v),
            COILC_ERR_LENGTH
        );
        // A NaN state stops; then pushes are refused.
        assert_eq!(
            coilc_session_check(s, 0, nan.as_ptr(), q.as_ptr(), DOF, &mut v),
            COILC_OK
        );
        assert_eq!(v.stop, 1);
        assert_eq!(push(s, 0, &q, &q, &tau), COILC_ERR_STATE);
        let _ = black_box(coilc_last_error_message());
    });
    assert_eq!(n, 0, "{n} allocations on the error paths");
    assert!(
        last().starts_with("coilc_session_push: the trial stopped at sample 0"),
        "{}",
        last()
    );
    free(s);
}

/// With workspace constraints (`coilc_session_set_workspace`: forward
/// kinematics of the constrained points every sample, predictive stop on)
/// a whole trial of per-sample calls allocates nothing, and neither does a
/// workspace stop (its reason and the constraint's index) or the checks
/// and refused pushes after it.
#[test]
fn per_sample_calls_with_workspace_constraints_allocate_nothing() {
    use coilc_capi::workspace::coilc_session_set_workspace;
    let far = c"[[workspace]]\nname = \"floor\"\nframe = \"tip\"\n\
halfspace = [{ normal = [0, 0, -1], offset_m = 50.0 }]\n\
[[workspace]]\nname = \"elbow\"\nframe = \"link3\"\npoint_m = [0, 0, 0.05]\n\
halfspace = [{ normal = [0, 0, -1], offset_m = 50.0 }]\n\
[[workspace]]\nname = \"fixture\"\nframe = \"tip\"\n\
box_min_m = [20, 20, 20]\nbox_max_m = [21, 21, 21]\nkeep = \"outside\"\n";
    let s = puma_session();
    // SAFETY (all calls): live session, NUL-terminated text, 6-long buffers.
    assert_eq!(
        unsafe { coilc_session_set_workspace(s, far.as_ptr()) },
        COILC_OK,
        "{}",
        last()
    );
    let (q_d, v_d, _) = trajectory(DOF, N, H);
    let (mut u, tau) = ([0.0; DOF], [1.0; DOF]);
    assert_eq!(unsafe { coilc_session_begin_trial(s) }, COILC_OK);
    let mut stops = 0;
    let n = allocations(|| {
        for k in 0..=N {
            let (q, qd) = (&q_d[k * DOF..][..DOF], &v_d[k * DOF..][..DOF]);
            let mut v = CoilcVerdict::default();
            let rc = unsafe { coilc_session_check(s, k, q.as_ptr(), qd.as_ptr(), DOF, &mut v) };
            assert_eq!(rc, COILC_OK);
            stops += v.stop;
            let rc = unsafe { coilc_session_input_at(s, k, u.as_mut_ptr(), DOF) };
            assert_eq!(rc, COILC_OK);
            let rc = push(s, k, q, qd, &tau);
            assert_eq!(rc, COILC_OK);
        }
    });
    assert_eq!(n, 0, "{n} allocations in {} samples", N + 1);
    assert_eq!(stops, 0, "the far constraints never fire");
    assert_eq!(unsafe { coilc_session_update(s) }, COILC_OK, "{}", last());

    // A ceiling below the arm: the first check stops on it (index 2, after
    // the elbow's constraint on link 3).
    let low = c"[[workspace]]\nname = \"elbow\"\nframe = \"link3\"\n\
halfspace = [{ normal = [0, 0, -1], offset_m = 50.0 }]\n\
[[workspace]]\nname = \"ceiling\"\nframe = \"tip\"\n\
halfspace = [{ normal = [0, 0, 1], offset_m = -50.0 }]\n";
    assert_eq!(
        unsafe { coilc_session_set_workspace(s, low.as_ptr()) },
        COILC_OK,
        "{}",
        last()
    );
    assert_eq!(unsafe { coilc_session_begin_trial(s) }, COILC_OK);
    let (q, qd) = (&q_d[..DOF], &v_d[..DOF]);
    let mut v = CoilcVerdict::default();
    let mut again = CoilcVerdict::default();
    let n = allocations(|| unsafe {
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), qd.as_ptr(), DOF, &mut v),
            COILC_OK
        );
        assert_eq!(
            coilc_session_check(s, 0, q.as_ptr(), qd.as_ptr(), DOF, &mut again),
            COILC_OK
        );
        assert_eq!(push(s, 0, q, qd, &tau), COILC_ERR_STATE);
    });
    assert_eq!(n, 0, "{n} allocations at a workspace stop");
    assert_eq!((v.stop, v.reason, v.joint), (1, COILC_REASON_WORKSPACE, 2));
    assert_eq!(again, v, "the stop is latched");
    free(s);
}
