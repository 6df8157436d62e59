//! Workspace constraints through the C ABI: `coilc_session_set_workspace`
//! hands the text of `[[workspace]]` tables to the library's one parser
//! and resolver ([`coilc::robot::Session::set_workspace_toml`]), with the
//! frames resolved on the model `coilc_session_set_law` named.

use std::ffi::CStr;
use std::os::raw::{c_char, c_int};

use crate::ffi::{coilc_session, guard, session};
use crate::session::{session_fail, Session};
use crate::status::{fail, Fail, COILC_ERR_INVALID, COILC_ERR_NULL, COILC_ERR_STATE};

/// Largest `[[workspace]]` text accepted, bytes (thousands of
/// constraints): bounds the parse and the resolved set's memory.
pub const MAX_WORKSPACE_TEXT: usize = 1 << 20;

impl Session {
    /// Makes the session's COILC or braking rule also stop when a
    /// constrained point reaches its region: `toml` is the text of one or
    /// more `[[workspace]]` tables (the experiment file's format), the
    /// frames resolved on the model of [`Session::set_law`]. Replaces the
    /// rule's workspace constraints (setting the rule again clears them).
    /// Refused without that model, for standard ILC and BEA, without a
    /// rule, and while a trial is open; on error nothing changes.
    pub fn set_workspace(&mut self, toml: &str) -> Result<(), Fail> {
        let Some(model) = &self.model else {
            return Err(fail(
                COILC_ERR_STATE,
                format_args!(
                    "the session has no arm model to resolve the workspace frames on: \
                     give it one with coilc_session_set_law(..., model, ...) (a built-in \
                     model's name, a URDF file or an arm table file; model-based weighting)"
                ),
            ));
        };
        self.inner
            .set_workspace_toml(model, toml)
            .map_err(|e| session_fail(&e))
    }
}

/// Sets workspace constraints on the session's COILC or braking rule; see
/// `coilc.h`.
///
/// # Safety
/// `s` as in [`crate::ffi::coilc_session_free`]; a non-NULL `toml` is a
/// NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn coilc_session_set_workspace(
    s: *mut coilc_session,
    toml: *const c_char,
) -> c_int {
    guard("coilc_session_set_workspace", || {
        let mut held = session(s)?;
        if toml.is_null() {
            return Err(fail(COILC_ERR_NULL, format_args!("toml is NULL")));
        }
        // SAFETY: non-NULL and NUL-terminated (contract).
        let text = unsafe { CStr::from_ptr(toml) };
        if text.count_bytes() > MAX_WORKSPACE_TEXT {
            return Err(fail(
                COILC_ERR_INVALID,
                format_args!(
                    "toml has {} bytes, more than the {MAX_WORKSPACE_TEXT} accepted",
                    text.count_bytes()
                ),
            ));
        }
        let Ok(text) = text.to_str() else {
            return Err(fail(
                COILC_ERR_INVALID,
                format_args!("toml is not valid UTF-8"),
            ));
        };
        held.get().set_workspace(text)
    })
}
