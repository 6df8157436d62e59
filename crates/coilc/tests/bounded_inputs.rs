//! Every file the library reads goes through one capped reader
//! (`persist::read_capped`, cap `persist::MAX_INPUT_BYTES` = 256 MiB): a
//! device without a length (`/dev/zero`) or a sparse file larger than the
//! cap is refused with the cap named in the message, by the experiment,
//! sweep, CSV-trajectory, URDF and learning-state readers alike, instead of
//! growing memory until the machine gives out.

use std::io::Write;
use std::path::{Path, PathBuf};

use coilc::persist::{read_capped, MAX_INPUT_BYTES};

/// A fresh folder under the system temp folder for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("coilc-bounded-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_cap_is_exact_and_named() {
    let d = scratch("exact");
    let p = d.join("f.bin");
    std::fs::File::create(&p)
        .unwrap()
        .write_all(&[7u8; 1000])
        .unwrap();
    assert_eq!(read_capped(&p, 1000).unwrap(), vec![7u8; 1000]);
    assert_eq!(read_capped(&p, 4096).unwrap().len(), 1000);
    let e = read_capped(&p, 999).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
    let msg = e.to_string();
    assert!(msg.contains("f.bin") && msg.contains("999 bytes"), "{msg}");
    let e = read_capped(&d, 10).unwrap_err().to_string();
    assert!(e.contains("folder"), "{e}");
    assert_eq!(MAX_INPUT_BYTES, 256 << 20);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_sparse_file_past_the_cap_is_refused_without_reading_it() {
    let d = scratch("sparse");
    let p = d.join("huge.urdf");
    let f = std::fs::File::create(&p).unwrap();
    // 1 GiB of holes: no disk, and reading it whole would need 1 GiB.
    f.set_len(4 * MAX_INPUT_BYTES).unwrap();
    drop(f);
    let msg = read_capped(&p, MAX_INPUT_BYTES).unwrap_err().to_string();
    assert!(msg.contains("256 MiB"), "{msg}");
    let e = coilc::urdf::load_file(&p, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("huge.urdf") && e.contains("256 MiB"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Every reader on `/dev/zero` (which never ends and states no length):
/// refused at the cap, the cap in the message. One test, so that at most
/// one reader holds its 256 MiB buffer at a time.
#[cfg(unix)]
#[test]
fn dev_zero_is_refused_by_every_reader() {
    let zero = Path::new("/dev/zero");
    if !zero.exists() {
        return;
    }
    let has_cap = |what: &str, msg: String| {
        assert!(
            msg.contains("256 MiB") && msg.contains("/dev/zero"),
            "{what}: {msg}"
        );
    };
    // Experiment file.
    let e = coilc::experiment::load_file(zero, &[]).unwrap_err();
    has_cap("experiment", e.to_string());
    // Sweep file.
    let e = coilc::experiment::Sweep::load(zero, &[]).unwrap_err();
    has_cap("sweep", e.to_string());
    // URDF.
    let e = coilc::urdf::load_file(zero, &Default::default()).unwrap_err();
    has_cap("urdf", e.to_string());
    // Learning state.
    let e = coilc::ilc::LearningState::read_file(zero).unwrap_err();
    has_cap("learning state", e.to_string());
    // CSV trajectory named by an experiment file.
    let ex = coilc::experiment::example("csv-trajectory").expect("the CSV example ships");
    let (exp, src) = coilc::experiment::parse(
        "csv-trajectory.toml",
        ex.toml,
        &["trajectory.csv=\"/dev/zero\"".to_string()],
    )
    .unwrap();
    let e = coilc::experiment::build(&exp, &src, Path::new(".")).unwrap_err();
    has_cap("csv", e.to_string());
}
