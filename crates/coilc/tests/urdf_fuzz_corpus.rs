//! Replays the URDF fuzz target's saved corpus (`fuzz/corpus/urdf/`)
//! through the same calls as `fuzz/fuzz_targets/urdf.rs`: every input gives
//! a model or an `Error::Urdf`, never a panic, and a loaded model evaluates
//! its dynamics. The corpus holds valid arms and broken ones; the test also
//! checks that both kinds are there (so a lost corpus fails it).

use coilc::urdf::{load_bytes, UrdfOptions};
use coilc::Error;

#[test]
fn corpus_replays_without_panics() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz/corpus/urdf");
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .expect("the fuzz corpus folder exists")
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    let (mut loaded, mut refused) = (0, 0);
    for path in &entries {
        let data = std::fs::read(path).unwrap();
        for options in [
            UrdfOptions::default(),
            UrdfOptions {
                tip: Some("tool0".into()),
                rigid: true,
            },
        ] {
            match load_bytes(&data, "fuzz.urdf", &options) {
                Ok(model) => {
                    loaded += 1;
                    let n = model.dof();
                    let mut d = coilc::Data::new(&model);
                    let x = vec![0.3; n];
                    let tau = coilc::rnea(&model, &mut d, &x, &x, &x).unwrap().to_vec();
                    assert!(tau.iter().all(|t| t.is_finite()), "{}", path.display());
                    coilc::crba(&model, &mut d, &x).unwrap();
                    let qdd = coilc::aba(&model, &mut d, &x, &x, &tau).unwrap();
                    assert!(qdd.iter().all(|a| a.is_finite()), "{}", path.display());
                    coilc::forward_kinematics(&model, &mut d, &x).unwrap();
                }
                Err(e) => {
                    refused += 1;
                    assert!(matches!(e, Error::Urdf { .. }), "{}: {e:?}", path.display());
                    assert!(e.to_string().starts_with("fuzz.urdf: "), "{e}");
                }
            }
        }
    }
    assert!(entries.len() >= 5, "corpus has {} files", entries.len());
    assert!(
        loaded > 0 && refused > 0,
        "loaded {loaded}, refused {refused}"
    );
}
