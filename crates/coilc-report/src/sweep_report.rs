//! A sweep's summary, figures (drawn by `plotters`, SVG backend, no system
//! fonts) and report, computed from its journal (`scenarios.csv`) alone, so
//! that a merged set of shards and a single run write the same files.

use std::collections::BTreeMap;

use anyhow::{bail, Result};
use plotters::prelude::*;
use serde_json::{json, Value};

use crate::report::html::{Figure, HtmlReport, Section};
use crate::report::table::Table;

use crate::plot::{color, err, FIGURE_WIDTH, STALL};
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
                stalled: f[r + 8] == "true",
                status: f[r + 9].clone(),
            });
        }
        Ok(Self { columns, rows })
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
        methods.insert(
            m.clone(),
            json!({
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
            }),
        );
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

/// The distribution of the first accurate trial per method.
fn trials_figure(j: &Journal) -> Result<String> {
    let methods = j.methods();
    let max = j.rows.iter().filter_map(|r| r.first).max().unwrap_or(1) + 1;
    let mut counts: Vec<Vec<usize>> = vec![vec![0; max + 1]; methods.len()];
    for (m, c) in methods.iter().zip(&mut counts) {
        for r in j.of(m) {
            if let Some(f) = r.first {
                c[f] += 1;
            }
        }
    }
    let ymax = counts.iter().flatten().copied().max().unwrap_or(1).max(1);
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (FIGURE_WIDTH, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut ch = ChartBuilder::on(&root)
            .caption("Trials to accuracy", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-0.5f64..max as f64 + 0.5, 0f64..ymax as f64 * 1.1)
            .map_err(err)?;
        ch.configure_mesh()
            .x_desc("first accurate trial (from 0)")
            .y_desc("scenarios")
            .draw()
            .map_err(err)?;
        for (m, c) in methods.iter().zip(&counts) {
            let col = color(m);
            let pts: Vec<(f64, f64)> = c
                .iter()
                .enumerate()
                .map(|(k, n)| (k as f64, *n as f64))
                .collect();
            ch.draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))
                .map_err(err)?
                .label(m.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                });
            ch.draw_series(
                pts.iter()
                    .filter(|p| p.1 > 0.0)
                    .map(|&p| Circle::new(p, 3, col.filled())),
            )
            .map_err(err)?;
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

/// The COILC / BEA robot-time ratio, one point per scenario (stalled COILC
/// runs in red).
fn ratio_figure(j: &Journal) -> Result<String> {
    let bea: BTreeMap<usize, &Row> = j.of("bea").map(|r| (r.scenario, r)).collect();
    let pts: Vec<(f64, f64, bool)> = j
        .of("coilc")
        .filter_map(|c| {
            let b = bea.get(&c.scenario)?;
            Some((c.scenario as f64, c.robot_time? / b.robot_time?, c.stalled))
        })
        .collect();
    let ymax = pts.iter().map(|p| p.1).fold(1.0f64, f64::max) * 1.1;
    let xmax = j.rows.iter().map(|r| r.scenario).max().unwrap_or(0) as f64 + 1.0;
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (FIGURE_WIDTH, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut ch = ChartBuilder::on(&root)
            .caption("COILC / BEA robot time", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-1f64..xmax, 0f64..ymax)
            .map_err(err)?;
        ch.configure_mesh()
            .x_desc("scenario")
            .y_desc("robot-time ratio COILC / BEA")
            .draw()
            .map_err(err)?;
        let c = color("coilc");
        ch.draw_series(
            pts.iter()
                .filter(|p| !p.2)
                .map(|p| Circle::new((p.0, p.1), 3, c.filled())),
        )
        .map_err(err)?
        .label("both reach mu")
        .legend(move |(x, y)| Circle::new((x + 10, y), 3, c.filled()));
        ch.draw_series(
            pts.iter()
                .filter(|p| p.2)
                .map(|p| Cross::new((p.0, p.1), 5, STALL.stroke_width(2))),
        )
        .map_err(err)?
        .label("COILC stalled")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, STALL.stroke_width(2)));
        ch.draw_series(LineSeries::new(
            vec![(-1.0, 1.0), (xmax, 1.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(err)?
        .label("ratio 1")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(s)
}

/// The first accurate trial against swept parameter `p`: per method the
/// median with a band from the first to the third quartile (grid values as
/// they are, random values in 8 bins); stalled runs marked.
fn param_figure(j: &Journal, p: usize) -> Result<Option<String>> {
    let xs: Vec<f64> = j
        .rows
        .iter()
        .map(|r| r.params[p])
        .filter(|x| x.is_finite())
        .collect();
    if xs.is_empty() {
        return Ok(None);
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
    let methods = j.methods();
    let budget = j.rows.iter().filter_map(|r| r.first).max().unwrap_or(1) as f64 + 1.0;
    let pad = if hi > lo {
        (hi - lo) * 0.05
    } else {
        lo.abs().max(1e-3) * 0.1
    };
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (FIGURE_WIDTH, 440)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut ch = ChartBuilder::on(&root)
            .caption(
                format!("First accurate trial against {}", j.columns[p]),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(lo - pad..hi + pad, 0f64..budget * 1.1)
            .map_err(err)?;
        ch.configure_mesh()
            .x_desc(j.columns[p].as_str())
            .y_desc("first accurate trial (median, quartile band)")
            .draw()
            .map_err(err)?;
        for m in &methods {
            let col = color(m);
            let mut groups: BTreeMap<i64, (f64, Vec<f64>)> = BTreeMap::new();
            for r in j.of(m) {
                let x = r.params[p];
                if let (true, Some(f)) = (x.is_finite(), r.first) {
                    let k = key(x);
                    groups
                        .entry((k * 1e9).round() as i64)
                        .or_insert((k, Vec::new()))
                        .1
                        .push(f as f64);
                }
            }
            let mut med = Vec::new();
            let mut band_lo = Vec::new();
            let mut band_hi = Vec::new();
            for (_, (x, mut v)) in groups {
                v.sort_by(f64::total_cmp);
                med.push((x, quantile(&v, 0.5).unwrap_or(0.0)));
                band_lo.push((x, quantile(&v, 0.25).unwrap_or(0.0)));
                band_hi.push((x, quantile(&v, 0.75).unwrap_or(0.0)));
            }
            let mut poly = band_hi.clone();
            poly.extend(band_lo.iter().rev());
            if poly.len() >= 3 {
                ch.draw_series(std::iter::once(Polygon::new(poly, col.mix(0.18).filled())))
                    .map_err(err)?;
            }
            ch.draw_series(LineSeries::new(med.clone(), col.stroke_width(2)))
                .map_err(err)?
                .label(m.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                });
            ch.draw_series(med.iter().map(|&q| Circle::new(q, 3, col.filled())))
                .map_err(err)?;
        }
        let stalls: Vec<(f64, f64)> = j
            .rows
            .iter()
            .filter(|r| r.stalled && r.params[p].is_finite())
            .map(|r| (r.params[p], r.first.map_or(budget, |f| f as f64)))
            .collect();
        ch.draw_series(
            stalls
                .iter()
                .map(|&q| Cross::new(q, 5, STALL.stroke_width(2))),
        )
        .map_err(err)?
        .label("stalled run (at the budget when never accurate)")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, STALL.stroke_width(2)));
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(Some(s))
}

/// Every figure: `(file, caption, svg)`.
pub fn figures(j: &Journal) -> Result<Vec<(String, String, String)>> {
    let mut v = vec![(
        "trials.svg".to_string(),
        "How many scenarios reached the accuracy μ at each trial, per method (scenarios that never did are not drawn).".to_string(),
        trials_figure(j)?,
    )];
    if j.methods().iter().any(|m| m == "coilc") && j.methods().iter().any(|m| m == "bea") {
        v.push((
            "ratio.svg".into(),
            "COILC's robot time until accuracy divided by BEA's, per scenario where both reached μ; red crosses: COILC stalled.".into(),
            ratio_figure(j)?,
        ));
    }
    for p in 0..j.columns.len().min(4) {
        if let Some(svg) = param_figure(j, p)? {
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
            v.push((
                format!("vs_{name}.svg"),
                format!("First accurate trial against `{}`: median per method with the band from the first to the third quartile; red crosses: stalled runs.", j.columns[p]),
                svg,
            ));
        }
    }
    Ok(v)
}

fn f(v: &Value) -> String {
    match v.as_f64() {
        Some(x) => format!("{x:.3}"),
        None => "–".into(),
    }
}

/// `report.html`: the summary tables, then the figures.
pub fn report_html(j: &Journal, s: &Value, figs: &[(String, String, String)]) -> String {
    let mut t = Table::new([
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
    ]);
    for m in j.methods() {
        let x = &s["methods"][&m];
        t.push_row([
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
        ]);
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
    for (_, cap, svg) in figs {
        figsec = figsec.figure(Figure::new(cap.clone(), svg.clone()));
    }
    HtmlReport::new(format!("Sweep `{}`", s["name"].as_str().unwrap_or("")))
        .subtitle("Results of every scenario: scenarios.csv; numbers: summary.json")
        .section(sec)
        .section(figsec)
        .render()
}
