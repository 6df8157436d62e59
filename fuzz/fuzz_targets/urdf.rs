//! Fuzz target for the URDF loader: any bytes must give a model or an
//! error, never a panic; a model that loads must evaluate its dynamics at
//! a state without panicking either. `crates/coilc/tests/urdf_fuzz_corpus.rs`
//! replays `fuzz/corpus/urdf/` through the same calls in `cargo test`.
#![no_main]

use coilc::urdf::{load_bytes, UrdfOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for options in [
        UrdfOptions::default(),
        UrdfOptions {
            tip: Some("tool0".into()),
            rigid: true,
        },
    ] {
        if let Ok(model) = load_bytes(data, "fuzz.urdf", &options) {
            let n = model.dof();
            let mut d = coilc::Data::new(&model);
            let x = vec![0.3; n];
            let _ = coilc::rnea(&model, &mut d, &x, &x, &x);
            let _ = coilc::crba(&model, &mut d, &x);
            let _ = coilc::aba(&model, &mut d, &x, &x, &x);
            let _ = coilc::forward_kinematics(&model, &mut d, &x);
        }
    }
});
