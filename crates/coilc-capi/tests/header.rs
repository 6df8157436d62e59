//! `include/coilc.h` matches the library: the same exported functions
//! (names, parameter counts, and every parameter's and the return's full C
//! type, mapped from the Rust types of the `#[no_mangle] extern "C" fn`s in
//! `src/ffi.rs` and `src/workspace.rs`), and the same `#define COILC_*` values as the Rust
//! constants (`COILC_ABI_VERSION` included); the header's structs have the
//! Rust layout; and the header compiles cleanly as C99 and as C++17
//! (`-Wall -Wextra -Werror -pedantic`).

use std::collections::BTreeMap;

const HEADER: &str = include_str!("../include/coilc.h");
const FFI_RS: &str = include_str!("../src/ffi.rs");
const WORKSPACE_RS: &str = include_str!("../src/workspace.rs");
const STATUS: &str = include_str!("../src/status.rs");
const SESSION: &str = include_str!("../src/session.rs");
const LIB: &str = include_str!("../src/lib.rs");

/// Every source file with `#[no_mangle]` exports, as one text.
fn ffi() -> String {
    format!("{FFI_RS}\n{WORKSPACE_RS}")
}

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
    let all = ffi();
    let mut rest = all.as_str();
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
        .chain(LIB.lines())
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

/// A C type in one spelling: `*` as its own token, single spaces
/// (`const double*` → `const double *`, `coilc_session **` → `coilc_session * *`).
fn canonical(c: &str) -> String {
    c.replace('*', " * ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// One function's C signature: return type and parameter types.
type Signature = (String, Vec<String>);

/// `name → signature` of the header's function declarations (parameter
/// names dropped), from header text `h`.
fn header_signatures(h: &str) -> BTreeMap<String, Signature> {
    let text: String = strip_comments(h)
        .lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n");
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    let mut out = BTreeMap::new();
    for decl in text.split(';') {
        // What follows the last brace: drops `extern "C" {` and struct bodies.
        let decl = decl.rsplit(['{', '}']).next().unwrap().trim();
        let Some(paren) = decl.find('(') else {
            continue;
        };
        if decl.contains("typedef") {
            continue;
        }
        let head = &decl[..paren];
        let name_at = head
            .trim_end()
            .rfind(|c: char| !ident(c))
            .map_or(0, |i| i + 1);
        let name = head[name_at..].trim().to_string();
        if !name.starts_with("coilc_") {
            continue;
        }
        let ret = canonical(&head[..name_at]);
        let list = decl[paren + 1..decl.rfind(')').unwrap()].trim();
        let params = if list.is_empty() || list == "void" {
            Vec::new()
        } else {
            list.split(',')
                .map(|p| {
                    let p = p.trim();
                    // Drop the parameter's name: the identifier at the end,
                    // unless the type would be left empty.
                    let cut = p.trim_end_matches(ident);
                    canonical(if cut.trim().is_empty() { p } else { cut })
                })
                .collect()
        };
        assert!(
            out.insert(name.clone(), (ret, params)).is_none(),
            "{name} declared twice"
        );
    }
    out
}

/// The C spelling of a Rust FFI type, as `coilc.h` must declare it.
fn c_type(rust: &str) -> String {
    let t = rust.trim();
    for (prefix, constant) in [("*const ", true), ("*mut ", false)] {
        if let Some(inner) = t.strip_prefix(prefix) {
            let pointee_is_pointer = inner.trim_start().starts_with('*');
            let inner = c_type(inner);
            return canonical(&match (constant, pointee_is_pointer) {
                (true, false) => format!("const {inner} *"),
                (true, true) => format!("{inner} const *"),
                (false, _) => format!("{inner} *"),
            });
        }
    }
    let base = t.rsplit("::").next().unwrap();
    let c = match base {
        "f64" | "c_double" => "double",
        "f32" | "c_float" => "float",
        "usize" | "size_t" => "size_t",
        "isize" => "ptrdiff_t",
        "c_int" => "int",
        "i32" => "int32_t",
        "c_uint" => "unsigned int",
        "c_long" => "long",
        "c_char" => "char",
        "c_void" => "void",
        "u8" => "uint8_t",
        "u16" => "uint16_t",
        "u32" => "uint32_t",
        "u64" => "uint64_t",
        "i64" => "int64_t",
        "bool" => "bool",
        "Session" | "coilc_session" => "coilc_session",
        "CoilcVerdict" => "coilc_verdict",
        "CoilcTrialInfo" => "coilc_trial_info",
        other => panic!(
            "no C spelling for the Rust FFI type `{other}` (in `{rust}`): extend c_type in tests/header.rs"
        ),
    };
    c.to_string()
}

/// Splits `s` at commas outside `<>`, `()` and `[]`.
fn split_top(s: &str) -> Vec<&str> {
    let (mut depth, mut start, mut out) = (0i32, 0, Vec::new());
    for (i, c) in s.char_indices() {
        match c {
            '<' | '(' | '[' => depth += 1,
            '>' | ')' | ']' => depth -= 1,
            ',' if depth == 0 => {
                out.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&s[start..]);
    out.into_iter().filter(|p| !p.trim().is_empty()).collect()
}

/// `name → signature` of the exported Rust functions, in C spelling.
fn rust_signatures(ffi: &str) -> BTreeMap<String, Signature> {
    let mut out = BTreeMap::new();
    let mut rest = ffi;
    while let Some(i) = rest.find("#[no_mangle]") {
        rest = &rest[i + "#[no_mangle]".len()..];
        let sig = &rest[rest.find("extern \"C\" fn ").unwrap() + "extern \"C\" fn ".len()..];
        let open = sig.find('(').unwrap();
        let name = sig[..open].trim().to_string();
        // The parameter list's closing parenthesis (types may hold parentheses).
        let mut depth = 0;
        let close = sig[open..]
            .char_indices()
            .find_map(|(i, c)| {
                match c {
                    '(' => depth += 1,
                    ')' => depth -= 1,
                    _ => {}
                }
                (depth == 0).then_some(open + i)
            })
            .unwrap();
        let params = split_top(&sig[open + 1..close])
            .into_iter()
            .map(|p| {
                let (_, ty) = p.split_once(':').unwrap_or_else(|| panic!("{name}: `{p}`"));
                c_type(ty)
            })
            .collect();
        let tail = &sig[close + 1..sig[close..].find('{').unwrap() + close];
        let ret = match tail.trim().strip_prefix("->") {
            Some(r) => c_type(r),
            None => "void".to_string(),
        };
        out.insert(name, (ret, params));
    }
    out
}

#[test]
fn header_types_match_the_rust_signatures() {
    let h = header_signatures(HEADER);
    let r = rust_signatures(&ffi());
    assert_eq!(
        h.keys().collect::<Vec<_>>(),
        r.keys().collect::<Vec<_>>(),
        "header (left) and src/ffi.rs (right) export different functions"
    );
    let differ: Vec<String> = r
        .iter()
        .filter(|(n, s)| h[*n] != **s)
        .map(|(n, s)| format!("{n}: header {:?}, Rust {s:?}", h[n]))
        .collect();
    assert!(differ.is_empty(), "C types differ:\n{}", differ.join("\n"));
    // Spot checks that the spelling is C's.
    assert_eq!(r["coilc_version"], ("const char *".to_string(), vec![]));
    assert_eq!(r["coilc_session_free"].1, ["coilc_session * *"]);
    assert_eq!(
        r["coilc_session_set_workspace"],
        (
            "int".to_string(),
            ["coilc_session *", "const char *"]
                .map(String::from)
                .to_vec()
        )
    );
    assert_eq!(
        r["coilc_session_check"],
        (
            "int".to_string(),
            [
                "coilc_session *",
                "size_t",
                "const double *",
                "const double *",
                "size_t",
                "coilc_verdict *"
            ]
            .map(String::from)
            .to_vec()
        )
    );
}

#[test]
fn the_type_comparison_sees_a_changed_type() {
    let base = header_signatures(HEADER);
    for (from, to) in [
        (
            "int coilc_session_check(coilc_session *s, size_t k, const double *q,",
            "int coilc_session_check(coilc_session *s, int k, const double *q,",
        ),
        (
            "int coilc_session_input_at(coilc_session *s, size_t k, double *u_out,",
            "int coilc_session_input_at(coilc_session *s, size_t k, const double *u_out,",
        ),
        (
            "const char *coilc_version(void);",
            "char *coilc_version(void);",
        ),
    ] {
        assert!(HEADER.contains(from), "the header no longer has `{from}`");
        let changed = header_signatures(&HEADER.replace(from, to));
        assert_ne!(changed, base, "{to}");
        assert_eq!(changed.len(), base.len());
    }
    assert_eq!(c_type("*const *mut Session"), "coilc_session * const *");
    assert_eq!(c_type("*mut std::os::raw::c_char"), "char *");
}

/// The C++ (or C) compiler for the compile checks: `$COILC_CXX`/`$CXX`
/// (`$COILC_CC`/`$CC`), else `c++` (`cc`); `None` after saying why when
/// there is none and `COILC_REQUIRE_CC` is not `1`.
fn compiler(cxx: bool) -> Option<String> {
    let (vars, default) = if cxx {
        (["COILC_CXX", "CXX"], "c++")
    } else {
        (["COILC_CC", "CC"], "cc")
    };
    let c = vars
        .iter()
        .find_map(|v| std::env::var(v).ok())
        .unwrap_or_else(|| default.into());
    let found = std::process::Command::new(&c)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if found {
        return Some(c);
    }
    assert!(
        std::env::var("COILC_REQUIRE_CC").map_or(true, |v| v != "1"),
        "COILC_REQUIRE_CC=1 but the compiler `{c}` was not found"
    );
    eprintln!("SKIPPED: no compiler `{c}` (COILC_REQUIRE_CC=1 makes this a failure)");
    None
}

/// Compiles `source` (which includes coilc.h) with `args`; panics with the
/// diagnostics when it does not compile cleanly.
fn compile_clean(compiler: &str, args: &[&str], file: &str, source: &str) {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("header_compile");
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join(file);
    std::fs::write(&src, source).unwrap();
    let o = std::process::Command::new(compiler)
        .args(args)
        .args([
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-fsyntax-only",
            "-I",
        ])
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/include"))
        .arg(&src)
        .output()
        .expect("run the compiler");
    assert!(
        o.status.success(),
        "{compiler} {args:?} on coilc.h:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Uses a few declarations so the compiler checks them, not only parses.
const USE_HEADER: &str = r#"#include "coilc.h"
#if COILC_ABI_VERSION != 0
#error "unexpected COILC_ABI_VERSION"
#endif
int use_header(coilc_session *s, const double *q, const double *qd);
int use_header(coilc_session *s, const double *q, const double *qd) {
    coilc_verdict v;
    int rc = coilc_session_check(s, 0, q, qd, 6, &v);
    return rc == COILC_OK && v.stop ? v.reason : rc + (coilc_version()[0] != 0);
}
"#;

#[test]
fn the_header_compiles_as_cxx17() {
    let Some(cxx) = compiler(true) else { return };
    compile_clean(&cxx, &["-std=c++17", "-x", "c++"], "use.cpp", USE_HEADER);
}

#[test]
fn the_header_compiles_as_c99() {
    let Some(cc) = compiler(false) else { return };
    compile_clean(&cc, &["-std=c99", "-x", "c"], "use.c", USE_HEADER);
}
