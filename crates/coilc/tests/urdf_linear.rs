//! The URDF loader's work grows linearly with the number of links: a
//! generated 32,000-link chain loads in about 8 times the time of a
//! 4,000-link one (a ratio, so the check does not depend on the machine's
//! speed), where the loader used to be quadratic.

use coilc::urdf::{load_str, UrdfOptions};
use std::time::Instant;

fn chain(links: usize, moving_every: usize) -> String {
    let mut s = String::with_capacity(links * 400);
    s.push_str("<?xml version=\"1.0\"?>\n<robot name=\"long\">\n");
    for i in 0..links {
        s.push_str(&format!(
            "  <link name=\"l{i}\">\n    <inertial>\n      <origin xyz=\"0 0 0.05\"/>\n      <mass value=\"0.1\"/>\n      <inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"1e-4\" iyz=\"0\" izz=\"1e-4\"/>\n    </inertial>\n  </link>\n"
        ));
    }
    for i in 1..links {
        let kind = if i % moving_every == 0 {
            "revolute"
        } else {
            "fixed"
        };
        s.push_str(&format!(
            "  <joint name=\"j{i}\" type=\"{kind}\">\n    <parent link=\"l{}\"/>\n    <child link=\"l{i}\"/>\n    <origin xyz=\"0 0 0.1\"/>\n    <axis xyz=\"0 0 1\"/>\n    <limit lower=\"-1\" upper=\"1\" effort=\"10\" velocity=\"1\"/>\n  </joint>\n",
            i - 1
        ));
    }
    s.push_str("</robot>\n");
    s
}

/// The fastest of three loads of `text`, s (the minimum is the least
/// disturbed by other processes on a shared machine).
fn best_of_three(text: &str) -> f64 {
    (0..3)
        .map(|_| {
            let t = Instant::now();
            let m = load_str(text, "chain.urdf", &UrdfOptions::default()).unwrap();
            let dt = t.elapsed().as_secs_f64();
            assert!(m.dof() > 0);
            dt
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_32000_link_chain_loads_in_time_linear_in_its_links() {
    // Mostly fixed joints (merged into the movable bodies, each merged link
    // kept as a named frame) with a revolute joint every 1,000 links: the
    // loader's per-link work (line numbers, merging, frame names) without
    // a 32,000-joint model. Linear work makes 8 times the links take about
    // 8 times as long; the quadratic loader took 64 times (4,000 links
    // 34 s, 8,000 links 157 s in a debug-info test build on a loaded
    // machine). The bound, 16, leaves a factor 2 for noise.
    let small = chain(4_000, 1_000);
    let large = chain(32_000, 1_000);
    let m = load_str(&large, "chain.urdf", &UrdfOptions::default()).unwrap();
    assert_eq!(m.dof(), 31, "one revolute joint per 1,000 links");
    let (t_small, t_large) = (best_of_three(&small), best_of_three(&large));
    let ratio = t_large / t_small;
    assert!(
        ratio < 16.0,
        "32,000 links took {t_large:.3} s, 4,000 took {t_small:.3} s: ratio {ratio:.1} (linear: 8, quadratic: 64)"
    );
}

#[test]
fn a_32000_joint_chain_loads() {
    // Every joint revolute: 31,999 coordinates, each link its own body.
    let text = chain(32_000, 1);
    let m = load_str(&text, "chain.urdf", &UrdfOptions::default()).unwrap();
    assert_eq!(m.dof(), 31_999);
}
