//! The robot-side safety contract through the C ABI: one test per defect
//! of issue 14's list that the C session had, model-based weighting from
//! a URDF file and an arm table, stale handles, free racing load and
//! free racing the per-sample calls, and a random call sequence property
//! test.

#![allow(unsafe_code)]

mod common;

use std::ffi::CString;
use std::ptr;

use coilc_capi::ffi::*;
use coilc_capi::session::*;
use coilc_capi::status::*;
use common::*;
use proptest::prelude::*;

const DOF: usize = 2;
const N: usize = 40;
const H: f64 = 0.01;

fn cpath(p: &std::path::Path) -> CString {
    CString::new(p.to_str().unwrap()).unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("robot_contract")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A session on the common trajectory with `law` gains `gd` (D signal)
/// and the given monitor code.
fn session_with(method: i32, gd: f64, eps: f64) -> *mut coilc_session {
    let s = new_session(DOF, N, H);
    let (lo, hi) = ([-BOX; DOF], [BOX; DOF]);
    let g = [gd; DOF];
    // SAFETY: live session, DOF-long arrays.
    unsafe {
        assert_eq!(
            coilc_session_set_monitor(
                s,
                method,
                lo.as_ptr(),
                hi.as_ptr(),
                ptr::null(),
                ptr::null(),
                DOF,
                eps
            ),
            COILC_OK,
            "{}",
            last()
        );
        assert_eq!(
            coilc_session_set_law(
                s,
                COILC_SIGNAL_D,
                ptr::null(),
                g.as_ptr(),
                DOF,
                1,
                0.0,
                ptr::null(),
                ptr::null()
            ),
            COILC_OK
        );
    }
    s
}

/// Runs a full trial at `q = q_d`, `q̇ = q̇_d + dv`, then update; returns
/// the update's status.
fn full_trial(s: *mut coilc_session, dv: f64) -> i32 {
    let (q, v, _) = trajectory(DOF, N, H);
    let mut out = CoilcVerdict::default();
    // SAFETY: live session, DOF-long slices.
    unsafe {
        assert_eq!(coilc_session_begin_trial(s), COILC_OK, "{}", last());
        for k in 0..=N {
            let qk = &q[k * DOF..(k + 1) * DOF];
            let vk: Vec<f64> = v[k * DOF..(k + 1) * DOF].iter().map(|x| x + dv).collect();
            assert_eq!(
                coilc_session_check(s, k, qk.as_ptr(), vk.as_ptr(), DOF, &mut out),
                COILC_OK
            );
            assert_eq!(out.stop, 0);
            let tau = [0.0; DOF];
            assert_eq!(push(s, k, qk, &vk, &tau), COILC_OK, "{}", last());
        }
        coilc_session_update(s)
    }
}

/// Defect: `LearningLaw::update` returned Ok with `u = ∞` on overflow and
/// `input_at` handed `∞` to the robot.
#[test]
fn an_overflowing_update_is_refused_and_the_input_stays_finite() {
    let s = session_with(COILC_METHOD_STANDARD, 1.7e308, 0.0);
    assert_eq!(full_trial(s, -1.0), COILC_OK);
    let before = input(s, DOF, N);
    assert!(before.iter().all(|v| v.is_finite() && *v > 1e308));
    assert_eq!(full_trial(s, -1.0), COILC_ERR_NON_FINITE);
    assert!(last().contains("updated input"), "{}", last());
    assert_eq!(input(s, DOF, N), before, "rolled back");
    let mut u = [0.0; DOF];
    // SAFETY: live session.
    assert_eq!(
        unsafe { coilc_session_input_at(s, 5, u.as_mut_ptr(), DOF) },
        COILC_OK
    );
    assert!(u.iter().all(|v| v.is_finite()));
    // The trial stays open after the failed update; abort it.
    // SAFETY: live session.
    assert_eq!(unsafe { coilc_session_abort_trial(s) }, COILC_OK);
    free(s);
}

/// Defect: a NaN velocity did not stop BEA, COILC without velocity bounds
/// or the braking rule, though the header said "A NaN state stops".
#[test]
fn a_nan_velocity_stops_bea_coilc_and_braking() {
    let bea = session_with(COILC_METHOD_BEA, 1.0, 0.5);
    let coilc = session_with(COILC_METHOD_COILC, 1.0, 0.0);
    let braking = session_with(COILC_METHOD_COILC, 1.0, 0.0);
    let (lo, hi, a) = ([-BOX; DOF], [BOX; DOF], [3.0; DOF]);
    // SAFETY: live session, DOF-long arrays.
    assert_eq!(
        unsafe {
            coilc_session_set_braking(
                braking,
                lo.as_ptr(),
                hi.as_ptr(),
                ptr::null(),
                ptr::null(),
                a.as_ptr(),
                DOF,
                0.0,
            )
        },
        COILC_OK
    );
    for s in [bea, coilc, braking] {
        for predictive in [0, 1] {
            let (q, qd) = ([0.0, 0.0], [0.0, f64::NAN]);
            let mut v = CoilcVerdict::default();
            // SAFETY: live session, DOF-long arrays.
            unsafe {
                assert_eq!(coilc_session_set_predictive(s, predictive), COILC_OK);
                assert_eq!(coilc_session_begin_trial(s), COILC_OK);
                assert_eq!(
                    coilc_session_check(s, 0, q.as_ptr(), qd.as_ptr(), DOF, &mut v),
                    COILC_OK
                );
                assert_eq!((v.stop, v.reason, v.joint), (1, COILC_REASON_NON_FINITE, 2));
                assert_eq!(coilc_session_abort_trial(s), COILC_OK);
            }
        }
        free(s);
    }
}

/// Defect: loading a state ignored the trajectory, the stop rule and the
/// weighting model; a state with trial = 2⁶⁴−1 was accepted.
#[test]
fn loading_checks_rule_trajectory_and_trial_index() {
    let d = tmp("load");
    let file = d.join("s.json");
    let a = session_with(COILC_METHOD_COILC, 1.0, 0.0);
    assert_eq!(full_trial(a, 0.1), COILC_OK);
    // SAFETY: live session, NUL-terminated path.
    assert_eq!(
        unsafe { coilc_session_save(a, cpath(&file).as_ptr()) },
        COILC_OK
    );
    let text = std::fs::read_to_string(&file).unwrap();
    // Another stop rule (BEA).
    let b = session_with(COILC_METHOD_BEA, 1.0, 0.5);
    // SAFETY: as above.
    assert_eq!(
        unsafe { coilc_session_load(b, cpath(&file).as_ptr()) },
        COILC_ERR_INCOMPATIBLE
    );
    assert!(last().contains("stop rule"), "{}", last());
    // Another trajectory (same grid and dof).
    let (q, v, acc) = trajectory(DOF, N, H);
    let q2: Vec<f64> = q.iter().map(|x| x * 0.5).collect();
    let mut c = ptr::null_mut();
    // SAFETY: arrays of (N + 1)·DOF values.
    unsafe {
        assert_eq!(
            coilc_session_new(
                DOF,
                N,
                H,
                q2.as_ptr(),
                v.as_ptr(),
                acc.as_ptr(),
                q.len(),
                &mut c
            ),
            COILC_OK
        );
        let (lo, hi, g) = ([-BOX; DOF], [BOX; DOF], [1.0; DOF]);
        coilc_session_set_monitor(
            c,
            COILC_METHOD_COILC,
            lo.as_ptr(),
            hi.as_ptr(),
            ptr::null(),
            ptr::null(),
            DOF,
            0.0,
        );
        coilc_session_set_law(
            c,
            COILC_SIGNAL_D,
            ptr::null(),
            g.as_ptr(),
            DOF,
            1,
            0.0,
            ptr::null(),
            ptr::null(),
        );
        assert_eq!(
            coilc_session_load(c, cpath(&file).as_ptr()),
            COILC_ERR_INCOMPATIBLE
        );
    }
    assert!(last().contains("trajectory"), "{}", last());
    // Trial index 2^64 − 1, and one inconsistent with the history.
    for bad in ["\"trial\":18446744073709551615", "\"trial\":7"] {
        let f = d.join("bad.json");
        std::fs::write(&f, text.replacen("\"trial\":1", bad, 1)).unwrap();
        let s = session_with(COILC_METHOD_COILC, 1.0, 0.0);
        // SAFETY: as above.
        assert_eq!(
            unsafe { coilc_session_load(s, cpath(&f).as_ptr()) },
            COILC_ERR_INCOMPATIBLE
        );
        assert!(last().contains("trial index"), "{}", last());
        let mut t = 9;
        // SAFETY: live session.
        assert_eq!(unsafe { coilc_session_trial(s, &mut t) }, COILC_OK);
        assert_eq!(t, 0);
        free(s);
    }
    // Its own state loads.
    let s = session_with(COILC_METHOD_COILC, 1.0, 0.0);
    // SAFETY: as above.
    assert_eq!(
        unsafe { coilc_session_load(s, cpath(&file).as_ptr()) },
        COILC_OK
    );
    assert_eq!(input(s, DOF, N), input(a, DOF, N));
    for x in [a, b, c, s] {
        free(x);
    }
}

/// Defect: model-based weighting from C took only a built-in model name,
/// so a URDF arm got constant weighting. A URDF path and an arm table file
/// now weigh with that arm's `M̂(q)`: the learned input is the library
/// session's with the same model, and differs from constant weighting.
#[test]
fn model_based_weighting_from_a_urdf_file_and_an_arm_table() {
    let dir = tmp("models");
    let table = dir.join("arm.toml");
    std::fs::write(
        &table,
        "name = \"two\"\nconvention = \"standard\"\ngravity_m_s2 = [0.0, -9.81, 0.0]\n\
         [[link]]\nname = \"a\"\na_m = 0.5\nmass_kg = 4.0\ncom_m = [-0.25, 0.0, 0.0]\n\
         inertia_kg_m2 = [[0.002, 0.0, 0.0], [0.0, 0.0833, 0.0], [0.0, 0.0, 0.0833]]\n\
         [[link]]\nname = \"b\"\na_m = 0.4\nmass_kg = 2.5\ncom_m = [-0.2, 0.0, 0.0]\n\
         inertia_kg_m2 = [[0.001, 0.0, 0.0], [0.0, 0.0333, 0.0], [0.0, 0.0, 0.0333]]\n",
    )
    .unwrap();
    let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../coilc/tests/fixtures/ur5.urdf")
        .canonicalize()
        .unwrap();
    for (dof, spec) in [(2usize, table.clone()), (6, urdf.clone())] {
        let n = 20;
        let s = new_session(dof, n, H);
        let (gp, gd) = (vec![0.4; dof], vec![2.0; dof]);
        let c = cpath(&spec);
        // SAFETY: live session, dof-long arrays, NUL-terminated model.
        let rc = unsafe {
            coilc_session_set_law(
                s,
                COILC_SIGNAL_PD,
                gp.as_ptr(),
                gd.as_ptr(),
                dof,
                1,
                0.0,
                c.as_ptr(),
                ptr::null(),
            )
        };
        assert_eq!(rc, COILC_OK, "{}", last());
        // SAFETY: live session.
        assert_eq!(unsafe { coilc_session_set_predictive(s, 0) }, COILC_OK);
        run_trial(s, dof, n, H);
        let weighted = input(s, dof, n);
        // The library session with the model loaded in Rust.
        let model = weighting_model(spec.to_str().unwrap()).unwrap();
        let m2 = if dof == 6 {
            coilc::urdf::load_file(&urdf, &coilc::urdf::UrdfOptions::default()).unwrap()
        } else {
            model.clone()
        };
        assert_eq!(format!("{model:?}"), format!("{m2:?}"));
        let constant = new_session(dof, n, H);
        // SAFETY: live session.
        assert_eq!(
            unsafe { coilc_session_set_predictive(constant, 0) },
            COILC_OK
        );
        run_trial(constant, dof, n, H);
        let plain = input(constant, dof, n);
        assert_ne!(
            weighted,
            plain,
            "{}: weighting changed nothing",
            spec.display()
        );
        // u* = M̂(q_l[k+1])·s[k+1] with W = I giving s: check one sample.
        let mut data = coilc::Data::new(&model);
        let (qr, _, _) = trajectory(dof, n, H);
        // The stand-in arm at sample 1 of trial 0.
        let (mut q, mut qd, mut p) = (vec![0.0; dof], vec![0.0; dof], vec![0.0; dof]);
        for i in 0..=1 {
            arm(i, n, H, &vec![0.0; dof], &mut p, &mut q, &mut qd);
        }
        let _ = qr;
        let m = coilc::crba(&model, &mut data, &q).unwrap();
        for r in 0..dof {
            let want: f64 = (0..dof).map(|c| m[(r, c)] * plain[c]).sum();
            assert!(
                (weighted[r] - want).abs() <= 1e-9 * (1.0 + want.abs()),
                "{} joint {r}: {} vs {want}",
                spec.display(),
                weighted[r]
            );
        }
        free(s);
        free(constant);
    }
    // A missing file or an unknown name is refused, naming it.
    let s = new_session(2, 20, H);
    let g = [1.0; 2];
    for bad in ["/nonexistent/arm.urdf", "kuka"] {
        let c = CString::new(bad).unwrap();
        // SAFETY: as above.
        let rc = unsafe {
            coilc_session_set_law(
                s,
                COILC_SIGNAL_D,
                ptr::null(),
                g.as_ptr(),
                2,
                1,
                0.0,
                c.as_ptr(),
                ptr::null(),
            )
        };
        assert_ne!(rc, COILC_OK);
        assert!(last().contains(bad), "{}", last());
    }
    free(s);
}

/// A freed handle is refused by every call, the per-sample ones too, also
/// when its registry slot now holds a newer session (generation check).
#[test]
fn a_stale_handle_is_refused_even_after_its_slot_is_reused() {
    let old = new_session(DOF, N, H);
    let copy = old;
    free(old);
    let fresh: Vec<_> = (0..4).map(|_| new_session(DOF, N, H)).collect();
    let (q, mut u) = ([0.0; DOF], [0.0; DOF]);
    let mut v = CoilcVerdict::default();
    // SAFETY: a stale handle is checked before use; DOF-long buffers.
    unsafe {
        assert_eq!(coilc_session_begin_trial(copy), COILC_ERR_INVALID);
        assert_eq!(
            coilc_session_check(copy, 0, q.as_ptr(), q.as_ptr(), DOF, &mut v),
            COILC_ERR_INVALID
        );
        assert_eq!(v.stop, 1, "a refused check says stop");
        assert_eq!(
            coilc_session_input_at(copy, 0, u.as_mut_ptr(), DOF),
            COILC_ERR_INVALID
        );
        assert_eq!(push(copy, 0, &q, &q, &q), COILC_ERR_INVALID);
        let mut c = copy;
        assert_eq!(coilc_session_free(&mut c), COILC_ERR_INVALID);
        // A value that is not a handle at all.
        assert_eq!(
            coilc_session_begin_trial(0x1234_5678 as *mut coilc_session),
            COILC_ERR_INVALID
        );
        assert_eq!(
            coilc_session_begin_trial(0x1234_5679 as *mut coilc_session),
            COILC_ERR_INVALID
        );
    }
    for s in fresh {
        run_trial(s, DOF, N, H);
        free(s);
    }
}

/// Defect: `coilc_session_free` on one thread while `coilc_session_load`
/// ran on another was a heap use-after-free (ASan). Now the load holds the
/// session: the free waits for it, and a load that starts after the free
/// is refused. Run 200 times with the two calls racing.
#[test]
fn free_racing_load_is_never_a_use_after_free() {
    let d = tmp("race");
    let file = d.join("s.json");
    let a = new_session(DOF, N, H);
    run_trial(a, DOF, N, H);
    // SAFETY: live session, NUL-terminated path.
    assert_eq!(
        unsafe { coilc_session_save(a, cpath(&file).as_ptr()) },
        COILC_OK
    );
    free(a);
    let path = cpath(&file);
    let (mut ok, mut refused) = (0, 0);
    for i in 0..200 {
        let s = new_session(DOF, N, H) as usize;
        let p = path.clone();
        let loader = std::thread::spawn(move || {
            let mut codes = Vec::new();
            for _ in 0..5 {
                // SAFETY: a possibly freed handle is checked before use.
                codes.push(unsafe { coilc_session_load(s as *mut coilc_session, p.as_ptr()) });
            }
            codes
        });
        if i % 2 == 0 {
            std::thread::yield_now();
        }
        let mut h = s as *mut coilc_session;
        // SAFETY: a live handle; the library waits for the load.
        assert_eq!(unsafe { coilc_session_free(&mut h) }, COILC_OK);
        for c in loader.join().unwrap() {
            match c {
                COILC_OK => ok += 1,
                COILC_ERR_INVALID | COILC_ERR_STATE => refused += 1,
                other => panic!("load returned {other}"),
            }
        }
    }
    assert_eq!(ok + refused, 1000);
    eprintln!("loads: {ok} ran, {refused} refused (freed or busy)");
}

/// The per-sample calls hold the session too: `coilc_session_free` on one
/// thread while another runs `check`/`input_at`/`push` in a loop never
/// frees the session under a call (a use-after-free under ASan,
/// `scripts/asan-capi.sh`), and every call after the free is refused as a
/// stale handle. Run 100 times with the free landing at random points of
/// the loop.
#[test]
fn free_racing_per_sample_calls_is_never_a_use_after_free() {
    let (q, v, _) = trajectory(DOF, N, H);
    let (mut ran, mut refused) = (0usize, 0usize);
    for i in 0..100 {
        let s = new_session(DOF, N, H);
        // SAFETY: live session.
        assert_eq!(unsafe { coilc_session_begin_trial(s) }, COILC_OK);
        let (qt, vt) = (q.clone(), v.clone());
        let addr = s as usize;
        let driver = std::thread::spawn(move || {
            let (q, v) = (qt, vt);
            let s = addr as *mut coilc_session;
            let tau = [1.0; DOF];
            let mut u = [0.0; DOF];
            let mut codes = Vec::new();
            // Loops over the trial until the handle goes stale.
            'trials: for _ in 0..50 {
                for k in 0..=N {
                    let (qk, vk) = (&q[k * DOF..][..DOF], &v[k * DOF..][..DOF]);
                    let mut verdict = CoilcVerdict::default();
                    // SAFETY: a possibly freed handle is checked before use;
                    // DOF-long buffers.
                    let rc = unsafe {
                        coilc_session_check(s, k, qk.as_ptr(), vk.as_ptr(), DOF, &mut verdict)
                    };
                    codes.push(rc);
                    if rc != COILC_OK {
                        break 'trials;
                    }
                    assert_eq!(verdict.stop, 0, "q = q_d lies inside the box");
                    let rc = unsafe { coilc_session_input_at(s, k, u.as_mut_ptr(), DOF) };
                    codes.push(rc);
                    let rc = push(s, k, qk, vk, &tau);
                    codes.push(rc);
                    if rc != COILC_OK {
                        break 'trials;
                    }
                }
                // SAFETY: as above.
                let rc = unsafe { coilc_session_abort_trial(s) };
                codes.push(rc);
                if rc != COILC_OK {
                    break;
                }
                codes.push(unsafe { coilc_session_begin_trial(s) });
            }
            codes
        });
        for _ in 0..(i % 7) * 40 {
            std::hint::spin_loop();
        }
        if i % 3 == 0 {
            std::thread::yield_now();
        }
        let mut h = s;
        // SAFETY: a live handle; the library waits for an in-flight call.
        assert_eq!(unsafe { coilc_session_free(&mut h) }, COILC_OK);
        let codes = driver.join().unwrap();
        // Before the free every call succeeds; once refused, the handle
        // is stale for good (the driver stops at the first refusal).
        let first_refusal = codes.iter().position(|c| *c != COILC_OK);
        if let Some(at) = first_refusal {
            assert!(
                matches!(codes[at], COILC_ERR_INVALID | COILC_ERR_STATE),
                "a racing call returned {}",
                codes[at]
            );
            assert!(
                codes[..at].iter().all(|c| *c == COILC_OK),
                "calls before the free: {:?}",
                &codes[..at]
            );
            refused += 1;
        }
        ran += codes.len();
        // The freed handle stays refused (a stale generation).
        let mut verdict = CoilcVerdict::default();
        // SAFETY: a freed handle is checked before use.
        let rc = unsafe { coilc_session_check(s, 0, q.as_ptr(), v.as_ptr(), DOF, &mut verdict) };
        assert_eq!(rc, COILC_ERR_INVALID, "{}", last());
        assert_eq!(verdict.stop, 1, "a refused check says stop");
    }
    eprintln!("per-sample calls: {ran} made, {refused} drivers refused after the free");
}

#[derive(Debug, Clone)]
enum Call {
    Begin,
    Check(usize, bool),
    Input(usize),
    Push(usize),
    Finish,
    Update,
    Save,
    Load,
    Free,
}

fn call() -> impl Strategy<Value = Call> {
    prop_oneof![
        3 => Just(Call::Begin),
        6 => (0usize..8, any::<bool>()).prop_map(|(k, o)| Call::Check(k, o)),
        1 => (0usize..8).prop_map(Call::Input),
        6 => (0usize..8).prop_map(Call::Push),
        2 => Just(Call::Finish),
        2 => Just(Call::Update),
        1 => Just(Call::Save),
        1 => Just(Call::Load),
        1 => Just(Call::Free),
    ]
}

const PN: usize = 6;

/// Applies `c` to `s` (1 joint, N = 6, box ±0.05, samples at q = 0.001·k
/// or 0.2 — outside); returns the status.
fn apply(s: &mut *mut coilc_session, c: &Call, file: &CString) -> i32 {
    let q_of = |k: usize, out: bool| [if out { 0.2 } else { 0.001 * k as f64 }];
    let qd = [0.1];
    let mut v = CoilcVerdict::default();
    // SAFETY: the handle may be stale (checked); 1-long buffers.
    unsafe {
        match c {
            Call::Begin => coilc_session_begin_trial(*s),
            Call::Check(k, o) => {
                coilc_session_check(*s, *k, q_of(*k, *o).as_ptr(), qd.as_ptr(), 1, &mut v)
            }
            Call::Input(k) => {
                let mut u = [0.0];
                let rc = coilc_session_input_at(*s, *k, u.as_mut_ptr(), 1);
                assert!(u[0].is_finite());
                let _ = rc;
                COILC_ERR_STATE // reads change nothing: not replayed
            }
            Call::Push(k) => {
                let tau = [0.0];
                push(*s, *k, &q_of(*k, false), &qd, &tau)
            }
            Call::Finish => coilc_session_finish(*s, ptr::null_mut()),
            Call::Update => coilc_session_update(*s),
            Call::Save => coilc_session_save(*s, file.as_ptr()),
            Call::Load => coilc_session_load(*s, file.as_ptr()),
            Call::Free => {
                let mut h = *s;
                coilc_session_free(&mut h)
            }
        }
    }
}

fn prop_session() -> *mut coilc_session {
    let q: Vec<f64> = (0..=PN).map(|k| 0.001 * k as f64).collect();
    let z = [0.1; PN + 1];
    let a = [0.0; PN + 1];
    let mut s = ptr::null_mut();
    // SAFETY: arrays of N + 1 values.
    unsafe {
        assert_eq!(
            coilc_session_new(
                1,
                PN,
                0.01,
                q.as_ptr(),
                z.as_ptr(),
                a.as_ptr(),
                PN + 1,
                &mut s
            ),
            COILC_OK
        );
        let (lo, hi, g) = ([-0.05], [0.05], [0.5]);
        coilc_session_set_monitor(
            s,
            COILC_METHOD_COILC,
            lo.as_ptr(),
            hi.as_ptr(),
            ptr::null(),
            ptr::null(),
            1,
            0.0,
        );
        coilc_session_set_predictive(s, 0);
        coilc_session_set_law(
            s,
            COILC_SIGNAL_D,
            ptr::null(),
            g.as_ptr(),
            1,
            1,
            0.0,
            ptr::null(),
            ptr::null(),
        );
    }
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]
    /// Random call sequences through the C ABI never panic (no
    /// COILC_ERR_PANIC), never record a post-stop or unchecked sample
    /// (every learned trial's stop time is a checked sample's), and leave
    /// the learned input, trial index and history that replaying only the
    /// accepted state-changing calls on a fresh session gives. A freed
    /// handle is refused by every later call.
    #[test]
    fn random_c_call_sequences_keep_the_contract(calls in proptest::collection::vec(call(), 0..60)) {
        let d = tmp(&format!("prop-{}", std::process::id()));
        let file = cpath(&d.join("s.json"));
        let mut s = prop_session();
        let mut accepted = Vec::new();
        let mut freed = false;
        let (mut checked, mut latched) = (None::<usize>, false);
        for c in &calls {
            let rc = apply(&mut s, c, &file);
            prop_assert_ne!(rc, COILC_ERR_PANIC);
            if freed {
                prop_assert!(rc == COILC_ERR_INVALID || matches!(c, Call::Input(_)), "{:?} on a freed handle: {}", c, rc);
                continue;
            }
            if matches!(c, Call::Free) {
                prop_assert_eq!(rc, COILC_OK);
                freed = true;
                continue;
            }
            // The contract: a push is accepted only right after its
            // sample's continuing check, never after a latched stop.
            match c {
                Call::Begin if rc == COILC_OK => { checked = None; latched = false; }
                Call::Check(k, out) if rc == COILC_OK => {
                    if *out { latched = true; checked = None; } else if !latched { checked = Some(*k); }
                }
                Call::Push(k) if rc == COILC_OK => {
                    prop_assert!(!latched, "a push after a latched stop was accepted");
                    prop_assert_eq!(checked, Some(*k), "an unchecked push was accepted");
                    checked = None;
                }
                _ => {}
            }
            if rc == COILC_OK {
                accepted.push(c.clone());
            }
        }
        if freed {
            return Ok(());
        }
        let mut r = prop_session();
        for c in &accepted {
            prop_assert_eq!(apply(&mut r, c, &file), COILC_OK, "replayed {:?}: {}", c, last());
        }
        let (mut t1, mut t2) = (0usize, 0usize);
        // SAFETY: live sessions.
        unsafe {
            coilc_session_trial(s, &mut t1);
            coilc_session_trial(r, &mut t2);
        }
        prop_assert_eq!(t1, t2);
        prop_assert_eq!(input(s, 1, PN), input(r, 1, PN));
        for l in 0..t1 {
            let (mut a, mut b) = (CoilcTrialInfo::default(), CoilcTrialInfo::default());
            // SAFETY: live sessions, writable outs.
            unsafe {
                coilc_session_trial_info(s, l, &mut a);
                coilc_session_trial_info(r, l, &mut b);
            }
            prop_assert_eq!(a, b);
        }
        free(s);
        free(r);
    }
}
