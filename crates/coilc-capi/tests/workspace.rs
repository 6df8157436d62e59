//! `coilc_session_set_workspace` through the C entry points: a COILC
//! session on the PUMA 560 (model `puma560`, model-based weighting) stops
//! with `COILC_REASON_WORKSPACE` and the constraint's index at the sample
//! the library's forward kinematics predicts, the state file's key covers
//! the constraints, and every refusal (unknown frame, no model, BEA, during
//! a trial, NULL, bad TOML) has a message naming what is wrong and leaves
//! the session as it was.
#![allow(unsafe_code)]

mod common;

use std::ffi::{CStr, CString};
use std::ptr;

use coilc::ilc::{Workspace, WorkspaceConstraint};
use coilc_capi::ffi::*;
use coilc_capi::session::*;
use coilc_capi::status::*;
use coilc_capi::workspace::coilc_session_set_workspace;
use common::{last, push};

const DOF: usize = 6;
const N: usize = 300;
const H: f64 = 0.002;

/// `q_j(t) = q0_j + v_j·t + ½·a_j·t²` and its derivatives, sample-major:
/// a motion the predictive stop's one-step prediction reproduces.
fn path() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q0 = [0.0, -0.6, 0.4, 0.0, 0.3, 0.0];
    let v = [-0.2, -0.4, 0.3, -0.1, -0.2, 0.0];
    let a = [0.0, -0.5, -0.4, 0.0, 0.2, 0.0];
    let (mut q, mut qd, mut qdd) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..=N {
        let t = k as f64 * H;
        for j in 0..DOF {
            q.push(q0[j] + v[j] * t + 0.5 * a[j] * t * t);
            qd.push(v[j] + a[j] * t);
            qdd.push(a[j]);
        }
    }
    (q, qd, qdd)
}

/// The tip's height along [`path`] (the library's forward kinematics).
fn tip_heights(q: &[f64]) -> Vec<f64> {
    let m = coilc::models::by_name("puma560").unwrap();
    let probe = WorkspaceConstraint::new(
        "probe",
        "tip",
        [0.0; 3],
        coilc::ilc::Region::Halfspaces(vec![
            coilc::ilc::Halfspace::new([0.0, 0.0, 1.0], 0.0).unwrap()
        ]),
    )
    .unwrap();
    let ws = Workspace::new(&m, vec![probe]).unwrap();
    let mut p = [[0.0; 3]];
    q.chunks(DOF)
        .map(|qk| {
            ws.points(qk, &mut p).unwrap();
            p[0][2]
        })
        .collect()
}

/// A session on [`path`]: COILC on a wide box (or BEA), the D law with
/// `model` (NULL: constant weighting).
fn new_session(method: i32, model: Option<&str>) -> *mut coilc_session {
    let (q, qd, qdd) = path();
    let mut s = ptr::null_mut();
    let (lo, hi, gd) = ([-10.0; DOF], [10.0; DOF], [1.0; DOF]);
    let model = model.map(|m| CString::new(m).unwrap());
    // SAFETY: arrays of the stated lengths; `s` is live after `new`.
    unsafe {
        let rc = coilc_session_new(
            DOF,
            N,
            H,
            q.as_ptr(),
            qd.as_ptr(),
            qdd.as_ptr(),
            q.len(),
            &mut s,
        );
        assert_eq!(rc, COILC_OK, "{}", last());
        let rc = coilc_session_set_monitor(
            s,
            method,
            lo.as_ptr(),
            hi.as_ptr(),
            ptr::null(),
            ptr::null(),
            DOF,
            0.1,
        );
        assert_eq!(rc, COILC_OK, "{}", last());
        let rc = coilc_session_set_law(
            s,
            COILC_SIGNAL_D,
            ptr::null(),
            gd.as_ptr(),
            DOF,
            1,
            0.0,
            model.as_ref().map_or(ptr::null(), |m| m.as_ptr()),
            ptr::null(),
        );
        assert_eq!(rc, COILC_OK, "{}", last());
    }
    s
}

/// Two constraints in chain order: an elbow ceiling never reached (1) and
/// a table `z ≥ height` under the tip (2).
fn tables(height: f64) -> CString {
    CString::new(format!(
        "[[workspace]]\nname = \"ceiling\"\nframe = \"link3\"\n\
         halfspace = [{{ normal = [0, 0, 1], offset_m = 50.0 }}]\n\n\
         [[workspace]]\nname = \"table\"\nframe = \"tip\"\npoint_m = [0, 0, 0]\n\
         halfspace = [{{ normal = [0, 0, -1], offset_m = {} }}]\n",
        -height
    ))
    .unwrap()
}

fn set_ws(s: *mut coilc_session, text: &CStr) -> i32 {
    // SAFETY: live session; NUL-terminated text.
    unsafe { coilc_session_set_workspace(s, text.as_ptr()) }
}

/// Runs the plant `q = q_d` until the session stops; returns the stop
/// sample and verdict (after pushing every sample before it).
fn run(s: *mut coilc_session) -> (usize, CoilcVerdict) {
    let (q, qd, _) = path();
    let tau = [0.0; DOF];
    // SAFETY (all calls): live session; DOF-long rows.
    assert_eq!(unsafe { coilc_session_begin_trial(s) }, COILC_OK);
    for k in 0..=N {
        let (qk, vk) = (&q[k * DOF..][..DOF], &qd[k * DOF..][..DOF]);
        let mut v = CoilcVerdict::default();
        let rc = unsafe { coilc_session_check(s, k, qk.as_ptr(), vk.as_ptr(), DOF, &mut v) };
        assert_eq!(rc, COILC_OK, "{}", last());
        if v.stop == 1 {
            return (k, v);
        }
        let rc = push(s, k, qk, vk, &tau);
        assert_eq!(rc, COILC_OK, "{}", last());
    }
    panic!("no stop");
}

/// A table crossed mid-path: with the predictive stop the session stops at
/// the last sample above it, without at the first below, both with reason
/// COILC_REASON_WORKSPACE and index 2 (the tip's table, after the elbow's
/// ceiling); the trial's history keeps the reason and index.
#[test]
fn a_coilc_session_stops_on_the_table_with_its_index() {
    let (q, _, _) = path();
    let z = tip_heights(&q);
    // The tip descends; a table 40 % of the way down.
    let (z0, zmin) = (z[0], z.iter().copied().fold(f64::INFINITY, f64::min));
    assert!(z0 - zmin > 0.05, "the path descends: {z0} → {zmin}");
    let height = z0 - 0.4 * (z0 - zmin);
    let first_below = z.iter().position(|&x| x < height).unwrap();
    for predictive in [1, 0] {
        let s = new_session(COILC_METHOD_COILC, Some("puma560"));
        // SAFETY: live session.
        assert_eq!(
            unsafe { coilc_session_set_predictive(s, predictive) },
            COILC_OK
        );
        assert_eq!(set_ws(s, &tables(height)), COILC_OK, "{}", last());
        let (k, v) = run(s);
        let expect = if predictive == 1 {
            first_below - 1
        } else {
            first_below
        };
        assert_eq!(k, expect, "predictive {predictive}");
        assert_eq!((v.reason, v.joint), (COILC_REASON_WORKSPACE, 2));
        // SAFETY: static string.
        let name = unsafe { CStr::from_ptr(coilc_reason_name(v.reason)) };
        assert_eq!(name.to_str().unwrap(), "workspace");
        // SAFETY: live session; writable info.
        unsafe {
            assert_eq!(coilc_session_update(s), COILC_OK, "{}", last());
            let mut info = CoilcTrialInfo::default();
            assert_eq!(coilc_session_trial_info(s, 0, &mut info), COILC_OK);
            assert_eq!((info.reason, info.joint), (COILC_REASON_WORKSPACE, 2));
            assert!((info.stop_time_s - k as f64 * H).abs() < 1e-12);
        }
        common::free(s);
    }
}

/// The saved state's key covers the constraints: refused under another
/// table height (COILC_ERR_INCOMPATIBLE naming the workspace), loaded
/// under the same.
#[test]
fn a_state_saved_under_one_table_is_refused_under_another() {
    let dir = std::env::temp_dir().join(format!("coilc-capi-ws-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = CString::new(dir.join("state.json").to_str().unwrap()).unwrap();
    let a = new_session(COILC_METHOD_COILC, Some("puma560"));
    assert_eq!(set_ws(a, &tables(-0.5)), COILC_OK, "{}", last());
    // SAFETY: live sessions; NUL-terminated path.
    unsafe {
        assert_eq!(coilc_session_save(a, file.as_ptr()), COILC_OK, "{}", last());
        let same = new_session(COILC_METHOD_COILC, Some("puma560"));
        assert_eq!(set_ws(same, &tables(-0.5)), COILC_OK);
        assert_eq!(
            coilc_session_load(same, file.as_ptr()),
            COILC_OK,
            "{}",
            last()
        );
        let other = new_session(COILC_METHOD_COILC, Some("puma560"));
        assert_eq!(set_ws(other, &tables(-0.4)), COILC_OK);
        assert_eq!(
            coilc_session_load(other, file.as_ptr()),
            COILC_ERR_INCOMPATIBLE
        );
        assert!(last().contains("workspace constraints"), "{}", last());
        for s in [a, same, other] {
            common::free(s);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every refusal names the problem and changes nothing: the session still
/// stops on the constraints it had.
#[test]
fn refusals_name_the_problem_and_change_nothing() {
    let s = new_session(COILC_METHOD_COILC, Some("puma560"));
    let bad_frame = CString::new(
        tables(0.0)
            .to_str()
            .unwrap()
            .replace("\"tip\"", "\"tool9\""),
    )
    .unwrap();
    assert_eq!(set_ws(s, &bad_frame), COILC_ERR_INVALID);
    let m = last();
    assert!(m.starts_with("coilc_session_set_workspace"), "{m}");
    assert!(m.contains("'tool9'") && m.contains("table"), "{m}");
    let syntax = CString::new("[[workspace]\nname = ").unwrap();
    assert_eq!(set_ws(s, &syntax), COILC_ERR_INVALID);
    assert!(last().contains("line"), "{}", last());
    let unknown = CString::new(tables(0.0).to_str().unwrap().replace("point_m", "offset")).unwrap();
    assert_eq!(set_ws(s, &unknown), COILC_ERR_INVALID);
    assert!(last().contains("offset"), "{}", last());
    assert_eq!(set_ws(s, c""), COILC_ERR_INVALID);
    assert!(last().contains("no [[workspace]] table"), "{}", last());
    // SAFETY: NULL text is refused before it is read.
    assert_eq!(
        unsafe { coilc_session_set_workspace(s, ptr::null()) },
        COILC_ERR_NULL
    );
    // SAFETY: NULL session is refused.
    assert_eq!(
        unsafe { coilc_session_set_workspace(ptr::null_mut(), tables(0.0).as_ptr()) },
        COILC_ERR_NULL
    );

    // During a trial.
    let (q, _, _) = path();
    let z = tip_heights(&q);
    let height = z[0] - 0.4 * (z[0] - z.iter().copied().fold(f64::INFINITY, f64::min));
    assert_eq!(set_ws(s, &tables(height)), COILC_OK, "{}", last());
    // SAFETY: live session.
    assert_eq!(unsafe { coilc_session_begin_trial(s) }, COILC_OK);
    assert_eq!(set_ws(s, &tables(-5.0)), COILC_ERR_STATE);
    assert!(last().contains("trial"), "{}", last());
    // SAFETY: live session.
    assert_eq!(unsafe { coilc_session_abort_trial(s) }, COILC_OK);
    // The refused calls left the table in place.
    let (k, v) = run(s);
    assert_eq!((v.reason, v.joint), (COILC_REASON_WORKSPACE, 2));
    assert!(k < N);
    common::free(s);

    // No model: constant weighting.
    let s = new_session(COILC_METHOD_COILC, None);
    assert_eq!(set_ws(s, &tables(0.0)), COILC_ERR_STATE);
    let m = last();
    assert!(
        m.contains("no arm model") && m.contains("coilc_session_set_law"),
        "{m}"
    );
    common::free(s);

    // BEA stops on no constraint.
    let s = new_session(COILC_METHOD_BEA, Some("puma560"));
    assert_eq!(set_ws(s, &tables(0.0)), COILC_ERR_INVALID);
    let m = last();
    assert!(m.contains("bea") && m.contains("coilc"), "{m}");
    common::free(s);
}

/// The C compiler (`$COILC_CC`, `$CC`, else `cc`), or `None` after saying
/// why when there is none and `COILC_REQUIRE_CC` is not `1`.
fn compiler() -> Option<String> {
    let cc = std::env::var("COILC_CC")
        .or_else(|_| std::env::var("CC"))
        .unwrap_or_else(|_| "cc".into());
    let found = std::process::Command::new(&cc)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if found {
        return Some(cc);
    }
    assert!(
        std::env::var("COILC_REQUIRE_CC").map_or(true, |v| v != "1"),
        "COILC_REQUIRE_CC=1 but no C compiler `{cc}` was found"
    );
    eprintln!(
        "SKIPPED the C program test: no C compiler `{cc}` (COILC_REQUIRE_CC=1 fails instead)"
    );
    None
}

/// `libcoilc_capi.a` cargo built for this test run.
fn static_library() -> std::path::PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    [
        deps.join("libcoilc_capi.a"),
        deps.parent().unwrap().join("libcoilc_capi.a"),
    ]
    .into_iter()
    .find(|p| p.is_file())
    .expect("libcoilc_capi.a next to the test binary")
}

/// `tests/c/workspace_stop.c`, compiled with the system C compiler against
/// the static library: it stops with reason `workspace` and index 2 at the
/// sample before the tip first goes below the table (predictive stop, on
/// the library's forward kinematics), and a frame the model does not have
/// is refused with a message naming it.
#[test]
fn a_c_program_stops_on_the_table_and_hears_about_a_bad_frame() {
    let Some(cc) = compiler() else { return };
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("coilc-capi-wsc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("workspace_stop");
    let out = std::process::Command::new(&cc)
        .args(["-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("include"))
        .arg(root.join("tests/c/workspace_stop.c"))
        .arg(static_library())
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "compiling workspace_stop.c failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (q, _, _) = path();
    let z = tip_heights(&q);
    let height = z[0] - 0.4 * (z[0] - z.iter().copied().fold(f64::INFINITY, f64::min));
    let height = format!("{height:.6}");
    let run = std::process::Command::new(&exe)
        .arg(&height)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(run.status.success(), "{text}");
    let h: f64 = height.parse().unwrap();
    let first_below = z.iter().position(|&x| x < h).unwrap();
    assert!(
        text.contains(&format!("stop {} workspace 2\n", first_below - 1)),
        "{text}"
    );
    let bad = text.lines().find(|l| l.starts_with("badframe")).unwrap();
    assert!(
        bad.starts_with(&format!(
            "badframe {COILC_ERR_INVALID} coilc_session_set_workspace"
        )),
        "{bad}"
    );
    assert!(bad.contains("'tap'"), "{bad}");
    std::fs::remove_dir_all(&dir).unwrap();
}
