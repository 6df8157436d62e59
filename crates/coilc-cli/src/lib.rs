//! The reporting layer of the `coilc` command-line tool, as a library: a
//! self-contained HTML report page and its tables (see [`report`]). It
//! depends on `std` only; the `coilc` binary in this package draws the
//! figures it embeds with `plotters` and uses it for `coilc run` and
//! `coilc sweep`.

pub mod report;
