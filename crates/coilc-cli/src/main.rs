//! The `coilc` command-line tool.
//!
//! `main` only parses, dispatches and reports: each command lives in its own
//! module, writes to the writer it is given and returns an error rather than
//! printing one. Errors are printed once, here, with their whole chain
//! (`{:#}`), and exit with code 2 (as ripgrep does); clap's own usage errors
//! also exit with 2. A closed stdout (`coilc … | head`) ends quietly.
//!
//! Every file a command writes is written by the `coilc-report` crate
//! (shared with the Python package); this crate parses arguments and
//! prints to the terminal.

mod cli;
mod model_cmd;
mod run_cmd;
mod sweep;
mod tune_cmd;

use std::io::{self, BufWriter, Write};
use std::process::ExitCode;

use clap::Parser;

use cli::{Cli, Command};

/// Exit code of `coilc tune` when no candidate reached μ.
const EXIT_NOT_TUNED: u8 = 3;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(EXIT_NOT_TUNED),
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// Dispatches one command; its output goes to a buffered stdout.
/// `Ok(false)`: the command ran but did not reach its goal (`coilc tune`
/// found no law that reaches μ), exit 3.
fn run(cli: Cli) -> anyhow::Result<bool> {
    let stdout = io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    match cli.command {
        Command::Model(args) => model_cmd::run(args, &mut out)?,
        Command::Run(args) => run_cmd::run(args, &mut out)?,
        Command::Check(args) => run_cmd::check(args, &mut out)?,
        Command::Example(args) => run_cmd::example(args, &mut out)?,
        Command::Sweep(args) => sweep::run(args, &mut out)?,
        Command::Merge(args) => sweep::merge(args, &mut out)?,
        Command::Tune(args) => {
            let reached = tune_cmd::run(args, &mut out)?;
            out.flush()?;
            return Ok(reached);
        }
    }
    out.flush()?;
    Ok(true)
}

/// Whether the error is a write to a closed pipe.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<io::Error>()
            .is_some_and(|io| io.kind() == io::ErrorKind::BrokenPipe)
    })
}
