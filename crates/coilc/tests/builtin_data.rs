//! The built-in PUMA 560 models are data: the embedded arm tables
//! (`data/arms/*.toml`, read by `ArmTable`, the experiment file's loader)
//! hold exactly the published parameter sets of
//! `fixtures/puma560_params.json` (Robotics Toolbox for Python 1.5.0 and
//! MATLAB RTB's `mdl_puma560akb.m`): every DH entry, mass, centre of mass,
//! inertia, motor constant and joint range, compared with `==` (the tables
//! were written from the same numbers); and the models built from them
//! reproduce the file's sanity values (forward kinematics, gravity load and
//! mass matrix at `q = 0`) to 1e-9. The mapped AKB table is the AKB table
//! with offsets, base and the consensus ranges, and the embedded PUMA 560
//! URDF loads to the consensus set's rigid-body model.

use coilc::arm::ArmTable;
use coilc::urdf::{load_str, UrdfOptions};
use coilc::{models, DhConvention, JointType, Model};
use serde_json::Value;

const PARAMS: &str = include_str!("fixtures/puma560_params.json");

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

fn vec(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(f).collect()
}

fn mat(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().flat_map(vec).collect()
}

fn dev(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            if (x - y).is_nan() {
                f64::INFINITY
            } else {
                (x - y).abs()
            }
        })
        .fold(0.0, f64::max)
        / scale
}

fn check_set(model: &Model, set: &Value) {
    let name = model.name().to_string();
    let modified = set["mdh"].as_bool().unwrap();
    assert_eq!(
        model.convention(),
        if modified {
            DhConvention::Modified
        } else {
            DhConvention::Standard
        },
        "{name}"
    );
    assert_eq!(
        model.gravity_vector().to_vec(),
        vec(&set["gravity"]),
        "{name}"
    );
    let ident: Vec<f64> = nalgebra::Matrix4::<f64>::identity()
        .transpose()
        .iter()
        .copied()
        .collect();
    assert_eq!(mat(&set["base"]), ident);
    assert_eq!(*model.base(), nalgebra::Matrix4::identity(), "{name}");
    assert_eq!(*model.tool(), nalgebra::Matrix4::identity(), "{name}");
    let links = set["links"].as_array().unwrap();
    assert_eq!(model.dof(), links.len());
    for (i, (l, r)) in model.links().iter().zip(links).enumerate() {
        let at = format!("{name} link {}", i + 1);
        assert_eq!(l.name, r["name"].as_str().unwrap(), "{at}");
        assert_eq!(l.joint, JointType::Revolute, "{at}");
        assert_eq!(r["joint_type"], "revolute", "{at}");
        assert_eq!(
            [l.dh.a, l.dh.d, l.dh.alpha, l.dh.theta, l.dh.offset],
            [
                f(&r["a"]),
                f(&r["d"]),
                f(&r["alpha"]),
                f(&r["theta_const"]),
                f(&r["offset"])
            ],
            "{at}: DH row"
        );
        assert_eq!(l.mass, f(&r["m"]), "{at}: mass");
        assert_eq!(l.com.to_vec(), vec(&r["r"]), "{at}: centre of mass");
        assert_eq!(
            l.inertia.iter().flatten().copied().collect::<Vec<_>>(),
            mat(&r["I"]),
            "{at}: inertia"
        );
        assert_eq!(l.motor.inertia, f(&r["Jm"]), "{at}: Jm");
        assert_eq!(l.motor.gear_ratio, f(&r["G"]), "{at}: G");
        assert_eq!(l.motor.viscous, f(&r["B"]), "{at}: B");
        assert_eq!(l.motor.coulomb.to_vec(), vec(&r["Tc"]), "{at}: Tc");
        let want = r["qlim"].as_array().map(|q| (f(&q[0]), f(&q[1])));
        assert_eq!(l.limits.position, want, "{at}: qlim");
        assert_eq!((l.limits.velocity, l.limits.torque), (None, None), "{at}");
    }
    // The file's sanity values at q = 0 (mass matrix with Jm included).
    let q = vec![0.0; 6];
    let s = &set["sanity"];
    let fk: Vec<f64> = {
        let t = model.tool_pose(&q).unwrap();
        (0..4)
            .flat_map(|r| (0..4).map(move |c| t[(r, c)]))
            .collect()
    };
    assert!(dev(&fk, &mat(&s["fkine_qz"])) <= 1e-9, "{name}: fkine");
    assert!(
        dev(&model.gravity_torque(&q).unwrap(), &vec(&s["gravload_qz"])) <= 1e-9,
        "{name}: gravload"
    );
    let m = model.mass_matrix(&q).unwrap();
    let mf: Vec<f64> = (0..6)
        .flat_map(|r| (0..6).map(move |c| (r, c)))
        .map(|(r, c)| m[(r, c)])
        .collect();
    assert!(dev(&mf, &mat(&s["inertia_qz"])) <= 1e-9, "{name}: inertia");
}

#[test]
fn embedded_tables_hold_the_published_sets() {
    let params: Value = serde_json::from_str(PARAMS).unwrap();
    let sets = params["models"].as_array().unwrap();
    assert!(sets[0]["model"].as_str().unwrap().starts_with("Puma560 "));
    assert!(sets[1]["model"]
        .as_str()
        .unwrap()
        .starts_with("Puma560-AKB"));
    check_set(&models::puma560(), &sets[0]);
    check_set(&models::puma560_akb(), &sets[1]);
}

#[test]
fn builtin_models_come_from_their_tables() {
    for name in ["puma560", "puma560-akb", "puma560-akb-mapped"] {
        let text = models::source(name).unwrap();
        let table: ArmTable = toml::from_str(text).unwrap();
        assert_eq!(table.name, name);
        assert_eq!(
            table.to_model().unwrap(),
            models::by_name(name).unwrap(),
            "{name}"
        );
    }
    assert!(models::source("planar2r").is_none());
}

#[test]
fn mapped_table_is_the_akb_table_in_consensus_coordinates() {
    use std::f64::consts::PI;
    let (akb, mapped, puma) = (
        models::puma560_akb(),
        models::puma560_akb_mapped(),
        models::puma560(),
    );
    let offsets = [0.0, PI, PI, 0.0, 0.0, PI];
    for i in 0..6 {
        let (a, m) = (&akb.links()[i], &mapped.links()[i]);
        let mut want = a.clone();
        want.dh.offset = offsets[i];
        want.limits = puma.links()[i].limits;
        assert_eq!(*m, want, "link {}", i + 1);
    }
    let base = nalgebra::Translation3::new(0.0, 0.0, 0.67183).to_homogeneous()
        * nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), PI).to_homogeneous();
    assert!((mapped.base() - base).abs().max() < 1e-15);
}

#[test]
fn puma560_urdf_is_the_consensus_rigid_body() {
    let opts = UrdfOptions {
        tip: Some("flange".into()),
        rigid: false,
    };
    let urdf = load_str(models::PUMA560_URDF, "puma560.urdf", &opts).unwrap();
    let rigid = models::puma560().with_friction(false).with_armature(false);
    assert_eq!(urdf.dof(), 6);
    assert_eq!(urdf.position_limits(), rigid.position_limits());
    // The published zero-mass link 1 with inertia is kept, with its warning.
    assert!(!urdf.warnings().is_empty());
    let mut seed = 0x5eed_u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
    };
    for _ in 0..20 {
        let q: Vec<f64> = (0..6).map(|_| rnd()).collect();
        let qd: Vec<f64> = (0..6).map(|_| rnd()).collect();
        let qdd: Vec<f64> = (0..6).map(|_| rnd()).collect();
        let a = urdf.inverse_dynamics(&q, &qd, &qdd).unwrap();
        let b = rigid.inverse_dynamics(&q, &qd, &qdd).unwrap();
        assert!(dev(&a, &b) < 1e-12, "{a:?} vs {b:?}");
        let ma = urdf.mass_matrix(&q).unwrap();
        let mb = rigid.mass_matrix(&q).unwrap();
        assert!(dev(ma.as_slice(), mb.as_slice()) < 1e-12);
        let pa = urdf.tool_pose(&q).unwrap();
        let pb = rigid.tool_pose(&q).unwrap();
        assert!(dev(pa.as_slice(), pb.as_slice()) < 1e-12);
    }
}
