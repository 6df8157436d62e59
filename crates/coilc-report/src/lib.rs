//! The writers of coilc's results folders, shared by the `coilc`
//! command-line tool and the Python package, so that both write the same
//! bytes for the same run:
//!
//! * [`results`]: one experiment's folder (`coilc run`, `Result.write`):
//!   `summary.json`, per-run CSV files, SVG figures, `report.html`, and the
//!   terminal tables;
//! * [`sweep_dir`]: a sweep's folder (`coilc sweep`, `coilc merge`): the
//!   journal `scenarios.csv`, `sweep.json`, kept scenarios as CSV and
//!   `.npy`, then [`sweep_report`]'s summary, figures and report;
//! * [`outdir`]: a results folder a run owns (staged beside the target,
//!   renamed into place) and the atomic write every file goes through;
//! * [`plot`]: the figure model — one layout (ranges, ticks, where each
//!   limit lies, legend boxes) read by the SVG writer (plotters, SVG
//!   backend) and the Vega-Lite writer (`STEM.vl.json` beside each
//!   `STEM.svg`); [`report`]: the HTML page and its tables (std only).
//!
//! Nothing here computes a result: every file is drawn from what the
//! library's runners returned.

pub mod outdir;
pub mod plot;
pub mod report;
pub mod results;
pub mod sweep_dir;
pub mod sweep_report;
