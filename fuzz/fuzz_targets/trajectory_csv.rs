//! Any bytes through the trajectory CSV reader: a reference or an error,
//! never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    coilc::experiment::fuzz::trajectory_csv(data);
});
