//! Running a [`Plan`]: every job on a small pool of threads (one simulator
//! per thread, nothing shared but the read-only plan), results in job order.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use crate::error::{Error, Result};
use crate::ilc::{LearningState, Method, TrialRecord};
use crate::sim::{run_ilc_with, IlcOutcome, RunHooks, Simulator};

use super::build::Plan;
use super::spec::KeptTrials;

/// A trial kept whole (every recorded row), for per-sample files and
/// figures.
#[derive(Debug, Clone)]
pub struct KeptTrial {
    /// Trial index.
    pub trial: usize,
    /// The trial as recorded (rows `0 … K` plus the stop row).
    pub record: TrialRecord,
    /// Per workspace constraint (in [`crate::ilc::Workspace::constraints`]
    /// order of [`super::PlanWorkspace::measured`]), the constrained
    /// point's clearance at every recorded row, m (positive: allowed;
    /// len `record.len()` each). Empty without workspace constraints.
    pub workspace_clearance_m: Vec<Vec<f64>>,
}

/// The clearance (m) of every constraint of `workspace` at every row of
/// `record`, per constraint (empty when `workspace` is).
pub fn workspace_clearances(
    workspace: &crate::ilc::Workspace,
    record: &TrialRecord,
) -> Result<Vec<Vec<f64>>> {
    let mut out = vec![Vec::with_capacity(record.len()); workspace.len()];
    if workspace.is_empty() {
        return Ok(out);
    }
    let mut c = vec![0.0; workspace.len()];
    for k in 0..record.len() {
        workspace.clearances(record.q().sample(k), &mut c)?;
        for (o, &x) in out.iter_mut().zip(&c) {
            o.push(x);
        }
    }
    Ok(out)
}

/// What one job produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Index into [`Plan::jobs`].
    pub job: usize,
    /// Index into [`Plan::parts`].
    pub part: usize,
    /// The method.
    pub method: Method,
    /// BEA margin `δ`, rad.
    pub delta: f64,
    /// BEA tube radius `ε`, rad.
    pub eps: f64,
    /// Per-trial metrics, summary and the learned input.
    pub outcome: IlcOutcome,
    /// The trials kept whole: per `[output] trials`, every trial, the
    /// [`keep_trial`] selection, or (`none`) only those the trajectory
    /// figures draw (which then get no file).
    pub kept: Vec<KeptTrial>,
}

/// Everything a plan's run produced, in job order.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// One result per job.
    pub runs: Vec<RunResult>,
    /// Wall-clock time of the run, s (the only field that is not a result).
    pub wall_time_s: f64,
}

impl Outcome {
    /// The runs of part `part`, in job order.
    pub fn part(&self, part: usize) -> impl Iterator<Item = &RunResult> {
        self.runs.iter().filter(move |r| r.part == part)
    }
}

/// Called after every update of job `job` with its learning state (to save
/// it, atomically, so that a crash loses nothing learned); an `Err` ends
/// the job with [`Error::Hook`].
pub type SaveState<'a> =
    dyn Fn(usize, &LearningState) -> std::result::Result<(), String> + Sync + 'a;

/// How to run a plan.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Worker threads (default: the available parallelism).
    pub threads: Option<usize>,
    /// Set from another thread (a Ctrl-C handler) to stop: every job ends
    /// after the trial it is running, and the run returns
    /// [`Error::Cancelled`].
    pub cancel: Option<&'a AtomicBool>,
    /// Receives each job's learning state after every update.
    pub save_state: Option<&'a SaveState<'a>>,
    /// Saved states to resume from, indexed by job (`None`: start at trial
    /// 0); a state that does not belong to its job is refused.
    pub resume: Vec<Option<LearningState>>,
}

impl std::fmt::Debug for RunOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("threads", &self.threads)
            .field("cancel", &self.cancel.is_some())
            .field("save_state", &self.save_state.is_some())
            .field(
                "resume",
                &self.resume.iter().filter(|r| r.is_some()).count(),
            )
            .finish()
    }
}

/// A file-name-safe name of job `job` of `plan`, unique within the plan:
/// `PART-METHOD`, with `-delta_D` in a study over δ (for saved states).
pub fn job_key(plan: &Plan, job: usize) -> String {
    let j = &plan.jobs[job];
    let part = &plan.parts[j.part].key;
    if j.in_delta_study {
        format!("{part}-delta_{:.3}-{}", j.delta, j.method)
    } else {
        format!("{part}-{}", j.method)
    }
}

/// The message the cancel hook ends a job with.
const CANCELLED: &str = "cancelled";

/// Whether trial `trial` of a run of `trials` is kept whole (`[output]
/// trials = "selected"`): the last and the first accurate one
/// (`first_accurate`); in the main comparison (`detailed`) also trials 0,
/// 1, 2, 5 and 10, which the trajectory figures draw. (The other parts'
/// figures are per-trial numbers; their trial 0 is the main comparison's
/// when the law is the same, and keeping it would double a results folder's
/// size.)
pub fn keep_trial(trial: usize, trials: usize, first_accurate: bool, detailed: bool) -> bool {
    trial + 1 == trials || first_accurate || (detailed && matches!(trial, 0 | 1 | 2 | 5 | 10))
}

/// Runs every job of `plan`; `progress(job, trial)` is called after each
/// trial (from worker threads). A job whose simulated state becomes
/// non-finite, or whose error grows tenfold, is not an error: its
/// [`IlcOutcome::status`] says where it diverged, its result holds the
/// trials that ran, and the other jobs run on. Any other error ends the run
/// (jobs in flight finish).
pub fn run_plan<F>(plan: &Plan, opts: &RunOptions, progress: F) -> Result<Outcome>
where
    F: Fn(usize, usize) + Sync,
{
    let started = Instant::now();
    let jobs = &plan.jobs;
    // Longest jobs first (standard ILC always runs full-length trials,
    // BEA's early trials are short), so the threads finish together.
    let cost = |m: Method| match m {
        Method::Standard => 0,
        Method::Coilc => 1,
        Method::Bea | Method::CoilcBraking => 2,
    };
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&i| cost(jobs[i].method));
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let slots: Vec<Mutex<Option<Result<RunResult>>>> =
        jobs.iter().map(|_| Mutex::new(None)).collect();
    let workers = opts
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, jobs.len().max(1));
    let cancelled = || opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                while let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                    if cancelled() || failed.load(Ordering::Relaxed) {
                        break;
                    }
                    let r = run_job(plan, i, opts, &progress);
                    if r.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    if let Ok(mut slot) = slots[i].lock() {
                        *slot = Some(r);
                    }
                }
            });
        }
    });
    let mut runs = Vec::with_capacity(jobs.len());
    let mut first_error = None;
    for slot in slots {
        match slot.into_inner().ok().flatten() {
            Some(Ok(r)) => runs.push(r),
            // A job ended by Ctrl-C, or never started.
            Some(Err(Error::Cancelled { .. })) | None => {}
            Some(Err(e)) => {
                first_error.get_or_insert(e);
            }
        }
    }
    if let Some(e) = first_error {
        return Err(e);
    }
    if runs.len() < jobs.len() {
        return Err(Error::Cancelled {
            finished: runs.len(),
            total: jobs.len(),
        });
    }
    Ok(Outcome {
        runs,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

fn run_job<F: Fn(usize, usize)>(
    plan: &Plan,
    i: usize,
    opts: &RunOptions,
    progress: &F,
) -> Result<RunResult> {
    let job = &plan.jobs[i];
    let mut sim = Simulator::new(
        plan.truth.clone(),
        plan.estimate.clone(),
        plan.controller.clone(),
        plan.sim.clone(),
    )?;
    let trials = job.settings.trials();
    let detailed = plan.parts[job.part].key == super::MAIN_PART;
    let policy = plan.resolved.output.trials;
    let mut kept = Vec::new();
    let mut kept_error = None;
    let mut seen_accurate = false;
    let mut hooks = RunHooks::new()
        .observer(|trial, record, m, _u| {
            progress(i, trial);
            let first_accurate = !seen_accurate && m.is_accurate(plan.mu);
            seen_accurate |= first_accurate;
            let keep = match policy {
                KeptTrials::All => true,
                KeptTrials::Selected => keep_trial(trial, trials, first_accurate, detailed),
                // The trajectory figures still draw theirs.
                KeptTrials::None => detailed && matches!(trial, 0 | 1 | 2 | 5 | 10),
            };
            if keep {
                // The same workspace every trial's metrics were measured
                // against (the simulated arm's), so figure and summary agree.
                match workspace_clearances(job.settings.workspace(), record) {
                    Ok(c) => kept.push(KeptTrial {
                        trial,
                        record: record.clone(),
                        workspace_clearance_m: c,
                    }),
                    Err(e) => {
                        kept_error.get_or_insert(e);
                    }
                }
            }
        })
        .on_update(|state| {
            if let Some(save) = opts.save_state {
                save(i, state)?;
            }
            // Ctrl-C ends the job at a trial boundary.
            if opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(CANCELLED.into());
            }
            Ok(())
        });
    if let Some(Some(state)) = opts.resume.get(i) {
        hooks = hooks.resume(state.clone());
    }
    let outcome = run_ilc_with(&mut sim, &plan.reference, &job.settings, &plan.u0, hooks).map_err(
        |e| match e {
            Error::Hook { ref message, .. } if message == CANCELLED => Error::Cancelled {
                finished: 0,
                total: 0,
            },
            e => Error::Job {
                part: plan.parts[job.part].key.clone(),
                method: job.method.as_str(),
                source: Box::new(e),
            },
        },
    )?;
    if let Some(e) = kept_error {
        return Err(Error::Job {
            part: plan.parts[job.part].key.clone(),
            method: job.method.as_str(),
            source: Box::new(e),
        });
    }
    Ok(RunResult {
        job: i,
        part: job.part,
        method: job.method,
        delta: job.delta,
        eps: job.eps,
        outcome,
        kept,
    })
}
