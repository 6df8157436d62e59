//! A sweep's summary, figures (drawn by `plotters`, SVG backend, no system
//! fonts) and report, computed from its journal (`scenarios.csv`) alone, so
//! that a merged set of shards and a single run write the same files.

use std::collections::BTreeMap;

use anyhow::{bail, Result};
use serde_json::{json, Value};

use crate::report::html::{self, HtmlReport, Section};
use crate::report::table::Table;

use crate::plot::{color, Figure, HLine, Panel, Series, Shape, Style, FIGURE_WIDTH, INK};
use crate::sweep_dir::split_csv;

/// One journal row, parsed.
#[derive(Debug, Clone)]
pub struct Row {
    /// Scenario index.
    pub scenario: usize,
    /// The swept values as numbers (`NaN` for a non-numeric value).
    pub params: Vec<f64>,
    /// Method name.
    pub method: String,
    /// First accurate trial.
    pub first: Option<usize>,
    /// Robot time until accuracy, s.
    pub robot_time: Option<f64>,
    /// Samples outside the box.
    pub violations: usize,
    /// Samples over a velocity limit.
    pub velocity_violations: usize,
    /// Samples outside a `[[workspace]]` constraint (`None`: the journal
    /// has no such column, the experiment had none).
    pub workspace_violations: Option<usize>,
    /// Whether the run stalled.
    pub stalled: bool,
    /// `ok` or the error.
    pub status: String,
    /// Refused draws.
    pub redraws: usize,
}

/// The journal as rows.
#[derive(Debug, Clone)]
pub struct Journal {
    /// The swept keys.
    pub columns: Vec<String>,
    /// Every row, in file order.
    pub rows: Vec<Row>,
    /// Whether the journal has the workspace column (the base experiment
    /// has `[[workspace]]` constraints).
    pub workspace: bool,
}

impl Journal {
    /// Parses a journal's text.
    pub fn from_text(text: &str) -> Result<Self> {
        let mut lines = text.lines();
        let Some(head) = lines.next() else {
            bail!("the journal is empty (no header)");
        };
        let h = split_csv(head);
        let Some(r) = h.iter().position(|c| c == "redraws") else {
            bail!("the journal's header has no `redraws` column");
        };
        let columns = h[1..r].to_vec();
        let ws = h
            .iter()
            .position(|c| c == crate::sweep_dir::WORKSPACE_COLUMN);
        let mut rows = Vec::new();
        for (n, l) in lines.enumerate() {
            let f = split_csv(l);
            if f.len() != h.len() {
                bail!(
                    "journal line {}: {} fields, the header has {}",
                    n + 2,
                    f.len(),
                    h.len()
                );
            }
            let u = |i: usize| f[i].parse::<usize>().ok();
            let x = |i: usize| f[i].parse::<f64>().ok();
            rows.push(Row {
                scenario: u(0).unwrap_or(usize::MAX),
                params: (1..r).map(|i| x(i).unwrap_or(f64::NAN)).collect(),
                redraws: u(r).unwrap_or(0),
                method: f[r + 1].clone(),
                first: u(r + 2),
                robot_time: x(r + 3),
                violations: u(r + 4).unwrap_or(0),
                velocity_violations: u(r + 5).unwrap_or(0),
                workspace_violations: ws.map(|i| u(i).unwrap_or(0)),
                stalled: f[r + 8] == "true",
                status: f[r + 9].clone(),
            });
        }
        Ok(Self {
            columns,
            rows,
            workspace: ws.is_some(),
        })
    }

    /// The methods, in order of first appearance.
    pub fn methods(&self) -> Vec<String> {
        let mut m: Vec<String> = Vec::new();
        for r in &self.rows {
            if !m.contains(&r.method) {
                m.push(r.method.clone());
            }
        }
        m
    }

    fn of<'a>(&'a self, method: &'a str) -> impl Iterator<Item = &'a Row> + 'a {
        self.rows.iter().filter(move |r| r.method == method)
    }
}

/// The `p`-quantile of sorted `v` (linear interpolation between order
/// statistics, Hyndman & Fan type 7).
pub fn quantile(v: &[f64], p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let h = (v.len() - 1) as f64 * p;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    Some(v[lo] + (h - lo as f64) * (v[hi] - v[lo]))
}

fn quartiles(mut v: Vec<f64>) -> Value {
    v.sort_by(f64::total_cmp);
    json!({
        "n": v.len(),
        "min": v.first(),
        "q1": quantile(&v, 0.25),
        "median": quantile(&v, 0.5),
        "q3": quantile(&v, 0.75),
        "max": v.last(),
    })
}

/// `summary.json`: per method the accurate fraction, quartiles of the
/// first accurate trial and the robot time, total violations, stalls and
/// failures; COILC against BEA where both reached μ.
pub fn summary(j: &Journal, name: &str, scenarios: usize, id: &str) -> Value {
    let mut methods = serde_json::Map::new();
    for m in j.methods() {
        let rows: Vec<&Row> = j.of(&m).collect();
        let ok = rows.iter().filter(|r| r.status == "ok").count();
        let acc = rows.iter().filter(|r| r.first.is_some()).count();
        let mut v = json!({
                "scenarios": rows.len(),
                "ok": ok,
                "failed": rows.len() - ok,
                "accurate_fraction": if rows.is_empty() { 0.0 } else { acc as f64 / rows.len() as f64 },
                "first_accurate_trial": quartiles(rows.iter().filter_map(|r| r.first.map(|f| f as f64)).collect()),
                "robot_time_s": quartiles(rows.iter().filter_map(|r| r.robot_time).collect()),
                "violations": rows.iter().map(|r| r.violations).sum::<usize>(),
                "scenarios_with_violations": rows.iter().filter(|r| r.violations > 0).count(),
                "velocity_violations": rows.iter().map(|r| r.velocity_violations).sum::<usize>(),
                "stalled": rows.iter().filter(|r| r.stalled).count(),
        });
        // Only with workspace constraints: a sweep without keeps its keys.
        if j.workspace {
            let ws = |r: &&Row| r.workspace_violations.unwrap_or(0);
            v["workspace_violations"] = json!(rows.iter().map(ws).sum::<usize>());
            v["scenarios_with_workspace_violations"] =
                json!(rows.iter().filter(|r| ws(r) > 0).count());
        }
        methods.insert(m.clone(), v);
    }
    let pairs = pairs(j, "coilc", "bea");
    let n = pairs.len();
    let frac = |f: &dyn Fn(usize, usize) -> bool| {
        if n == 0 {
            0.0
        } else {
            pairs.iter().filter(|(c, b, _)| f(*c, *b)).count() as f64 / n as f64
        }
    };
    let finished: std::collections::BTreeSet<usize> = j.rows.iter().map(|r| r.scenario).collect();
    json!({
        "name": name,
        "id": id,
        "scenarios": scenarios,
        "finished": finished.len(),
        "redraws": j.rows.iter().filter(|r| r.method == j.methods().first().cloned().unwrap_or_default()).map(|r| r.redraws).sum::<usize>(),
        "swept": j.columns,
        "methods": methods,
        "coilc_vs_bea": {
            "both_accurate": n,
            "fewer_trials": frac(&|c, b| c < b),
            "equal_trials": frac(&|c, b| c == b),
            "more_trials": frac(&|c, b| c > b),
            "fewer_or_equal_trials": frac(&|c, b| c <= b),
            "robot_time_ratio": quartiles(pairs.iter().map(|p| p.2).collect()),
        },
    })
}

/// `(a's first accurate trial, b's, a's robot time / b's)` per scenario
/// where both reached μ.
fn pairs(j: &Journal, a: &str, b: &str) -> Vec<(usize, usize, f64)> {
    let bs: BTreeMap<usize, &Row> = j.of(b).map(|r| (r.scenario, r)).collect();
    j.of(a)
        .filter_map(|ra| {
            let rb = bs.get(&ra.scenario)?;
            Some((ra.first?, rb.first?, ra.robot_time? / rb.robot_time?))
        })
        .collect()
}

/// What a run's first accurate trial says, for the figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reached {
    /// Accurate first at this trial.
    At(usize),
    /// Not accurate within the trial budget.
    Never,
    /// Diverged or failed (its `status` is not `ok`).
    Diverged,
}

impl Row {
    fn reached(&self) -> Reached {
        if self.status != "ok" {
            Reached::Diverged
        } else {
            self.first.map_or(Reached::Never, Reached::At)
        }
    }
}

/// Where the two categories sit on a trial axis: `budget + g` (never) and
/// `budget + 2g` (diverged), `g` wide enough that their labels stay apart.
fn category_positions(budget: usize) -> (f64, f64) {
    let g = budget.div_ceil(8).max(2) as f64;
    (budget as f64 - 1.0 + g, budget as f64 - 1.0 + 2.0 * g)
}

/// Per method: `(accurate, never, diverged)` run counts.
fn counts(j: &Journal, m: &str) -> (usize, usize, usize) {
    j.of(m).fold((0, 0, 0), |(a, n, d), r| match r.reached() {
        Reached::At(_) => (a + 1, n, d),
        Reached::Never => (a, n + 1, d),
        Reached::Diverged => (a, n, d + 1),
    })
}

/// A method's legend entry with its counts.
fn counted(j: &Journal, m: &str) -> String {
    let (a, n, d) = counts(j, m);
    format!("{m}: {a} accurate, {n} never, {d} diverged")
}

/// The y (or x) of a run on a trial axis with the two categories.
fn trial_value(r: &Row, budget: usize) -> f64 {
    let (never, diverged) = category_positions(budget);
    match r.reached() {
        Reached::At(k) => k as f64,
        Reached::Never => never,
        Reached::Diverged => diverged,
    }
}

/// The trial axis' category labels.
fn never_label(budget: usize) -> String {
    format!("never in {budget}")
}

/// The distribution of the first accurate trial per method: a histogram
/// with one bar per method in every integer bin, never-accurate and
/// diverged runs as their own bins right of the budget.
fn trials_figure(j: &Journal, budget: usize) -> Figure {
    let methods = j.methods();
    let (never, diverged) = category_positions(budget);
    let w = 0.8 / methods.len().max(1) as f64;
    let mut p = Panel::new(
        "scenarios per first accurate trial",
        format!("first accurate trial (from 0; budget {budget} trials)"),
        "scenarios",
    )
    .integer_x()
    .integer_y()
    .x_category(never, never_label(budget))
    .x_category(diverged, "diverged")
    .x_ticks_upto(budget as f64 - 1.0)
    .x_range(-0.6, diverged + 0.6);
    for (i, m) in methods.iter().enumerate() {
        let mut bins: BTreeMap<i64, usize> = BTreeMap::new();
        for r in j.of(m) {
            *bins
                .entry((trial_value(r, budget) * 2.0) as i64)
                .or_default() += 1;
        }
        let off = (i as f64 - (methods.len() as f64 - 1.0) / 2.0) * w;
        let pts: Vec<(f64, f64)> = bins
            .iter()
            .map(|(k, n)| (*k as f64 / 2.0 + off, *n as f64))
            .collect();
        p = p.series(
            Series::new(counted(j, m), pts, Style::Bars)
                .color(color(m))
                .bar_width(w),
        );
    }
    Figure::new(
        "trials",
        "Trials to accuracy",
        format!("How many scenarios first reached the accuracy μ at each trial, per method (one bar per method and trial); runs not accurate within the budget of {budget} trials and runs that diverged or failed are the two bins on the right; the legend counts each."),
        vec![p],
        1,
        FIGURE_WIDTH,
    )
}

/// The COILC / BEA robot-time ratio, one point per scenario (stalled COILC
/// runs crossed).
fn ratio_figure(j: &Journal) -> Figure {
    let bea: BTreeMap<usize, &Row> = j.of("bea").map(|r| (r.scenario, r)).collect();
    let pts: Vec<(f64, f64, bool)> = j
        .of("coilc")
        .filter_map(|c| {
            let b = bea.get(&c.scenario)?;
            Some((c.scenario as f64, c.robot_time? / b.robot_time?, c.stalled))
        })
        .collect();
    let ok: Vec<(f64, f64)> = pts.iter().filter(|p| !p.2).map(|p| (p.0, p.1)).collect();
    let st: Vec<(f64, f64)> = pts.iter().filter(|p| p.2).map(|p| (p.0, p.1)).collect();
    // One panel under the figure's title: no second title.
    let mut p = Panel::new("", "scenario", "robot-time ratio COILC / BEA")
        .integer_x()
        .series(
            Series::new(format!("both reach μ ({})", ok.len()), ok, Style::Markers)
                .color(color("coilc")),
        )
        .hline(HLine::new(1.0, "ratio 1", INK, false));
    if !st.is_empty() {
        p = p.series(
            Series::new(format!("COILC stalled ({})", st.len()), st, Style::Markers)
                .color(INK)
                .shape(Shape::Cross),
        );
    }
    Figure::new(
        "ratio",
        "COILC / BEA robot time",
        "COILC's robot time until accuracy divided by BEA's, per scenario where both reached μ; black crosses: COILC stalled.",
        vec![p],
        1,
        FIGURE_WIDTH,
    )
}

/// The first accurate trial against swept parameter `p`: every run as a
/// point (never-accurate and diverged runs in their own rows above the
/// budget), and per method the median over each grid value (random values
/// in 8 bins) counting those runs at their row; stalled runs ringed.
fn param_figure(j: &Journal, p: usize, budget: usize) -> Option<Figure> {
    let xs: Vec<f64> = j
        .rows
        .iter()
        .map(|r| r.params[p])
        .filter(|x| x.is_finite())
        .collect();
    if xs.is_empty() {
        return None;
    }
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let mut distinct: Vec<f64> = xs.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let bins = 8usize;
    let key = |x: f64| -> f64 {
        if distinct.len() <= 12 || hi <= lo {
            x
        } else {
            let b = (((x - lo) / (hi - lo)) * bins as f64)
                .floor()
                .min(bins as f64 - 1.0);
            lo + (b + 0.5) * (hi - lo) / bins as f64
        }
    };
    let (never, diverged) = category_positions(budget);
    let mut panel = Panel::new("", j.columns[p].as_str(), "first accurate trial")
        .integer_y()
        .y_category(never, never_label(budget))
        .y_category(diverged, "diverged")
        .y_ticks_upto(budget as f64 - 1.0)
        .y_range(-0.6, diverged + 0.6);
    let methods = j.methods();
    for (i, m) in methods.iter().enumerate() {
        // Each method's points sit a fixed fraction of a trial off its row
        // (the same for every point), so coinciding runs stay visible.
        let dodge = (i as f64 - (methods.len() as f64 - 1.0) / 2.0) * 0.22;
        let mut groups: BTreeMap<i64, (f64, Vec<f64>)> = BTreeMap::new();
        let mut pts = Vec::new();
        for r in j.of(m).filter(|r| r.params[p].is_finite()) {
            let y = trial_value(r, budget);
            pts.push((r.params[p], y + dodge));
            let k = key(r.params[p]);
            groups
                .entry((k * 1e9).round() as i64)
                .or_insert((k, Vec::new()))
                .1
                .push(y);
        }
        let med: Vec<(f64, f64)> = groups
            .into_values()
            .map(|(x, mut v)| {
                v.sort_by(f64::total_cmp);
                (x, quantile(&v, 0.5).unwrap_or(f64::NAN))
            })
            .collect();
        panel = panel
            .series(Series::new(counted(j, m), pts, Style::Markers).color(color(m)))
            .series(Series::new(format!("{m} median"), med, Style::Line).color(color(m)));
    }
    let stalls: Vec<(f64, f64)> = j
        .rows
        .iter()
        .filter(|r| r.stalled && r.params[p].is_finite())
        .map(|r| (r.params[p], trial_value(r, budget)))
        .collect();
    if !stalls.is_empty() {
        panel = panel.series(
            Series::new(
                format!("stalled run ({})", stalls.len()),
                stalls,
                Style::Markers,
            )
            .color(INK)
            .shape(Shape::Ring),
        );
    }
    let name: String = j.columns[p]
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Some(Figure::new(
        format!("vs_{name}"),
        format!("First accurate trial against {}", j.columns[p]),
        format!("First accurate trial against `{}`: every run as a point (each method's points a fifth of a trial above or below its row, so coinciding runs stay visible); runs not accurate within the budget of {budget} trials and runs that diverged or failed in their own rows at the top; lines: the median per method over each value (random values in 8 bins), counting those runs at their row; black rings: stalled runs.", j.columns[p]),
        vec![panel],
        1,
        FIGURE_WIDTH,
    ))
}

/// Every figure of a sweep whose runs had `budget` trials each.
pub fn figures(j: &Journal, budget: usize) -> Vec<Figure> {
    // A swept budget: the largest one (the category bins sit beyond it).
    let budget = match j.columns.iter().position(|c| c == "run.trials") {
        Some(c) => j
            .rows
            .iter()
            .map(|r| r.params[c])
            .filter(|x| x.is_finite())
            .fold(budget as f64, f64::max) as usize,
        None => budget,
    };
    let mut v = vec![trials_figure(j, budget)];
    if j.methods().iter().any(|m| m == "coilc") && j.methods().iter().any(|m| m == "bea") {
        v.push(ratio_figure(j));
    }
    for p in 0..j.columns.len().min(4) {
        v.extend(param_figure(j, p, budget));
    }
    v
}

/// What the report's header says about the run that wrote it.
#[derive(Debug, Clone, Default)]
pub struct Header {
    /// The command line.
    pub command: String,
    /// When the report was written (UTC).
    pub date: String,
    /// The study's settings as `(key, value)`.
    pub settings: Vec<(String, String)>,
}

/// The trial budget (`run.trials`) and the settings shown in the report,
/// from a sweep's `resolved.toml` text.
pub fn settings(resolved: &str) -> Result<(usize, Vec<(String, String)>)> {
    let t: toml::Table = resolved
        .parse()
        .map_err(|e| anyhow::anyhow!("resolved.toml: {e}"))?;
    let budget = t
        .get("run")
        .and_then(|r| r.get("trials"))
        .and_then(toml::Value::as_integer)
        .and_then(|n| usize::try_from(n).ok())
        .ok_or_else(|| anyhow::anyhow!("resolved.toml: no integer `run.trials`"))?;
    let mut v = vec![("trials per run".to_string(), budget.to_string())];
    if let Some(mu) = t.get("accuracy") {
        v.push(("accuracy".into(), inline(mu)));
    }
    if let Some(toml::Value::Table(sw)) = t.get("sweep") {
        for (k, x) in sw {
            v.push((format!("sweep.{k}"), inline(x)));
        }
    }
    Ok((budget, v))
}

/// A TOML value on one line.
fn inline(v: &toml::Value) -> String {
    match v {
        toml::Value::Table(t) => format!(
            "{{ {} }}",
            t.iter()
                .map(|(k, x)| format!("{k} = {}", inline(x)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        toml::Value::Array(a) => {
            format!("[{}]", a.iter().map(inline).collect::<Vec<_>>().join(", "))
        }
        other => other.to_string(),
    }
}

fn f(v: &Value) -> String {
    match v.as_f64() {
        Some(x) => format!("{x:.3}"),
        None => "–".into(),
    }
}

/// `report.html`: the summary tables, then the figures.
pub fn report_html(j: &Journal, s: &Value, figs: &[(String, String)], head: &Header) -> String {
    let mut columns = vec![
        "method",
        "scenarios",
        "failed",
        "accurate",
        "trials q1",
        "median",
        "q3",
        "robot time median, s",
        "violations",
        "stalled",
    ];
    if j.workspace {
        columns.push("workspace violations");
    }
    let mut t = Table::new(columns);
    for m in j.methods() {
        let x = &s["methods"][&m];
        let mut row = vec![
            m.clone(),
            x["scenarios"].to_string(),
            x["failed"].to_string(),
            format!(
                "{:.1} %",
                100.0 * x["accurate_fraction"].as_f64().unwrap_or(0.0)
            ),
            f(&x["first_accurate_trial"]["q1"]),
            f(&x["first_accurate_trial"]["median"]),
            f(&x["first_accurate_trial"]["q3"]),
            f(&x["robot_time_s"]["median"]),
            x["violations"].to_string(),
            x["stalled"].to_string(),
        ];
        if j.workspace {
            row.push(x["workspace_violations"].to_string());
        }
        t.push_row(row);
    }
    let c = &s["coilc_vs_bea"];
    let mut sec = Section::new("Summary")
        .paragraph(format!(
            "{} of {} scenarios finished; swept: {}.",
            s["finished"],
            s["scenarios"],
            j.columns.join(", ")
        ))
        .table(t.caption("Per method over the scenarios"));
    if c["both_accurate"].as_u64().unwrap_or(0) > 0 {
        sec = sec.paragraph(format!(
            "COILC against BEA where both reached μ ({} scenarios): fewer trials in {:.1} %, equal in {:.1} %, more in {:.1} %; robot-time ratio median {}, quartiles {} … {}.",
            c["both_accurate"],
            100.0 * c["fewer_trials"].as_f64().unwrap_or(0.0),
            100.0 * c["equal_trials"].as_f64().unwrap_or(0.0),
            100.0 * c["more_trials"].as_f64().unwrap_or(0.0),
            f(&c["robot_time_ratio"]["median"]),
            f(&c["robot_time_ratio"]["q1"]),
            f(&c["robot_time_ratio"]["q3"]),
        ));
    }
    let mut figsec = Section::new("Figures");
    for (cap, svg) in figs {
        figsec = figsec.figure(html::Figure::new(cap.clone(), svg.clone()));
    }
    HtmlReport::new(format!("Sweep `{}`", s["name"].as_str().unwrap_or("")))
        .subtitle(format!(
            "coilc {} · {} · {} — results of every scenario: scenarios.csv; numbers: summary.json",
            env!("CARGO_PKG_VERSION"),
            head.date,
            head.command
        ))
        .section(Section::new("Settings").settings(head.settings.clone()))
        .section(sec)
        .section(figsec)
        .render()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::Placement;

    /// Three scenarios, budget 25: standard accurate at 3, 4 and never;
    /// BEA accurate at 10, diverged, never; COILC accurate at 2, 2, 7.
    const JOURNAL: &str = "\
scenario,k,redraws,method,first_accurate_trial,robot_time_s,violations,velocity_violations,early_stops,final_max_error_rad,stalled,status
0,1.0,0,standard,3,9.6,10,0,0,0.01,false,ok
0,1.0,0,bea,10,20.0,0,0,4,0.01,false,ok
0,1.0,0,coilc,2,5.0,0,0,2,0.01,false,ok
1,2.0,0,standard,4,12.8,0,0,0,0.01,false,ok
1,2.0,0,bea,,,0,0,9,5.0,false,diverged: the last trial's error 5 rad is more than 10 times trial 0's
1,2.0,0,coilc,2,6.0,0,0,2,0.01,true,ok
2,3.0,0,standard,,,40,0,0,0.5,false,ok
2,3.0,0,bea,,,0,0,25,0.2,false,ok
2,3.0,0,coilc,7,9.0,0,0,5,0.01,false,ok
";

    #[test]
    fn never_accurate_and_diverged_runs_are_counted_and_binned_right_of_the_budget() {
        let j = Journal::from_text(JOURNAL).unwrap();
        let figs = figures(&j, 25);
        let stems: Vec<&str> = figs.iter().map(|f| f.stem.as_str()).collect();
        assert_eq!(stems, ["trials", "ratio", "vs_k"]);
        let (never, diverged) = category_positions(25);
        assert!(never > 24.0 && diverged > never, "{never} {diverged}");
        for f in [&figs[0], &figs[2]] {
            let l = f.layout();
            let pl = &l.panels[0];
            let legend: Vec<&str> = pl.legend.iter().map(|i| i.label.as_str()).collect();
            for want in [
                "standard: 2 accurate, 1 never, 0 diverged",
                "bea: 1 accurate, 1 never, 1 diverged",
                "coilc: 3 accurate, 0 never, 0 diverged",
            ] {
                assert!(legend.contains(&want), "{}: {legend:?}", f.stem);
            }
            let axis = if f.stem == "trials" { &pl.x } else { &pl.y };
            let cat: Vec<(f64, &str)> = axis
                .ticks
                .iter()
                .filter(|t| t.category)
                .map(|t| (t.value, t.label.as_str()))
                .collect();
            assert_eq!(cat, [(never, "never in 25"), (diverged, "diverged")]);
            for t in axis.ticks.iter().filter(|t| !t.category) {
                assert!(t.label.parse::<i64>().is_ok() && t.value < never, "{t:?}");
            }
        }
        // The histogram's counts are integers; the spec carries the legend.
        let v = figs[0].vega_lite();
        let text = v.to_string();
        assert!(text.contains("bea: 1 accurate, 1 never, 1 diverged"));
        let l = figs[0].layout();
        let y = &l.panels[0].y;
        assert!(
            y.ticks.iter().all(|t| t.label.parse::<i64>().is_ok()),
            "{:?}",
            y.ticks
        );
        // The ratio's reference line is at 1 exactly.
        let l = figs[1].layout();
        let r = &l.panels[0].rules[0];
        match r.place {
            Placement::At(px) => assert!((l.panels[0].y.unmap(px) - 1.0).abs() < 1e-9),
            p => panic!("{p:?}"),
        }
    }

    #[test]
    fn the_workspace_column_is_summed_per_method_only_when_the_journal_has_it() {
        let s = summary(&Journal::from_text(JOURNAL).unwrap(), "x", 3, "id");
        assert!(!s.to_string().contains("workspace"));
        // The same journal with the workspace column appended to each row.
        let counts = [7, 0, 0, 5, 0, 0, 0, 0, 0];
        let mut text = String::new();
        for (i, l) in JOURNAL.lines().enumerate() {
            text.push_str(l);
            match i {
                0 => text.push_str(",workspace_violations"),
                _ => text.push_str(&format!(",{}", counts[i - 1])),
            }
            text.push('\n');
        }
        let j = Journal::from_text(&text).unwrap();
        assert!(j.workspace);
        let s = summary(&j, "x", 3, "id");
        assert_eq!(s["methods"]["standard"]["workspace_violations"], 12);
        assert_eq!(
            s["methods"]["standard"]["scenarios_with_workspace_violations"],
            2
        );
        assert_eq!(s["methods"]["coilc"]["workspace_violations"], 0);
        // The other columns read as before (the column is last).
        assert_eq!(s["methods"]["standard"]["violations"], 50);
        assert_eq!(s["methods"]["bea"]["failed"], 1);
        let table = crate::sweep_dir::methods_table(&s).to_text();
        assert!(table.contains("workspace violations"), "{table}");
    }

    #[test]
    fn the_settings_come_from_resolved_toml() {
        let (b, s) =
            settings("name = \"x\"\n[run]\ntrials = 17\n[sweep]\ndraws = 4\nseed = 9\n").unwrap();
        assert_eq!(b, 17);
        assert!(
            s.contains(&("sweep.draws".to_string(), "4".to_string())),
            "{s:?}"
        );
        let e = settings("[run]\n").unwrap_err().to_string();
        assert!(e.contains("run.trials"), "{e}");
    }
}
