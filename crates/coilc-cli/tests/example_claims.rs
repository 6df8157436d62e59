//! What the shipped examples' comments say of them holds: each claim in a
//! file's header is checked here on a full run of that file.

mod common;

use common::{coilc, ok, run_summary, tmp};
use serde_json::Value;

fn run_example(name: &str) -> Value {
    let dir = tmp("claims", name);
    ok(&coilc(&["example", name, "--out", dir.to_str().unwrap()]));
    let file = dir.join(format!("{name}.toml"));
    let summary = run_summary(&file, &dir.join("results"), &[]);
    let _ = std::fs::remove_dir_all(&dir);
    summary
}

#[test]
fn planar_2link_does_what_its_header_says() {
    let s = run_example("planar-2link");
    let m = |name: &str| s["methods"][name].clone();
    let (standard, bea, coilc_m) = (m("standard"), m("bea"), m("coilc"));
    // "standard ILC leaves the box in its first trials"
    assert!(standard["violations"].as_u64().unwrap() > 0, "{standard}");
    assert!(standard["trials"][0]["violations"].as_u64().unwrap() > 0);
    // "COILC's first trials stop at the elbow's limits (its speed limit,
    // then its upper position limit) and it learns the payload away within
    // the 40 trials"
    let trials = coilc_m["trials"].as_array().unwrap();
    assert_eq!(trials[0]["stop_reason"], "velocity_max:2");
    assert_eq!(trials[1]["stop_reason"], "position_max:2");
    for t in trials {
        let reason = t["stop_reason"].as_str().unwrap();
        assert!(reason == "completed" || reason.ends_with(":2"), "{reason}");
    }
    assert_eq!(coilc_m["violations"].as_u64(), Some(0), "{coilc_m}");
    let first = coilc_m["first_accurate_trial"]
        .as_u64()
        .expect("COILC reaches mu");
    assert!(first < 40, "{first}");
    // "BEA stays inside the box too but does not reach mu within them"
    assert_eq!(bea["violations"].as_u64(), Some(0), "{bea}");
    assert!(bea["first_accurate_trial"].is_null(), "{bea}");
    assert_eq!(bea["trials"][0]["stop_reason"], "error_bound");
}

/// Every `docs/NAME.md` that a shipped example, the README or the
/// architecture notes point a reader to exists.
#[test]
fn every_docs_file_the_project_names_exists() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut texts = vec![
        std::fs::read_to_string(root.join("README.md")).unwrap(),
        std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap(),
    ];
    for e in std::fs::read_dir(root.join("crates/coilc/experiments")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            texts.push(std::fs::read_to_string(p).unwrap());
        }
    }
    let mut named = 0;
    for t in &texts {
        for (i, _) in t.match_indices("docs/") {
            let rest = &t[i + 5..];
            let end = rest
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.'))
                .unwrap_or(rest.len());
            let name = rest[..end].trim_end_matches('.');
            if name.ends_with(".md") {
                named += 1;
                assert!(
                    root.join("docs").join(name).is_file(),
                    "docs/{name} is named but missing"
                );
            }
        }
    }
    assert!(
        named > 0,
        "no docs/*.md reference found: the scan is broken"
    );
}
