//! diagnostics (todo)
