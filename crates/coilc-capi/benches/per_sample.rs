//! Per-sample cost of the C ABI (filled in below).
fn main() {}
