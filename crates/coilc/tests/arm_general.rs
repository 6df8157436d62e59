//! Arm tables with general joints (`origin` + `axis`, the URDF way): the
//! UR5 written as a TOML table from the numbers of `fixtures/ur5.urdf`
//! gives the same model dynamics as the URDF loader (to rounding), and
//! mixing `origin` with DH keys, or `axis` without `origin`, is refused
//! naming the link.

use coilc::arm::ArmTable;
use coilc::urdf::{load_str, UrdfOptions};

const UR5_TABLE: &str = r#"
name = "ur5-table"
convention = "standard"

[[link]]
name = "shoulder_link"
origin = { xyz_m = [0.0, 0.0, 0.089159] }
axis = [0.0, 0.0, 1.0]
mass_kg = 3.7
inertia_kg_m2 = [[0.010267495893, 0.0, 0.0], [0.0, 0.010267495893, 0.0], [0.0, 0.0, 0.00666]]
limits = { position_rad = [-6.28318530718, 6.28318530718], velocity_rad_s = 3.15, torque_nm = 150.0 }

[[link]]
name = "upper_arm_link"
origin = { xyz_m = [0.0, 0.13585, 0.0], rpy_rad = [0.0, 1.57079632679, 0.0] }
axis = [0.0, 1.0, 0.0]
mass_kg = 8.393
com_m = [0.0, 0.0, 0.28]
inertia_kg_m2 = [[0.22689067591, 0.0, 0.0], [0.0, 0.22689067591, 0.0], [0.0, 0.0, 0.0151074]]

[[link]]
name = "forearm_link"
origin = { xyz_m = [0.0, -0.1197, 0.425] }
axis = [0.0, 1.0, 0.0]
mass_kg = 2.275
com_m = [0.0, 0.0, 0.25]
inertia_kg_m2 = [[0.049443313556, 0.0, 0.0], [0.0, 0.049443313556, 0.0], [0.0, 0.0, 0.004095]]

[[link]]
name = "wrist_1_link"
origin = { xyz_m = [0.0, 0.0, 0.39225], rpy_rad = [0.0, 1.57079632679, 0.0] }
axis = [0.0, 1.0, 0.0]
mass_kg = 1.219
inertia_kg_m2 = [[0.111172755531, 0.0, 0.0], [0.0, 0.111172755531, 0.0], [0.0, 0.0, 0.21942]]

[[link]]
name = "wrist_2_link"
origin = { xyz_m = [0.0, 0.093, 0.0] }
axis = [0.0, 0.0, 1.0]
mass_kg = 1.219
inertia_kg_m2 = [[0.111172755531, 0.0, 0.0], [0.0, 0.111172755531, 0.0], [0.0, 0.0, 0.21942]]

[[link]]
name = "wrist_3_link"
origin = { xyz_m = [0.0, 0.0, 0.09465] }
axis = [0.0, 1.0, 0.0]
mass_kg = 0.1879
inertia_kg_m2 = [[0.0171364731454, 0.0, 0.0], [0.0, 0.0171364731454, 0.0], [0.0, 0.0, 0.033822]]
"#;

#[test]
fn a_general_table_equals_the_urdf_file() {
    let table: ArmTable = toml::from_str(UR5_TABLE).unwrap();
    let t = table.to_model().unwrap();
    let u = load_str(
        include_str!("fixtures/ur5.urdf"),
        "ur5.urdf",
        &UrdfOptions::default(),
    )
    .unwrap();
    assert_eq!(t.dof(), 6);
    let q = [0.3, -1.1, 0.8, 0.2, -0.5, 1.7];
    let qd = [1.0, -0.4, 0.6, -1.5, 0.9, 0.2];
    let qdd = [0.5, 1.5, -2.0, 0.3, -0.7, 1.1];
    let close = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() < 1e-12 * (1.0 + y.abs()))
    };
    assert!(close(
        &t.inverse_dynamics(&q, &qd, &qdd).unwrap(),
        &u.inverse_dynamics(&q, &qd, &qdd).unwrap()
    ));
    assert!(close(
        t.mass_matrix(&q).unwrap().as_slice(),
        u.mass_matrix(&q).unwrap().as_slice()
    ));
    assert!(close(
        t.tool_pose(&q).unwrap().as_slice(),
        u.tool_pose(&q).unwrap().as_slice()
    ));
    assert_eq!(t.links()[0].limits.torque, Some(150.0));
}

#[test]
fn origin_excludes_dh_keys_and_axis_needs_origin() {
    let mixed = UR5_TABLE.replacen(
        "name = \"forearm_link\"",
        "name = \"forearm_link\"\na_m = 0.1",
        1,
    );
    let e = toml::from_str::<ArmTable>(&mixed)
        .unwrap()
        .to_model()
        .unwrap_err()
        .to_string();
    assert!(e.contains("link 3") && e.contains("DH keys"), "{e}");
    let bare = UR5_TABLE.replacen("origin = { xyz_m = [0.0, -0.1197, 0.425] }\n", "", 1);
    let e = toml::from_str::<ArmTable>(&bare)
        .unwrap()
        .to_model()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("link 3") && e.contains("`axis` needs `origin`"),
        "{e}"
    );
    let zero = UR5_TABLE.replacen("axis = [0.0, 1.0, 0.0]", "axis = [0.0, 0.0, 0.0]", 1);
    let e = toml::from_str::<ArmTable>(&zero)
        .unwrap()
        .to_model()
        .unwrap_err()
        .to_string();
    assert!(e.contains("link 2") && e.contains("non-zero"), "{e}");
}
