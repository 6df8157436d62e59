//! The algorithms against hand-derived closed forms. (1) The planar 2R arm
//! of `models::planar_2r` (point masses at the link tips, gravity along −y):
//! mass matrix, Coriolis vector, gravity torque, inverse and forward
//! dynamics, and tip position. (2) Prismatic joints: a single vertical
//! prismatic joint (`τ = m(q̈ + g)`) and a revolute–prismatic "polar" arm
//! in a vertical plane, built in both DH conventions, whose Lagrangian is
//! short enough to differentiate by hand. Tolerance: `max|a − b| ≤ 1e-12 ·
//! max(1, max|b|)` — the closed forms are evaluated with the same
//! sines and cosines, so only rounding (~10 ε on O(10) N·m torques) may
//! separate them.

mod common;

use coilc::{models, Consistency, Data, DhConvention, DhRow, LinkSpec, Model, ModelBuilder};
use common::{rel_dev, Rng};
use std::f64::consts::FRAC_PI_2;

const G: f64 = 9.81;
const TOL: f64 = 1e-12;

/// Closed-form terms of the planar 2R arm with point masses at the tips.
///
/// Tip positions: `p1 = l1(c1, s1)`, `p2 = p1 + l2(c12, s12)`. Height is `y`
/// (gravity `−G·ŷ`), so `V = m1 G l1 s1 + m2 G (l1 s1 + l2 s12)` and
/// `g = ∂V/∂q = [(m1+m2) G l1 c1 + m2 G l2 c12, m2 G l2 c12]`.
/// `T = ½ m1 |ṗ1|² + ½ m2 |ṗ2|²` gives
/// `M11 = m1 l1² + m2(l1² + 2 l1 l2 c2 + l2²)`, `M12 = m2(l1 l2 c2 + l2²)`,
/// `M22 = m2 l2²`, and with `hc = −m2 l1 l2 s2` the Christoffel terms give
/// `C q̇ = [hc(2 q̇1 q̇2 + q̇2²), −hc q̇1²]`.
struct TwoR {
    l1: f64,
    l2: f64,
    m1: f64,
    m2: f64,
}

impl TwoR {
    fn mass(&self, q: &[f64]) -> [[f64; 2]; 2] {
        let (l1, l2, m1, m2) = (self.l1, self.l2, self.m1, self.m2);
        let c2 = q[1].cos();
        let m11 = m1 * l1 * l1 + m2 * (l1 * l1 + 2.0 * l1 * l2 * c2 + l2 * l2);
        let m12 = m2 * (l1 * l2 * c2 + l2 * l2);
        let m22 = m2 * l2 * l2;
        [[m11, m12], [m12, m22]]
    }

    fn coriolis(&self, q: &[f64], qd: &[f64]) -> [f64; 2] {
        let hc = -self.m2 * self.l1 * self.l2 * q[1].sin();
        [
            hc * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]),
            -hc * qd[0] * qd[0],
        ]
    }

    fn gravity(&self, q: &[f64]) -> [f64; 2] {
        let (l1, l2, m1, m2) = (self.l1, self.l2, self.m1, self.m2);
        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        [
            (m1 + m2) * G * l1 * c1 + m2 * G * l2 * c12,
            m2 * G * l2 * c12,
        ]
    }

    fn tip(&self, q: &[f64]) -> [f64; 2] {
        let q12 = q[0] + q[1];
        [
            self.l1 * q[0].cos() + self.l2 * q12.cos(),
            self.l1 * q[0].sin() + self.l2 * q12.sin(),
        ]
    }
}

fn flat(m: &nalgebra::DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    (0..n)
        .flat_map(|r| (0..n).map(move |c| (r, c)))
        .map(|(r, c)| m[(r, c)])
        .collect()
}

#[test]
fn planar_2r_matches_closed_form() {
    let mut rng = Rng::new(21);
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let arm = TwoR {
            l1: rng.uniform(0.2, 1.5),
            l2: rng.uniform(0.2, 1.5),
            m1: rng.uniform(0.1, 5.0),
            m2: rng.uniform(0.1, 5.0),
        };
        let model = models::planar_2r(arm.l1, arm.l2, arm.m1, arm.m2);
        assert_eq!(model.gravity_vector(), [0.0, -G, 0.0]);
        let mut d = Data::new(&model);
        for _ in 0..50 {
            let q = rng.vec(2, -3.2, 3.2);
            let qd = rng.vec(2, -3.0, 3.0);
            let qdd = rng.vec(2, -10.0, 10.0);
            let mut check = |what: &str, got: &[f64], want: &[f64]| {
                let e = rel_dev(got, want);
                worst = worst.max(e);
                assert!(
                    e <= TOL,
                    "2R {what}: {got:?} vs closed form {want:?} ({e:e}) at q = {q:?}"
                );
            };

            let mc = arm.mass(&q);
            let m = coilc::crba(&model, &mut d, &q).unwrap();
            check("M", &flat(m), &[mc[0][0], mc[0][1], mc[1][0], mc[1][1]]);

            let cc = arm.coriolis(&q, &qd);
            check(
                "C q̇",
                coilc::coriolis(&model, &mut d, &q, &qd).unwrap(),
                &cc,
            );

            let gc = arm.gravity(&q);
            check("g", coilc::gravity(&model, &mut d, &q).unwrap(), &gc);

            // τ = M q̈ + C q̇ + g (no motors, no friction).
            let tau = [
                mc[0][0] * qdd[0] + mc[0][1] * qdd[1] + cc[0] + gc[0],
                mc[1][0] * qdd[0] + mc[1][1] * qdd[1] + cc[1] + gc[1],
            ];
            check(
                "τ",
                coilc::rnea(&model, &mut d, &q, &qd, &qdd).unwrap(),
                &tau,
            );

            // q̈ = M⁻¹(τ − C q̇ − g) with the explicit 2×2 inverse, for an
            // independent random τ.
            let t = rng.vec(2, -30.0, 30.0);
            let r = [t[0] - cc[0] - gc[0], t[1] - cc[1] - gc[1]];
            let det = mc[0][0] * mc[1][1] - mc[0][1] * mc[1][0];
            let acc = [
                (mc[1][1] * r[0] - mc[0][1] * r[1]) / det,
                (-mc[1][0] * r[0] + mc[0][0] * r[1]) / det,
            ];
            // M is near-singular at c2 = ±1 only through m1 → 0; here
            // det ≥ m1 m2 l1² l2² > 0, yet the inverse costs some digits.
            let got = coilc::aba(&model, &mut d, &q, &qd, &t).unwrap();
            let e = rel_dev(got, &acc);
            assert!(e <= 1e-10, "2R q̈: {got:?} vs {acc:?} ({e:e})");

            let p = coilc::forward_kinematics(&model, &mut d, &q).unwrap();
            let tip = arm.tip(&q);
            check(
                "tip",
                &[p[(0, 3)], p[(1, 3)], p[(2, 3)]],
                &[tip[0], tip[1], 0.0],
            );
        }
    }
    println!("planar 2R: worst deviation from the closed form {worst:.2e}");
}

#[test]
fn planar_2r_gravity_signs() {
    // Independent of any algebra: stretched out horizontally along +x, the
    // arm needs positive torques on both joints to hold it against −y
    // gravity (counter-clockwise lifts), the full static moments; hanging
    // straight down it needs none.
    let model = models::planar_2r(1.0, 0.5, 2.0, 3.0);
    let mut d = Data::new(&model);
    let g = coilc::gravity(&model, &mut d, &[0.0, 0.0]).unwrap();
    assert!((g[0] - G * (2.0 * 1.0 + 3.0 * 1.5)).abs() < 1e-12, "{g:?}");
    assert!((g[1] - G * 3.0 * 0.5).abs() < 1e-12, "{g:?}");
    let g = coilc::gravity(&model, &mut d, &[-FRAC_PI_2, 0.0]).unwrap();
    assert!(g.iter().all(|v| v.abs() < 1e-12), "hanging: {g:?}");
    // Released from horizontal with zero torque, it falls: q̈1 < 0.
    let a = coilc::aba(&model, &mut d, &[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0]).unwrap();
    assert!(a[0] < -1.0, "{a:?}");
}

#[test]
fn vertical_prismatic_joint() {
    // One prismatic joint along world z (standard DH, θ = 0), mass m with
    // an arbitrary COM and a physical inertia: a translating body, so
    // τ = m(q̈ + G) exactly, M = m, no velocity terms; the frame sits at
    // z = q + offset.
    let (m, offset) = (3.7, 0.25);
    let model = ModelBuilder::new("lift", DhConvention::Standard)
        .link(
            LinkSpec::prismatic(
                "lift",
                DhRow {
                    a: 0.1,
                    alpha: 0.3,
                    offset,
                    ..DhRow::default()
                },
            )
            .with_inertial(
                m,
                [0.05, -0.02, 0.1],
                [[0.02, 0.001, 0.0], [0.001, 0.03, 0.0], [0.0, 0.0, 0.04]],
            ),
        )
        .build()
        .unwrap();
    assert!(model.warnings().is_empty(), "{:?}", model.warnings());
    let mut d = Data::new(&model);
    let mut rng = Rng::new(22);
    for _ in 0..100 {
        let (q, qd, qdd) = (
            rng.uniform(-1.0, 1.0),
            rng.uniform(-2.0, 2.0),
            rng.uniform(-20.0, 20.0),
        );
        let tau = coilc::rnea(&model, &mut d, &[q], &[qd], &[qdd]).unwrap()[0];
        assert!(
            (tau - m * (qdd + G)).abs() <= TOL * tau.abs().max(1.0),
            "τ = {tau}"
        );
        let acc = coilc::aba(&model, &mut d, &[q], &[qd], &[tau]).unwrap()[0];
        assert!((acc - qdd).abs() <= TOL * qdd.abs().max(1.0), "q̈ = {acc}");
        assert!((coilc::crba(&model, &mut d, &[q]).unwrap()[(0, 0)] - m).abs() <= TOL);
        assert!(coilc::coriolis(&model, &mut d, &[q], &[qd]).unwrap()[0].abs() <= TOL);
        assert!((coilc::gravity(&model, &mut d, &[q]).unwrap()[0] - m * G).abs() <= TOL * m * G);
        let p = coilc::forward_kinematics(&model, &mut d, &[q]).unwrap();
        // Frame 1 = Tz(q + offset)·Tx(a)·Rx(α): origin at (a, 0, q + offset).
        assert!((p[(2, 3)] - (q + offset)).abs() <= TOL, "z = {}", p[(2, 3)]);
        assert!((p[(0, 3)] - 0.1).abs() <= TOL);
    }
}

/// A revolute–prismatic "polar" arm in the vertical x–y plane (gravity −y):
/// joint 1 turns about world z, joint 2 slides radially, at angle q1 from
/// +x. Link 1 is a thin rod along the radial direction: mass m1 at radius
/// r1 and moment J1 about z; link 2 a rod along its own slide axis with its
/// COM at the frame origin (radius q2), mass m2, moment J2 about z.
///
/// `T = ½(m1 r1² + J1 + J2 + m2 q2²) q̇1² + ½ m2 q̇2²`,
/// `V = G (m1 r1 + m2 q2) sin q1`, so
/// `M = diag(m1 r1² + J1 + J2 + m2 q2², m2)`,
/// `C q̇ = [2 m2 q2 q̇1 q̇2, −m2 q2 q̇1²]`,
/// `g = [G (m1 r1 + m2 q2) cos q1, m2 G sin q1]`.
struct Polar {
    m1: f64,
    r1: f64,
    j1: f64,
    m2: f64,
    j2: f64,
}

impl Polar {
    /// Standard DH: row 1 `Rz(q1 + π/2)·Rx(π/2)` puts `z1` radial and `y1`
    /// along world z; row 2 is `Tz(q2)`. Rod inertias: zero about the
    /// rod's own axis (z), J about the two others.
    fn standard(&self) -> Model {
        ModelBuilder::new("polar-std", DhConvention::Standard)
            .gravity([0.0, -G, 0.0])
            .consistency(Consistency::Strict)
            .link(
                LinkSpec::revolute(
                    "turn",
                    DhRow {
                        alpha: FRAC_PI_2,
                        offset: FRAC_PI_2,
                        ..DhRow::default()
                    },
                )
                .with_inertial(
                    self.m1,
                    [0.0, 0.0, self.r1],
                    rod([1.0, 1.0, 0.0], self.j1),
                ),
            )
            .link(
                LinkSpec::prismatic("slide", DhRow::default()).with_inertial(
                    self.m2,
                    [0.0; 3],
                    rod([1.0, 1.0, 0.0], self.j2),
                ),
            )
            .build()
            .unwrap()
    }

    /// Modified DH: row 1 `Rz(q1 + π/2)` (frame 1: `z1` = world z, radial
    /// = −y1), row 2 `Rx(π/2)·Tz(q2)` (frame 2 as in the standard table).
    fn modified(&self) -> Model {
        ModelBuilder::new("polar-mdh", DhConvention::Modified)
            .gravity([0.0, -G, 0.0])
            .consistency(Consistency::Strict)
            .link(
                LinkSpec::revolute(
                    "turn",
                    DhRow {
                        offset: FRAC_PI_2,
                        ..DhRow::default()
                    },
                )
                .with_inertial(
                    self.m1,
                    [0.0, -self.r1, 0.0],
                    rod([1.0, 0.0, 1.0], self.j1),
                ),
            )
            .link(
                LinkSpec::prismatic(
                    "slide",
                    DhRow {
                        alpha: FRAC_PI_2,
                        ..DhRow::default()
                    },
                )
                .with_inertial(self.m2, [0.0; 3], rod([1.0, 1.0, 0.0], self.j2)),
            )
            .build()
            .unwrap()
    }

    fn mass(&self, q: &[f64]) -> [f64; 2] {
        [
            self.m1 * self.r1 * self.r1 + self.j1 + self.j2 + self.m2 * q[1] * q[1],
            self.m2,
        ]
    }

    fn coriolis(&self, q: &[f64], qd: &[f64]) -> [f64; 2] {
        [
            2.0 * self.m2 * q[1] * qd[0] * qd[1],
            -self.m2 * q[1] * qd[0] * qd[0],
        ]
    }

    fn gravity(&self, q: &[f64]) -> [f64; 2] {
        [
            G * (self.m1 * self.r1 + self.m2 * q[1]) * q[0].cos(),
            self.m2 * G * q[0].sin(),
        ]
    }
}

/// Inertia `J·diag(axes)`: a thin rod has J about the two axes across it.
fn rod(axes: [f64; 3], j: f64) -> [[f64; 3]; 3] {
    [
        [axes[0] * j, 0.0, 0.0],
        [0.0, axes[1] * j, 0.0],
        [0.0, 0.0, axes[2] * j],
    ]
}

#[test]
fn revolute_prismatic_arm_matches_closed_form_in_both_conventions() {
    let mut rng = Rng::new(23);
    let mut worst: f64 = 0.0;
    for _ in 0..10 {
        let arm = Polar {
            m1: rng.uniform(0.5, 4.0),
            r1: rng.uniform(0.1, 0.6),
            j1: rng.uniform(0.01, 0.2),
            m2: rng.uniform(0.5, 4.0),
            j2: rng.uniform(0.01, 0.2),
        };
        for model in [arm.standard(), arm.modified()] {
            let mut d = Data::new(&model);
            for _ in 0..50 {
                let q = [rng.uniform(-3.2, 3.2), rng.uniform(-1.0, 1.0)];
                let qd = rng.vec(2, -3.0, 3.0);
                let qdd = rng.vec(2, -10.0, 10.0);
                let mut check = |what: &str, got: &[f64], want: &[f64]| {
                    let e = rel_dev(got, want);
                    worst = worst.max(e);
                    assert!(
                        e <= TOL,
                        "{} {what}: {got:?} vs closed form {want:?} ({e:e}) at q = {q:?}",
                        model.name()
                    );
                };
                let mc = arm.mass(&q);
                let m = coilc::crba(&model, &mut d, &q).unwrap();
                check("M", &flat(m), &[mc[0], 0.0, 0.0, mc[1]]);
                let cc = arm.coriolis(&q, &qd);
                check(
                    "C q̇",
                    coilc::coriolis(&model, &mut d, &q, &qd).unwrap(),
                    &cc,
                );
                let gc = arm.gravity(&q);
                check("g", coilc::gravity(&model, &mut d, &q).unwrap(), &gc);
                let tau = [
                    mc[0] * qdd[0] + cc[0] + gc[0],
                    mc[1] * qdd[1] + cc[1] + gc[1],
                ];
                check(
                    "τ",
                    coilc::rnea(&model, &mut d, &q, &qd, &qdd).unwrap(),
                    &tau,
                );
                check(
                    "q̈",
                    coilc::aba(&model, &mut d, &q, &qd, &tau).unwrap(),
                    &qdd,
                );
                // The slider's frame origin is at radius q2 along angle q1.
                let p = coilc::forward_kinematics(&model, &mut d, &q).unwrap();
                check(
                    "slider position",
                    &[p[(0, 3)], p[(1, 3)], p[(2, 3)]],
                    &[q[1] * q[0].cos(), q[1] * q[0].sin(), 0.0],
                );
            }
        }
    }
    println!("R-P arm (standard and modified DH): worst deviation {worst:.2e}");
}
