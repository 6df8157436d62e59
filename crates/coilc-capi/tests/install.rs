//! `scripts/install-capi.sh PREFIX LIBDIR` installs the C library that
//! `cargo test` built into a temp prefix, and C programs build against that
//! prefix the two ways a user would: with `pkg-config` and with CMake's
//! `find_package(coilc)`.
//!
//! What is checked:
//! - the prefix holds exactly the promised files: the header, the shared
//!   library `libcoilc.so.VERSION` with the symlinks `libcoilc.so.ABI` and
//!   `libcoilc.so`, `libcoilc.a`, `coilc.pc`, `coilcConfig.cmake` and
//!   `coilcConfigVersion.cmake`;
//! - the shared library's soname is `libcoilc.so.<COILC_ABI_VERSION>`, and
//!   a program linked with `-lcoilc` records that name (`NEEDED`), not the
//!   file's;
//! - a small C program, built with `pkg-config --cflags --libs coilc` and,
//!   separately, by CMake against `coilc::coilc` (shared) and
//!   `coilc::coilc_static`, runs and reports the library's version string,
//!   a refused call's status code and message, and a session's trial index —
//!   the values the Rust side defines;
//! - `examples/c/robot_loop.c` compiles and links against the prefix by
//!   both routes (running it needs the plant of `tests/c_example.rs`);
//! - `find_package(coilc 0.1)` succeeds and `find_package(coilc 0.2)` is
//!   refused by the version file (before 1.0 a minor release may break).
//!
//! `cc`, `pkg-config`, `cmake` and `readelf` are needed; as root on Debian
//! the test installs `cmake` and `pkg-config` with apt-get where missing.
//! Otherwise it is skipped with a message, and with `COILC_REQUIRE_CC=1`
//! (set by `.ci/run`) it fails instead.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use coilc_capi::{COILC_ABI_VERSION, SONAME};

const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Calls whose results the Rust side defines; prints them one per line.
const SMOKE_C: &str = r#"#include <stdio.h>
#include <string.h>
#include "coilc.h"

int main(void) {
    double q[2] = {0.0, 0.0};
    coilc_session *s = NULL;
    size_t trial = 99;
    int bad = coilc_session_new(1, 1, 0.001, q, q, q, 2, NULL);
    printf("abi %d\n", COILC_ABI_VERSION);
    printf("version %s\n", coilc_version());
    printf("reason1 %s\n", coilc_reason_name(COILC_REASON_COMPLETED));
    printf("null_out %d %s\n", bad, strlen(coilc_last_error_message()) > 0 ? "message" : "none");
    if (coilc_session_new(1, 1, 0.001, q, q, q, 2, &s) != COILC_OK ||
        coilc_session_trial(s, &trial) != COILC_OK) {
        printf("error %s\n", coilc_last_error_message());
        return 1;
    }
    printf("trial %zu\n", trial);
    bad = coilc_session_free(&s);
    printf("free %d %s\n", bad, s == NULL ? "null" : "set");
    return 0;
}
"#;

const CMAKE_LISTS: &str = r#"cmake_minimum_required(VERSION 3.16)
project(coilc_install_test C)
find_package(coilc ${COILC_WANT} REQUIRED)
add_executable(smoke smoke.c)
target_link_libraries(smoke PRIVATE coilc::coilc)
add_executable(smoke_static smoke.c)
target_link_libraries(smoke_static PRIVATE coilc::coilc_static)
add_executable(robot_loop robot_loop.c)
target_compile_definitions(robot_loop PRIVATE _POSIX_C_SOURCE=200112L)
target_link_libraries(robot_loop PRIVATE coilc::coilc)
"#;

fn have(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status").is_ok_and(|s| {
        s.lines()
            .find_map(|l| l.strip_prefix("Uid:"))
            .and_then(|l| l.split_whitespace().next().map(|u| u == "0"))
            .unwrap_or(false)
    })
}

/// The C compiler, after installing `cmake`/`pkg-config` where missing;
/// `None` (after saying why) when a tool is missing and not required.
fn tools() -> Option<String> {
    let cc = std::env::var("COILC_CC")
        .or_else(|_| std::env::var("CC"))
        .unwrap_or_else(|_| "cc".into());
    let missing = |cc: &str| -> Vec<String> {
        [cc, "pkg-config", "cmake", "readelf"]
            .into_iter()
            .filter(|p| !have(p))
            .map(String::from)
            .collect()
    };
    let mut gone = missing(&cc);
    if gone.iter().any(|p| p == "cmake" || p == "pkg-config") && is_root() && have("apt-get") {
        eprintln!("install: installing cmake pkg-config with apt-get");
        let apt = |args: &[&str]| {
            Command::new("apt-get")
                .args(["-q", "-o", "DPkg::Lock::Timeout=300"])
                .args(args)
                .env("DEBIAN_FRONTEND", "noninteractive")
                .output()
                .is_ok_and(|o| o.status.success())
        };
        let _ = apt(&["update"])
            && apt(&[
                "install",
                "-y",
                "--no-install-recommends",
                "cmake",
                "pkg-config",
            ]);
        gone = missing(&cc);
    }
    if gone.is_empty() {
        return Some(cc);
    }
    let why = format!(
        "{} not found (apt-get could not install them)",
        gone.join(", ")
    );
    assert!(
        std::env::var("COILC_REQUIRE_CC").map_or(true, |v| v != "1"),
        "COILC_REQUIRE_CC=1 but {why}"
    );
    eprintln!("SKIPPED install: {why} (COILC_REQUIRE_CC=1 makes this a failure)");
    None
}

/// The folder holding the `libcoilc_capi.{so,a}` this `cargo test` built.
fn built_libraries() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let found = [deps, deps.parent().unwrap()]
        .into_iter()
        .find(|d| d.join("libcoilc_capi.so").is_file() && d.join("libcoilc_capi.a").is_file())
        .unwrap_or_else(|| panic!("libcoilc_capi.so/.a not found near {}", exe.display()))
        .to_path_buf();
    found
}

fn ok(o: &Output, what: &str) -> String {
    assert!(
        o.status.success(),
        "{what}: {}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// `readelf -d` entries of one tag (`SONAME`, `NEEDED`): the names in `[…]`.
fn dynamic(file: &Path, tag: &str) -> Vec<String> {
    let out = ok(
        &Command::new("readelf")
            .arg("-d")
            .arg(file)
            .output()
            .unwrap(),
        "readelf -d",
    );
    out.lines()
        .filter(|l| l.contains(&format!("({tag})")))
        .filter_map(|l| Some(l[l.find('[')? + 1..l.rfind(']')?].to_string()))
        .collect()
}

/// Runs a built smoke program and checks what it printed.
fn check_smoke(exe: &Path, ld_path: Option<&Path>) {
    let mut c = Command::new(exe);
    if let Some(p) = ld_path {
        c.env("LD_LIBRARY_PATH", p);
    }
    let out = ok(&c.output().unwrap(), &exe.display().to_string());
    let want = format!(
        "abi {COILC_ABI_VERSION}\nversion {VERSION}\nreason1 completed\nnull_out {} message\n\
         trial 0\nfree {} null\n",
        coilc_capi::status::COILC_ERR_NULL,
        coilc_capi::status::COILC_OK
    );
    assert_eq!(out, want, "{}", exe.display());
}

#[test]
fn the_installed_prefix_builds_c_programs_with_pkg_config_and_cmake() {
    let Some(cc) = tools() else { return };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("install");
    let _ = std::fs::remove_dir_all(&dir);
    let (prefix, src) = (dir.join("prefix"), dir.join("src"));
    std::fs::create_dir_all(&src).unwrap();
    let libs = built_libraries();
    let said = ok(
        &Command::new("sh")
            .arg(root.join("scripts/install-capi.sh"))
            .arg(&prefix)
            .arg(&libs)
            .output()
            .unwrap(),
        "scripts/install-capi.sh",
    );
    assert!(said.contains(SONAME), "{said}");
    assert_eq!(SONAME, format!("libcoilc.so.{COILC_ABI_VERSION}"));

    // The files, the symlink chain and the soname.
    let lib = prefix.join("lib");
    let real = format!("libcoilc.so.{VERSION}");
    for f in [
        "include/coilc.h",
        "lib/libcoilc.a",
        "lib/pkgconfig/coilc.pc",
        "lib/cmake/coilc/coilcConfig.cmake",
        "lib/cmake/coilc/coilcConfigVersion.cmake",
    ] {
        assert!(prefix.join(f).is_file(), "{f} not installed");
    }
    assert!(lib.join(&real).is_file());
    assert_eq!(
        std::fs::read_link(lib.join(SONAME)).unwrap(),
        Path::new(&real)
    );
    assert_eq!(
        std::fs::read_link(lib.join("libcoilc.so")).unwrap(),
        Path::new(SONAME)
    );
    assert_eq!(dynamic(&lib.join(&real), "SONAME"), [SONAME]);
    assert_eq!(
        std::fs::read(prefix.join("include/coilc.h")).unwrap(),
        std::fs::read(root.join("crates/coilc-capi/include/coilc.h")).unwrap()
    );
    std::fs::write(src.join("smoke.c"), SMOKE_C).unwrap();
    std::fs::copy(
        root.join("examples/c/robot_loop.c"),
        src.join("robot_loop.c"),
    )
    .unwrap();

    // pkg-config.
    let pc = |args: &[&str]| -> Vec<String> {
        ok(
            &Command::new("pkg-config")
                .args(args)
                .arg("coilc")
                .env("PKG_CONFIG_PATH", lib.join("pkgconfig"))
                .output()
                .unwrap(),
            &format!("pkg-config {args:?} coilc"),
        )
        .split_whitespace()
        .map(String::from)
        .collect()
    };
    assert_eq!(pc(&["--modversion"]), [VERSION]);
    let (cflags, libs) = (pc(&["--cflags"]), pc(&["--libs"]));
    assert_eq!(cflags, [format!("-I{}", prefix.join("include").display())]);
    assert!(libs.contains(&"-lcoilc".to_string()), "{libs:?}");
    assert!(pc(&["--static", "--libs"]).contains(&"-lpthread".to_string()));
    let build = |name: &str| {
        let exe = dir.join(format!("{name}_pc"));
        ok(
            &Command::new(&cc)
                .args([
                    "-std=c99",
                    "-D_POSIX_C_SOURCE=200112L",
                    "-Wall",
                    "-Wextra",
                    "-Werror",
                ])
                .args(&cflags)
                .arg(src.join(format!("{name}.c")))
                .args(&libs)
                .arg("-o")
                .arg(&exe)
                .output()
                .unwrap(),
            &format!("cc {name}.c with pkg-config's flags {cflags:?} {libs:?}"),
        );
        exe
    };
    let smoke = build("smoke");
    assert!(dynamic(&smoke, "NEEDED").contains(&SONAME.to_string()));
    check_smoke(&smoke, Some(&lib));
    let robot = build("robot_loop");
    assert!(dynamic(&robot, "NEEDED").contains(&SONAME.to_string()));

    // CMake: find_package(coilc 0.1) with both targets; 0.2 refused.
    std::fs::write(src.join("CMakeLists.txt"), CMAKE_LISTS).unwrap();
    let configure = |want: &str, build: &Path| {
        Command::new("cmake")
            .arg("-S")
            .arg(&src)
            .arg("-B")
            .arg(build)
            .arg(format!("-DCMAKE_PREFIX_PATH={}", prefix.display()))
            .arg(format!("-DCOILC_WANT={want}"))
            .arg(format!("-DCMAKE_C_COMPILER={cc}"))
            .arg("-DCMAKE_C_FLAGS=-Wall -Wextra -Werror")
            .output()
            .unwrap()
    };
    let refused = configure("0.2", &dir.join("build_0.2"));
    assert!(
        !refused.status.success(),
        "find_package(coilc 0.2) accepted {VERSION}"
    );
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains(VERSION),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
    );
    let b = dir.join("build");
    ok(
        &configure("0.1", &b),
        "cmake configure with find_package(coilc 0.1)",
    );
    ok(
        &Command::new("cmake")
            .arg("--build")
            .arg(&b)
            .output()
            .unwrap(),
        "cmake --build",
    );
    // The shared target: CMake's build-tree RPATH finds the prefix's library.
    check_smoke(&b.join("smoke"), None);
    assert!(dynamic(&b.join("smoke"), "NEEDED").contains(&SONAME.to_string()));
    // The static target: no libcoilc at run time.
    check_smoke(&b.join("smoke_static"), None);
    assert!(!dynamic(&b.join("smoke_static"), "NEEDED")
        .iter()
        .any(|n| n.starts_with("libcoilc")));
    assert!(dynamic(&b.join("robot_loop"), "NEEDED").contains(&SONAME.to_string()));
}
