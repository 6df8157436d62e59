//! Gives the C library its soname, `libcoilc.so.<COILC_ABI_VERSION>`, so
//! that programs linked against it record the ABI they were built for (see
//! `scripts/install-capi.sh`, which installs the file under that name).
//! The version is read from `src/lib.rs` (`pub const COILC_ABI_VERSION`),
//! its one definition. No native code is built here.

fn main() {
    println!("cargo:rerun-if-changed=src/lib.rs");
    let lib = std::fs::read_to_string("src/lib.rs").expect("reading src/lib.rs");
    let abi: u32 = lib
        .lines()
        .find_map(|l| {
            l.trim()
                .strip_prefix("pub const COILC_ABI_VERSION: c_int = ")
        })
        .and_then(|v| v.trim_end_matches(';').trim().parse().ok())
        .expect("src/lib.rs defines `pub const COILC_ABI_VERSION: c_int = N;`");
    let soname = format!("libcoilc.so.{abi}");
    println!("cargo:rustc-env=COILC_SONAME={soname}");
    // ELF platforms only; the flag is GNU ld / lld / gold syntax.
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if matches!(
        os.as_str(),
        "linux" | "android" | "freebsd" | "netbsd" | "openbsd" | "dragonfly"
    ) {
        println!("cargo:rustc-cdylib-link-arg=-Wl,-soname,{soname}");
    }
}
