//! `coilc sweep FILE` and `coilc merge DIR… --out DIR`: the arguments, the
//! progress bar and the closing line. The folder (journal, `--resume`,
//! shards, summary, figures, report) is written by
//! [`coilc_report::sweep_dir`].

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{anyhow, bail, Context, Result};
use coilc::experiment::Sweep;
use coilc_report::sweep_dir::{self, SweepOptions};
use indicatif::{ProgressBar, ProgressStyle};

use crate::cli::{MergeArgs, SweepArgs, MAX_OVERRIDES};

/// `I/N`, `auto/N` (the index from `JOB_COMPLETION_INDEX`, else
/// `SLURM_ARRAY_TASK_ID`), or none.
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, n) = s
        .split_once('/')
        .with_context(|| format!("--shard {s}: expected I/N or auto/N"))?;
    let n: usize = n
        .trim()
        .parse()
        .ok()
        .filter(|n| *n >= 1)
        .with_context(|| format!("--shard {s}: N must be a whole number ≥ 1"))?;
    let i: usize = if i.trim() == "auto" {
        let (var, v) = ["JOB_COMPLETION_INDEX", "SLURM_ARRAY_TASK_ID"]
            .iter()
            .find_map(|v| std::env::var(v).ok().map(|x| (*v, x)))
            .with_context(|| {
                format!("--shard {s}: neither JOB_COMPLETION_INDEX nor SLURM_ARRAY_TASK_ID is set")
            })?;
        v.trim()
            .parse()
            .map_err(|_| anyhow!("--shard {s}: {var}={v} is not a whole number"))?
    } else {
        i.trim()
            .parse()
            .map_err(|_| anyhow!("--shard {s}: I must be a whole number or `auto`"))?
    };
    if i >= n {
        bail!(
            "--shard {s}: the index is {i}; shards count from 0 to {}",
            n - 1
        );
    }
    Ok((i, n))
}

/// `coilc sweep`.
pub fn run(args: SweepArgs, out: &mut dyn Write) -> Result<()> {
    if args.set.len() > MAX_OVERRIDES {
        bail!("{} overrides; at most {MAX_OVERRIDES}", args.set.len());
    }
    let sweep = Sweep::load(&args.file, &args.set).map_err(|p| anyhow!("{p}"))?;
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if let Some(n) = args.threads {
        if !(1..=1024).contains(&n) {
            bail!("--threads must be 1 … 1024, got {n}");
        }
    }
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} scenarios {per_sec} ETA {eta}",
        )
        .expect("valid template"),
    );
    if args.quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = Arc::clone(&cancel);
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::Relaxed));
    }
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let done = sweep_dir::run(
        &sweep,
        &SweepOptions {
            dir: &args.out,
            shard,
            resume: args.resume,
            threads: args.threads,
            cancel: &cancel,
            progress: &progress,
        },
    );
    bar.finish_and_clear();
    let done = done?;
    writeln!(
        out,
        "{} scenario(s) in {:.2} s ({:.3} scenarios/s); {} of {} finished{}; results in {}",
        done.ran,
        done.wall_s,
        done.ran as f64 / done.wall_s.max(1e-9),
        done.finished,
        done.mine,
        shard.map_or_else(String::new, |(i, n)| format!(" in shard {i}/{n}")),
        args.out.display()
    )?;
    if done.interrupted {
        bail!(
            "interrupted: {} of {} scenarios finished; the summary covers those; \
             `coilc sweep {} --out {} --resume` runs the rest",
            done.finished,
            done.mine,
            args.file.display(),
            args.out.display()
        );
    }
    Ok(())
}

/// `coilc merge DIR… --out DIR`.
pub fn merge(args: MergeArgs, out: &mut dyn Write) -> Result<()> {
    let (n, scenarios) = sweep_dir::merge(&args.dirs, &args.out)?;
    writeln!(
        out,
        "merged {n} shard(s), {scenarios} scenarios, into {}",
        args.out.display()
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse() {
        assert_eq!(parse_shard("1/3").unwrap(), (1, 3));
        assert!(parse_shard("3/3").is_err());
        assert!(parse_shard("x/3").is_err());
        assert!(parse_shard("1/0").is_err());
    }
}
