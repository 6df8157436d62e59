//! `coilc tune` through the built binary: on a file whose D law makes
//! COILC fail, the tuned file's law makes it reach μ with no sample outside
//! the box (checked by running the written file, not by trusting the
//! tune's own table); with no way to reach μ it exits 3 and says why; a law
//! that reaches μ and then loses it ranks below a slower one that keeps it;
//! with an `[uncertainty]` section a candidate scores as its worst plant,
//! and the table names that plant. Every claim of the candidates table a
//! test relies on is checked by `coilc run` of that law.

mod common;

use std::path::Path;

use common::{coilc, ok, run_summary, tmp, two_link_d, with_line};
use serde_json::Value;

/// The shared two-link file (a D law with `Γ_d = 3 K_d`, above the `2 K_d`
/// of monotone convergence, 15 trials).
fn diverging_d_law() -> String {
    two_link_d()
}

/// `--set` overrides that give the file the law of a candidate label
/// (`pd Γp/Kp=1 Γd/Kd=0.25 q=5Hz tail=hold_correction`).
fn law_sets(label: &str) -> Vec<String> {
    let num = |t: &str| format!("{:?}", t.parse::<f64>().unwrap());
    label
        .split_whitespace()
        .map(|tok| {
            if tok == "d" || tok == "pd" {
                format!("law.signal=\"{tok}\"")
            } else if let Some(x) = tok.strip_prefix("Γd/Kd=") {
                format!("law.gd_over_kd={}", num(x))
            } else if let Some(x) = tok.strip_prefix("Γp/Kp=") {
                format!("law.gp_over_kp={}", num(x))
            } else if let Some(x) = tok.strip_prefix("q=").and_then(|x| x.strip_suffix("Hz")) {
                format!("law.q_filter_hz={}", num(x))
            } else if tok == "tail=hold_correction" {
                "law.tail=\"hold_correction\"".to_string()
            } else {
                panic!("unknown token `{tok}` in the label `{label}`")
            }
        })
        .collect()
}

/// The candidates CSV as rows of named fields, in rank order.
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = split_csv(lines.next().unwrap());
    lines
        .map(|l| {
            let cells = split_csv(l);
            assert_eq!(cells.len(), head.len(), "{l}");
            head.iter().cloned().zip(cells).collect()
        })
        .collect()
}

fn split_csv(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// COILC's `summary.json` entry for `file` run with `sets` (COILC only).
fn coilc_with(file: &Path, out: &Path, sets: &[String]) -> Value {
    let mut extra: Vec<&str> = vec!["--set", r#"part=[{ key = "main", methods = ["coilc"] }]"#];
    for s in sets {
        extra.push("--set");
        extra.push(s);
    }
    let s = run_summary(file, out, &extra);
    let _ = std::fs::remove_dir_all(out);
    s["methods"]["coilc"].clone()
}

fn coilc_result(file: &Path, out: &Path) -> Value {
    let s = run_summary(
        file,
        out,
        &["--set", r#"part=[{ key = "main", methods = ["coilc"] }]"#],
    );
    s["methods"]["coilc"].clone()
}

#[test]
fn tune_turns_a_failing_d_law_into_one_under_which_coilc_reaches_mu() {
    let dir = tmp("tune", "diverging");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("two-link-d.toml");
    std::fs::write(&file, diverging_d_law()).unwrap();

    // The premise: with the file's own law COILC does not reach μ.
    let before = coilc_result(&file, &dir.join("before"));
    assert!(before["first_accurate_trial"].is_null(), "{before}");

    let tuned = dir.join("tuned.toml");
    let o = coilc(&[
        "tune",
        file.to_str().unwrap(),
        "--out",
        tuned.to_str().unwrap(),
        "--quiet",
    ]);
    let text = ok(&o);
    assert!(text.contains("chosen: "), "{text}");
    let csv = std::fs::read_to_string(dir.join("tuned.candidates.csv")).unwrap();
    // A header and one row per candidate (13 laws × 4 filters × 2 tails).
    assert_eq!(csv.lines().count(), 1 + 104, "{csv}");

    // The tuned file is a complete experiment whose law differs from the
    // file's, and under it COILC reaches μ with no sample outside the box.
    let tuned_text = std::fs::read_to_string(&tuned).unwrap();
    assert!(
        tuned_text.starts_with("# Tuned by `coilc tune`"),
        "{tuned_text}"
    );
    let doc: toml::Table = toml::from_str(&tuned_text).unwrap();
    assert_ne!(
        doc["law"].get("gd_over_kd").and_then(|v| v.as_float()),
        Some(3.0),
        "{tuned_text}"
    );
    let after = coilc_result(&tuned, &dir.join("after"));
    let first = after["first_accurate_trial"]
        .as_u64()
        .unwrap_or_else(|| panic!("COILC does not reach mu under the tuned law: {after}"));
    assert!(first < 15, "{after}");
    assert_eq!(after["violations"].as_u64(), Some(0), "{after}");
    // What the tune's table said of the chosen law is what the run did.
    assert!(
        text.contains(&format!("reaches μ at trial {first}, stays within μ)")),
        "{text}"
    );
    assert_eq!(after["stayed_accurate"].as_bool(), Some(true), "{after}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tune_exits_3_and_names_the_limit_when_no_law_reaches_mu() {
    let dir = tmp("tune", "hopeless");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("one-trial.toml");
    // One trial: the unmodelled payload's error cannot be learned away
    // before the budget ends, whatever the law.
    std::fs::write(
        &file,
        with_line(&diverging_d_law(), "trials = 15", "trials = 1"),
    )
    .unwrap();
    let o = coilc(&["tune", file.to_str().unwrap(), "--quiet"]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{stdout}");
    assert!(
        stdout.contains("no candidate made coilc reach μ"),
        "{stdout}"
    );
    assert!(stdout.contains("limited by: "), "{stdout}");
    // The tuned file is still written (with the closest law), beside FILE.
    let tuned = std::fs::read_to_string(dir.join("one-trial.tuned.toml")).unwrap();
    assert!(tuned.contains("No candidate reached mu"), "{tuned}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tune_refuses_an_unknown_method_and_vary_key() {
    let dir = tmp("tune", "bad-args");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("f.toml");
    std::fs::write(&file, diverging_d_law()).unwrap();
    let o = coilc(&["tune", file.to_str().unwrap(), "--method", "pid"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown method `pid`"));
    let o = coilc(&["tune", file.to_str().unwrap(), "--vary", "gains"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("only `--vary feedback`"));
    // The ranking rule is stated where a user looks for it.
    let help = ok(&coilc(&["tune", "--help"]));
    assert!(
        help.contains("below every law that stays accurate"),
        "{help}"
    );
    assert!(!dir.join("f.tuned.toml").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_law_that_loses_accuracy_ranks_below_a_slower_one_that_keeps_it() {
    let dir = tmp("tune", "lost");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("tight.toml");
    // μ just above the error floor of some laws: their error dips below it
    // and comes back above.
    let text = with_line(&diverging_d_law(), "mu_rad = 0.02", "mu_rad = 0.011");
    std::fs::write(&file, text).unwrap();
    let tuned = dir.join("tuned.toml");
    let o = coilc(&[
        "tune",
        file.to_str().unwrap(),
        "--out",
        tuned.to_str().unwrap(),
        "--quiet",
    ]);
    ok(&o);
    let rows = csv_rows(&dir.join("tuned.candidates.csv"));
    let trials = |r: &std::collections::HashMap<String, String>| {
        r["first_accurate_trial"].parse::<usize>().ok()
    };
    let lost: Vec<usize> = (0..rows.len())
        .filter(|&i| !rows[i]["accuracy_lost_at_trial"].is_empty())
        .collect();
    let held: Vec<usize> = (0..rows.len())
        .filter(|&i| trials(&rows[i]).is_some() && rows[i]["accuracy_lost_at_trial"].is_empty())
        .collect();
    // The premise: a law that loses accuracy reaches μ sooner than one that
    // keeps it (so fewest-trials-first alone would have put it above).
    let faster = *lost
        .iter()
        .find(|&&l| held.iter().any(|&h| trials(&rows[h]) > trials(&rows[l])))
        .unwrap_or_else(|| panic!("no lost law faster than a kept one: {rows:?}"));
    // The rule: every law that keeps accuracy ranks above every law that
    // loses it.
    assert!(
        held.iter().all(|&h| lost.iter().all(|&l| h < l)),
        "{rows:?}"
    );
    // The table's claim about that law is what `coilc run` does with it.
    let label = &rows[faster]["law"];
    let run = coilc_with(&file, &dir.join("lost-run"), &law_sets(label));
    assert_eq!(
        run["first_accurate_trial"].as_u64().map(|x| x as usize),
        trials(&rows[faster]),
        "{label}: {run}"
    );
    assert_eq!(run["stayed_accurate"].as_bool(), Some(false), "{run}");
    assert_eq!(
        run["accuracy_lost_at_trial"]
            .as_u64()
            .map(|x| x.to_string()),
        Some(rows[faster]["accuracy_lost_at_trial"].clone()),
        "{run}"
    );
    // The chosen law keeps accuracy when run from the tuned file.
    let chosen = coilc_with(&tuned, &dir.join("chosen-run"), &[]);
    assert_eq!(chosen["stayed_accurate"].as_bool(), Some(true), "{chosen}");
    assert_eq!(
        chosen["first_accurate_trial"].as_u64().map(|x| x as usize),
        trials(&rows[0]),
        "{chosen}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn with_uncertainty_a_candidate_scores_as_its_worst_plant_and_the_table_names_it() {
    let dir = tmp("tune", "uncertain");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("uncertain.toml");
    // The file's payload is 0.5 kg; the controller may face up to 0.8 kg.
    let text = format!(
        "{}[uncertainty]\npayload_mass_kg = [0.5, 0.8]\npayload_position_m = [0.0, 0.0, 0.0]\n",
        with_line(&diverging_d_law(), "trials = 15", "trials = 8")
    );
    std::fs::write(&file, text).unwrap();
    let o = coilc(&["tune", file.to_str().unwrap(), "--quiet"]);
    let stdout = ok(&o);
    assert!(
        stdout.contains("draw 1 = the arm with a 0.8 kg payload"),
        "{stdout}"
    );
    let rows = csv_rows(&dir.join("uncertain.tuned.candidates.csv"));
    let heavy = "the arm with a 0.8 kg payload at [0, 0, 0] m ([uncertainty])";
    // A law that reaches μ and keeps it whose worst plant is the heavier
    // draw.
    let i = rows
        .iter()
        .position(|r| {
            r["worst_plant"] == heavy
                && r["first_accurate_trial"] != "never"
                && r["accuracy_lost_at_trial"].is_empty()
        })
        .unwrap_or_else(|| panic!("no reaching law worst on the heavy draw: {rows:?}"));
    let label = rows[i]["law"].clone();
    let sets = law_sets(&label);
    let mut heavy_sets = sets.clone();
    heavy_sets.push("arm.payload.mass_kg=0.8".to_string());
    let on_heavy = coilc_with(&file, &dir.join("heavy"), &heavy_sets);
    let on_file = coilc_with(&file, &dir.join("nominal"), &sets);
    let n = |v: &Value| v["first_accurate_trial"].as_u64();
    // Its score is the heavier arm's run, and that arm is slower than the
    // file's own (which a tune on the simulated arm alone would have used).
    assert_eq!(
        n(&on_heavy).map(|x| x.to_string()),
        Some(rows[i]["first_accurate_trial"].clone()),
        "{label}: {on_heavy}"
    );
    assert!(n(&on_file) < n(&on_heavy), "{on_file} vs {on_heavy}");
    // Ranked by the worst plant: no candidate above it is slower on its own
    // worst plant.
    for r in &rows[..i] {
        let t: Option<u64> = r["first_accurate_trial"].parse().ok();
        assert!(t.is_some() && t <= n(&on_heavy), "{r:?} above {label}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
