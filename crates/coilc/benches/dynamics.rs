//! Dynamics benchmarks: RNEA, CRBA, ABA, gravity and forward kinematics on
//! random states, cycled so that the branch predictor and caches see
//! realistic variety, for
//!
//! - `puma560`: the consensus set with armature and friction (DH, revolute
//!   fast path);
//! - `ur5`: the UR5 loaded from `tests/fixtures/ur5.urdf` (general joint
//!   origins, put into the fast path's form at build time);
//! - `panda7`: the Panda-like 7-joint arm of
//!   `tests/fixtures/panda_like.urdf` with `--tip panda_hand` (fingers
//!   merged), also on the fast path;
//! - `urdf_prismatic6`: a 6-joint URDF arm with two prismatic joints, which
//!   takes the general path.
//!
//! Run: `cargo bench -p coilc --bench dynamics`.

use coilc::urdf::{load_str, UrdfOptions};
use coilc::{models, Data, Model};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

/// xorshift64*: a tiny deterministic generator (seeded), so runs compare.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
        lo + (hi - lo) * (x as f64 / (1u64 << 53) as f64)
    }
}

const STATES: usize = 1024;

/// `STATES` states of `n` joints: `[q, qd, qdd, tau]`, drawn per joint in
/// turn (for the PUMA 560 the same numbers as before URDF arms existed).
fn states(n: usize) -> Vec<[Vec<f64>; 4]> {
    let mut r = Rng(560);
    (0..STATES)
        .map(|_| {
            let mut s = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
            for j in 0..n {
                s[0][j] = r.uniform(-std::f64::consts::PI, std::f64::consts::PI);
                s[1][j] = r.uniform(-1.0, 1.0);
                s[2][j] = r.uniform(-1.0, 1.0);
                s[3][j] = r.uniform(-1.0, 1.0);
            }
            s
        })
        .collect()
}

fn urdf(text: &str, tip: Option<&str>) -> Model {
    load_str(
        text,
        "bench.urdf",
        &UrdfOptions {
            tip: tip.map(str::to_string),
            rigid: false,
        },
    )
    .expect("the benchmark URDF loads")
}

/// Two prismatic joints among four revolute ones, rotated origins.
const PRISMATIC6: &str = r#"<robot name="prismatic6"><link name="base"/>
<link name="l1"><inertial><origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><mass value="3"/><inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.02"/></inertial></link>
<link name="l2"><inertial><origin xyz="0.1 0 0"/><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial></link>
<link name="l3"><inertial><origin xyz="0 0.1 0"/><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial></link>
<link name="l4"><inertial><origin xyz="0 0 0.05"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/></inertial></link>
<link name="l5"><inertial><origin xyz="0.05 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.005"/></inertial></link>
<link name="l6"><inertial><mass value="0.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/></joint>
<joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2" rpy="1.5708 0 0"/><axis xyz="0 0 1"/></joint>
<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/></joint>
<joint name="j4" type="prismatic"><parent link="l3"/><child link="l4"/><origin xyz="0 0.2 0"/><axis xyz="1 0 0"/></joint>
<joint name="j5" type="revolute"><parent link="l4"/><child link="l5"/><origin xyz="0 0 0.1" rpy="0 0.5 0"/><axis xyz="0 0 1"/></joint>
<joint name="j6" type="revolute"><parent link="l5"/><child link="l6"/><origin xyz="0.1 0 0"/><axis xyz="1 0 0"/></joint>
</robot>"#;

fn bench_model(c: &mut Criterion, group: &str, model: &Model) {
    let mut data = Data::new(model);
    let xs = states(model.dof());
    let mut g = c.benchmark_group(group);
    let mut i = 0usize;
    let mut next = || {
        i = (i + 1) % STATES;
        &xs[i]
    };
    g.bench_function("rnea", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::rnea(model, &mut data, &s[0], &s[1], &s[2]).unwrap()[0])
        })
    });
    g.bench_function("crba", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::crba(model, &mut data, &s[0]).unwrap()[(0, 0)])
        })
    });
    g.bench_function("aba", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::aba(model, &mut data, &s[0], &s[1], &s[3]).unwrap()[0])
        })
    });
    g.bench_function("gravity", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::gravity(model, &mut data, &s[0]).unwrap()[0])
        })
    });
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::forward_kinematics(model, &mut data, &s[0]).unwrap()[(0, 3)])
        })
    });
    g.finish();
}

fn dynamics(c: &mut Criterion) {
    bench_model(c, "puma560", &models::puma560());
    bench_model(
        c,
        "ur5",
        &urdf(include_str!("../tests/fixtures/ur5.urdf"), None),
    );
    bench_model(
        c,
        "panda7",
        &urdf(
            include_str!("../tests/fixtures/panda_like.urdf"),
            Some("panda_hand"),
        ),
    );
    bench_model(c, "urdf_prismatic6", &urdf(PRISMATIC6, None));
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = dynamics
}
criterion_main!(benches);
