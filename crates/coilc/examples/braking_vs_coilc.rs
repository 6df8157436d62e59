//! COILC against its braking-safe form on the paper experiment: first
//! accurate trial, robot time `Σ S_l` until then, and — for every trial the
//! braking rule stopped — what the simulated arm did when braked from the
//! stop state by the simulator's braking controller, once with a controller
//! that knows the simulated arm exactly and once on the controller's
//! estimate (the AKB set without the 2.5 kg payload — what a real
//! controller has; the bound covers payloads of 0–6 kg, the paper's stated
//! `[uncertainty]`). Run:
//! `cargo run --release -p coilc --example braking_vs_coilc`.

use coilc::ilc::{Method, StopReason, StopRule};
use coilc::paper::PaperExperiment;
use coilc::sim::run_ilc;

fn main() -> coilc::Result<()> {
    let exp = PaperExperiment::default();
    let reference = exp.reference()?;
    let u0 = exp.u0()?;
    println!(
        "paper experiment, {} trials, μ = {} rad",
        exp.trials, exp.mu
    );
    for method in [Method::Coilc, Method::CoilcBraking] {
        let settings = exp.settings(method, false)?;
        if let StopRule::Braking { a_max, margin, .. } = settings.rule() {
            let a: Vec<String> = a_max.iter().map(|a| format!("{a:.3}")).collect();
            println!(
                "braking rule: a_max = [{}] rad/s², margin = {margin} rad",
                a.join(", ")
            );
        }
        let mut sim = exp.simulator()?;
        let truth = exp.truth()?;
        let mut exact =
            coilc::sim::Simulator::new(truth.clone(), truth, exp.controller()?, exp.sim.clone())?;
        let mut on_estimate = exp.simulator()?;
        let bounds = settings.bounds().clone();
        let mut brakes = Vec::new();
        let out = run_ilc(&mut sim, &reference, &settings, &u0, |_, record, _, _| {
            if let (StopRule::Braking { a_max, .. }, StopReason::Braking(_)) =
                (settings.rule(), record.reason())
            {
                let last = record.len() - 1;
                let (q, qd) = (record.q().sample(last), record.qd().sample(last));
                brakes.push((
                    exact.brake(q, qd, a_max, &bounds, exp.h, 10.0),
                    on_estimate.brake(q, qd, a_max, &bounds, exp.h, 10.0),
                ));
            }
        })?;
        let s = out.summary;
        println!(
            "{:<14} first accurate trial {:>5}  robot time Σ S_l {:>8}  samples outside box {}",
            method.as_str(),
            s.first_accurate_trial
                .map_or("never".into(), |t| t.to_string()),
            s.robot_time_s.map_or("-".into(), |t| format!("{t:.3} s")),
            out.trials.iter().map(|m| m.samples_outside).sum::<usize>()
        );
        if !brakes.is_empty() {
            let mut exact_runs = Vec::new();
            let mut estimate_runs = Vec::new();
            for (a, b) in brakes {
                exact_runs.push(a?);
                estimate_runs.push(b?);
            }
            for (label, runs) in [
                ("braked knowing the simulated arm", &exact_runs),
                ("braked on the controller's estimate", &estimate_runs),
            ] {
                let worst = runs
                    .iter()
                    .min_by(|a, b| a.min_bound_distance.total_cmp(&b.min_bound_distance))
                    .unwrap();
                println!(
                    "  {} braking stops, {label}: all at rest within 10 s: {}, longest {:.3} s, \
                     Σ {:.3} s; closest approach to a bound {:.4} rad (joint {}); saturated steps {}",
                    runs.len(),
                    runs.iter().all(|b| b.at_rest),
                    runs.iter().map(|b| b.time_to_rest).fold(0.0, f64::max),
                    runs.iter().map(|b| b.time_to_rest).sum::<f64>(),
                    worst.min_bound_distance,
                    worst.min_bound_joint + 1,
                    runs.iter().map(|b| b.saturated_steps).sum::<usize>()
                );
            }
        }
    }
    Ok(())
}
