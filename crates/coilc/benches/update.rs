//! The between-trial update, `LearningLaw::update`, for a 5 s trial at
//! 1 kHz on the 6-joint PUMA 560 (5000 input samples): the paper
//! experiment's law (D-type, model-based weighting `L = M̂(q)·Γ_d` — one
//! CRBA per sample — and the torque clamp), the same with a zero-phase
//! Q-filter, and a PD law with constant weighting. The record is a real
//! trial: the paper trajectory stretched to 5 s, simulated once without a
//! stop. Target: ≤ 2 ms per update.
//!
//! Run: `cargo bench -p coilc --bench update`.

use coilc::ilc::{LawWorkspace, LearningLaw, LearningSignal, QFilter, StopRule, TrialRecord};
use coilc::paper::PaperExperiment;
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn update(c: &mut Criterion) {
    let mut exp = PaperExperiment::default();
    let scale = 5.0 / exp.waypoints.times.last().unwrap();
    exp.waypoints.times = exp.waypoints.times.iter().map(|t| t * scale).collect();
    let reference = exp.reference().unwrap();
    assert_eq!(reference.grid().intervals(), 5000);
    let mut sim = exp.simulator().unwrap();
    let u0 = exp.u0().unwrap();
    let mut record = TrialRecord::new(reference.grid(), 6).unwrap();
    sim.run_trial(0, &reference, &u0, &StopRule::Never, &mut record)
        .unwrap();

    let paper = exp.law.clone();
    let mut filtered = paper.clone();
    filtered.q_filter = Some(QFilter { cutoff_hz: 20.0 });
    let pd = LearningLaw::new(LearningSignal::Pd {
        gp: vec![100.0; 6],
        gd: vec![20.0; 6],
    });
    let mut g = c.benchmark_group("update_5s_1khz_6dof");
    for (name, law) in [
        ("paper_law_model_weighted", &paper),
        ("paper_law_q_filter_20hz", &filtered),
        ("pd_constant_weighting", &pd),
    ] {
        let mut ws = LawWorkspace::with_estimate(law, &reference, sim.estimate()).unwrap();
        let mut u = u0.clone();
        g.bench_function(name, |b| {
            b.iter(|| {
                // The same record every time: u moves on, the work is equal.
                law.update(&record, &reference, &u0, &mut u, &mut ws)
                    .unwrap();
                black_box(u.get(2500, 4))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, update);
criterion_main!(benches);
