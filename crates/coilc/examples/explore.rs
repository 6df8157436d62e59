//! Quick study of the paper experiment's settings: prints per-trial stop
//! times and errors for each method. Not part of the CLI.
use coilc::ilc::Method;
use coilc::paper::PaperExperiment;
use coilc::sim::run_ilc;

fn main() {
    let mut args = std::env::args().skip(1);
    let mut exp = PaperExperiment::default();
    let aggressive = args.next().map(|a| a == "aggr").unwrap_or(false);
    if let Some(p) = args.next() {
        exp.payload_kg = p.parse().unwrap();
    }
    if let Some(w) = args.next() {
        let w: f64 = w.parse().unwrap();
        exp.omega_n = [w; 6];
    }
    if let Some(t) = args.next() {
        exp.trials = t.parse().unwrap();
    }
    exp.law = {
        let kp: Vec<f64> = exp.omega_n.iter().map(|w| w * w).collect();
        let kd: Vec<f64> = exp
            .omega_n
            .iter()
            .zip(exp.zeta)
            .map(|(w, z)| 2.0 * z * w)
            .collect();
        let mut l = exp.law.clone();
        l.signal = coilc::ilc::LearningSignal::Pd { gp: kp, gd: kd };
        l
    };
    let reference = exp.reference().unwrap();
    for method in [Method::Standard, Method::Bea, Method::Coilc] {
        let mut sim = exp.simulator().unwrap();
        let s = exp.settings(method, aggressive).unwrap();
        let t0 = std::time::Instant::now();
        let out = run_ilc(
            &mut sim,
            &reference,
            &s,
            &exp.u0().unwrap(),
            |_, _, _, _| {},
        )
        .unwrap();
        print!(
            "{:8} {:?} {:.2}s |",
            method.as_str(),
            out.summary.first_accurate_trial,
            t0.elapsed().as_secs_f64()
        );
        for m in out.trials.iter().take(20) {
            print!(
                " {:.2}/{:.3}/{}/{}",
                m.stop_time, m.max_error_norm, m.reason, m.samples_outside
            );
        }
        println!();
    }
}
