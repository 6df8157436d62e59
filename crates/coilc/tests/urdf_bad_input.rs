//! Broken URDF files: each gives its own clear error (checked by content:
//! it names the file, the element or link or joint, and what was expected),
//! never a panic. Also what must *not* be an error: zero-mass links, a
//! fixed joint's axis and limits, ignored elements, and a triangle-
//! inequality breach (a warning).

use coilc::urdf::{load_str, UrdfOptions};
use coilc::{Error, Model};

const LINK: &str = r#"<inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#;

/// A two-joint arm `base → a → b`; `extra` is spliced into the `<robot>`,
/// `j2` replaces the second joint's inner elements after `type`.
fn arm(j1_extra: &str, extra: &str) -> String {
    format!(
        r#"<robot name="t">
  <link name="base"/>
  <link name="a">{LINK}</link>
  <link name="b">{LINK}</link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>{j1_extra}</joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/></joint>
  {extra}
</robot>"#
    )
}

fn load(text: &str, tip: Option<&str>) -> Result<Model, Error> {
    load_str(
        text,
        "arm.urdf",
        &UrdfOptions {
            tip: tip.map(str::to_string),
            rigid: false,
        },
    )
}

/// The error message, which must name the file and contain every `needle`.
fn error(text: &str, tip: Option<&str>, needles: &[&str]) -> String {
    let e = load(text, tip).expect_err("must be refused");
    assert!(matches!(e, Error::Urdf { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.starts_with("arm.urdf: "), "{msg}");
    for n in needles {
        assert!(msg.contains(n), "`{n}` missing in: {msg}");
    }
    msg
}

#[test]
fn the_template_is_valid() {
    let m = load(&arm("", ""), None).unwrap();
    assert_eq!(m.dof(), 2);
    assert!(m.warnings().is_empty());
}

#[test]
fn not_xml() {
    error(
        "this is < not xml",
        None,
        &["document", "not well-formed XML"],
    );
    error(
        "<robot><link name='a'></robot>",
        None,
        &["not well-formed XML"],
    );
    error(
        "<model/>",
        None,
        &["<model>", "expected the root element <robot>"],
    );
}

#[test]
fn no_links() {
    error(
        "<robot name='r'/>",
        None,
        &["<robot name=\"r\">", "no <link>"],
    );
}

#[test]
fn unknown_parent() {
    let t = arm("", "").replace(r#"<parent link="a"/>"#, r#"<parent link="ghost"/>"#);
    error(
        &t,
        None,
        &[
            "<joint name=\"j2\">",
            "<parent>",
            "`ghost`",
            "does not define",
        ],
    );
}

#[test]
fn branching_without_tip_lists_the_tips() {
    let t = arm(
        "",
        &format!(
            r#"<link name="c">{LINK}</link><joint name="j3" type="prismatic"><parent link="a"/><child link="c"/><axis xyz="1 0 0"/></joint>"#
        ),
    );
    error(&t, None, &["branches", "--tip", "b, c"]);
    // Either tip works; the other branch is locked and merged.
    assert_eq!(load(&t, Some("b")).unwrap().dof(), 2);
    assert_eq!(load(&t, Some("c")).unwrap().dof(), 2);
}

#[test]
fn tip_that_is_not_a_link() {
    error(
        &arm("", ""),
        Some("hand"),
        &["tip `hand`", "not a link", "base, a, b"],
    );
}

#[test]
fn zero_axis() {
    for kind in ["revolute", "continuous", "prismatic"] {
        let t = arm("", "").replace(
            r#"<joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>"#,
            &format!(r#"<joint name="j2" type="{kind}"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>"#),
        );
        error(
            &t,
            None,
            &["<joint name=\"j2\">", "<axis>", kind, "non-zero"],
        );
    }
    // A fixed joint's axis (and limits) are ignored.
    let t = arm(
        "",
        r#"<link name="tool0"/><joint name="f" type="fixed"><parent link="b"/><child link="tool0"/><axis xyz="0 0 0"/><limit lower="1" upper="-1"/></joint>"#,
    );
    assert_eq!(load(&t, None).unwrap().dof(), 2);
}

#[test]
fn negative_mass() {
    let t = arm("", "").replacen(r#"<mass value="1"/>"#, r#"<mass value="-2"/>"#, 1);
    error(
        &t,
        None,
        &["<link name=\"a\">", "<mass>", "-2 kg is negative"],
    );
}

#[test]
fn inertia_with_negative_eigenvalue_and_triangle_breach() {
    let t = arm("", "").replacen(r#"iyy="0.1""#, r#"iyy="-0.1""#, 1);
    error(
        &t,
        None,
        &[
            "<link name=\"a\">",
            "<inertia>",
            "negative principal moment",
        ],
    );
    // Positive definite but Ixx + Iyy < Izz: accepted with a warning.
    let t = arm("", "").replacen(r#"izz="0.1""#, r#"izz="0.5""#, 1);
    let m = load(&t, None).unwrap();
    assert_eq!(m.warnings().len(), 1, "{:?}", m.warnings());
    assert!(m.warnings()[0].to_string().contains("triangle inequality"));
}

#[test]
fn lower_above_upper() {
    let t = arm(
        r#"<limit lower="1" upper="-1" effort="1" velocity="1"/>"#,
        "",
    );
    error(
        &t,
        None,
        &[
            "<joint name=\"j1\">",
            "<limit>",
            "lower = 1 is above upper = -1",
        ],
    );
    // Continuous joints ignore lower/upper, even inverted ones.
    let t = t.replacen(r#"type="revolute""#, r#"type="continuous""#, 1);
    assert_eq!(load(&t, None).unwrap().position_limits()[0], None);
}

#[test]
fn missing_inertial_on_a_moving_link() {
    let t = arm("", "").replacen(
        &format!(r#"<link name="b">{LINK}</link>"#),
        r#"<link name="b"/>"#,
        1,
    );
    error(
        &t,
        None,
        &["<link name=\"b\">", "no <inertial>", "`j2` moves it"],
    );
    // Zero mass and zero inertia are fine.
    let zero = r#"<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#;
    let t = arm("", "").replacen(
        &format!(r#"<link name="b">{LINK}</link>"#),
        &format!(r#"<link name="b">{zero}</link>"#),
        1,
    );
    assert_eq!(load(&t, None).unwrap().links()[1].mass, 0.0);
}

#[test]
fn mimic_on_the_chain_is_refused_off_it_locked() {
    let t = arm("", "").replace(
        r#"<axis xyz="0 1 0"/></joint>"#,
        r#"<axis xyz="0 1 0"/><mimic joint="j1" multiplier="2"/></joint>"#,
    );
    error(
        &t,
        None,
        &["<joint name=\"j2\">", "mimics joint `j1`", "on the chain"],
    );
    // Off the chain (tip a): locked, its link merged into a.
    let m = load(&t, Some("a")).unwrap();
    assert_eq!(m.dof(), 1);
    assert_eq!(m.links()[0].mass, 2.0);
}

#[test]
fn loops_and_second_parents() {
    let t = arm(
        "",
        r#"<joint name="back" type="fixed"><parent link="b"/><child link="a"/></joint>"#,
    );
    error(
        &t,
        None,
        &["<joint name=\"back\">", "already has parent joint `j1`"],
    );
    let t = r#"<robot><link name="a"/><link name="b"/>
      <joint name="x" type="fixed"><parent link="a"/><child link="b"/></joint>
      <joint name="y" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
    error(t, None, &["loop"]);
}

#[test]
fn not_a_number() {
    for bad in ["NaN", "inf", "1e400", "abc"] {
        let t = arm("", "").replacen(
            r#"<origin xyz="0 0 0.5"/>"#,
            &format!(r#"<origin xyz="0 {bad} 0.5"/>"#),
            1,
        );
        error(&t, None, &["<joint name=\"j2\">", "<origin>", "`xyz`", bad]);
    }
    let t = arm("", "").replacen(r#"<origin xyz="0 0 0.5"/>"#, r#"<origin xyz="0 0.5"/>"#, 1);
    error(&t, None, &["`xyz`", "needs three numbers, has 2"]);
}

#[test]
fn ten_megabytes_of_nested_garbage() {
    let mut t = String::from("<robot>");
    let mut depth = 0;
    while t.len() < 10_000_000 {
        t.push_str("<g a='&#1;'>");
        depth += 1;
    }
    for _ in 0..depth / 2 {
        t.push_str("</g>");
    }
    // Unbalanced: malformed XML, reported as such.
    error(&t, None, &["document"]);
    // Balanced and well-formed: no links.
    let mut t = String::from("<robot>");
    for _ in 0..depth {
        t.push_str("<g>");
    }
    for _ in 0..depth {
        t.push_str("</g>");
    }
    t.push_str("</robot>");
    let e = load(&t, None).expect_err("refused");
    assert!(e.to_string().contains("arm.urdf"), "{e}");
}

#[test]
fn no_movable_joint() {
    let t = r#"<robot><link name="a"/><link name="b"/><joint name="x" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"#;
    error(t, None, &["no revolute, continuous or prismatic joint"]);
    error(t, Some("b"), &["<link name=\"b\">", "no movable joint"]);
}
