//! The reporting layer of the `coilc` command-line tool, as a library:
//! hand-written SVG charts and a self-contained HTML report (see
//! [`report`]). It depends on `std` only, so other tools can draw the same
//! figures; the `coilc` binary in this package uses it for `coilc run`.

pub mod report;
