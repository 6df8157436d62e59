//! Random garbage through every C entry point, called from Rust: NULL
//! pointers, wrong lengths, NaN and ±∞, huge counts, out-of-range codes,
//! bad paths and files, calls in any order, double frees. Every call must
//! return a status code (never `COILC_ERR_PANIC`: a caught panic is a bug),
//! set a message that names the function whenever it fails, and leave the
//! session usable; NULL sessions are always `COILC_ERR_NULL`. A hang or an
//! abort fails the test run.
//!
//! Array arguments always point to at least as many values as a call could
//! accept (the session's own joint count): what is random is the claimed
//! length and the values, as in a C caller's mistakes that the library can
//! detect. Dangling handles in the per-sample calls cannot be detected
//! (the header says so) and are not sent.

#![allow(unsafe_code)]

mod common;

use std::ffi::CString;
use std::os::raw::{c_char, c_int};
use std::path::PathBuf;
use std::ptr;
use std::sync::atomic::{AtomicUsize, Ordering};

use coilc_capi::ffi::*;
use coilc_capi::session::*;
use coilc_capi::status::*;
use common::last;
use proptest::prelude::*;

/// Values of an array argument.
#[derive(Debug, Clone, Copy)]
enum Vals {
    Good,
    Null,
    Nan,
    Inf,
    Huge,
    Reversed,
}

/// The claimed length of an array argument.
#[derive(Debug, Clone, Copy)]
enum Claim {
    Right,
    Off(i8),
    Zero,
    Huge,
}

#[derive(Debug, Clone, Copy)]
enum Sample {
    Next,
    At(usize),
    Huge,
}

#[derive(Debug, Clone, Copy)]
enum PathKind {
    Good,
    Dir,
    MissingDir,
    Empty,
    Null,
    Garbage,
    NotUtf8,
}

#[derive(Debug, Clone, Copy)]
enum ModelKind {
    Null,
    Planar,
    Puma,
    Unknown,
    NotUtf8,
}

#[derive(Debug, Clone)]
enum Op {
    New {
        dof: usize,
        n: usize,
        h: f64,
        len: Claim,
        vals: [Vals; 3],
    },
    SetMonitor {
        method: c_int,
        vals: [Vals; 4],
        dof: Claim,
        eps: f64,
    },
    SetBraking {
        vals: [Vals; 5],
        dof: Claim,
        margin: f64,
    },
    SetLaw {
        signal: c_int,
        gp: Vals,
        gd: Vals,
        dof: Claim,
        lead: usize,
        gamma: f64,
        model: ModelKind,
        limit: Vals,
    },
    Begin,
    Check {
        k: Sample,
        q: Vals,
        qd: Vals,
        dof: Claim,
        out_null: bool,
    },
    Push {
        k: Sample,
        vals: [Vals; 4],
        dof: Claim,
    },
    InputAt {
        k: Sample,
        out_null: bool,
        dof: Claim,
    },
    GetInput {
        len: Claim,
        out_null: bool,
    },
    Update,
    Abort,
    Trial {
        out_null: bool,
    },
    TrialInfo {
        trial: usize,
        out_null: bool,
    },
    Save(PathKind),
    Load(PathKind),
    Free,
    RunTrial {
        scale: f64,
        nan_at: Option<usize>,
    },
    NullSession,
}

fn vals() -> impl Strategy<Value = Vals> {
    prop_oneof![
        6 => Just(Vals::Good),
        1 => Just(Vals::Null),
        1 => Just(Vals::Nan),
        1 => Just(Vals::Inf),
        1 => Just(Vals::Huge),
        1 => Just(Vals::Reversed),
    ]
}

fn claim() -> impl Strategy<Value = Claim> {
    prop_oneof![
        6 => Just(Claim::Right),
        1 => (-3i8..4).prop_map(Claim::Off),
        1 => Just(Claim::Zero),
        1 => Just(Claim::Huge),
    ]
}

fn sample() -> impl Strategy<Value = Sample> {
    prop_oneof![6 => Just(Sample::Next), 2 => (0usize..80).prop_map(Sample::At), 1 => Just(Sample::Huge)]
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -2.0f64..2.0,
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1e-300),
        1 => Just(1e300),
        1 => Just(f64::MIN_POSITIVE / 4.0),
    ]
}

fn path_kind() -> impl Strategy<Value = PathKind> {
    prop_oneof![
        4 => Just(PathKind::Good),
        1 => Just(PathKind::Dir),
        1 => Just(PathKind::MissingDir),
        1 => Just(PathKind::Empty),
        1 => Just(PathKind::Null),
        1 => Just(PathKind::Garbage),
        1 => Just(PathKind::NotUtf8),
    ]
}

fn op() -> impl Strategy<Value = Op> {
    // Counts are small (so an accepted one fits the buffers) or beyond
    // any limit (2^33 and up: refused before anything is read).
    let count = prop_oneof![8 => 0usize..9, 1 => (33u32..63).prop_map(|b| 1usize << b), 1 => Just(usize::MAX)];
    let intervals = prop_oneof![8 => 0usize..60, 1 => (33u32..63).prop_map(|b| 1usize << b), 1 => Just(usize::MAX)];
    let step = prop_oneof![6 => Just(0.01), 1 => float()];
    prop_oneof![
        2 => (count, intervals, step, claim(), [vals(), vals(), vals()])
            .prop_map(|(dof, n, h, len, vals)| Op::New { dof, n, h, len, vals }),
        2 => (prop_oneof![4 => 0 as c_int..3, 1 => any::<c_int>()], [vals(), vals(), vals(), vals()], claim(), float())
            .prop_map(|(method, vals, dof, eps)| Op::SetMonitor { method, vals, dof, eps }),
        1 => ([vals(), vals(), vals(), vals(), vals()], claim(), prop_oneof![3 => Just(0.01), 1 => float()])
            .prop_map(|(vals, dof, margin)| Op::SetBraking { vals, dof, margin }),
        2 => (
            prop_oneof![4 => 0 as c_int..2, 1 => any::<c_int>()],
            vals(), vals(), claim(),
            prop_oneof![4 => 0usize..3, 1 => any::<usize>()],
            prop_oneof![3 => Just(0.0), 1 => float()],
            prop_oneof![3 => Just(ModelKind::Null), 1 => Just(ModelKind::Planar), 1 => Just(ModelKind::Puma), 1 => Just(ModelKind::Unknown), 1 => Just(ModelKind::NotUtf8)],
            prop_oneof![3 => Just(Vals::Null), 1 => vals()],
        )
            .prop_map(|(signal, gp, gd, dof, lead, gamma, model, limit)| Op::SetLaw { signal, gp, gd, dof, lead, gamma, model, limit }),
        2 => Just(Op::Begin),
        3 => (sample(), vals(), vals(), claim(), prop::bool::weighted(0.1))
            .prop_map(|(k, q, qd, dof, out_null)| Op::Check { k, q, qd, dof, out_null }),
        3 => (sample(), [vals(), vals(), vals(), vals()], claim()).prop_map(|(k, vals, dof)| Op::Push { k, vals, dof }),
        1 => (sample(), prop::bool::weighted(0.1), claim()).prop_map(|(k, out_null, dof)| Op::InputAt { k, out_null, dof }),
        1 => (claim(), prop::bool::weighted(0.1)).prop_map(|(len, out_null)| Op::GetInput { len, out_null }),
        2 => Just(Op::Update),
        1 => Just(Op::Abort),
        1 => prop::bool::weighted(0.2).prop_map(|out_null| Op::Trial { out_null }),
        1 => (prop_oneof![0usize..4, Just(usize::MAX)], prop::bool::weighted(0.2)).prop_map(|(trial, out_null)| Op::TrialInfo { trial, out_null }),
        1 => path_kind().prop_map(Op::Save),
        1 => path_kind().prop_map(Op::Load),
        1 => Just(Op::Free),
        3 => (prop_oneof![4 => 0.0f64..1.5, 1 => float()], prop::option::weighted(0.2, 0usize..60))
            .prop_map(|(scale, nan_at)| Op::RunTrial { scale, nan_at }),
        1 => Just(Op::NullSession),
    ]
}

/// Room in every array buffer: more than any count a call can accept.
const ROOM: usize = 512;

struct Case {
    s: *mut coilc_session,
    dof: usize,
    n: usize,
    next: usize,
    dir: PathBuf,
    bufs: Vec<Vec<f64>>,
}

/// The status invariant: a known code, never a caught panic, and a
/// message naming the function when it failed.
fn ok_status(name: &str, rc: c_int) -> Result<(), TestCaseError> {
    if let Some(c) = usize::try_from(-rc).ok().and_then(|i| SEEN.get(i)) {
        c.fetch_add(1, Ordering::Relaxed);
    }
    if rc == COILC_OK && name == "coilc_session_update" {
        LEARNED.fetch_add(1, Ordering::Relaxed);
    }
    if rc == COILC_OK && name == "coilc_session_load" {
        LOADED.fetch_add(1, Ordering::Relaxed);
    }
    prop_assert!(
        (COILC_ERR_INCOMPATIBLE..=COILC_OK).contains(&rc),
        "{name}: status {rc}: {}",
        last()
    );
    if rc != COILC_OK {
        let m = last();
        prop_assert!(m.starts_with(&format!("{name}: ")), "{name}: message {m:?}");
    }
    Ok(())
}

impl Case {
    fn claim(&self, c: Claim, right: usize) -> usize {
        match c {
            Claim::Right => right,
            Claim::Off(d) => right.saturating_add_signed(d as isize),
            Claim::Zero => 0,
            Claim::Huge => usize::MAX / 8,
        }
    }

    /// A buffer with `ROOM` values of kind `v` (`Reversed`: descending, so a
    /// min/max pair built from two of them is crossed).
    fn array(&mut self, v: Vals, base: f64) -> *const f64 {
        let fill = match v {
            Vals::Good => base,
            Vals::Nan => f64::NAN,
            Vals::Inf => f64::INFINITY,
            Vals::Huge => 1e308,
            Vals::Reversed => -base,
            Vals::Null => return ptr::null(),
        };
        self.bufs.push(vec![fill; ROOM]);
        self.bufs.last().unwrap().as_ptr()
    }

    fn sample(&self, k: Sample) -> usize {
        match k {
            Sample::Next => self.next,
            Sample::At(k) => k,
            Sample::Huge => usize::MAX,
        }
    }

    fn path(&self, p: PathKind) -> Option<CString> {
        Some(match p {
            PathKind::Good => CString::new(self.dir.join("state.json").to_str().unwrap()).unwrap(),
            PathKind::Dir => CString::new(self.dir.to_str().unwrap()).unwrap(),
            PathKind::MissingDir => {
                CString::new(self.dir.join("nope/state.json").to_str().unwrap()).unwrap()
            }
            PathKind::Empty => CString::new("").unwrap(),
            PathKind::Null => return None,
            PathKind::Garbage => {
                let p = self.dir.join("garbage.json");
                std::fs::write(
                    &p,
                    b"{\"format\": \"coilc-learning-state\", \"version\": 1, \"u\": [1e999, \x01",
                )
                .unwrap();
                CString::new(p.to_str().unwrap()).unwrap()
            }
            PathKind::NotUtf8 => CString::new(vec![b'/', 0xff, 0xfe]).unwrap(),
        })
    }

    fn run(&mut self, op: &Op) -> Result<(), TestCaseError> {
        self.bufs.clear();
        let s = self.s;
        let dof = self.dof;
        // SAFETY (every call below): `s` is NULL or the live session of this
        // case; every array has ROOM ≥ any accepted length; strings are
        // NUL-terminated; out-pointers are valid or NULL.
        unsafe {
            match op {
                Op::New {
                    dof: d,
                    n,
                    h,
                    len,
                    vals,
                } => {
                    let right = n
                        .checked_add(1)
                        .and_then(|x| x.checked_mul(*d))
                        .unwrap_or(usize::MAX);
                    let len = self.claim(*len, right);
                    let bufs: Vec<Vec<f64>> = vals
                        .iter()
                        .map(|v| match v {
                            Vals::Null => Vec::new(),
                            Vals::Good | Vals::Reversed => vec![0.1; ROOM.max(len.min(4096))],
                            Vals::Nan => vec![f64::NAN; ROOM.max(len.min(4096))],
                            Vals::Inf => vec![f64::NEG_INFINITY; ROOM.max(len.min(4096))],
                            Vals::Huge => vec![1e308; ROOM.max(len.min(4096))],
                        })
                        .collect();
                    let p = |i: usize| {
                        if matches!(vals[i], Vals::Null) {
                            ptr::null()
                        } else {
                            bufs[i].as_ptr()
                        }
                    };
                    let mut out = std::ptr::dangling_mut::<coilc_session>(); // garbage: must be overwritten
                    let rc = coilc_session_new(*d, *n, *h, p(0), p(1), p(2), len, &mut out);
                    ok_status("coilc_session_new", rc)?;
                    if rc == COILC_OK {
                        prop_assert!(!out.is_null());
                        prop_assert!(len <= 4096, "accepted a length the buffers do not have");
                        let mut old = self.s;
                        prop_assert_eq!(coilc_session_free(&mut old), COILC_OK);
                        self.s = out;
                        self.dof = *d;
                        self.n = *n;
                        self.next = 0;
                    } else {
                        prop_assert!(out.is_null(), "failure leaves *out NULL");
                    }
                }
                Op::SetMonitor {
                    method,
                    vals,
                    dof: c,
                    eps,
                } => {
                    let a = [
                        self.array(vals[0], -0.6),
                        self.array(vals[1], 0.6),
                        self.array(vals[2], -5.0),
                        self.array(vals[3], 5.0),
                    ];
                    let rc = coilc_session_set_monitor(
                        s,
                        *method,
                        a[0],
                        a[1],
                        a[2],
                        a[3],
                        self.claim(*c, dof),
                        *eps,
                    );
                    ok_status("coilc_session_set_monitor", rc)?;
                }
                Op::SetBraking {
                    vals,
                    dof: c,
                    margin,
                } => {
                    let a = [
                        self.array(vals[0], -0.6),
                        self.array(vals[1], 0.6),
                        self.array(vals[2], -5.0),
                        self.array(vals[3], 5.0),
                        self.array(vals[4], 3.0),
                    ];
                    let rc = coilc_session_set_braking(
                        s,
                        a[0],
                        a[1],
                        a[2],
                        a[3],
                        a[4],
                        self.claim(*c, dof),
                        *margin,
                    );
                    ok_status("coilc_session_set_braking", rc)?;
                }
                Op::SetLaw {
                    signal,
                    gp,
                    gd,
                    dof: c,
                    lead,
                    gamma,
                    model,
                    limit,
                } => {
                    let (gp, gd, lim) = (
                        self.array(*gp, 0.4),
                        self.array(*gd, 2.0),
                        self.array(*limit, 50.0),
                    );
                    let name: Option<CString> = match model {
                        ModelKind::Null => None,
                        ModelKind::Planar => Some(CString::new("planar2r").unwrap()),
                        ModelKind::Puma => Some(CString::new("puma560").unwrap()),
                        ModelKind::Unknown => Some(CString::new("kuka-lbr").unwrap()),
                        ModelKind::NotUtf8 => Some(CString::new(vec![0xc3u8, 0x28]).unwrap()),
                    };
                    let m: *const c_char = name.as_ref().map_or(ptr::null(), |c| c.as_ptr());
                    let rc = coilc_session_set_law(
                        s,
                        *signal,
                        gp,
                        gd,
                        self.claim(*c, dof),
                        *lead,
                        *gamma,
                        m,
                        lim,
                    );
                    ok_status("coilc_session_set_law", rc)?;
                }
                Op::Begin => {
                    let rc = coilc_session_begin_trial(s);
                    ok_status("coilc_session_begin_trial", rc)?;
                    if rc == COILC_OK {
                        self.next = 0;
                    }
                }
                Op::Check {
                    k,
                    q,
                    qd,
                    dof: c,
                    out_null,
                } => {
                    let (q, qd) = (self.array(*q, 0.1), self.array(*qd, 0.2));
                    let mut v = CoilcVerdict {
                        stop: 7,
                        reason: 7,
                        joint: 7,
                    };
                    let out = if *out_null {
                        ptr::null_mut()
                    } else {
                        &mut v as *mut _
                    };
                    let rc =
                        coilc_session_check(s, self.sample(*k), q, qd, self.claim(*c, dof), out);
                    ok_status("coilc_session_check", rc)?;
                    if rc != COILC_OK && !out_null {
                        prop_assert_eq!(v.stop, 1, "a failed check says stop");
                    }
                    if rc == COILC_OK {
                        prop_assert!(v.stop == 0 || v.stop == 1);
                    }
                }
                Op::Push { k, vals, dof: c } => {
                    let a = [
                        self.array(vals[0], 0.1),
                        self.array(vals[1], 0.2),
                        self.array(vals[2], 0.0),
                        self.array(vals[3], 1.0),
                    ];
                    let rc = coilc_session_push(
                        s,
                        self.sample(*k),
                        a[0],
                        a[1],
                        a[2],
                        a[3],
                        self.claim(*c, dof),
                    );
                    ok_status("coilc_session_push", rc)?;
                    if rc == COILC_OK {
                        self.next += 1;
                    }
                }
                Op::InputAt {
                    k,
                    out_null,
                    dof: c,
                } => {
                    let mut u = vec![0.0; ROOM];
                    let out = if *out_null {
                        ptr::null_mut()
                    } else {
                        u.as_mut_ptr()
                    };
                    let rc = coilc_session_input_at(s, self.sample(*k), out, self.claim(*c, dof));
                    ok_status("coilc_session_input_at", rc)?;
                    if rc == COILC_OK {
                        prop_assert!(
                            u[..dof].iter().all(|x| x.is_finite()),
                            "learned input is finite"
                        );
                    }
                }
                Op::GetInput { len, out_null } => {
                    let right = self.n * dof;
                    let len = self.claim(*len, right);
                    let mut u = vec![0.0; ROOM.max(len.min(4096))];
                    let out = if *out_null {
                        ptr::null_mut()
                    } else {
                        u.as_mut_ptr()
                    };
                    let rc = coilc_session_get_input(s, out, len);
                    ok_status("coilc_session_get_input", rc)?;
                }
                Op::Update => ok_status("coilc_session_update", coilc_session_update(s))?,
                Op::Abort => ok_status("coilc_session_abort_trial", coilc_session_abort_trial(s))?,
                Op::Trial { out_null } => {
                    let mut t = 0usize;
                    let out = if *out_null {
                        ptr::null_mut()
                    } else {
                        &mut t as *mut _
                    };
                    ok_status("coilc_session_trial", coilc_session_trial(s, out))?;
                }
                Op::TrialInfo { trial, out_null } => {
                    let mut t = CoilcTrialInfo::default();
                    let out = if *out_null {
                        ptr::null_mut()
                    } else {
                        &mut t as *mut _
                    };
                    let rc = coilc_session_trial_info(s, *trial, out);
                    ok_status("coilc_session_trial_info", rc)?;
                    if rc == COILC_OK {
                        prop_assert!(t.stop_time_s.is_finite() && t.max_error_rad.is_finite());
                    }
                }
                Op::Save(p) => {
                    let c = self.path(*p);
                    ok_status(
                        "coilc_session_save",
                        coilc_session_save(s, c.as_ref().map_or(ptr::null(), |c| c.as_ptr())),
                    )?;
                }
                Op::Load(p) => {
                    let c = self.path(*p);
                    ok_status(
                        "coilc_session_load",
                        coilc_session_load(s, c.as_ref().map_or(ptr::null(), |c| c.as_ptr())),
                    )?;
                }
                Op::Free => {
                    let copy = self.s;
                    prop_assert_eq!(coilc_session_free(&mut self.s), COILC_OK);
                    prop_assert!(self.s.is_null());
                    if !copy.is_null() {
                        // The freed handle through a stale copy: refused.
                        let mut stale = copy;
                        prop_assert_eq!(coilc_session_free(&mut stale), COILC_ERR_INVALID);
                        prop_assert_eq!(stale, copy, "a refused free leaves the pointer");
                        prop_assert_eq!(coilc_session_update(copy), COILC_ERR_INVALID);
                        prop_assert_eq!(coilc_session_begin_trial(copy), COILC_ERR_INVALID);
                    }
                    prop_assert_eq!(
                        coilc_session_free(&mut self.s),
                        COILC_OK,
                        "freeing NULL is a no-op"
                    );
                    prop_assert_eq!(coilc_session_free(ptr::null_mut()), COILC_OK);
                }
                Op::RunTrial { scale, nan_at } => {
                    if s.is_null() {
                        return Ok(());
                    }
                    let rc = coilc_session_begin_trial(s);
                    ok_status("coilc_session_begin_trial", rc)?;
                    if rc != COILC_OK {
                        return Ok(());
                    }
                    self.next = 0;
                    let (mut q, mut u, tau) = (vec![0.0; dof], vec![0.0; dof], vec![1.0; dof]);
                    for k in 0..=self.n {
                        for (j, x) in q.iter_mut().enumerate() {
                            *x = 0.5 * ((k as f64) * 0.01 * 2.0 + j as f64).sin() * scale;
                        }
                        if Some(k) == *nan_at {
                            q[0] = f64::NAN;
                        }
                        let mut v = CoilcVerdict::default();
                        let rc = coilc_session_check(s, k, q.as_ptr(), q.as_ptr(), dof, &mut v);
                        ok_status("coilc_session_check", rc)?;
                        if rc != COILC_OK || v.stop == 1 {
                            break;
                        }
                        ok_status(
                            "coilc_session_input_at",
                            coilc_session_input_at(s, k, u.as_mut_ptr(), dof),
                        )?;
                        let rc = coilc_session_push(
                            s,
                            k,
                            q.as_ptr(),
                            q.as_ptr(),
                            ptr::null(),
                            tau.as_ptr(),
                            dof,
                        );
                        ok_status("coilc_session_push", rc)?;
                        if rc != COILC_OK {
                            break;
                        }
                        self.next += 1;
                    }
                    let rc = coilc_session_update(s);
                    ok_status("coilc_session_update", rc)?;
                    if rc != COILC_OK {
                        ok_status("coilc_session_abort_trial", coilc_session_abort_trial(s))?;
                    }
                }
                Op::NullSession => {
                    let n = ptr::null_mut();
                    let x = [0.0; 8];
                    let mut u = [0.0; 8];
                    let mut v = CoilcVerdict::default();
                    let mut t = 0usize;
                    let mut info = CoilcTrialInfo::default();
                    let p = c"x.json".as_ptr();
                    macro_rules! null {
                        ($name:literal, $call:expr) => {{
                            let rc = $call;
                            prop_assert_eq!(rc, COILC_ERR_NULL, "{} with a NULL session", $name);
                            ok_status($name, rc)?;
                        }};
                    }
                    null!(
                        "coilc_session_set_monitor",
                        coilc_session_set_monitor(
                            n,
                            2,
                            x.as_ptr(),
                            x.as_ptr(),
                            ptr::null(),
                            ptr::null(),
                            1,
                            0.1
                        )
                    );
                    null!(
                        "coilc_session_set_law",
                        coilc_session_set_law(
                            n,
                            0,
                            ptr::null(),
                            x.as_ptr(),
                            1,
                            1,
                            0.0,
                            ptr::null(),
                            ptr::null()
                        )
                    );
                    null!(
                        "coilc_session_set_braking",
                        coilc_session_set_braking(
                            n,
                            x.as_ptr(),
                            x.as_ptr(),
                            ptr::null(),
                            ptr::null(),
                            x.as_ptr(),
                            1,
                            0.0
                        )
                    );
                    null!("coilc_session_save", coilc_session_save(n, p));
                    null!("coilc_session_load", coilc_session_load(n, p));
                    null!("coilc_session_trial", coilc_session_trial(n, &mut t));
                    null!("coilc_session_begin_trial", coilc_session_begin_trial(n));
                    null!(
                        "coilc_session_check",
                        coilc_session_check(n, 0, x.as_ptr(), x.as_ptr(), 1, &mut v)
                    );
                    null!(
                        "coilc_session_push",
                        coilc_session_push(n, 0, x.as_ptr(), x.as_ptr(), x.as_ptr(), x.as_ptr(), 1)
                    );
                    null!(
                        "coilc_session_input_at",
                        coilc_session_input_at(n, 0, u.as_mut_ptr(), 1)
                    );
                    null!(
                        "coilc_session_get_input",
                        coilc_session_get_input(n, u.as_mut_ptr(), 1)
                    );
                    null!("coilc_session_update", coilc_session_update(n));
                    null!("coilc_session_abort_trial", coilc_session_abort_trial(n));
                    null!(
                        "coilc_session_trial_info",
                        coilc_session_trial_info(n, 0, &mut info)
                    );
                    prop_assert_eq!(
                        coilc_session_new(
                            1,
                            1,
                            0.1,
                            x.as_ptr(),
                            x.as_ptr(),
                            x.as_ptr(),
                            2,
                            ptr::null_mut()
                        ),
                        COILC_ERR_NULL
                    );
                }
            }
        }
        Ok(())
    }
}

static CASES: AtomicUsize = AtomicUsize::new(0);

/// A case starts from a working session (2 joints, 40 intervals), so the
/// garbage reaches the deep states too.
fn start() -> Case {
    let case = CASES.fetch_add(1, Ordering::Relaxed);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("garbage/{case}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Case {
        s: common::new_session(2, 40, 0.01),
        dof: 2,
        n: 40,
        next: 0,
        dir,
        bufs: Vec::new(),
    }
}

/// How often each status came back, over all cases: the garbage must reach
/// the deep states (learning, saving, loading) and the error paths.
static SEEN: [AtomicUsize; 9] = [const { AtomicUsize::new(0) }; 9];
static LEARNED: AtomicUsize = AtomicUsize::new(0);
static LOADED: AtomicUsize = AtomicUsize::new(0);

#[test]
fn garbage_gets_a_status_code() {
    // A fixed seed: the coverage asserts below (every status seen, some
    // update and load succeeding) are about these 300 cases, so an
    // unlucky unseeded draw cannot fail them at random.
    let config = ProptestConfig {
        cases: 300,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(2026),
        ..ProptestConfig::default()
    };
    let mut runner = proptest::test_runner::TestRunner::new(config);
    let result = runner.run(&prop::collection::vec(op(), 1..40), |ops| {
        let mut case = start();
        let result = ops.iter().try_for_each(|op| case.run(op));
        // SAFETY: the case's session is live or NULL.
        unsafe { coilc_session_free(&mut case.s) };
        let _ = std::fs::remove_dir_all(&case.dir);
        result
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let seen: Vec<usize> = SEEN.iter().map(|c| c.load(Ordering::Relaxed)).collect();
    // Every status but the panic one occurred.
    for (i, n) in seen.iter().enumerate().take(8) {
        assert!(*n > 0, "status {} never returned: {seen:?}", -(i as i32));
    }
    assert_eq!(seen[8], 0, "a caught panic");
    assert!(LEARNED.load(Ordering::Relaxed) > 0 && LOADED.load(Ordering::Relaxed) > 0);
}

#[test]
fn strings_from_the_library_are_valid() {
    use std::ffi::CStr;
    // SAFETY: the library returns static NUL-terminated strings.
    unsafe {
        assert_eq!(
            CStr::from_ptr(coilc_version()).to_str().unwrap(),
            env!("CARGO_PKG_VERSION")
        );
        assert_eq!(
            CStr::from_ptr(coilc_reason_name(COILC_REASON_POSITION_MAX))
                .to_str()
                .unwrap(),
            "position_max"
        );
        assert_eq!(
            CStr::from_ptr(coilc_reason_name(COILC_REASON_WORKSPACE))
                .to_str()
                .unwrap(),
            "workspace"
        );
        for code in [c_int::MIN, -1, COILC_REASON_WORKSPACE + 1, c_int::MAX] {
            assert_eq!(
                CStr::from_ptr(coilc_reason_name(code)).to_str().unwrap(),
                "unknown"
            );
        }
    }
    // Another thread has its own (empty) message.
    let s = std::ptr::null_mut();
    // SAFETY: NULL session.
    assert_eq!(unsafe { coilc_session_update(s) }, COILC_ERR_NULL);
    let other = std::thread::spawn(last).join().unwrap();
    assert_eq!(other, "");
    assert_eq!(last(), "coilc_session_update: the session is NULL");
}
