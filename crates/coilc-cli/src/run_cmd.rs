//! `coilc run [FILE]`, `coilc check FILE` and `coilc example`: parse the
//! arguments into an experiment and its overrides, hand them to the
//! library, pick the writers. Nothing here computes a result.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::{anyhow, bail, Context, Result};
use coilc::experiment::{self, Experiment, Plan, Problems, RunOptions, Source};
use coilc::Error;
use coilc_report::outdir::Staging;
use coilc_report::provenance::{cli_command, utc_now};
use coilc_report::results;

use crate::cli::{CheckArgs, ExampleArgs, RunArgs, MAX_OVERRIDES};
use crate::progress::Progress;

/// The built-in default experiment.
pub const DEFAULT_EXAMPLE: &str = "paper";

/// The overrides the convenience flags stand for, then the explicit
/// `--set`s (which therefore win).
fn overrides(args: &RunArgs) -> Result<Vec<String>> {
    let mut v = Vec::new();
    if let Some(n) = args.trials {
        v.push(format!("run.trials={n}"));
    }
    if args.stop_when_accurate {
        v.push("run.stop_when_accurate=true".into());
    }
    if let Some(p) = args.payload {
        v.push(format!("arm.payload.mass_kg={}", toml_num(p)));
    }
    if let Some(t) = args.tool {
        v.push(format!(
            "arm.payload.position_m=[0.0, 0.0, {}]",
            toml_num(t)
        ));
    }
    if let Some(w) = args.omega_n {
        v.push(format!("feedback.omega_n_rad_s={}", toml_num(w)));
        v.push("feedback.zeta=1.0".into());
    }
    if let Some(m) = args.mu {
        v.push(format!("accuracy.mu_rad={}", toml_num(m)));
    }
    if let Some(d) = args.delta {
        v.push(format!("accuracy.delta_rad={}", toml_num(d)));
    }
    if let Some(n) = args.substeps {
        v.push(format!("simulation.substeps={n}"));
    }
    v.extend(args.set.iter().cloned());
    if v.len() > MAX_OVERRIDES {
        bail!(
            "{} overrides; at most {MAX_OVERRIDES} (put them in a file)",
            v.len()
        );
    }
    Ok(v)
}

/// A number as a TOML value (`nan`, `inf` included, so that the file's
/// checks see and name them).
fn toml_num(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x:?}")
    }
}

fn problems(p: Problems) -> anyhow::Error {
    anyhow!("{p}")
}

/// The experiment of `file` (or the built-in default) with overrides, and
/// the folder its relative paths start from.
fn load(file: Option<&Path>, ov: &[String]) -> Result<(Experiment, Source, PathBuf)> {
    match file {
        Some(path) => {
            let (e, s) = experiment::load_file(path, ov).map_err(problems)?;
            let base = path
                .parent()
                .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
            Ok((e, s, base))
        }
        None => {
            let ex = experiment::example(DEFAULT_EXAMPLE).context("the default example ships")?;
            let (e, s) = experiment::parse("<built-in paper>", ex.toml, ov).map_err(problems)?;
            Ok((e, s, PathBuf::from(".")))
        }
    }
}

/// Removes the parts named by `--skip-part` (and the two legacy flags).
fn skip_parts(exp: &mut Experiment, args: &RunArgs) -> Result<()> {
    let mut skip = args.skip_part.clone();
    if args.skip_transient_growth {
        skip.push("transient_growth".into());
    }
    if args.skip_epsilon_study {
        skip.push("epsilon_study".into());
    }
    if skip.is_empty() {
        return Ok(());
    }
    let keys: Vec<String> = exp.parts.iter().map(|p| p.key.clone()).collect();
    for k in &args.skip_part {
        if !keys.contains(k) {
            bail!(
                "--skip-part {k}: the experiment has no such part (parts: {})",
                keys.join(", ")
            );
        }
    }
    exp.parts.retain(|p| !skip.contains(&p.key));
    if exp.parts.is_empty() && !keys.is_empty() {
        bail!("every part of the experiment was skipped; nothing to run");
    }
    Ok(())
}

/// `coilc run`: runs the experiment and writes its results folder; the
/// tables go to `out`, progress and warnings to stderr.
pub fn run(args: RunArgs, out: &mut dyn Write) -> Result<()> {
    // Installed first, so that Ctrl-C at any moment (even while the plan is
    // built) ends the run cleanly rather than killing it.
    let cancel = Arc::new(AtomicBool::new(false));
    {
        let c = Arc::clone(&cancel);
        // One handler per process; the binary runs one command.
        let _ = ctrlc::set_handler(move || c.store(true, Ordering::Relaxed));
    }
    let ov = overrides(&args)?;
    let (mut exp, src, base) = load(args.file.as_deref(), &ov)?;
    // The parts as the file wrote them, for the key a hint names.
    let file_parts: Vec<String> = exp.parts.iter().map(|p| p.key.clone()).collect();
    skip_parts(&mut exp, &args)?;
    let plan = experiment::build(&exp, &src, &base).map_err(problems)?;
    for w in &plan.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(n) = args.threads {
        if !(1..=1024).contains(&n) {
            bail!("--threads must be 1 … 1024, got {n}");
        }
    }
    let staging = Staging::begin(&args.out)?;

    let total: usize = plan.jobs.iter().map(|j| j.settings.trials()).sum();
    let bar = Progress::new("coilc run", "trials", args.quiet, args.progress_every)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    let resume = resume_states(&plan, args.resume_state.as_deref())?;
    if let Some(dir) = &args.save_state {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let save = |job: usize, state: &coilc::ilc::LearningState| -> Result<(), String> {
        let dir = args.save_state.as_deref().unwrap_or(Path::new("."));
        let path = dir.join(format!("{}.json", experiment::job_key(&plan, job)));
        coilc_report::outdir::write_atomic(&path, state.to_json().as_bytes())
            .map_err(|e| format!("{e:#}"))
    };
    let opts = RunOptions {
        threads: args.threads,
        cancel: Some(&cancel),
        save_state: args
            .save_state
            .is_some()
            .then_some(&save as &experiment::SaveState),
        resume,
    };
    let outcome = match experiment::run_plan(&plan, &opts, |_, _| {
        bar.update(done.fetch_add(1, Ordering::Relaxed) + 1, total, None)
    }) {
        Ok(o) => o,
        Err(Error::Cancelled { finished, total }) => {
            bar.finish();
            bail!(
                "interrupted after {finished} of {total} runs; nothing was written: {}",
                staging.left_behind()
            );
        }
        Err(e) => {
            bar.finish();
            return Err(anyhow!(e)).context(staging.left_behind());
        }
    };
    bar.finish();

    let ctx = results::Ctx {
        plan: &plan,
        outcome: &outcome,
        command: cli_command(),
        date: utc_now(),
    };
    results::print_tables(out, &ctx)?;
    for r in outcome.runs.iter().filter(|r| r.outcome.status.diverged()) {
        eprintln!(
            "warning: part `{}`, {}: {}; the other methods' results are written. {}",
            plan.parts[r.part].key,
            r.method,
            r.outcome.status,
            drop_hint(&plan, &file_parts, r)
        );
    }
    results::write_all(staging.dir(), &ctx)
        .with_context(|| format!("writing the results; {}", staging.left_behind()))?;
    let target = args.out.display().to_string();
    staging.commit(&results::manifest(&ctx))?;
    writeln!(
        out,
        "\n{} runs ({} trials) in {:.2} s; results in {target}",
        outcome.runs.len(),
        outcome
            .runs
            .iter()
            .map(|r| r.outcome.trials.len())
            .sum::<usize>(),
        outcome.wall_time_s
    )?;
    writeln!(out, "report: {}", args.out.join("report.html").display())?;
    Ok(())
}

/// How to run the experiment without `r`'s method: the `--set` that gives
/// its part the other methods, on the key the file wrote (`part[I].methods`),
/// or a whole `part` array when the file has none.
fn drop_hint(plan: &Plan, file_parts: &[String], r: &experiment::RunResult) -> String {
    let part = &plan.parts[r.part].key;
    let others: Vec<String> = plan
        .jobs
        .iter()
        .filter(|j| j.part == r.part && j.method != r.method)
        .map(|j| format!("\"{}\"", j.method))
        .fold(Vec::new(), |mut v, m| {
            if !v.contains(&m) {
                v.push(m);
            }
            v
        });
    if others.is_empty() {
        return format!("It was the only method of part `{part}`.");
    }
    let list = others.join(", ");
    match file_parts.iter().position(|k| k == part) {
        Some(i) => format!("To drop it: --set 'part[{i}].methods=[{list}]'"),
        None => format!("To drop it: --set 'part=[{{ key = \"{part}\", methods = [{list}] }}]'"),
    }
}

/// The saved state of each job found in `dir` (`PART-METHOD.json`), or
/// none. A state saved after the last trial of its budget has nothing left
/// to run: its job runs again from trial 0 (the simulation is
/// deterministic, so with the same results).
fn resume_states(
    plan: &Plan,
    dir: Option<&Path>,
) -> Result<Vec<Option<coilc::ilc::LearningState>>> {
    let Some(dir) = dir else {
        return Ok(Vec::new());
    };
    if !dir.is_dir() {
        bail!("--resume-state {}: not a folder", dir.display());
    }
    (0..plan.jobs.len())
        .map(|j| {
            let path = dir.join(format!("{}.json", experiment::job_key(plan, j)));
            if !path.exists() {
                return Ok(None);
            }
            let state = coilc::ilc::LearningState::read_file(&path).map_err(|e| anyhow!("{e}"))?;
            let job = &plan.jobs[j];
            state
                .check_compatible(job.settings.law(), plan.reference.grid(), plan.dof())
                .map_err(|e| anyhow!("{}: {e}", path.display()))?;
            Ok((state.trial() < job.settings.trials()).then_some(state))
        })
        .collect()
}

/// `coilc check FILE`: every problem, or what would run and the
/// diagnostics.
pub fn check(args: CheckArgs, out: &mut dyn Write) -> Result<()> {
    if args.set.len() > MAX_OVERRIDES {
        bail!("{} overrides; at most {MAX_OVERRIDES}", args.set.len());
    }
    let (exp, _) = experiment::load_file(&args.file, &args.set).map_err(problems)?;
    if exp.sweep.is_some() {
        let sweep = experiment::Sweep::load(&args.file, &args.set).map_err(problems)?;
        let warnings = sweep.check_all().map_err(problems)?;
        writeln!(
            out,
            "{}: ok — sweep of `{}`: {} scenario(s) over {}",
            args.file.display(),
            sweep.base.name,
            sweep.scenarios,
            if sweep.columns().is_empty() {
                "nothing".to_string()
            } else {
                sweep.columns().join(", ")
            }
        )?;
        for w in warnings {
            writeln!(out, "warning: {w}")?;
        }
    }
    let plan: Plan = experiment::prepare(&args.file, &args.set).map_err(problems)?;
    writeln!(
        out,
        "{}: ok — `{}`: {} joints, {} part(s), {} run(s), T = {} s, h = {} s",
        args.file.display(),
        plan.resolved.name,
        plan.dof(),
        plan.parts.len(),
        plan.jobs.len(),
        plan.reference.grid().duration(),
        plan.reference.grid().h()
    )?;
    for p in &plan.parts {
        let d = &p.diagnostic;
        writeln!(
            out,
            "  part `{}`: {}; diagnostic {}",
            p.key,
            results::law_name(&p.law),
            results::diag_text(d)
        )?;
    }
    for d in &plan.workspace.desired {
        writeln!(
            out,
            "  workspace `{}`: the desired path's clearance is ≥ {:.4} m (t = {:.3} s); \
             μ maps to ≤ {:.4} m, ε to ≤ {:.4} m (‖R‖ = {:.3} m/rad)",
            d.tag,
            d.min_clearance_m,
            d.time_s,
            plan.mu * d.sensitivity_m_per_rad,
            plan.eps() * d.sensitivity_m_per_rad,
            d.sensitivity_m_per_rad
        )?;
    }
    for w in plan.warnings.iter().chain(&plan.model_warnings) {
        writeln!(out, "warning: {w}")?;
    }
    Ok(())
}

/// `coilc example [NAME] [--out DIR]`.
pub fn example(args: ExampleArgs, out: &mut dyn Write) -> Result<()> {
    let Some(name) = args.name else {
        for e in experiment::examples() {
            writeln!(out, "{:<16} {}", e.name, e.summary)?;
        }
        return Ok(());
    };
    let ex = experiment::example(&name).with_context(|| {
        let names: Vec<&str> = experiment::examples().iter().map(|e| e.name).collect();
        format!("no example `{name}` (examples: {})", names.join(", "))
    })?;
    match args.out {
        None => write!(out, "{}", ex.toml)?,
        Some(dir) => {
            let written = ex
                .write_to(&dir)
                .with_context(|| format!("writing example `{name}` into {}", dir.display()))?;
            for p in written {
                writeln!(out, "{}", p.display())?;
            }
        }
    }
    Ok(())
}
