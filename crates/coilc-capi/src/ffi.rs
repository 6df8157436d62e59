//! The `extern "C"` entry points (declared in `include/coilc.h`).
//!
//! Every function: runs its body under `catch_unwind` (a panic becomes
//! `COILC_ERR_PANIC`, never an unwind into C), checks every pointer for
//! NULL and alignment and every length against the session before it makes
//! a slice, and returns a status code with the message in
//! [`crate::status`]'s thread-local buffer, prefixed with its name.

use std::ffi::CStr;
use std::os::raw::{c_char, c_int};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use coilc::ilc::Verdict;

use crate::registry::{self, Held, Refusal};
use crate::session::{reason_code, Session, COILC_REASON_NONE};
use crate::status::{
    fail, last_message_ptr, prefix_last, Fail, COILC_ERR_INVALID, COILC_ERR_LENGTH, COILC_ERR_NULL,
    COILC_ERR_PANIC, COILC_ERR_STATE, COILC_OK,
};

/// The opaque handle C sees as `coilc_session *`: an encoded registry
/// entry ([`crate::registry`]), never dereferenced as a pointer.
#[allow(non_camel_case_types)]
#[repr(C)]
pub struct coilc_session {
    _opaque: [u8; 0],
}

/// The answer of [`coilc_session_check`] (`coilc_verdict` in C).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CoilcVerdict {
    /// 1: stop the trial now; 0: go on.
    pub stop: c_int,
    /// A `COILC_REASON_*` code (`COILC_REASON_NONE` when `stop` is 0).
    pub reason: c_int,
    /// The joint the stop belongs to, 1-based; 0 when none.
    pub joint: c_int,
}

/// One learned trial (`coilc_trial_info` in C).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CoilcTrialInfo {
    /// Trial index, 0-based.
    pub trial: usize,
    /// `S_l`, when the trial ended, s (`T` when it completed).
    pub stop_time_s: f64,
    /// A `COILC_REASON_*` code.
    pub reason: c_int,
    /// The joint of the stop, 1-based; 0 when none.
    pub joint: c_int,
    /// `sup_k ‖q_d[k] − q[k]‖₂` over the pushed samples, rad.
    pub max_error_rad: f64,
}

/// Runs `f` under `catch_unwind` and turns its result into a status code.
#[inline]
pub(crate) fn guard(name: &str, f: impl FnOnce() -> Result<(), Fail>) -> c_int {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => COILC_OK,
        Ok(Err(Fail(code))) => {
            prefix_last(name);
            code
        }
        Err(_) => {
            fail(
                COILC_ERR_PANIC,
                format_args!("{name}: internal error (panic caught); free this handle"),
            );
            COILC_ERR_PANIC
        }
    }
}

/// Holds the session of handle `s` for the call (see [`crate::registry`]):
/// NULL, a misaligned value, a freed (stale) or foreign handle and a
/// session another thread is using are refused. Allocation-free and
/// non-blocking (one compare-and-swap).
#[inline]
pub(crate) fn session(s: *mut coilc_session) -> Result<Held, Fail> {
    if s.is_null() {
        return Err(fail(COILC_ERR_NULL, format_args!("the session is NULL")));
    }
    registry::hold(s as usize).map_err(refusal)
}

#[inline]
fn refusal(r: Refusal) -> Fail {
    match r {
        Refusal::Misaligned => fail(
            COILC_ERR_INVALID,
            format_args!("the session pointer is not aligned: not a coilc_session"),
        ),
        Refusal::NotLive => fail(
            COILC_ERR_INVALID,
            format_args!("not a live coilc_session (freed already, or never created)"),
        ),
        Refusal::Busy => fail(
            COILC_ERR_STATE,
            format_args!(
                "the session is in use by another thread's call (a session is used by \
                 one thread at a time)"
            ),
        ),
    }
}

/// A slice of `len` doubles at `p` (NULL refused).
///
/// # Safety
/// A non-NULL `p` must point to `len` readable doubles.
#[inline]
unsafe fn slice<'a>(p: *const f64, len: usize, name: &str) -> Result<&'a [f64], Fail> {
    if p.is_null() {
        return Err(fail(COILC_ERR_NULL, format_args!("{name} is NULL")));
    }
    if !p.is_aligned() {
        return Err(fail(
            COILC_ERR_INVALID,
            format_args!("{name} is not aligned for double"),
        ));
    }
    // SAFETY: non-NULL, aligned, and the caller guarantees `len` values.
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// Like [`slice`], with NULL meaning "not given".
///
/// # Safety
/// As [`slice`].
#[inline]
unsafe fn opt_slice<'a>(p: *const f64, len: usize, name: &str) -> Result<Option<&'a [f64]>, Fail> {
    if p.is_null() {
        Ok(None)
    } else {
        // SAFETY: forwarded contract.
        unsafe { slice(p, len, name) }.map(Some)
    }
}

/// A mutable slice of `len` doubles at `p` (NULL refused).
///
/// # Safety
/// A non-NULL `p` must point to `len` writable doubles not aliased by
/// another argument.
#[inline]
unsafe fn slice_mut<'a>(p: *mut f64, len: usize, name: &str) -> Result<&'a mut [f64], Fail> {
    if p.is_null() {
        return Err(fail(COILC_ERR_NULL, format_args!("{name} is NULL")));
    }
    if !p.is_aligned() {
        return Err(fail(
            COILC_ERR_INVALID,
            format_args!("{name} is not aligned for double"),
        ));
    }
    // SAFETY: non-NULL, aligned, and the caller guarantees `len` writable
    // values.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, len) })
}

/// A path from a NUL-terminated UTF-8 string.
///
/// # Safety
/// A non-NULL `p` must point to a NUL-terminated string.
unsafe fn path<'a>(p: *const c_char, name: &str) -> Result<&'a Path, Fail> {
    if p.is_null() {
        return Err(fail(COILC_ERR_NULL, format_args!("{name} is NULL")));
    }
    // SAFETY: non-NULL, and the caller guarantees a NUL-terminated string.
    let c = unsafe { CStr::from_ptr(p) };
    match c.to_str() {
        Ok("") => Err(fail(COILC_ERR_INVALID, format_args!("{name} is empty"))),
        Ok(s) => Ok(Path::new(s)),
        Err(_) => Err(fail(
            COILC_ERR_INVALID,
            format_args!("{name} is not valid UTF-8"),
        )),
    }
}

/// Checks that a call's length argument is the session's joint count
/// before any slice is made from it.
#[inline]
fn same_dof(s: &Session, dof: usize) -> Result<(), Fail> {
    if dof != s.dof() {
        return Err(fail(
            COILC_ERR_LENGTH,
            format_args!("dof is {dof}, the session has {} joints", s.dof()),
        ));
    }
    Ok(())
}

/// The library version, a static NUL-terminated string. Thread-safe.
#[no_mangle]
pub extern "C" fn coilc_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr() as *const c_char
}

/// This thread's last error message (NUL-terminated, UTF-8; empty if no
/// call failed on this thread). Valid until the next failing call on this
/// thread; owned by the library (do not free).
#[no_mangle]
pub extern "C" fn coilc_last_error_message() -> *const c_char {
    catch_unwind(last_message_ptr).unwrap_or(c"".as_ptr())
}

/// The name of a `COILC_REASON_*` code (`"position_max"`, …; `"unknown"`
/// for other values), a static string. Thread-safe.
#[no_mangle]
pub extern "C" fn coilc_reason_name(reason: c_int) -> *const c_char {
    let s: &'static CStr = match reason {
        0 => c"none",
        1 => c"completed",
        2 => c"error_bound",
        3 => c"position_min",
        4 => c"position_max",
        5 => c"velocity_min",
        6 => c"velocity_max",
        7 => c"braking",
        8 => c"non_finite",
        9 => c"ended_by_driver",
        10 => c"workspace",
        _ => c"unknown",
    };
    s.as_ptr()
}

/// Creates a session for a desired trajectory; see `coilc.h`.
///
/// # Safety
/// `q_d`, `qd_d`, `qdd_d` must each point to `len` doubles; `out` to a
/// writable `coilc_session *`.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_new(
    dof: usize,
    intervals: usize,
    h: f64,
    q_d: *const f64,
    qd_d: *const f64,
    qdd_d: *const f64,
    len: usize,
    out: *mut *mut coilc_session,
) -> c_int {
    guard("coilc_session_new", || {
        if out.is_null() {
            return Err(fail(COILC_ERR_NULL, format_args!("out is NULL")));
        }
        if !out.is_aligned() {
            return Err(fail(COILC_ERR_INVALID, format_args!("out is not aligned")));
        }
        // SAFETY: `out` is non-NULL, aligned and writable (caller contract).
        unsafe { out.write(std::ptr::null_mut()) };
        let expected = Session::trajectory_len(dof, intervals)?;
        if len != expected {
            return Err(fail(
                COILC_ERR_LENGTH,
                format_args!("len is {len}, expected (intervals + 1)·dof = {expected}"),
            ));
        }
        // SAFETY: each pointer is checked and covers `len` values (contract).
        let (a, b, c) = unsafe {
            (
                slice(q_d, len, "q_d")?,
                slice(qd_d, len, "qd_d")?,
                slice(qdd_d, len, "qdd_d")?,
            )
        };
        let session = Box::new(Session::new(dof, intervals, h, a, b, c)?);
        let Some(handle) = registry::insert(session) else {
            return Err(fail(
                COILC_ERR_INVALID,
                format_args!(
                    "{} sessions are alive: free one first",
                    registry::MAX_SESSIONS
                ),
            ));
        };
        // SAFETY: as above.
        unsafe { out.write(handle as *mut coilc_session) };
        Ok(())
    })
}

/// Frees `*session` and sets it to NULL; see `coilc.h`.
///
/// # Safety
/// `session` is NULL or points to a readable, writable `coilc_session *`.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_free(session: *mut *mut coilc_session) -> c_int {
    guard("coilc_session_free", || {
        if session.is_null() {
            return Ok(());
        }
        if !session.is_aligned() {
            return Err(fail(
                COILC_ERR_INVALID,
                format_args!("the coilc_session ** is not aligned"),
            ));
        }
        // SAFETY: non-NULL, aligned, readable (contract).
        let s = unsafe { session.read() };
        if s.is_null() {
            return Ok(());
        }
        registry::remove(s as usize).map_err(|r| match r {
            Refusal::NotLive => fail(
                COILC_ERR_INVALID,
                format_args!("not a live coilc_session (double free?)"),
            ),
            other => refusal(other),
        })?;
        // SAFETY: as the read above.
        unsafe { session.write(std::ptr::null_mut()) };
        Ok(())
    })
}

/// Sets the stop rule; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`]; each non-NULL array points to `dof`
/// doubles.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_set_monitor(
    s: *mut coilc_session,
    method: c_int,
    q_min: *const f64,
    q_max: *const f64,
    qd_min: *const f64,
    qd_max: *const f64,
    dof: usize,
    eps: f64,
) -> c_int {
    guard("coilc_session_set_monitor", || {
        let mut held = session(s)?;
        let s = held.get();
        same_dof(s, dof)?;
        // SAFETY: non-NULL arrays hold `dof` values (contract).
        let (a, b, c, d) = unsafe {
            (
                opt_slice(q_min, dof, "q_min")?,
                opt_slice(q_max, dof, "q_max")?,
                opt_slice(qd_min, dof, "qd_min")?,
                opt_slice(qd_max, dof, "qd_max")?,
            )
        };
        s.set_monitor(method, a, b, c, d, eps)
    })
}

/// Sets the braking-safe COILC rule; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`]; `q_min`, `q_max`, `a_max` and
/// non-NULL `qd_min`, `qd_max` point to `dof` doubles.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_set_braking(
    s: *mut coilc_session,
    q_min: *const f64,
    q_max: *const f64,
    qd_min: *const f64,
    qd_max: *const f64,
    a_max: *const f64,
    dof: usize,
    margin: f64,
) -> c_int {
    guard("coilc_session_set_braking", || {
        let mut held = session(s)?;
        let s = held.get();
        same_dof(s, dof)?;
        // SAFETY: arrays hold `dof` values (contract).
        let (a, b, c, d, e) = unsafe {
            (
                slice(q_min, dof, "q_min")?,
                slice(q_max, dof, "q_max")?,
                opt_slice(qd_min, dof, "qd_min")?,
                opt_slice(qd_max, dof, "qd_max")?,
                slice(a_max, dof, "a_max")?,
            )
        };
        s.set_braking(a, b, c, d, e, margin)
    })
}

/// Sets the learning law; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`]; `gd` and non-NULL `gp`,
/// `torque_limit` point to `dof` doubles; a non-NULL `model` is a
/// NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_set_law(
    s: *mut coilc_session,
    signal: c_int,
    gp: *const f64,
    gd: *const f64,
    dof: usize,
    lead: usize,
    gamma: f64,
    model: *const c_char,
    torque_limit: *const f64,
) -> c_int {
    guard("coilc_session_set_law", || {
        let mut held = session(s)?;
        let s = held.get();
        same_dof(s, dof)?;
        // SAFETY: arrays hold `dof` values; `model` is NUL-terminated.
        let (gp, gd, lim) = unsafe {
            (
                opt_slice(gp, dof, "gp")?,
                slice(gd, dof, "gd")?,
                opt_slice(torque_limit, dof, "torque_limit")?,
            )
        };
        let model = if model.is_null() {
            None
        } else {
            // SAFETY: non-NULL and NUL-terminated (contract).
            match unsafe { CStr::from_ptr(model) }.to_str() {
                Ok(m) => Some(m),
                Err(_) => {
                    return Err(fail(
                        COILC_ERR_INVALID,
                        format_args!("model is not valid UTF-8"),
                    ))
                }
            }
        };
        s.set_law(signal, gp, gd, lead, gamma, model, lim)
    })
}

/// Saves the learning state atomically; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`]; `path` is NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_save(s: *mut coilc_session, path: *const c_char) -> c_int {
    guard("coilc_session_save", || {
        let mut held = session(s)?;
        // SAFETY: NUL-terminated path (contract).
        let p = unsafe { self::path(path, "path")? };
        let s = held.get();
        s.save(p)
    })
}

/// Loads a learning state; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`]; `path` is NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_load(s: *mut coilc_session, path: *const c_char) -> c_int {
    guard("coilc_session_load", || {
        let mut held = session(s)?;
        // SAFETY: NUL-terminated path (contract).
        let p = unsafe { self::path(path, "path")? };
        let s = held.get();
        s.load(p)
    })
}

/// The trial the current input is for; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`]; `out` points to a writable `size_t`.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_trial(s: *mut coilc_session, out: *mut usize) -> c_int {
    guard("coilc_session_trial", || {
        let mut held = session(s)?;
        let s = held.get();
        if out.is_null() || !out.is_aligned() {
            return Err(fail(
                COILC_ERR_NULL,
                format_args!("out is NULL or misaligned"),
            ));
        }
        // SAFETY: non-NULL, aligned, writable (contract).
        unsafe { out.write(s.trial()) };
        Ok(())
    })
}

/// Starts a trial; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`].
#[no_mangle]
pub unsafe extern "C" fn coilc_session_begin_trial(s: *mut coilc_session) -> c_int {
    guard("coilc_session_begin_trial", || {
        session(s)?.get().begin_trial()
    })
}

/// The per-sample stop check; see `coilc.h`. Allocation-free.
///
/// # Safety
/// `s` as in [`coilc_session_free`] (looked up and held for the call: a
/// stale handle is refused); `q`, `qd` point to
/// `dof` doubles; `out` to a writable `coilc_verdict`.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_check(
    s: *mut coilc_session,
    k: usize,
    q: *const f64,
    qd: *const f64,
    dof: usize,
    out: *mut CoilcVerdict,
) -> c_int {
    guard("coilc_session_check", || {
        if out.is_null() || !out.is_aligned() {
            return Err(fail(
                COILC_ERR_NULL,
                format_args!("out is NULL or misaligned"),
            ));
        }
        // A failed check must not let the arm go on: stop unless proven
        // otherwise.
        let stop = CoilcVerdict {
            stop: 1,
            reason: COILC_REASON_NONE,
            joint: 0,
        };
        // SAFETY: non-NULL, aligned, writable (contract).
        unsafe { out.write(stop) };
        let mut held = session(s)?;
        let s = held.get();
        same_dof(s, dof)?;
        // SAFETY: `dof` values each (contract).
        let (q, qd) = unsafe { (slice(q, dof, "q")?, slice(qd, dof, "qd")?) };
        let v = match s.check(k, q, qd)? {
            Verdict::Continue => CoilcVerdict::default(),
            Verdict::Stop(why) => {
                let (reason, joint) = reason_code(why, rule_of(s));
                CoilcVerdict {
                    stop: 1,
                    reason,
                    joint,
                }
            }
        };
        // SAFETY: as above.
        unsafe { out.write(v) };
        Ok(())
    })
}

/// The per-sample record push; see `coilc.h`. Allocation-free.
///
/// # Safety
/// `s` as in [`coilc_session_free`] (looked up and held for the call: a
/// stale handle is refused); `q`, `qd`, `tau` and a
/// non-NULL `qdd` point to `dof` doubles.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_push(
    s: *mut coilc_session,
    k: usize,
    q: *const f64,
    qd: *const f64,
    qdd: *const f64,
    tau: *const f64,
    dof: usize,
) -> c_int {
    guard("coilc_session_push", || {
        let mut held = session(s)?;
        let s = held.get();
        same_dof(s, dof)?;
        // SAFETY: `dof` values each (contract).
        let (q, qd, qdd, tau) = unsafe {
            (
                slice(q, dof, "q")?,
                slice(qd, dof, "qd")?,
                opt_slice(qdd, dof, "qdd")?,
                slice(tau, dof, "tau")?,
            )
        };
        s.push(k, q, qd, qdd, tau)
    })
}

/// The learned input at sample `k`; see `coilc.h`. Allocation-free.
///
/// # Safety
/// `s` as in [`coilc_session_free`] (looked up and held for the call: a
/// stale handle is refused); `u_out` points to
/// `dof` writable doubles.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_input_at(
    s: *mut coilc_session,
    k: usize,
    u_out: *mut f64,
    dof: usize,
) -> c_int {
    guard("coilc_session_input_at", || {
        let mut held = session(s)?;
        let s = held.get();
        same_dof(s, dof)?;
        // SAFETY: `dof` writable values (contract).
        let out = unsafe { slice_mut(u_out, dof, "u_out")? };
        s.input_at(k, out)
    })
}

/// The whole learned input; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`]; `u_out` points to `len` writable
/// doubles.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_get_input(
    s: *mut coilc_session,
    u_out: *mut f64,
    len: usize,
) -> c_int {
    guard("coilc_session_get_input", || {
        let mut held = session(s)?;
        let s = held.get();
        let expected = s.intervals() * s.dof();
        if len != expected {
            return Err(fail(
                COILC_ERR_LENGTH,
                format_args!("len is {len}, expected intervals·dof = {expected}"),
            ));
        }
        // SAFETY: `len` writable values (contract).
        let out = unsafe { slice_mut(u_out, len, "u_out")? };
        s.input(out)
    })
}

/// Ends the trial and learns from it; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`].
#[no_mangle]
pub unsafe extern "C" fn coilc_session_update(s: *mut coilc_session) -> c_int {
    guard("coilc_session_update", || session(s)?.get().update())
}

/// Turns the one-sample-ahead stop on or off; see `coilc.h`.
///
/// # Safety
/// `s` is a handle from `coilc_session_new` (checked).
#[no_mangle]
pub unsafe extern "C" fn coilc_session_set_predictive(s: *mut coilc_session, on: c_int) -> c_int {
    guard("coilc_session_set_predictive", || {
        session(s)?.get().set_predictive(on != 0)
    })
}

/// Ends the running trial; see `coilc.h`.
///
/// # Safety
/// `s` is a handle from `coilc_session_new` (checked); `out` is NULL or
/// points to a writable `coilc_trial_info`.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_finish(
    s: *mut coilc_session,
    out: *mut CoilcTrialInfo,
) -> c_int {
    guard("coilc_session_finish", || {
        if !out.is_null() && !out.is_aligned() {
            return Err(fail(COILC_ERR_NULL, format_args!("out is misaligned")));
        }
        let mut held = session(s)?;
        let s = held.get();
        let t = s.finish()?;
        if !out.is_null() {
            let (reason, joint) = reason_code(t.reason, rule_of(s));
            // SAFETY: non-NULL, aligned, writable (contract).
            unsafe {
                out.write(CoilcTrialInfo {
                    trial: s.trial(),
                    stop_time_s: t.stop_time_s,
                    reason,
                    joint,
                    max_error_rad: t.max_error_rad,
                })
            };
        }
        Ok(())
    })
}

/// Drops the running trial without learning; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`].
#[no_mangle]
pub unsafe extern "C" fn coilc_session_abort_trial(s: *mut coilc_session) -> c_int {
    guard("coilc_session_abort_trial", || {
        session(s)?.get().abort_trial()
    })
}

/// What learned trial `trial` did; see `coilc.h`.
///
/// # Safety
/// `s` as in [`coilc_session_free`]; `out` points to a writable
/// `coilc_trial_info`.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_trial_info(
    s: *mut coilc_session,
    trial: usize,
    out: *mut CoilcTrialInfo,
) -> c_int {
    guard("coilc_session_trial_info", || {
        let mut held = session(s)?;
        let s = held.get();
        if out.is_null() || !out.is_aligned() {
            return Err(fail(
                COILC_ERR_NULL,
                format_args!("out is NULL or misaligned"),
            ));
        }
        let t = s.trial_info(trial)?;
        let (reason, joint) = reason_code(t.reason, rule_of(s));
        // SAFETY: non-NULL, aligned, writable (contract).
        unsafe {
            out.write(CoilcTrialInfo {
                trial,
                stop_time_s: t.stop_time_s,
                reason,
                joint,
                max_error_rad: t.max_error_rad,
            })
        };
        Ok(())
    })
}

/// The session's stop rule (the empty rule before one is set, which has no
/// workspace constraint to number).
fn rule_of(s: &crate::session::Session) -> &coilc::ilc::StopRule {
    static NEVER: coilc::ilc::StopRule = coilc::ilc::StopRule::Never;
    s.inner().rule().unwrap_or(&NEVER)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_a_status_code() {
        let code = guard("f", || panic!("boom"));
        assert_eq!(code, COILC_ERR_PANIC);
        assert!(crate::status::last_error().contains("panic caught"));
    }
}
