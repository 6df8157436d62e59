//! Dynamics benchmarks for the PUMA 560 (consensus set with armature and
//! friction): RNEA, CRBA, ABA and gravity on random states, cycled so that
//! the branch predictor and caches see realistic variety.
//!
//! Run: `cargo bench -p coilc --bench dynamics`.

use coilc::{models, Data};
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

fn states() -> Vec<[[f64; 6]; 4]> {
    let mut r = Rng(560);
    (0..STATES)
        .map(|_| {
            let mut s = [[0.0; 6]; 4];
            for j in 0..6 {
                s[0][j] = r.uniform(-std::f64::consts::PI, std::f64::consts::PI);
                s[1][j] = r.uniform(-1.0, 1.0);
                s[2][j] = r.uniform(-1.0, 1.0);
                s[3][j] = r.uniform(-1.0, 1.0);
            }
            s
        })
        .collect()
}

fn dynamics(c: &mut Criterion) {
    let model = models::puma560();
    let mut data = Data::new(&model);
    let xs = states();
    let mut g = c.benchmark_group("puma560");
    let mut i = 0usize;
    let mut next = || {
        i = (i + 1) % STATES;
        &xs[i]
    };
    g.bench_function("rnea", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::rnea(&model, &mut data, &s[0], &s[1], &s[2]).unwrap()[0])
        })
    });
    g.bench_function("crba", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::crba(&model, &mut data, &s[0]).unwrap()[(0, 0)])
        })
    });
    g.bench_function("aba", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::aba(&model, &mut data, &s[0], &s[1], &s[3]).unwrap()[0])
        })
    });
    g.bench_function("gravity", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::gravity(&model, &mut data, &s[0]).unwrap()[0])
        })
    });
    g.bench_function("forward_kinematics", |b| {
        b.iter(|| {
            let s = next();
            black_box(coilc::forward_kinematics(&model, &mut data, &s[0]).unwrap()[(0, 3)])
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = dynamics
}
criterion_main!(benches);
