//! # coilc-capi — the robot side of coilc behind a C ABI
//!
//! A real robot controller (C or C++, 1 kHz, must never block or unwind)
//! drives one [`Session`] per arm through the functions in
//! `include/coilc.h`:
//!
//! 1. `coilc_session_new` with the desired trajectory `q_d`, `q̇_d`, `q̈_d`
//!    (`(N + 1)·dof` values each, rad, rad/s, rad/s²) and the step `h` (s);
//! 2. `coilc_session_set_monitor` (standard ILC, BEA with `ε`, or COILC with
//!    the box) or `coilc_session_set_braking` (braking-safe COILC: box,
//!    deceleration bound, margin), and `coilc_session_set_law` (D/PD
//!    signal, gains, lead, `γ`, constant or model-based weighting
//!    `W = M̂(q)`, torque clamp);
//! 3. optionally `coilc_session_load` to continue a saved session;
//! 4. per trial: `coilc_session_begin_trial`; per sample `k`:
//!    `coilc_session_check` (stop?), `coilc_session_input_at` (the learned
//!    feedforward `u[k]`, N·m), `coilc_session_push` (the measured sample);
//!    then `coilc_session_update` (the learning law, paper eqs. 2, 8, 14;
//!    it finishes the trial first unless `coilc_session_finish` did) and
//!    `coilc_session_save` (atomic).
//!
//! The session is a thin wrapper of [`coilc::robot::Session`], the one
//! trial state machine Rust, C and Python share (pushes only after a
//! continuing check, latched stops, once-only updates with rollback,
//! predictive stops, keyed state files). Handles are registry entries with
//! generations ([`registry`]): every call holds its session while it runs,
//! and a freed handle is refused. The per-sample calls allocate nothing
//! (also on their error paths), never wait, and dispatch by `match` only. Every entry point catches panics and returns
//! an integer status (`COILC_OK = 0`, negative errors) with a thread-local
//! message (`coilc_last_error_message`).
//!
//! Rust callers may use [`Session`] directly; the `extern "C"` functions
//! are in [`ffi`].

// FFI needs `unsafe`: raw pointers from C become slices and handles, and
// `#[no_mangle]` exports are unsafe attributes. Each unsafe block is
// commented with the contract (stated in `coilc.h`) that makes it sound.
#![allow(unsafe_code)]

pub mod ffi;
pub mod registry;
pub mod session;
pub mod status;
pub mod workspace;

use std::os::raw::c_int;

/// Version of the C ABI (`COILC_ABI_VERSION` in `coilc.h`): raised when a
/// change breaks programs compiled against an older header (a removed or
/// retyped function, a changed struct or code). It is the major number of
/// the shared library's soname, `libcoilc.so.0` (set by `build.rs`), so a
/// program linked against one ABI never loads another.
pub const COILC_ABI_VERSION: c_int = 0;

/// The shared library's soname, `libcoilc.so.<COILC_ABI_VERSION>`.
pub const SONAME: &str = env!("COILC_SONAME");

pub use ffi::{CoilcTrialInfo, CoilcVerdict};
pub use session::{Session, TrialSummary, MAX_VALUES};
pub use status::{last_error, Fail};
