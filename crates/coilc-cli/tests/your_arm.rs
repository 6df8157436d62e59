//! What `docs/your-arm.md` says of its worked example holds: the first
//! UR5 file is predicted to diverge and sags at its start pose; the tuned
//! file makes COILC accurate at trial 20 and keeps it, with no sample
//! outside the box (a regression check of the guide's table), while the
//! same law without its Q-filter is accurate sooner (trial 15) but loses it
//! at trial 16 — the faster law `tune` ranked below it; the candidates CSV
//! beside the tuned file says the same of both.

mod common;

use std::path::PathBuf;

use common::{coilc, ok, run_summary, tmp};

fn guide_file(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs/your-arm")
        .join(name)
}

#[test]
fn the_first_ur5_file_is_called_diverging_and_its_sag_is_reported() {
    let stdout = ok(&coilc(&[
        "check",
        guide_file("ur5-first.toml").to_str().unwrap(),
    ]));
    assert!(
        stdout.contains("verdict: diverges within 7 trials"),
        "{stdout}"
    );
    assert!(stdout.contains("on the simulated arm"), "{stdout}");
    assert!(stdout.contains("sag of 0.4148 rad on joint 3"), "{stdout}");
}

#[test]
fn the_tuned_ur5_file_does_what_the_guide_says() {
    let out = tmp("your-arm", "tuned");
    let s = run_summary(&guide_file("ur5-tuned.toml"), &out, &[]);
    let m = |name: &str| s["methods"][name].clone();
    let (standard, bea, coilc_m) = (m("standard"), m("bea"), m("coilc"));
    assert_eq!(
        coilc_m["first_accurate_trial"].as_u64(),
        Some(20),
        "{coilc_m}"
    );
    assert_eq!(
        coilc_m["stayed_accurate"].as_bool(),
        Some(true),
        "{coilc_m}"
    );
    assert!(coilc_m["accuracy_lost_at_trial"].is_null(), "{coilc_m}");
    assert!((coilc_m["robot_time_s"].as_f64().unwrap() - 25.673).abs() <= 5e-4);
    assert_eq!(
        standard["first_accurate_trial"].as_u64(),
        Some(27),
        "{standard}"
    );
    assert_eq!(standard["stayed_accurate"].as_bool(), Some(true));
    assert!(bea["first_accurate_trial"].is_null(), "{bea}");
    for x in [&standard, &bea, &coilc_m] {
        assert_eq!(x["violations"].as_u64(), Some(0), "{x}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_faster_law_the_tune_ranked_lower_loses_accuracy() {
    let tuned = std::fs::read_to_string(guide_file("ur5-tuned.toml")).unwrap();
    assert!(tuned.contains("\nq_filter_hz = 5.0\n"), "{tuned}");
    // The same file without the Q-filter, in a scratch folder (so its URDF
    // path, relative to the guide's folder, is made absolute).
    let urdf = "urdf = \"../../crates/coilc/tests/fixtures/ur5.urdf\"";
    assert!(tuned.contains(urdf), "{tuned}");
    let abs = guide_file("../../crates/coilc/tests/fixtures/ur5.urdf");
    let dir = tmp("your-arm", "unfiltered-file");
    std::fs::create_dir_all(&dir).unwrap();
    let unfiltered = dir.join("ur5-unfiltered.toml");
    std::fs::write(
        &unfiltered,
        tuned
            .replace("\nq_filter_hz = 5.0\n", "\n")
            .replace(urdf, &format!("urdf = {:?}", abs.to_str().unwrap())),
    )
    .unwrap();
    let out = tmp("your-arm", "unfiltered");
    let s = run_summary(
        &unfiltered,
        &out,
        &["--set", r#"part=[{ key = "main", methods = ["coilc"] }]"#],
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&out);
    let c = &s["methods"]["coilc"];
    assert_eq!(c["first_accurate_trial"].as_u64(), Some(15), "{c}");
    assert_eq!(c["stayed_accurate"].as_bool(), Some(false), "{c}");
    assert_eq!(c["accuracy_lost_at_trial"].as_u64(), Some(16), "{c}");
    assert!((c["robot_time_s"].as_f64().unwrap() - 17.115).abs() <= 5e-4);
    assert_eq!(c["violations"].as_u64(), Some(0), "{c}");

    // The candidates CSV written with the tuned file ranks the chosen law
    // first and this one, though faster, below every law that kept μ.
    let csv = std::fs::read_to_string(guide_file("ur5-tuned.candidates.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(
        &rows[0][1..6],
        &[
            "d Γd/Kd=1.5 q=5Hz tail=hold_correction ωn×1.4",
            "monotone",
            "the simulated arm",
            "20",
            ""
        ],
        "{csv}"
    );
    let lost = rows
        .iter()
        .position(|r| r[1] == "d Γd/Kd=1.5 tail=hold_correction ωn×1.4")
        .unwrap();
    assert_eq!(&rows[lost][4..6], &["15", "16"], "{csv}");
    let kept_last = rows
        .iter()
        .rposition(|r| r[4].parse::<u64>().is_ok() && r[5].is_empty())
        .unwrap();
    assert!(kept_last < lost, "{csv}");
}
