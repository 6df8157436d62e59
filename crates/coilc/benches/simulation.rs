//! Simulation benchmarks: one closed-loop RK4 step (against the physics it
//! must do — four forward-dynamics calls of the arm and one inverse-dynamics
//! call of the estimate — measured in the same run), one full trial of the
//! paper experiment, and the whole default experiment (both parts, three
//! methods, 50 trials each, sequential on one thread).
//!
//! Run: `cargo bench -p coilc --bench simulation`.

use coilc::ilc::{Method, StopMonitor, StopRule, TrialRecord};
use coilc::paper::PaperExperiment;
use coilc::sim::run_ilc;
use coilc::{Data, TimeGrid};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

/// Steps per measured short trial: the per-step figure is time / STEPS.
const STEPS: usize = 200;

fn step(c: &mut Criterion) {
    let exp = PaperExperiment::default();
    let full = exp.reference().unwrap();
    // The first STEPS intervals of the paper trajectory.
    let grid = TimeGrid::new(exp.h, STEPS).unwrap();
    let cut = |s: &coilc::Signal| {
        coilc::Signal::from_vec(6, s.as_slice()[..(STEPS + 1) * 6].to_vec()).unwrap()
    };
    let reference =
        coilc::Reference::new(grid, cut(full.q()), cut(full.qd()), cut(full.qdd())).unwrap();
    let mut sim = exp.simulator().unwrap();
    let u = coilc::Signal::zeros(STEPS, 6);
    let mut rec = TrialRecord::new(grid, 6).unwrap();
    let mut g = c.benchmark_group("closed_loop");
    g.throughput(criterion::Throughput::Elements(STEPS as u64));
    g.bench_function("rk4_steps_200", |b| {
        b.iter(|| {
            sim.run_trial(0, &reference, &u, &StopRule::Never, &mut rec)
                .unwrap();
            black_box(rec.q().get(STEPS, 1))
        })
    });
    // The physics of the same 200 steps: 4 ABA (truth) + 1 RNEA (estimate).
    let truth = exp.truth().unwrap();
    let est = exp.estimate();
    let (mut dt, mut de) = (Data::new(&truth), Data::new(&est));
    let mut tau = [0.0; 6];
    g.bench_function("physics_4aba_1rnea_200", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for k in 0..STEPS {
                let (q, qd, qdd) = (
                    reference.q().sample(k),
                    reference.qd().sample(k),
                    reference.qdd().sample(k),
                );
                tau.copy_from_slice(coilc::rnea(&est, &mut de, q, qd, qdd).unwrap());
                for _ in 0..4 {
                    acc += coilc::aba(&truth, &mut dt, q, qd, &tau).unwrap()[1];
                }
            }
            black_box(acc)
        })
    });
    g.finish();

    // The hardware-side stop monitor: one check per sample.
    let mut g = c.benchmark_group("stop_monitor");
    let full = exp.table.full_box().unwrap();
    for method in Method::ALL {
        let rule = method.stop_rule(&full, exp.eps()).unwrap();
        let monitor = StopMonitor::new(&rule, &reference).unwrap();
        let mut k = 0usize;
        g.bench_function(format!("check_{}", method.as_str()), |b| {
            b.iter(|| {
                k = (k + 1) % (STEPS + 1);
                black_box(
                    monitor
                        .check(k, reference.q().sample(k), reference.qd().sample(k))
                        .unwrap(),
                )
            })
        });
    }
    g.finish();
}

fn trial(c: &mut Criterion) {
    let exp = PaperExperiment::default();
    let reference = exp.reference().unwrap();
    let mut sim = exp.simulator().unwrap();
    let u = exp.u0().unwrap();
    let mut rec = TrialRecord::new(reference.grid(), 6).unwrap();
    let mut g = c.benchmark_group("paper");
    g.sample_size(20);
    g.bench_function("full_trial_standard", |b| {
        b.iter(|| {
            sim.run_trial(0, &reference, &u, &StopRule::Never, &mut rec)
                .unwrap();
            black_box(rec.len())
        })
    });
    g.sample_size(10);
    g.bench_function("default_experiment_sequential", |b| {
        b.iter(|| {
            let mut n = 0;
            for aggressive in [false, true] {
                for m in Method::ALL {
                    let s = exp.settings(m, aggressive).unwrap();
                    let out = run_ilc(&mut sim, &reference, &s, &u, |_, _, _, _| {}).unwrap();
                    n += out.trials.len();
                }
            }
            black_box(n)
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(3));
    targets = step, trial
}
criterion_main!(benches);
