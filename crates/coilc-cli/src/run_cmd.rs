//! `coilc run`: the paper experiment (SPEC §5) — standard ILC, BEA and COILC
//! on the PUMA 560, once with the main learning law and once with the
//! aggressive gain of the transient-growth study (Fig. 1) — and its report.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use anyhow::{bail, Context, Result};
use coilc::ilc::diagnostics::{acceleration_diagnostic, linearised_loop_diagnostic, Diagnostic};
use coilc::ilc::metrics::TrialMetrics;
use coilc::ilc::{admissibility, LearningLaw, LearningSignal, Method, TrialRecord};
use coilc::paper::PaperExperiment;
use coilc::sim::{run_ilc, IlcOutcome};
use coilc::Reference;
use indicatif::{ProgressBar, ProgressStyle};

use crate::cli::RunArgs;
use crate::results;

/// BEA margins `δ` (rad) of the ε study (paper Fig. 3) besides the main
/// run's: `ε = μ + δ` must stay within eq. 11's margin of the desired
/// trajectory (0.105 rad in the default experiment). These runs end at
/// their first accurate trial.
pub const EPS_STUDY_DELTAS: [f64; 2] = [0.01, 0.02];

pub use coilc::sim::MAX_TRIALS;

/// The parts of the default run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Part {
    /// The comparison with the main learning law.
    Main,
    /// The aggressive gain of the transient-growth study.
    TransientGrowth,
    /// BEA with another margin `δ` (index into [`EPS_STUDY_DELTAS`]).
    EpsilonStudy(usize),
}

impl Part {
    /// Folder and JSON key of the part.
    pub fn key(&self) -> &'static str {
        match self {
            Part::Main => "main",
            Part::TransientGrowth => "transient_growth",
            Part::EpsilonStudy(_) => "epsilon_study",
        }
    }
}

/// A trial kept for the figures: time, positions per joint, error norm.
#[derive(Debug, Clone)]
pub struct Trace {
    /// Trial index.
    pub trial: usize,
    /// Row times, s.
    pub t: Vec<f64>,
    /// Positions per joint (`q[j][row]`), rad.
    pub q: Vec<Vec<f64>>,
}

/// Everything one (part, method) run produced.
#[derive(Debug)]
pub struct MethodRun {
    /// Which part.
    pub part: Part,
    /// Which method.
    pub method: Method,
    /// The run's outcome (metrics per trial, summary, final input).
    pub outcome: IlcOutcome,
    /// Trials kept for plotting.
    pub traces: Vec<Trace>,
}

/// What the report needs besides the runs.
pub struct RunContext {
    /// The experiment's settings.
    pub exp: PaperExperiment,
    /// The desired trajectory.
    pub reference: Reference,
    /// Convergence diagnostic of the main law.
    pub diag_main: Diagnostic,
    /// Convergence diagnostic of the aggressive law.
    pub diag_aggr: Diagnostic,
}

/// Trials whose samples are written to `trial_NNN.csv` and kept for Fig. 5.
fn selected(trial: usize, trials: usize) -> bool {
    matches!(trial, 0..=5 | 10 | 15 | 20 | 30 | 40) || trial + 1 == trials
}

/// Runs the experiment and writes the report; progress on stderr, the
/// tables on `out`.
pub fn run(args: RunArgs, out: &mut dyn Write) -> Result<()> {
    let exp = experiment(&args)?;
    let reference = exp.reference().context("building the desired trajectory")?;
    let bounds = exp.bounds()?;

    // Refuse an inadmissible trajectory before any trial runs (SPEC §2).
    admissibility::check_bea(&reference, &bounds, exp.eps())
        .context("BEA admissibility (paper eq. 11)")?;
    admissibility::check_coilc(&reference, &bounds, exp.mu)
        .context("COILC admissibility (paper eq. 13)")?;
    let full = exp.table.full_box()?;
    admissibility::check_velocity(&reference, &full, 0.0)
        .context("desired velocities against Table 1 velocity limits")?;

    let diag_main = diagnostic(&exp, &exp.law, &reference)?;
    let diag_aggr = diagnostic(&exp, &exp.aggressive_law, &reference)?;
    for (name, d) in [("main law", &diag_main), ("aggressive law", &diag_aggr)] {
        if let Some(w) = d.warning() {
            eprintln!("warning: {name}: {w}");
        }
    }

    let out_dir = args.out.clone();
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("creating the results folder {}", out_dir.display()))?;

    let mut jobs: Vec<(Part, Method)> = [Part::Main, Part::TransientGrowth]
        .into_iter()
        .filter(|p| *p == Part::Main || !args.skip_transient_growth)
        .flat_map(|p| Method::ALL.into_iter().map(move |m| (p, m)))
        .collect();
    if !args.skip_epsilon_study {
        jobs.extend((0..EPS_STUDY_DELTAS.len()).map(|i| (Part::EpsilonStudy(i), Method::Bea)));
    }
    let bar = ProgressBar::new((jobs.len() * exp.trials) as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} trials {msg}",
        )
        .expect("valid template"),
    );
    if args.quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let started = std::time::Instant::now();
    let runs = run_jobs(
        &exp,
        &reference,
        &jobs,
        &out_dir,
        &bar,
        args.stop_when_accurate,
    )?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();

    let ctx = RunContext {
        exp,
        reference,
        diag_main,
        diag_aggr,
    };
    results::print_tables(out, &ctx, &runs)?;
    results::write_all(&out_dir, &ctx, &runs, elapsed)?;
    writeln!(
        out,
        "\n{} runs ({} trials) in {elapsed:.2} s; results in {}",
        runs.len(),
        runs.iter().map(|r| r.outcome.trials.len()).sum::<usize>(),
        out_dir.display()
    )?;
    writeln!(out, "report: {}", out_dir.join("report.html").display())?;
    Ok(())
}

/// The convergence diagnostic that fits the law (SPEC §2): eq. 3's `ρ` for
/// the acceleration-error signal, the linearised closed loop for D and PD
/// signals.
fn diagnostic(
    exp: &PaperExperiment,
    law: &LearningLaw,
    reference: &Reference,
) -> Result<Diagnostic> {
    Ok(match law.signal {
        LearningSignal::Acceleration { .. } => {
            acceleration_diagnostic(law, &exp.estimate(), &exp.truth()?, reference)?
        }
        LearningSignal::D { .. } | LearningSignal::Pd { .. } => {
            let ctl = exp.controller()?;
            linearised_loop_diagnostic(law, &ctl.kp, &ctl.kd, exp.h)?
        }
    })
}

/// The default experiment with the command line's overrides applied; each
/// refusal names its flag.
fn experiment(args: &RunArgs) -> Result<PaperExperiment> {
    let positive = |name: &str, v: f64| -> Result<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            bail!("{name} must be positive and finite, got {v}")
        }
    };
    let mut exp = PaperExperiment::default();
    if let Some(n) = args.trials {
        if !(1..=MAX_TRIALS).contains(&n) {
            bail!("--trials must be between 1 and {MAX_TRIALS}, got {n}");
        }
        exp.trials = n;
    }
    if let Some(w) = args.omega_n {
        exp = exp.with_bandwidth(positive("--omega-n", w)?, 1.0);
    }
    if let Some(p) = args.payload {
        if !(p.is_finite() && p >= 0.0) {
            bail!("--payload must be a finite mass ≥ 0 kg, got {p}");
        }
        exp.payload_kg = p;
    }
    if let Some(t) = args.tool {
        if !t.is_finite() {
            bail!("--tool must be finite, got {t}");
        }
        exp.payload_offset[2] = t;
    }
    if let Some(m) = args.mu {
        exp.mu = positive("--mu", m)?;
    }
    if let Some(d) = args.delta {
        exp.delta = positive("--delta", d)?;
    }
    if let Some(n) = args.substeps {
        if n == 0 {
            bail!("--substeps must be at least 1");
        }
        exp.sim.substeps = n;
    }
    Ok(exp)
}

/// Runs every (part, method) job on a small pool of threads (one simulator
/// per thread, nothing shared but the read-only settings); results come
/// back in job order.
fn run_jobs(
    exp: &PaperExperiment,
    reference: &Reference,
    jobs: &[(Part, Method)],
    out_dir: &Path,
    bar: &ProgressBar,
    stop_when_accurate: bool,
) -> Result<Vec<MethodRun>> {
    // Longest jobs first (standard ILC always runs full-length trials,
    // BEA's early trials are short), so two threads finish together.
    let cost = |m: Method| match m {
        Method::Standard => 0,
        Method::Coilc => 1,
        Method::Bea | Method::CoilcBraking => 2,
    };
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&i| cost(jobs[i].1));
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<Result<MethodRun>>>> =
        jobs.iter().map(|_| Mutex::new(None)).collect();
    let workers = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(jobs.len())
        .max(1);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                while let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let (part, method) = jobs[i];
                    let r = run_one(
                        exp,
                        reference,
                        part,
                        method,
                        out_dir,
                        bar,
                        stop_when_accurate,
                    );
                    *slots[i].lock().expect("no poisoned slot") = Some(r);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| {
            m.into_inner()
                .expect("no poisoned slot")
                .expect("every job ran")
        })
        .collect()
}

fn run_one(
    exp: &PaperExperiment,
    reference: &Reference,
    part: Part,
    method: Method,
    out_dir: &Path,
    bar: &ProgressBar,
    stop_when_accurate: bool,
) -> Result<MethodRun> {
    let study;
    let exp = match part {
        Part::EpsilonStudy(i) => {
            study = PaperExperiment {
                delta: EPS_STUDY_DELTAS[i],
                ..exp.clone()
            };
            &study
        }
        _ => exp,
    };
    let settings = exp.settings(method, part == Part::TransientGrowth)?;
    // The ε study asks how fast BEA converges for each ε: its runs end at
    // the first accurate trial (the main runs spend the whole budget, as
    // the paper did).
    let settings = settings
        .with_stop_when_accurate(stop_when_accurate || matches!(part, Part::EpsilonStudy(_)));
    let mut sim = exp.simulator()?;
    let dir = method_dir(out_dir, part, method);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut traces = Vec::new();
    let mut io_error: Option<anyhow::Error> = None;
    let mut kept_accurate = false;
    let outcome = run_ilc(
        &mut sim,
        reference,
        &settings,
        &exp.u0()?,
        |trial, record: &TrialRecord, m: &TrialMetrics, _u| {
            bar.inc(1);
            let first_accurate = !kept_accurate && m.is_accurate(exp.mu);
            kept_accurate |= first_accurate;
            if selected(trial, exp.trials) || first_accurate {
                let path = dir.join(format!("trial_{trial:03}.csv"));
                if let Err(e) = results::write_trial_csv(&path, record) {
                    io_error.get_or_insert(e);
                }
                traces.push(Trace {
                    trial,
                    t: record.t()[..record.len()].to_vec(),
                    q: (0..record.dof())
                        .map(|j| (0..record.len()).map(|k| record.q().get(k, j)).collect())
                        .collect(),
                });
            }
        },
    )
    .with_context(|| format!("{} run of {}", part.key(), method.as_str()))?;
    if let Some(e) = io_error {
        return Err(e);
    }
    results::write_trials_csv(&dir.join("trials.csv"), &outcome.trials)?;
    results::write_input_csv(&dir.join("learned_input.csv"), &outcome.u, exp.h)?;
    Ok(MethodRun {
        part,
        method,
        outcome,
        traces,
    })
}

/// `DIR/METHOD` for the main part, `DIR/transient_growth/METHOD` for the
/// other.
pub fn method_dir(out: &Path, part: Part, method: Method) -> PathBuf {
    match part {
        Part::Main => out.join(method.as_str()),
        Part::TransientGrowth => out.join("transient_growth").join(method.as_str()),
        Part::EpsilonStudy(i) => out
            .join("epsilon_study")
            .join(format!("delta_{:.3}", EPS_STUDY_DELTAS[i]))
            .join(method.as_str()),
    }
}
