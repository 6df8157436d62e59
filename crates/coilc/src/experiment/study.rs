//! Running a study: many scenarios on all cores. [`run_sweep`] is the one
//! runner of sweeps, used by `coilc sweep`, the Python `coilc.sweep` and
//! anything else that runs a [`Scenarios`] source; [`super::run_plan`] stays
//! the runner of one experiment.
//!
//! Parallelism is over scenarios (`rayon`, one scenario per task, its
//! methods one after another on one worker): with hundreds of scenarios
//! every core is busy, and a scenario's result depends on its index alone,
//! never on the thread or shard that ran it. The runner writes nothing:
//! each finished scenario goes to the caller's `on_scenario` (which appends
//! it to a journal, say), and a resumed study passes the scenarios its
//! journal already holds as `skip`.

use std::collections::BTreeSet;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use super::build::Plan;
use super::load::Problems;
use super::spec::StallSpec;
use super::sweep::{run_scenario, MethodRow, ScenarioInfo, Sweep};
use crate::error::Error;
use crate::ilc::TrialRecord;

/// Largest number of worker threads.
pub const MAX_THREADS: usize = 1024;

/// A numbered set of scenarios (a [`Sweep`] is one).
pub trait Scenarios: Sync {
    /// Number of scenarios (indices `0 … count − 1`).
    fn count(&self) -> usize;
    /// The swept values of scenario `index` and its checked plan, or every
    /// problem that stops it from running.
    fn scenario(&self, index: usize) -> (ScenarioInfo, std::result::Result<Plan, Problems>);
    /// The methods every scenario runs, in order (the rows a scenario whose
    /// plan does not build gets, each with the problems as `status`).
    fn methods(&self) -> Vec<String>;
    /// The stall detector's settings.
    fn stall(&self) -> &StallSpec;
    /// Whether scenario `index`'s last trials are kept whole.
    fn keep(&self, index: usize) -> bool;
}

impl Scenarios for Sweep {
    fn count(&self) -> usize {
        self.scenarios
    }

    fn scenario(&self, index: usize) -> (ScenarioInfo, std::result::Result<Plan, Problems>) {
        Sweep::scenario(self, index)
    }

    fn methods(&self) -> Vec<String> {
        self.base_plan()
            .map(|p| main_methods(&p))
            .unwrap_or_default()
    }

    fn stall(&self) -> &StallSpec {
        &self.spec.stall
    }

    fn keep(&self, index: usize) -> bool {
        self.spec.keep_scenarios.contains(&index)
    }
}

/// The methods of a plan's comparison part (`main`, else the first part),
/// in job order: the rows of each of its scenarios.
pub fn main_methods(plan: &Plan) -> Vec<String> {
    let part = plan
        .parts
        .iter()
        .position(|p| p.key == super::MAIN_PART)
        .unwrap_or(0);
    plan.jobs
        .iter()
        .filter(|j| j.part == part)
        .map(|j| j.method.as_str().to_string())
        .collect()
}

/// Which scenarios a run of `count` scenarios owns under shard `(i, n)`:
/// those with `index mod n = i` (all without a shard).
pub fn shard_indices(count: usize, shard: Option<(usize, usize)>) -> Vec<usize> {
    (0..count)
        .filter(|s| shard.is_none_or(|(i, n)| s % n == i))
        .collect()
}

/// How to run a study.
#[derive(Default)]
pub struct StudyOptions<'a> {
    /// Worker threads, 1 … [`MAX_THREADS`] (default: all cores).
    pub threads: Option<usize>,
    /// Shard `(i, n)`, `i < n`: only scenarios with `index mod n = i`.
    pub shard: Option<(usize, usize)>,
    /// Scenarios already finished (read back from a journal): not run
    /// again.
    pub skip: BTreeSet<usize>,
    /// Set from another thread (a Ctrl-C handler) to stop: the scenarios
    /// in flight finish, no new one starts.
    pub cancel: Option<&'a AtomicBool>,
}

/// Where a study stands, passed to the progress callback after each
/// scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StudyProgress {
    /// Scenarios this run finished so far.
    pub done: usize,
    /// Scenarios this run has to run (its shard less `skip`).
    pub total: usize,
    /// Of `done`, scenarios with a method whose status is not `ok` (a plan
    /// that does not build, a non-finite state, a diverged run).
    pub failures: usize,
    /// Wall time since the run started, s.
    pub elapsed_s: f64,
}

impl StudyProgress {
    /// Scenarios per second so far (0 before the first).
    pub fn rate(&self) -> f64 {
        if self.elapsed_s > 0.0 {
            self.done as f64 / self.elapsed_s
        } else {
            0.0
        }
    }

    /// Estimated seconds left at the rate so far (`None` before the first
    /// scenario).
    pub fn eta_s(&self) -> Option<f64> {
        let r = self.rate();
        (r > 0.0).then(|| (self.total - self.done.min(self.total)) as f64 / r)
    }
}

/// One finished scenario.
#[derive(Debug, Clone)]
pub struct ScenarioOutput {
    /// Its index, swept values and redraws.
    pub info: ScenarioInfo,
    /// One row per method ([`Scenarios::methods`] order when the plan did
    /// not build).
    pub rows: Vec<MethodRow>,
    /// `(method, last trial)` of a kept scenario.
    pub kept: Vec<(String, TrialRecord)>,
}

/// What a study run did.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyDone {
    /// The scenarios of the shard, in index order.
    pub mine: Vec<usize>,
    /// The scenarios this run finished.
    pub ran: usize,
    /// Of those, scenarios with a failed method.
    pub failures: usize,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Whether `cancel` stopped it before every scenario ran.
    pub cancelled: bool,
}

/// One line of text from the problems that ended a scenario.
fn one_line(s: &str) -> String {
    s.lines().map(str::trim).collect::<Vec<_>>().join("; ")
}

/// Runs scenario `index` of `src`: its methods, or, when its plan does not
/// build, one row per method carrying the problems as `status`.
pub fn run_one<S: Scenarios + ?Sized>(src: &S, index: usize, methods: &[String]) -> ScenarioOutput {
    let (info, plan) = src.scenario(index);
    match plan {
        Ok(plan) => {
            let res = run_scenario(&plan, src.stall(), src.keep(index));
            ScenarioOutput {
                info,
                rows: res.rows,
                kept: res.kept,
            }
        }
        Err(p) => {
            let status = one_line(&p.to_string());
            let rows = methods
                .iter()
                .map(|m| MethodRow::failed(m, status.clone()))
                .collect();
            ScenarioOutput {
                info,
                rows,
                kept: Vec::new(),
            }
        }
    }
}

/// Runs the scenarios of `src` that `opts` selects on a `rayon` pool.
/// `on_scenario` receives each finished scenario (from worker threads, in
/// no particular order); the first `Err` from it stops the study
/// (scenarios in flight finish) and is returned. `progress` is called after
/// each `on_scenario`, one call at a time. Bad options are an
/// [`Error::InvalidParameter`] converted into `E`.
pub fn run_sweep<S, E, F, P>(
    src: &S,
    opts: &StudyOptions,
    on_scenario: F,
    progress: P,
) -> std::result::Result<StudyDone, E>
where
    S: Scenarios + ?Sized,
    E: From<Error> + Send,
    F: Fn(ScenarioOutput) -> std::result::Result<(), E> + Sync,
    P: Fn(StudyProgress) + Sync,
{
    if let Some(n) = opts.threads {
        if !(1..=MAX_THREADS).contains(&n) {
            return Err(Error::InvalidParameter {
                name: "threads".into(),
                reason: format!("must be 1 … {MAX_THREADS}, got {n}"),
            }
            .into());
        }
    }
    if let Some((i, n)) = opts.shard {
        if n == 0 || i >= n {
            return Err(Error::InvalidParameter {
                name: "shard".into(),
                reason: format!("({i}, {n}): needs n ≥ 1 and 0 ≤ i < n"),
            }
            .into());
        }
    }
    let mine = shard_indices(src.count(), opts.shard);
    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|i| !opts.skip.contains(i))
        .collect();
    let methods = src.methods();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| {
            E::from(Error::InvalidParameter {
                name: "threads".into(),
                reason: format!("cannot start the worker threads: {e}"),
            })
        })?;
    let started = Instant::now();
    let cancelled = || opts.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let done = AtomicUsize::new(0);
    let failures = AtomicUsize::new(0);
    let hook_err: Mutex<Option<E>> = Mutex::new(None);
    let stopped = AtomicBool::new(false);
    // `progress` is called under this lock, so its calls are ordered and
    // `done` never goes backwards from the caller's point of view.
    let report = Mutex::new(());
    pool.install(|| {
        todo.par_iter().with_max_len(1).for_each(|&i| {
            if cancelled() || stopped.load(Ordering::Relaxed) {
                return;
            }
            let out = run_one(src, i, &methods);
            let failed = out.rows.iter().any(|r| r.status != "ok");
            if let Err(e) = on_scenario(out) {
                stopped.store(true, Ordering::Relaxed);
                if let Ok(mut h) = hook_err.lock() {
                    h.get_or_insert(e);
                }
                return;
            }
            let _guard = report.lock();
            let f =
                failures.fetch_add(usize::from(failed), Ordering::Relaxed) + usize::from(failed);
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(StudyProgress {
                done: d,
                total: todo.len(),
                failures: f,
                elapsed_s: started.elapsed().as_secs_f64(),
            });
        });
    });
    if let Some(e) = hook_err.into_inner().ok().flatten() {
        return Err(e);
    }
    let ran = done.into_inner();
    Ok(StudyDone {
        mine,
        ran,
        failures: failures.into_inner(),
        wall_time_s: started.elapsed().as_secs_f64(),
        cancelled: ran < todo.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::load::Problem;

    /// Scenarios whose plans never build: the runner's bookkeeping without
    /// a simulation.
    struct Refused {
        n: usize,
        stall: StallSpec,
    }

    impl Scenarios for Refused {
        fn count(&self) -> usize {
            self.n
        }
        fn scenario(&self, index: usize) -> (ScenarioInfo, std::result::Result<Plan, Problems>) {
            let info = ScenarioInfo {
                index,
                values: vec![format!("{index}")],
                redraws: 0,
            };
            let p = Problem {
                origin: "test".into(),
                location: None,
                key: None,
                message: format!("no plan for {index}\nsecond line"),
            };
            (info, Err(Problems(vec![p])))
        }
        fn methods(&self) -> Vec<String> {
            vec!["standard".into(), "coilc".into()]
        }
        fn stall(&self) -> &StallSpec {
            &self.stall
        }
        fn keep(&self, _: usize) -> bool {
            false
        }
    }

    fn src(n: usize) -> Refused {
        Refused {
            n,
            stall: StallSpec {
                min_advance_s: 0.1,
                trials: 3,
            },
        }
    }

    fn run(
        src: &Refused,
        opts: &StudyOptions,
    ) -> (StudyDone, Vec<ScenarioOutput>, Vec<StudyProgress>) {
        let got = Mutex::new(Vec::new());
        let seen = Mutex::new(Vec::new());
        let done = run_sweep::<_, Error, _, _>(
            src,
            opts,
            |s| {
                got.lock().unwrap().push(s);
                Ok(())
            },
            |p| seen.lock().unwrap().push(p),
        )
        .unwrap();
        let mut got = got.into_inner().unwrap();
        got.sort_by_key(|s| s.info.index);
        (done, got, seen.into_inner().unwrap())
    }

    #[test]
    fn shards_split_the_scenarios_once_each_and_skip_is_not_rerun() {
        let s = src(10);
        let mut all = Vec::new();
        for i in 0..3 {
            let opts = StudyOptions {
                threads: Some(2),
                shard: Some((i, 3)),
                ..StudyOptions::default()
            };
            let (done, got, _) = run(&s, &opts);
            assert_eq!(
                done.mine,
                (0..10).filter(|k| k % 3 == i).collect::<Vec<_>>()
            );
            assert_eq!(done.ran, done.mine.len());
            assert!(!done.cancelled);
            all.extend(got.iter().map(|g| g.info.index));
        }
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        let opts = StudyOptions {
            skip: [0, 2, 9].into_iter().collect(),
            ..StudyOptions::default()
        };
        let (done, got, _) = run(&s, &opts);
        let idx: Vec<usize> = got.iter().map(|g| g.info.index).collect();
        assert_eq!(idx, [1, 3, 4, 5, 6, 7, 8]);
        assert_eq!((done.ran, done.mine.len()), (7, 10));
    }

    #[test]
    fn a_refused_plan_gives_every_method_a_one_line_status_and_counts_as_failed() {
        let (done, got, seen) = run(&src(4), &StudyOptions::default());
        assert_eq!(done.failures, 4);
        for g in &got {
            let methods: Vec<&str> = g.rows.iter().map(|r| r.method.as_str()).collect();
            assert_eq!(methods, ["standard", "coilc"]);
            for r in &g.rows {
                assert!(!r.status.contains('\n'), "{}", r.status);
                assert!(r
                    .status
                    .contains(&format!("no plan for {}; second line", g.info.index)));
            }
        }
        // Progress: one call per scenario, done counting 1, 2, 3, 4.
        let d: Vec<usize> = seen.iter().map(|p| p.done).collect();
        assert_eq!(d, [1, 2, 3, 4]);
        assert!(seen.iter().all(|p| p.total == 4 && p.failures == p.done));
    }

    #[test]
    fn cancel_stops_before_new_scenarios_and_hook_errors_stop_the_study() {
        let stop = AtomicBool::new(true);
        let opts = StudyOptions {
            cancel: Some(&stop),
            ..StudyOptions::default()
        };
        let (done, got, _) = run(&src(5), &opts);
        assert!(got.is_empty());
        assert!(done.cancelled && done.ran == 0);
        /// A caller's own error type.
        #[derive(Debug, PartialEq)]
        struct Disk(String);
        impl From<Error> for Disk {
            fn from(e: Error) -> Self {
                Disk(e.to_string())
            }
        }
        let r = run_sweep(
            &src(5),
            &StudyOptions {
                threads: Some(1),
                ..StudyOptions::default()
            },
            |s| Err(Disk(format!("disk full at {}", s.info.index))),
            |_| {},
        );
        assert_eq!(r.unwrap_err(), Disk("disk full at 0".into()));
    }

    #[test]
    fn bad_threads_and_shards_are_refused_by_name() {
        for opts in [
            StudyOptions {
                threads: Some(0),
                ..StudyOptions::default()
            },
            StudyOptions {
                shard: Some((3, 3)),
                ..StudyOptions::default()
            },
        ] {
            let e = run_sweep::<_, Error, _, _>(&src(2), &opts, |_| Ok(()), |_| {}).unwrap_err();
            assert!(matches!(e, Error::InvalidParameter { .. }), "{e}");
        }
    }
}
