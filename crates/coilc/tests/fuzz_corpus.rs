//! Replays the fuzzers' saved corpus (`fuzz/corpus/*`) through the same
//! library functions the fuzz targets call, so every input the fuzzers
//! kept is a regression test: parsing never panics, and the inputs known
//! to be good still parse (and the known-broken ones still fail).

use std::path::PathBuf;

use coilc::experiment::fuzz;

fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| {
            (
                e.file_name().to_string_lossy().to_string(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn experiment_corpus_replays_without_panics() {
    let files = corpus("experiment");
    assert!(files.len() >= 10, "{} files", files.len());
    for (name, data) in &files {
        let ok = std::panic::catch_unwind(|| fuzz::experiment(data))
            .unwrap_or_else(|_| panic!("{name} panicked"));
        // The shipped examples build (the CSV example's file is not next
        // to the corpus copy, so it cannot); the broken edits do not.
        let expect = matches!(
            name.as_str(),
            "paper.toml" | "paper-pd.toml" | "planar-2link.toml"
        );
        assert_eq!(ok, expect, "{name}");
    }
}

#[test]
fn trajectory_csv_corpus_replays_without_panics() {
    let files = corpus("trajectory_csv");
    assert!(files.len() >= 4);
    for (name, data) in &files {
        let ok = std::panic::catch_unwind(|| fuzz::trajectory_csv(data))
            .unwrap_or_else(|_| panic!("{name} panicked"));
        if name == "good.csv" || name == "coarse.csv" {
            assert!(ok, "{name}");
        }
    }
}
