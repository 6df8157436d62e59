//! Any bytes through the experiment parser and plan builder: a plan or
//! problems, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    coilc::experiment::fuzz::experiment(data);
});
