//! Studies over many scenarios (`coilc sweep`): a scenario is the base
//! experiment with some keys set on its parsed document, exactly as
//! `--set KEY=VALUE` sets them, so every scenario meets every check a file
//! meets ([`super::build`]).
//!
//! Scenario `i` of a sweep with grid axes `a_0 … a_{m−1}` (sizes
//! `n_0 … n_{m−1}`) and `draws` Monte Carlo draws per grid point is grid
//! point `g = i / draws` (axis 0 slowest) and draw `i mod draws`. Its
//! random numbers come from a SplitMix64 generator (Steele, Lea & Flood,
//! "Fast splittable pseudorandom number generators", OOPSLA 2014) seeded
//! with `seed ⊕ mix(i)`, where `mix` is SplitMix64's output function: a
//! scenario's draws depend on the sweep seed and its index alone, never
//! on the thread or shard that runs it.

use toml::Value;

use super::build::{build, build_with, Plan};
use super::load::{parse, parse_with_values, KeyPath, Problem, Problems, Source};
use super::spec::{Distribution, Experiment, RandomKey, StallSpec, SweepSpec};
use crate::ilc::metrics::TrialMetrics;
use crate::ilc::{Method, TrialRecord};
use crate::sim::{run_ilc, Simulator};

/// Largest number of scenarios in one sweep (a larger study is several
/// sweeps; the journal and the summary stay small).
pub const MAX_SCENARIOS: usize = 10_000_000;

pub use crate::ilc::metrics::DIVERGENCE_FACTOR;

/// SplitMix64's output function (a bijection of `u64`).
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The SplitMix64 generator: state `s ← s + 0x9E3779B97F4A7C15`, output
/// `mix64(s)`.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator with state `seed`.
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// The generator of scenario `index` of a sweep with seed `seed`:
    /// state `seed ⊕ mix64(index)`.
    pub fn for_scenario(seed: u64, index: usize) -> Self {
        Self::new(seed ^ mix64(index as u64))
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.state)
    }

    /// Uniform on `[0, 1)` with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller: `sqrt(−2 ln u₁) cos(2π u₂)`, `u₁ ∈ (0, 1]`).
    pub fn next_normal(&mut self) -> f64 {
        let u1 = 1.0 - self.next_f64();
        let u2 = self.next_f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A checked sweep: the base file, its overrides and its `sweep` section.
#[derive(Debug, Clone)]
pub struct Sweep {
    origin: String,
    text: String,
    overrides: Vec<String>,
    base_dir: std::path::PathBuf,
    /// The base experiment (with `--set` overrides), every default filled in.
    pub base: Experiment,
    /// The sweep section.
    pub spec: SweepSpec,
    grid_keys: Vec<KeyPath>,
    random_keys: Vec<KeyPath>,
    /// Number of scenarios.
    pub scenarios: usize,
}

/// One scenario's swept values and how many draws were refused.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioInfo {
    /// Scenario index.
    pub index: usize,
    /// The swept values in [`Sweep::columns`] order, as written in the
    /// journal (numbers in shortest round-trip form).
    pub values: Vec<String>,
    /// Draws the plan's checks refused before this one.
    pub redraws: usize,
}

/// One method's result in one scenario (a journal row).
#[derive(Debug, Clone, PartialEq)]
pub struct MethodRow {
    /// `standard`, `bea`, `coilc`, `coilc_braking`.
    pub method: String,
    /// First accurate trial (from 0), if any.
    pub first_accurate_trial: Option<usize>,
    /// The first later trial that was not accurate, if any
    /// ([`crate::ilc::metrics::RunSummary::accuracy_lost_at_trial`]; not a
    /// journal column: `coilc tune` ranks a law that loses accuracy below
    /// every law that keeps it).
    pub accuracy_lost_at_trial: Option<usize>,
    /// Robot time until accuracy, s.
    pub robot_time_s: Option<f64>,
    /// Samples outside the position box, all trials.
    pub violations: usize,
    /// Samples over a velocity limit, all trials.
    pub velocity_violations: usize,
    /// Samples with some constrained point outside its `[[workspace]]`
    /// region, all trials (0 without workspace constraints; the journal
    /// has the column only when the base experiment has constraints).
    pub workspace_violations: usize,
    /// Trials stopped before `T`.
    pub early_stops: usize,
    /// Samples at a torque limit, all trials (not a journal column; `coilc
    /// tune` names saturation as what limits a law).
    pub saturated_samples: usize,
    /// `sup_t ‖e‖₂` of the last trial, rad.
    pub final_max_error_rad: Option<f64>,
    /// Whether the stall detector flagged the run.
    pub stalled: bool,
    /// `ok`, `diverged at trial …: …` ([`crate::ilc::metrics::RunStatus`]),
    /// or the error that ended the run.
    pub status: String,
}

impl MethodRow {
    /// The row of `method` in a scenario that did not run it: no trial,
    /// `status` says why.
    pub fn failed(method: &str, status: String) -> Self {
        Self {
            method: method.to_string(),
            first_accurate_trial: None,
            accuracy_lost_at_trial: None,
            robot_time_s: None,
            violations: 0,
            velocity_violations: 0,
            workspace_violations: 0,
            early_stops: 0,
            saturated_samples: 0,
            final_max_error_rad: None,
            stalled: false,
            status,
        }
    }
}

fn number_text(v: &Value) -> String {
    match v {
        Value::Float(x) => format!("{x}"),
        Value::Integer(i) => format!("{i}"),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl Sweep {
    /// Parses `text` (named `origin`) with `overrides` and checks its
    /// `sweep` section and its base experiment (the plan of the base must
    /// build). `base_dir` is where relative files are found.
    pub fn parse(
        origin: &str,
        text: &str,
        overrides: &[String],
        base_dir: &std::path::Path,
    ) -> Result<Self, Problems> {
        let (base, src) = parse(origin, text, overrides)?;
        let Some(spec) = base.sweep.clone() else {
            return Err(Problems(vec![src.problem(
                None,
                "has no `sweep` section; `coilc run` runs a single experiment",
            )]));
        };
        let mut problems = Vec::new();
        let key = |k: &str| KeyPath::parse("sweep").map(|p| p.key(k));
        let grid_keys = check_keys(
            &src,
            "grid",
            spec.grid.iter().map(|a| a.key.as_str()),
            &mut problems,
        );
        let random_keys = check_keys(
            &src,
            "random",
            spec.random.iter().map(|r| r.key.as_str()),
            &mut problems,
        );
        for (i, a) in spec.grid.iter().enumerate() {
            if a.values.is_empty() {
                problems.push(src.problem(
                    key("grid").map(|k| k.index(i).key("values")),
                    "is empty; a grid axis needs at least one value",
                ));
            }
        }
        for (i, r) in spec.random.iter().enumerate() {
            if let Err(m) = check_distribution(r) {
                problems.push(src.problem(key("random").map(|k| k.index(i)), m));
            }
        }
        let mut all: Vec<String> = spec.grid.iter().map(|a| a.key.clone()).collect();
        all.extend(spec.random.iter().map(|r| r.key.clone()));
        for (i, k) in all.iter().enumerate() {
            if all[..i].contains(k) {
                problems.push(src.problem(key("grid"), format!("sweeps `{k}` twice")));
            }
        }
        if spec.draws == 0 {
            problems.push(src.problem(key("draws"), "must be at least 1"));
        }
        if spec.draws > 1 && spec.random.is_empty() {
            problems.push(src.problem(
                key("draws"),
                "is above 1 but no key is drawn (`[[sweep.random]]`); the draws would be identical",
            ));
        }
        if !(spec.stall.min_advance_s.is_finite() && spec.stall.min_advance_s > 0.0) {
            problems.push(src.problem(
                key("stall").map(|k| k.key("min_advance_s")),
                "must be a positive number of seconds",
            ));
        }
        if spec.stall.trials == 0 {
            problems.push(src.problem(key("stall").map(|k| k.key("trials")), "must be at least 1"));
        }
        let scenarios = spec.grid.iter().try_fold(spec.draws.max(1), |n, a| {
            n.checked_mul(a.values.len().max(1))
        });
        let scenarios = match scenarios {
            Some(n) if n <= MAX_SCENARIOS => n,
            _ => {
                problems.push(src.problem(
                    key("grid"),
                    format!("gives more than {MAX_SCENARIOS} scenarios; split the study"),
                ));
                0
            }
        };
        for (i, &k) in spec.keep_scenarios.iter().enumerate() {
            if k >= scenarios {
                problems.push(src.problem(
                    key("keep_scenarios").map(|p| p.index(i)),
                    format!(
                        "is scenario {k}; the sweep has {scenarios} (0 … {})",
                        scenarios.saturating_sub(1)
                    ),
                ));
            }
        }
        if !problems.is_empty() {
            return Err(Problems(problems));
        }
        // The base must run as it is.
        build_with(&base, &src, base_dir, false)?;
        Ok(Self {
            origin: origin.to_string(),
            text: text.to_string(),
            overrides: overrides.to_vec(),
            base_dir: base_dir.to_path_buf(),
            base,
            spec,
            grid_keys,
            random_keys,
            scenarios,
        })
    }

    /// Reads and checks the sweep file at `path`.
    pub fn load(path: &std::path::Path, overrides: &[String]) -> Result<Self, Problems> {
        let origin = path.display().to_string();
        let bytes =
            crate::persist::read_capped(path, crate::persist::MAX_INPUT_BYTES).map_err(|e| {
                Problems(vec![Problem {
                    origin: origin.clone(),
                    location: None,
                    key: None,
                    message: format!("cannot read the file: {e}"),
                }])
            })?;
        let text = super::text_of(&bytes).map_err(|m| {
            Problems(vec![Problem {
                origin: origin.clone(),
                location: None,
                key: None,
                message: m,
            }])
        })?;
        let base = path.parent().unwrap_or(std::path::Path::new("."));
        Self::parse(&origin, text, overrides, base)
    }

    /// The swept keys, grid axes first: the journal's parameter columns.
    pub fn columns(&self) -> Vec<String> {
        self.grid_keys
            .iter()
            .chain(&self.random_keys)
            .map(|k| k.to_string())
            .collect()
    }

    /// The values set in scenario `index` at draw attempt `attempt`
    /// (`attempt` > 0 after refused draws).
    fn values(&self, index: usize, rng: &mut SplitMix64) -> Vec<(KeyPath, Value)> {
        let mut g = index / self.spec.draws.max(1);
        let mut picks = vec![0; self.spec.grid.len()];
        for (a, axis) in self.spec.grid.iter().enumerate().rev() {
            picks[a] = g % axis.values.len();
            g /= axis.values.len();
        }
        let mut v: Vec<(KeyPath, Value)> = self
            .grid_keys
            .iter()
            .zip(&self.spec.grid)
            .zip(&picks)
            .map(|((k, a), &p)| (k.clone(), a.values[p].clone()))
            .collect();
        for (k, r) in self.random_keys.iter().zip(&self.spec.random) {
            v.push((k.clone(), draw(r, rng)));
        }
        v
    }

    /// The checked plan of scenario `index` (drawing again while the checks
    /// refuse a draw, at most `max_redraws` times), or its swept values and
    /// every problem of the last draw.
    pub fn scenario(&self, index: usize) -> (ScenarioInfo, Result<Plan, Problems>) {
        let mut rng = SplitMix64::for_scenario(self.spec.seed, index);
        let mut redraws = 0;
        loop {
            let values = self.values(index, &mut rng);
            let info = ScenarioInfo {
                index,
                values: values.iter().map(|(_, v)| number_text(v)).collect(),
                redraws,
            };
            let plan = parse_with_values(&self.origin, &self.text, &self.overrides, &values)
                .and_then(|(e, s)| build_with(&e, &s, &self.base_dir, false))
                .and_then(|p| {
                    // Every scenario runs the base's methods (the journal
                    // has one row per method): a draw that would drop one
                    // is refused like an inadmissible draw.
                    match p.dropped_methods.first() {
                        None => Ok(p),
                        Some(d) => Err(Problems(vec![Problem {
                            origin: self.origin.clone(),
                            location: None,
                            key: None,
                            message: d.reason.clone(),
                        }])),
                    }
                });
            match plan {
                Err(p) if !self.spec.random.is_empty() && redraws < self.spec.max_redraws => {
                    let _ = p;
                    redraws += 1;
                }
                other => return (info, other),
            }
        }
    }

    /// `coilc check`: every grid point builds, and every random key can be
    /// set to its bounds (or each of its choices) on the base; a bound whose
    /// plan the checks refuse is a warning (such draws are redrawn), a value
    /// of the wrong type or a key that is not in the schema is a problem.
    pub fn check_all(&self) -> Result<Vec<String>, Problems> {
        let mut problems = Vec::new();
        let mut warnings = Vec::new();
        let points = self.scenarios / self.spec.draws.max(1);
        if self.spec.random.is_empty() {
            for g in 0..points {
                if let (info, Err(p)) = self.scenario(g * self.spec.draws.max(1)) {
                    let _ = info;
                    problems.extend(p.0);
                }
            }
        } else {
            // Grid points with the random keys as in the base.
            let mut rng = SplitMix64::new(0);
            for g in 0..points {
                let mut values = self.values(g * self.spec.draws.max(1), &mut rng);
                values.truncate(self.grid_keys.len());
                if let Err(p) = self.build_values(&values) {
                    problems.extend(p.0);
                }
            }
            for (k, r) in self.random_keys.iter().zip(&self.spec.random) {
                for v in bounds_of(r) {
                    match parse_with_values(
                        &self.origin,
                        &self.text,
                        &self.overrides,
                        &[(k.clone(), v.clone())],
                    ) {
                        Err(p) => problems.extend(p.0),
                        Ok((e, s)) => {
                            if let Err(p) = build_with(&e, &s, &self.base_dir, false) {
                                warnings.push(format!(
                                    "`{k}` = {}: such a draw is refused and redrawn: {}",
                                    number_text(&v),
                                    p.0.first().map_or(String::new(), |x| x.message.clone())
                                ));
                            }
                        }
                    }
                }
            }
        }
        if problems.is_empty() {
            Ok(warnings)
        } else {
            problems.dedup();
            Err(Problems(problems))
        }
    }

    fn build_values(&self, values: &[(KeyPath, Value)]) -> Result<Plan, Problems> {
        let (e, s) = parse_with_values(&self.origin, &self.text, &self.overrides, values)?;
        build_with(&e, &s, &self.base_dir, false)
    }

    /// The plan of the base experiment (the file with `--set` overrides).
    pub fn base_plan(&self) -> Result<Plan, Problems> {
        let (e, s) = parse(&self.origin, &self.text, &self.overrides)?;
        build(&e, &s, &self.base_dir)
    }

    /// The base experiment's source (for `resolved.toml`).
    pub fn base_source(&self) -> Result<Source, Problems> {
        parse(&self.origin, &self.text, &self.overrides).map(|(_, s)| s)
    }
}

fn check_keys<'a>(
    src: &Source,
    what: &str,
    keys: impl Iterator<Item = &'a str>,
    problems: &mut Vec<Problem>,
) -> Vec<KeyPath> {
    keys.enumerate()
        .map(|(i, k)| {
            KeyPath::parse(k).unwrap_or_else(|| {
                problems.push(src.problem(
                    KeyPath::parse("sweep").map(|p| p.key(what).index(i).key("key")),
                    format!("`{k}` is not a key path (keys separated by `.`, indices as `[2]`)"),
                ));
                KeyPath::default()
            })
        })
        .collect()
}

fn finite(x: Option<f64>, name: &str) -> Result<f64, String> {
    match x {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(format!("`{name}` must be a finite number")),
        None => Err(format!("needs `{name}`")),
    }
}

fn check_distribution(r: &RandomKey) -> Result<(), String> {
    let d = r.distribution;
    let unused = |names: &[(&str, bool)]| -> Result<(), String> {
        for (n, given) in names {
            if *given {
                return Err(format!("`{n}` does not apply to distribution {d:?}"));
            }
        }
        Ok(())
    };
    match d {
        Distribution::Uniform | Distribution::LogUniform => {
            let (lo, hi) = (finite(r.min, "min")?, finite(r.max, "max")?);
            if lo > hi {
                return Err(format!("needs min ≤ max, got {lo} > {hi}"));
            }
            if d == Distribution::LogUniform && lo <= 0.0 {
                return Err(format!("log_uniform needs 0 < min, got {lo}"));
            }
            unused(&[
                ("mean", r.mean.is_some()),
                ("std_dev", r.std_dev.is_some()),
                ("values", r.values.is_some()),
            ])
        }
        Distribution::Normal => {
            finite(r.mean, "mean")?;
            let s = finite(r.std_dev, "std_dev")?;
            if s < 0.0 {
                return Err(format!("needs std_dev ≥ 0, got {s}"));
            }
            let lo = r.min.map(|_| finite(r.min, "min")).transpose()?;
            let hi = r.max.map(|_| finite(r.max, "max")).transpose()?;
            if let (Some(lo), Some(hi)) = (lo, hi) {
                if lo >= hi {
                    return Err(format!("needs min < max, got {lo} ≥ {hi}"));
                }
            }
            unused(&[("values", r.values.is_some())])
        }
        Distribution::Choice => {
            match &r.values {
                Some(v) if !v.is_empty() => {}
                _ => return Err("choice needs a non-empty `values`".into()),
            }
            unused(&[
                ("min", r.min.is_some()),
                ("max", r.max.is_some()),
                ("mean", r.mean.is_some()),
                ("std_dev", r.std_dev.is_some()),
            ])
        }
    }
}

/// The values `coilc check` tries for a random key.
fn bounds_of(r: &RandomKey) -> Vec<Value> {
    match r.distribution {
        Distribution::Choice => r.values.clone().unwrap_or_default(),
        Distribution::Normal => {
            let m = r.mean.unwrap_or(0.0);
            let s = r.std_dev.unwrap_or(0.0);
            vec![
                Value::Float(r.min.unwrap_or(m - 3.0 * s)),
                Value::Float(r.max.unwrap_or(m + 3.0 * s)),
            ]
        }
        _ => vec![
            Value::Float(r.min.unwrap_or(0.0)),
            Value::Float(r.max.unwrap_or(0.0)),
        ],
    }
}

/// One draw from a checked distribution.
fn draw(r: &RandomKey, rng: &mut SplitMix64) -> Value {
    let lo = r.min.unwrap_or(f64::NEG_INFINITY);
    let hi = r.max.unwrap_or(f64::INFINITY);
    match r.distribution {
        Distribution::Uniform => Value::Float(lo + (hi - lo) * rng.next_f64()),
        Distribution::LogUniform => {
            Value::Float((lo.ln() + (hi.ln() - lo.ln()) * rng.next_f64()).exp())
        }
        Distribution::Normal => {
            let (m, s) = (r.mean.unwrap_or(0.0), r.std_dev.unwrap_or(0.0));
            // Truncation by rejection; after 1000 misses (a window far in
            // the tail) the nearest bound.
            for _ in 0..1000 {
                let x = m + s * rng.next_normal();
                if (lo..=hi).contains(&x) {
                    return Value::Float(x);
                }
            }
            Value::Float(m.clamp(lo, hi))
        }
        Distribution::Choice => {
            let v = r.values.as_deref().unwrap_or(&[]);
            let i = (rng.next_u64() % v.len().max(1) as u64) as usize;
            v.get(i).cloned().unwrap_or(Value::Float(f64::NAN))
        }
    }
}

/// Whether a run stalled: some `window + 1` consecutive trials all stopped
/// before `T`, and the stop time advanced by less than `min_advance_s`
/// from the first to the last of them (`S_{l+w} − S_l < min_advance_s`).
pub fn stalled(trials: &[TrialMetrics], spec: &StallSpec) -> bool {
    let w = spec.trials;
    if w == 0 || trials.len() <= w {
        return false;
    }
    trials.windows(w + 1).any(|win| {
        win.iter().all(|t| !t.reason.is_completed())
            && win[w].stop_time - win[0].stop_time < spec.min_advance_s
    })
}

/// Per trial, how far the stop time advanced over the previous trial,
/// `S_l − S_{l−1}` (s; trial 0 gets `S_0`).
pub fn stop_time_advance(trials: &[TrialMetrics]) -> Vec<f64> {
    let mut prev = 0.0;
    trials
        .iter()
        .map(|t| {
            let d = t.stop_time - prev;
            prev = t.stop_time;
            d
        })
        .collect()
}

/// The result of one scenario: a row per method of the plan's first part
/// (`main` when present), and, when `keep` is set, each method's last trial
/// recorded whole.
#[derive(Debug, Clone)]
pub struct ScenarioResult {
    /// One row per method.
    pub rows: Vec<MethodRow>,
    /// `(method, last trial)` when kept.
    pub kept: Vec<(String, TrialRecord)>,
}

/// Runs scenario `plan`: the jobs of its comparison part one after another
/// (the sweep's parallelism is over scenarios). A run that diverges (a
/// non-finite state, an error grown tenfold) or fails gets that in
/// `status`; the other methods still run.
pub fn run_scenario(plan: &Plan, stall: &StallSpec, keep: bool) -> ScenarioResult {
    let part = plan
        .parts
        .iter()
        .position(|p| p.key == super::MAIN_PART)
        .unwrap_or(0);
    let mut rows = Vec::new();
    let mut kept = Vec::new();
    for job in plan.jobs.iter().filter(|j| j.part == part) {
        let method = job.method.as_str().to_string();
        let failed = |e: String| MethodRow::failed(&method, e);
        let mut sim = match Simulator::new(
            plan.truth.clone(),
            plan.estimate.clone(),
            plan.controller.clone(),
            plan.sim.clone(),
        ) {
            Ok(s) => s,
            Err(e) => {
                rows.push(failed(e.to_string()));
                continue;
            }
        };
        let mut last: Option<TrialRecord> = None;
        let res = run_ilc(
            &mut sim,
            &plan.reference,
            &job.settings,
            &plan.u0,
            |l, rec, _, _| {
                // Only kept scenarios (a few) pay for the copy.
                if keep {
                    let _ = l;
                    last = Some(rec.clone());
                }
            },
        );
        match res {
            Ok(o) => {
                let fin = o.trials.last().map(|t| t.max_error_norm);
                // One wording with `coilc run` ([`RunStatus`]'s Display).
                let status = o.status.to_string();
                rows.push(MethodRow {
                    method: method.clone(),
                    first_accurate_trial: o.summary.first_accurate_trial,
                    accuracy_lost_at_trial: o.summary.accuracy_lost_at_trial,
                    robot_time_s: o.summary.robot_time_s,
                    violations: o.trials.iter().map(|t| t.samples_outside).sum(),
                    velocity_violations: o.trials.iter().map(|t| t.velocity_violations).sum(),
                    workspace_violations: o
                        .trials
                        .iter()
                        .map(|t| t.workspace_samples_outside)
                        .sum(),
                    early_stops: o.trials.iter().filter(|t| !t.reason.is_completed()).count(),
                    saturated_samples: o.trials.iter().map(|t| t.saturated_samples).sum(),
                    final_max_error_rad: fin,
                    stalled: matches!(job.method, Method::Coilc | Method::CoilcBraking)
                        && stalled(&o.trials, stall),
                    status,
                });
                if let Some(r) = last {
                    kept.push((method, r));
                }
            }
            Err(e) => rows.push(failed(e.to_string())),
        }
    }
    ScenarioResult { rows, kept }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ilc::StopReason;

    fn m(stop_time: f64, completed: bool) -> TrialMetrics {
        TrialMetrics {
            stop_time,
            reason: if completed {
                StopReason::Completed
            } else {
                StopReason::VelocityMax(4)
            },
            max_error_norm: 0.1,
            max_error: vec![0.1],
            rms_error: vec![0.1],
            min_bound_distance: 0.0,
            min_bound_output: 0,
            samples_outside: 0,
            velocity_violations: 0,
            saturated_samples: 0,
            min_workspace_clearance_m: None,
            workspace_samples_outside: 0,
            workspace_outside: Vec::new(),
        }
    }

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // First outputs of SplitMix64 seeded with 1234567 (the reference C
        // implementation by Vigna, splitmix64.c).
        let mut r = SplitMix64::new(1234567);
        assert_eq!(r.next_u64(), 6457827717110365317);
        assert_eq!(r.next_u64(), 3203168211198807973);
        assert_eq!(r.next_u64(), 9817491932198370423);
    }

    #[test]
    fn a_stop_time_creeping_3ms_a_trial_is_a_stall() {
        let creeping: Vec<_> = (0..20).map(|l| m(1.0 + 0.003 * l as f64, false)).collect();
        let spec = StallSpec {
            min_advance_s: 0.05,
            trials: 5,
        };
        assert!(stalled(&creeping, &spec));
        // 20 ms a trial is progress, and completed trials are never a stall.
        let moving: Vec<_> = (0..20).map(|l| m(1.0 + 0.02 * l as f64, false)).collect();
        assert!(!stalled(&moving, &spec));
        let done: Vec<_> = (0..20).map(|_| m(3.2, true)).collect();
        assert!(!stalled(&done, &spec));
        let adv = stop_time_advance(&creeping);
        assert!((adv[3] - 0.003).abs() < 1e-12 && adv[0] == 1.0);
    }
}
