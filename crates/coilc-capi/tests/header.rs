//! `include/coilc.h` matches the library: the same exported functions
//! (names and parameter counts) as the `#[no_mangle] extern "C" fn`s in
//! `src/ffi.rs`, and the same `#define COILC_*` values as the Rust
//! constants; the header's structs have the Rust layout.

use std::collections::BTreeMap;

const HEADER: &str = include_str!("../include/coilc.h");
const FFI: &str = include_str!("../src/ffi.rs");
const STATUS: &str = include_str!("../src/status.rs");
const SESSION: &str = include_str!("../src/session.rs");

/// Parameter count of a parenthesised list (`void` and `()` are 0).
fn params(list: &str) -> usize {
    let l = list.trim();
    if l.is_empty() || l == "void" {
        0
    } else {
        l.split(',').filter(|p| !p.trim().is_empty()).count()
    }
}

/// Header text without comments.
fn strip_comments(s: &str) -> String {
    let mut out = String::new();
    let mut rest = s;
    while let Some(i) = rest.find("/*") {
        out.push_str(&rest[..i]);
        rest = match rest[i..].find("*/") {
            Some(j) => &rest[i + j + 2..],
            None => "",
        };
    }
    out.push_str(rest);
    out
}

/// `name → parameter count` of the header's function declarations.
fn header_functions() -> BTreeMap<String, usize> {
    let text = strip_comments(HEADER);
    let mut out = BTreeMap::new();
    // Declarations end with `);` and may span lines: split on `;`.
    for decl in text.split(';') {
        let decl = decl.trim();
        let Some(open) = decl.find("coilc_").and_then(|i| {
            let tail = &decl[i..];
            tail.find('(').map(|p| (i, i + p))
        }) else {
            continue;
        };
        let (start, paren) = open;
        let name = decl[start..paren].trim();
        if decl.starts_with('#')
            || decl.contains("typedef")
            || !name.chars().all(|c| c.is_alphanumeric() || c == '_')
        {
            continue;
        }
        let close = decl
            .rfind(')')
            .expect("a declaration closes its parameter list");
        assert!(
            out.insert(name.to_string(), params(&decl[paren + 1..close]))
                .is_none(),
            "{name} declared twice"
        );
    }
    out
}

/// `name → parameter count` of the exported Rust functions.
fn rust_functions() -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    let mut rest = FFI;
    while let Some(i) = rest.find("#[no_mangle]") {
        rest = &rest[i + "#[no_mangle]".len()..];
        let sig_start = rest
            .find("extern \"C\" fn ")
            .expect("#[no_mangle] on an extern fn")
            + "extern \"C\" fn ".len();
        let sig = &rest[sig_start..];
        let paren = sig.find('(').unwrap();
        let name = sig[..paren].trim().to_string();
        let close = sig.find(')').unwrap();
        out.insert(name, params(&sig[paren + 1..close]));
    }
    out
}

fn header_defines() -> BTreeMap<String, i64> {
    HEADER
        .lines()
        .filter_map(|l| l.strip_prefix("#define COILC_"))
        .filter_map(|l| {
            let mut it = l.split_whitespace();
            let name = format!("COILC_{}", it.next()?);
            let v = it.next()?.parse().ok()?;
            Some((name, v))
        })
        .collect()
}

fn rust_constants() -> BTreeMap<String, i64> {
    STATUS
        .lines()
        .chain(SESSION.lines())
        .filter_map(|l| l.trim().strip_prefix("pub const COILC_"))
        .map(|l| {
            let (name, value) = l.split_once(": c_int = ").expect("a c_int constant");
            (
                format!("COILC_{name}"),
                value.trim_end_matches(';').parse().expect("an integer"),
            )
        })
        .collect()
}

#[test]
fn header_declares_exactly_the_exported_functions() {
    let h = header_functions();
    let r = rust_functions();
    assert!(
        r.len() >= 18,
        "parsed {} exported functions: {r:?}",
        r.len()
    );
    assert_eq!(h, r, "header (left) and src/ffi.rs (right) differ");
}

#[test]
fn header_constants_have_the_rust_values() {
    let h = header_defines();
    let r = rust_constants();
    assert!(r.len() >= 20, "parsed {} constants", r.len());
    assert_eq!(h, r, "header (left) and Rust (right) constants differ");
    assert_eq!(r["COILC_OK"], 0);
    assert!(r
        .iter()
        .filter(|(k, _)| k.starts_with("COILC_ERR_"))
        .all(|(_, v)| *v < 0));
}

#[test]
fn header_structs_have_the_rust_layout() {
    use coilc_capi::{CoilcTrialInfo, CoilcVerdict};
    use std::mem::{offset_of, size_of};
    // coilc_verdict: three ints.
    assert_eq!(
        size_of::<CoilcVerdict>(),
        3 * size_of::<std::os::raw::c_int>()
    );
    // coilc_trial_info: size_t, double, int, int, double — C's layout rules.
    let align = |o: usize, a: usize| o.div_ceil(a) * a;
    let f = std::mem::align_of::<f64>();
    let t = align(size_of::<usize>(), f);
    assert_eq!(offset_of!(CoilcTrialInfo, trial), 0);
    assert_eq!(offset_of!(CoilcTrialInfo, stop_time_s), t);
    assert_eq!(offset_of!(CoilcTrialInfo, reason), t + 8);
    assert_eq!(offset_of!(CoilcTrialInfo, joint), t + 12);
    assert_eq!(offset_of!(CoilcTrialInfo, max_error_rad), align(t + 16, f));
    assert!(HEADER.contains("size_t trial;") && HEADER.contains("double stop_time_s;"));
}

#[test]
fn the_parsers_see_a_difference() {
    // The comparison is not vacuous: dropping one declaration is noticed.
    let mut h = header_functions();
    h.remove("coilc_session_push");
    assert_ne!(h, rust_functions());
    assert_eq!(params("const double *q, size_t dof"), 2);
    assert_eq!(params("void"), 0);
}
