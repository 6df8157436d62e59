//! Status codes and the thread-local last-error message.
//!
//! The message lives in a fixed buffer per thread, so that setting it — also
//! on the error path of a per-sample call — allocates nothing. A message
//! longer than the buffer is cut at a character boundary.

use std::cell::RefCell;
use std::fmt::{self, Write as _};
use std::os::raw::{c_char, c_int};

/// Success.
pub const COILC_OK: c_int = 0;
/// A required pointer argument is NULL (or misaligned).
pub const COILC_ERR_NULL: c_int = -1;
/// An array length or count is wrong (or too large).
pub const COILC_ERR_LENGTH: c_int = -2;
/// An input value is NaN or infinite; the message names the sample and joint.
pub const COILC_ERR_NON_FINITE: c_int = -3;
/// A parameter is out of range (gain, step, method code, model name, …).
pub const COILC_ERR_INVALID: c_int = -4;
/// The call is not allowed now (wrong order: no trial running, trial
/// stopped, monitor or law not set, …).
pub const COILC_ERR_STATE: c_int = -5;
/// Reading or writing a file failed; the message names the file.
pub const COILC_ERR_IO: c_int = -6;
/// A learning-state file belongs to another arm, grid or law (or is not a
/// valid state file); the message names the difference.
pub const COILC_ERR_INCOMPATIBLE: c_int = -7;
/// An internal error (a caught panic). The handle may be inconsistent:
/// free it.
pub const COILC_ERR_PANIC: c_int = -8;

/// Capacity of the message buffer, bytes, including the terminating NUL.
const MSG_CAP: usize = 512;

/// An error already described in this thread's message buffer
/// ([`last_error`]): only its status code (a negative `COILC_ERR_*`)
/// travels, so failing allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fail(pub c_int);

// `repr(C)`: `buf` is at offset 0, so a pointer to the cell's value is a
// pointer to the text.
#[repr(C)]
struct Msg {
    buf: [u8; MSG_CAP],
    len: usize,
}

impl Msg {
    fn terminate(&mut self) {
        // Keep the text valid UTF-8 after any cut.
        let valid = match std::str::from_utf8(&self.buf[..self.len]) {
            Ok(_) => self.len,
            Err(e) => e.valid_up_to(),
        };
        self.len = valid;
        self.buf[valid] = 0;
    }

    /// Puts `prefix: ` in front of the current text (which may be cut).
    fn prepend(&mut self, prefix: &str) {
        let add = (prefix.len() + 2).min(MSG_CAP - 1);
        let keep = self.len.min(MSG_CAP - 1 - add);
        self.buf.copy_within(0..keep, add);
        let p = &prefix.as_bytes()[..add.saturating_sub(2).min(prefix.len())];
        self.buf[..p.len()].copy_from_slice(p);
        if add >= 2 {
            self.buf[add - 2] = b':';
            self.buf[add - 1] = b' ';
        }
        self.len = add + keep;
        self.terminate();
    }
}

impl fmt::Write for Msg {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = MSG_CAP - 1 - self.len;
        let mut n = s.len().min(room);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.buf[self.len..self.len + n].copy_from_slice(&s.as_bytes()[..n]);
        self.len += n;
        Ok(())
    }
}

thread_local! {
    // Const-initialised and without a destructor: no lazy allocation.
    static LAST: RefCell<Msg> = const {
        RefCell::new(Msg {
            buf: [0; MSG_CAP],
            len: 0,
        })
    };
}

/// Records `args` as this thread's last error and returns `code` as a
/// [`Fail`]. Allocation-free.
pub(crate) fn fail(code: c_int, args: fmt::Arguments<'_>) -> Fail {
    let _ = LAST.try_with(|m| {
        if let Ok(mut m) = m.try_borrow_mut() {
            m.len = 0;
            let _ = m.write_fmt(args);
            m.terminate();
        }
    });
    Fail(code)
}

/// Puts the entry point's name in front of the last error message.
pub(crate) fn prefix_last(name: &str) {
    let _ = LAST.try_with(|m| {
        if let Ok(mut m) = m.try_borrow_mut() {
            m.prepend(name);
        }
    });
}

/// A pointer to this thread's NUL-terminated last error message (empty when
/// no call has failed on this thread).
pub(crate) fn last_message_ptr() -> *const c_char {
    LAST.try_with(|m| m.as_ptr() as *const Msg as *const c_char)
        .unwrap_or(EMPTY.as_ptr() as *const c_char)
}

/// The text of this thread's last error message (for Rust callers and tests).
pub fn last_error() -> String {
    LAST.try_with(|m| {
        m.try_borrow()
            .map(|m| String::from_utf8_lossy(&m.buf[..m.len]).into_owned())
            .unwrap_or_default()
    })
    .unwrap_or_default()
}

static EMPTY: [u8; 1] = [0];

/// Maps a library error to a status code and records its message.
pub(crate) fn from_error(e: &coilc::Error) -> Fail {
    let code = match e {
        coilc::Error::DimensionMismatch { .. } => COILC_ERR_LENGTH,
        coilc::Error::NonFinite { .. }
        | coilc::Error::NonFiniteSample { .. }
        | coilc::Error::NonFiniteState { .. } => COILC_ERR_NON_FINITE,
        _ => COILC_ERR_INVALID,
    };
    fail(code, format_args!("{e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_cut_at_a_char_boundary_and_prefixed() {
        let long = "é".repeat(400); // 800 bytes
        fail(COILC_ERR_INVALID, format_args!("{long}"));
        let m = last_error();
        assert!(m.len() < MSG_CAP && m.len() >= MSG_CAP - 2, "{}", m.len());
        assert!(m.chars().all(|c| c == 'é'));
        fail(COILC_ERR_INVALID, format_args!("bad k"));
        prefix_last("coilc_session_check");
        assert_eq!(last_error(), "coilc_session_check: bad k");
        fail(COILC_ERR_INVALID, format_args!("{long}"));
        prefix_last("f");
        let m = last_error();
        assert!(m.starts_with("f: é"), "{m}");
    }
}
