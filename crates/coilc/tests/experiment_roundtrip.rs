//! Random valid experiments (small arms from random DH tables, random
//! limits, trajectories, laws and parts) survive serialise → parse →
//! serialise unchanged, and the ones built from consistent parts build into
//! a plan whose box is the limits shifted by the joint offsets.

use std::path::Path;

use coilc::arm::{ArmTable, Convention, JointKind, LimitsRow, LinkRow, MotorRow};
use coilc::experiment::*;
use coilc::ilc::Method;
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -10.0..10.0f64,
        Just(0.0),
        Just(-0.0),
        Just(1e-300),
        Just(1.5e17)
    ]
}

fn per_joint(n: usize) -> impl Strategy<Value = PerJoint> {
    prop_oneof![
        (0.1..20.0f64).prop_map(PerJoint::All),
        prop::collection::vec(0.1..20.0f64, n).prop_map(PerJoint::Each),
    ]
}

fn link() -> impl Strategy<Value = LinkRow> {
    (
        (finite(), finite(), finite(), finite(), finite()),
        (0.0..10.0f64, prop::array::uniform3(-1.0..1.0f64)),
        prop::option::of((1.0..100.0f64, 0.0..1e-3f64, finite(), finite())),
        (-3.0..0.0f64, 0.1..3.0f64, prop::option::of(0.5..5.0f64)),
        any::<bool>(),
    )
        .prop_map(
            |((a, alpha, d, theta, offset), (mass, com), motor, (lo, width, vel), prismatic)| {
                LinkRow {
                    name: Some("l".into()),
                    joint: if prismatic {
                        JointKind::Prismatic
                    } else {
                        JointKind::Revolute
                    },
                    a_m: a,
                    alpha_rad: alpha,
                    d_m: d,
                    theta_rad: theta,
                    offset,
                    mass_kg: mass,
                    com_m: com,
                    inertia_kg_m2: [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]],
                    motor: motor.map(|(g, j, b, c)| MotorRow {
                        gear_ratio: g,
                        inertia_kg_m2: j,
                        viscous_nm_s_rad: b,
                        coulomb_nm: [c, -c],
                    }),
                    limits: LimitsRow {
                        position_rad: Some([lo, lo + width]),
                        velocity_rad_s: vel,
                        torque_nm: Some(50.0),
                    },
                    origin: None,
                    axis: None,
                }
            },
        )
}

fn law(n: usize) -> impl Strategy<Value = LawSpec> {
    (
        prop_oneof![
            Just(SignalKind::D),
            Just(SignalKind::Pd),
            Just(SignalKind::Acceleration)
        ],
        per_joint(n),
        0.1..3.0f64,
        0usize..3,
        0.0..0.9f64,
        prop::option::of(1.0..100.0f64),
        any::<bool>(),
    )
        .prop_map(|(signal, g, r, lead, gamma, q, model)| LawSpec {
            signal,
            gd: matches!(signal, SignalKind::Pd).then(|| g.clone()),
            gd_over_kd: matches!(signal, SignalKind::D).then_some(r),
            gp: None,
            gp_over_kp: matches!(signal, SignalKind::Pd).then_some(r),
            ga: matches!(signal, SignalKind::Acceleration).then_some(g),
            weighting: if model {
                WeightingKind::Model
            } else {
                WeightingKind::Constant
            },
            lead,
            gamma,
            u0: U0Spec::default(),
            q_filter_hz: q,
            clamp_to_torque_limits: true,
            tail: Default::default(),
        })
}

prop_compose! {
    fn experiment()(n in 1usize..5)(
        links in prop::collection::vec(link(), n),
        modified in any::<bool>(),
        offset in prop::collection::vec(-3.0..3.0f64, n),
        start in prop::collection::vec(-0.1..0.1f64, n),
        to in prop::collection::vec(-0.5..0.5f64, n),
        durations in prop::collection::vec(0.1..2.0f64, 1..4),
        mu in 0.001..0.1f64,
        delta in 0.001..0.1f64,
        w in per_joint(n),
        law in law(n),
        part_law in prop::option::of(law(n)),
        trials in 1usize..100,
        seed in 0u64..(i64::MAX as u64),
        payload in prop::option::of(0.0..5.0f64),
        uncertainty in prop::option::of((0.0..3.0f64, 0.0..3.0f64, any::<bool>(), any::<bool>())),
    ) -> Experiment {
        let dof = links.len();
        let lim_lo: Vec<f64> = links.iter().zip(&offset).map(|(l, o)| l.limits.position_rad.unwrap()[0] + o).collect();
        let lim_hi: Vec<f64> = links.iter().zip(&offset).map(|(l, o)| l.limits.position_rad.unwrap()[1] + o).collect();
        Experiment {
            name: "random".into(),
            description: "a random experiment".into(),
            arm: ArmSpec {
                model: None,
                urdf: None,
                tip: None,
                table: Some(ArmTable {
                    name: "random".into(),
                    convention: if modified { Convention::Modified } else { Convention::Standard },
                    gravity_m_s2: [0.0, 0.0, -9.81],
                    base: None,
                    tool: None,
                    link: links,
                }),
                friction: true,
                armature: true,
                coulomb: CoulombSpec::default(),
                payload: payload.map(|m| PayloadSpec { mass_kg: m, position_m: [0.0, 0.0, 0.1], inertia_kg_m2: None }),
            },
            estimate: EstimateSpec {
                perturb: Some(Perturbation {
                    mass_scale: PerJoint::All(1.1),
                    com_scale: PerJoint::Each(vec![1.0; dof]),
                    inertia_scale: PerJoint::All(0.9),
                    random_relative: 0.1,
                    seed,
                }),
                ..EstimateSpec::default()
            },
            joints: JointsSpec { offset_rad: Some(offset) },
            trajectory: TrajectorySpec {
                coordinates: TrajectoryCoordinates::Model,
                start_rad: Some(start),
                segment: durations.iter().map(|d| SegmentSpec { to_rad: to.clone(), duration_s: *d }).collect(),
                ..TrajectorySpec::default()
            },
            limits: LimitsSpec {
                position_min_rad: Some(lim_lo),
                position_max_rad: Some(lim_hi),
                ..LimitsSpec::default()
            },
            accuracy: AccuracySpec { mu_rad: mu, delta_rad: Some(delta), eps_rad: None },
            feedback: FeedbackSpec { omega_n_rad_s: Some(w), zeta: Some(PerJoint::All(1.0)), kp: None, kd: None },
            law,
            simulation: SimulationSpec::default(),
            run: RunSpec { trials, stop_when_accurate: false },
            output: OutputSpec::default(),
            workspace: vec![],
            parts: vec![PartSpec {
                key: "main".into(),
                title: "t".into(),
                methods: vec![MethodName(Method::Standard), MethodName(Method::Coilc)],
                law: part_law,
                delta_rad: None,
                trials: None,
                stop_when_accurate: None,
                braking: None,
            }],
            sweep: None,
            // Every form of every [uncertainty] key: a point or a box, one
            // scale range or one per link.
            uncertainty: uncertainty.map(|(m, w, point, each)| UncertaintySpec {
                payload_mass_kg: Some([m, m + w]),
                payload_position_m: Some(if point {
                    Span::Point([0.0, 0.0, w])
                } else {
                    Span::Range { min: [-w, -w, 0.0], max: [w, w, 2.0 * w] }
                }),
                link_mass_scale: Some(if each {
                    ScaleSpan::Each { min: vec![0.9; dof], max: vec![1.0 + w; dof] }
                } else {
                    ScaleSpan::All([1.0, 1.0 + w])
                }),
            }),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn serialise_parse_serialise_is_the_identity(exp in experiment()) {
        let text = to_toml(&exp);
        let (back, _) = parse("random.toml", &text, &[]).map_err(|p| TestCaseError::fail(p.to_string()))?;
        prop_assert_eq!(&back, &exp);
        prop_assert_eq!(to_toml(&back), text);
    }

    /// Building never panics on a random experiment: it gives a plan or
    /// problems; a plan's box is the file's limits minus the offsets.
    #[test]
    fn building_gives_a_plan_or_problems(exp in experiment()) {
        let (e, src) = parse("random.toml", &to_toml(&exp), &[]).unwrap();
        match build(&e, &src, Path::new(".")) {
            Ok(plan) => {
                let off = exp.joints.offset_rad.as_ref().unwrap();
                let lo = exp.limits.position_min_rad.as_ref().unwrap();
                for j in 0..plan.dof() {
                    prop_assert_eq!(plan.bounds.q_min()[j], lo[j] - off[j]);
                }
            }
            Err(problems) => {
                prop_assert!(!problems.0.is_empty());
                for p in &problems.0 {
                    prop_assert!(p.to_string().starts_with("random.toml"), "{}", p);
                }
            }
        }
    }
}
