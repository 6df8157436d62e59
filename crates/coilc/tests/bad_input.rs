//! Bad input gives an [`coilc::Error`], never a panic, and the error names
//! what is wrong: the link (Display counts from 1, the field from 0) for a
//! bad model description — mismatched DH columns, negative or non-finite
//! mass, non-symmetric or non-PSD inertia, a base that is not a rigid
//! transform — and the argument and entry for bad algorithm input —
//! non-finite `q`/`q̇`/`q̈`/`τ`, wrong lengths, a `Data` built for another
//! model — checked on every algorithm. Physical consistency: the published
//! PUMA 560 sets build with readable warnings (zero-mass link 1, link 3 of
//! the consensus set breaking the triangle inequality), `Consistency::Strict`
//! refuses the same tables naming the link, `Consistency::Off` yields none.

use coilc::{
    models, Consistency, CoulombLaw, Data, DhConvention, DhRow, Error, LinkSpec, Model,
    ModelBuilder,
};

/// A valid three-link arm; `corrupt` may spoil link specs before build.
fn arm(corrupt: impl FnOnce(&mut [LinkSpec])) -> coilc::Result<Model> {
    let mut links: Vec<LinkSpec> = (0..3)
        .map(|i| {
            LinkSpec::revolute(
                format!("l{}", i + 1),
                DhRow {
                    a: 0.3,
                    alpha: 0.5,
                    ..DhRow::default()
                },
            )
            .with_inertial(
                1.0,
                [0.1, 0.0, 0.0],
                [[0.02, 0.0, 0.0], [0.0, 0.03, 0.0], [0.0, 0.0, 0.04]],
            )
        })
        .collect();
    corrupt(&mut links);
    let mut b = ModelBuilder::new("arm", DhConvention::Standard);
    for l in links {
        b = b.link(l);
    }
    b.build()
}

/// The error must be `InvalidModel` for `link` (0-based) and its Display
/// must name "link {link+1}" and contain every `words` entry.
fn expect_link_error(r: coilc::Result<Model>, link: usize, words: &[&str]) {
    let e = r.expect_err("the builder accepted a bad link");
    match &e {
        Error::InvalidModel { link: Some(l), .. } => assert_eq!(*l, link, "{e}"),
        other => panic!("expected InvalidModel for link {link}, got {other:?}"),
    }
    let text = e.to_string();
    assert!(
        text.contains(&format!("link {}:", link + 1)),
        "message does not name link {}: {text}",
        link + 1
    );
    for w in words {
        assert!(text.contains(w), "message lacks {w:?}: {text}");
    }
}

#[test]
fn valid_arm_builds() {
    // The baseline the corruptions start from is accepted without
    // findings, so each refusal below is caused by its corruption.
    let m = arm(|_| {}).unwrap();
    assert!(m.warnings().is_empty(), "{:?}", m.warnings());
}

#[test]
fn dh_table_with_mismatched_columns() {
    let b = || ModelBuilder::new("t", DhConvention::Standard);
    let three = [0.0; 3];
    for (col, r) in [
        ("alpha", b().dh_table(&three, &[0.0; 2], &three, &three)),
        ("d", b().dh_table(&three, &three, &[0.0; 4], &three)),
        ("offset", b().dh_table(&three, &three, &three, &[0.0; 1])),
    ] {
        let e = r.expect_err("mismatched DH columns accepted");
        assert!(
            matches!(&e, Error::InvalidModel { link: None, what } if what.contains(col)),
            "{e:?}"
        );
        let text = e.to_string();
        assert!(
            text.contains(&format!("column `{col}`")) && text.contains("column `a` has 3"),
            "{text}"
        );
    }
    // Equal lengths are fine and give one revolute link per row.
    let m = b()
        .dh_table(&three, &three, &[0.1, 0.2, 0.3], &three)
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(m.dof(), 3);
}

#[test]
fn negative_or_non_finite_mass() {
    expect_link_error(arm(|l| l[1].mass = -2.0), 1, &["mass", "-2"]);
    expect_link_error(arm(|l| l[2].mass = f64::NAN), 2, &["mass"]);
    expect_link_error(arm(|l| l[0].com[1] = f64::INFINITY), 0, &["centre of mass"]);
}

#[test]
fn non_symmetric_inertia() {
    expect_link_error(
        arm(|l| l[2].inertia[0][1] = 0.005),
        2,
        &["not symmetric", "I[0][1]"],
    );
}

#[test]
fn non_psd_inertia() {
    // Positive diagonal, symmetric, but eigenvalues 0.05, −0.01, 0.04:
    // only an eigenvalue check catches it. A hard error even when
    // consistency checks are off.
    let bad = [[0.02, 0.03, 0.0], [0.03, 0.02, 0.0], [0.0, 0.0, 0.04]];
    expect_link_error(arm(|l| l[0].inertia = bad), 0, &["positive semi-definite"]);
    let mut b = ModelBuilder::new("off", DhConvention::Modified).consistency(Consistency::Off);
    b = b.link(LinkSpec::revolute("a", DhRow::default()).with_inertial(1.0, [0.0; 3], bad));
    let e = b
        .build()
        .expect_err("non-PSD inertia accepted with consistency off");
    assert!(
        matches!(e, Error::InvalidModel { link: Some(0), .. }),
        "{e:?}"
    );
}

#[test]
fn bad_base_and_payload_and_smoothing() {
    let mut t = nalgebra::Matrix4::identity();
    t[(0, 0)] = 2.0; // a scaling, not a rotation
    let e = ModelBuilder::new("b", DhConvention::Standard)
        .base(t)
        .link(LinkSpec::revolute("a", DhRow::default()))
        .build()
        .expect_err("scaled base accepted");
    assert!(
        matches!(&e, Error::InvalidModel { link: None, .. }) && e.to_string().contains("base"),
        "{e}"
    );
    let p = models::puma560();
    let e = p
        .with_payload(-1.0, [0.0; 3])
        .expect_err("negative payload");
    assert!(
        matches!(&e, Error::InvalidParameter { name, .. } if name == "payload"),
        "{e:?}"
    );
    let e = p
        .with_coulomb_law(CoulombLaw::Tanh { v_s: 0.0 })
        .expect_err("v_s = 0");
    assert!(e.to_string().contains("v_s"), "{e}");
}

/// Runs every algorithm with the given arguments and returns each error
/// (or panics when one succeeds).
fn all_errors(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
    x: &[f64],
) -> Vec<(&'static str, Error)> {
    fn err<T: std::fmt::Debug>(name: &'static str, r: coilc::Result<T>) -> (&'static str, Error) {
        (name, r.expect_err(name))
    }
    vec![
        err("rnea", coilc::rnea(model, data, q, qd, x).map(|_| ())),
        err("crba", coilc::crba(model, data, q).map(|_| ())),
        err("aba", coilc::aba(model, data, q, qd, x).map(|_| ())),
        err("gravity", coilc::gravity(model, data, q).map(|_| ())),
        err("coriolis", coilc::coriolis(model, data, q, qd).map(|_| ())),
        err(
            "nonlinear_effects",
            coilc::nonlinear_effects(model, data, q, qd).map(|_| ()),
        ),
        err(
            "forward_kinematics",
            coilc::forward_kinematics(model, data, q).map(|_| ()),
        ),
    ]
}

#[test]
fn non_finite_q_names_argument_and_entry() {
    let m = models::puma560();
    let mut d = Data::new(&m);
    let z = [0.0; 6];
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut q = [0.1; 6];
        q[3] = bad;
        for (algo, e) in all_errors(&m, &mut d, &q, &z, &z) {
            assert_eq!(
                e,
                Error::NonFinite {
                    argument: "q",
                    index: 3
                },
                "{algo}"
            );
            let text = e.to_string();
            assert!(
                text.contains("`q`") && text.contains("entry 4"),
                "{algo}: {text}"
            );
        }
    }
}

#[test]
fn non_finite_qd_qdd_tau_name_argument_and_entry() {
    let m = models::puma560();
    let mut d = Data::new(&m);
    let q = [0.1; 6];
    let z = [0.0; 6];
    let mut qd = [0.2; 6];
    qd[5] = f64::NAN;
    let mut x = [0.3; 6];
    x[1] = f64::INFINITY;
    let nf = |argument, index| Error::NonFinite { argument, index };
    let checks: Vec<(&str, coilc::Result<()>, Error)> = vec![
        (
            "rnea qd",
            coilc::rnea(&m, &mut d, &q, &qd, &z).map(|_| ()),
            nf("qd", 5),
        ),
        (
            "rnea qdd",
            coilc::rnea(&m, &mut d, &q, &z, &x).map(|_| ()),
            nf("qdd", 1),
        ),
        (
            "aba qd",
            coilc::aba(&m, &mut d, &q, &qd, &z).map(|_| ()),
            nf("qd", 5),
        ),
        (
            "aba tau",
            coilc::aba(&m, &mut d, &q, &z, &x).map(|_| ()),
            nf("tau", 1),
        ),
        (
            "coriolis qd",
            coilc::coriolis(&m, &mut d, &q, &qd).map(|_| ()),
            nf("qd", 5),
        ),
        (
            "nonlinear_effects qd",
            coilc::nonlinear_effects(&m, &mut d, &q, &qd).map(|_| ()),
            nf("qd", 5),
        ),
    ];
    for (what, r, want) in checks {
        let e = r.expect_err(what);
        assert_eq!(e, want, "{what}");
        let text = e.to_string();
        let (arg, entry) = match &want {
            Error::NonFinite { argument, index } => (*argument, index + 1),
            _ => unreachable!(),
        };
        assert!(
            text.contains(&format!("`{arg}`")) && text.contains(&format!("entry {entry}")),
            "{what}: {text}"
        );
    }
}

#[test]
fn wrong_lengths_name_argument() {
    let m = models::puma560();
    let mut d = Data::new(&m);
    let (q5, z6) = ([0.0; 5], [0.0; 6]);
    for (algo, e) in all_errors(&m, &mut d, &q5, &z6, &z6) {
        assert_eq!(
            e,
            Error::DimensionMismatch {
                argument: "q",
                expected: 6,
                found: 5
            },
            "{algo}"
        );
        assert!(
            e.to_string().contains("`q` has 5 entries, expected 6"),
            "{algo}: {e}"
        );
    }
    let z7 = [0.0; 7];
    let dm = |argument, found| Error::DimensionMismatch {
        argument,
        expected: 6,
        found,
    };
    let e = coilc::rnea(&m, &mut d, &z6, &z7, &z6).unwrap_err();
    assert_eq!(e, dm("qd", 7));
    let e = coilc::rnea(&m, &mut d, &z6, &z6, &q5).unwrap_err();
    assert_eq!(e, dm("qdd", 5));
    let e = coilc::aba(&m, &mut d, &z6, &z6, &z7).unwrap_err();
    assert_eq!(e, dm("tau", 7));
    assert!(e.to_string().contains("`tau`"), "{e}");
    let e = coilc::coriolis(&m, &mut d, &z6, &q5).unwrap_err();
    assert_eq!(e, dm("qd", 5));
}

#[test]
fn data_built_for_another_model() {
    let puma = models::puma560();
    let planar = models::planar_2r(1.0, 1.0, 1.0, 1.0);
    let mut d = Data::new(&planar);
    let z = [0.0; 6];
    for (algo, e) in all_errors(&puma, &mut d, &z, &z, &z) {
        assert_eq!(
            e,
            Error::DimensionMismatch {
                argument: "data",
                expected: 6,
                found: 2
            },
            "{algo}"
        );
        assert!(e.to_string().contains("`data`"), "{algo}: {e}");
    }
    // The workspace is still usable for its own model afterwards.
    assert!(coilc::gravity(&planar, &mut d, &[0.0, 0.0]).is_ok());
}

#[test]
fn published_sets_build_with_readable_warnings() {
    // Consensus set: link 1 (zero mass, inertia diag(0, 0.35, 0), which
    // also breaks the triangle inequality) and link 3 (Ixx + Izz =
    // 0.0785 < Iyy = 0.086).
    let p = models::puma560();
    let w: Vec<(usize, String)> = p
        .warnings()
        .iter()
        .map(|w| (w.link, w.to_string()))
        .collect();
    let links: Vec<usize> = w.iter().map(|(l, _)| *l).collect();
    assert_eq!(links, [0, 0, 2], "{w:?}");
    assert!(
        w.iter()
            .any(|(l, t)| *l == 0 && t.starts_with("link 1: ") && t.contains("zero mass")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|(l, t)| *l == 2 && t.starts_with("link 3: ") && t.contains("triangle")),
        "{w:?}"
    );
    // AKB set: link 1 only (its link 3 is consistent).
    let a = models::puma560_akb();
    let links: Vec<usize> = a.warnings().iter().map(|w| w.link).collect();
    assert_eq!(links, [0, 0], "{:?}", a.warnings());
    assert!(a
        .warnings()
        .iter()
        .any(|w| w.to_string().starts_with("link 1: ") && w.what.contains("zero mass")));
}

#[test]
fn strict_refuses_the_published_tables_naming_the_link() {
    let strict = |m: &Model| m.to_builder().consistency(Consistency::Strict).build();
    expect_link_error(strict(&models::puma560()), 0, &[]);
    expect_link_error(strict(&models::puma560_akb()), 0, &[]);
    // With link 1 made physical, Strict stops at link 3 of the consensus
    // set and says why.
    let mut b = models::puma560()
        .to_builder()
        .consistency(Consistency::Strict);
    let l1 = b.link_mut(0).unwrap();
    l1.mass = 1.0;
    l1.inertia = [[0.2, 0.0, 0.0], [0.0, 0.35, 0.0], [0.0, 0.0, 0.2]];
    expect_link_error(b.build(), 2, &["triangle inequality"]);
    // … while the AKB set with the same repair is accepted outright.
    let mut b = models::puma560_akb()
        .to_builder()
        .consistency(Consistency::Strict);
    let l1 = b.link_mut(0).unwrap();
    l1.mass = 1.0;
    l1.inertia = [[0.2, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.35]];
    assert!(b.build().unwrap().warnings().is_empty());
}

#[test]
fn consistency_off_yields_no_warnings_and_the_same_dynamics() {
    for m in [models::puma560(), models::puma560_akb()] {
        let off = m
            .to_builder()
            .consistency(Consistency::Off)
            .build()
            .unwrap();
        assert!(off.warnings().is_empty(), "{:?}", off.warnings());
        assert!(!m.warnings().is_empty());
        let q = [0.3, -0.2, 0.5, 0.1, -0.4, 0.2];
        let (mut d1, mut d2) = (Data::new(&m), Data::new(&off));
        let m1 = coilc::crba(&m, &mut d1, &q).unwrap();
        let m2 = coilc::crba(&off, &mut d2, &q).unwrap();
        assert_eq!(m1, m2, "{}", m.name());
    }
}
