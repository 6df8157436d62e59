//! Scratch study of the paper experiment's settings (not part of the CLI).
//! Overrides via env: WP="t:q1,..,q6;t:..." PL=kg OFF=m WN=w|w1,..,w6
//! ZETA=z LAW="pd:a,b" (Γp=a·Kp, Γd=b·Kd) | "d:b" | "default" AGGR=1 TRIALS=n
//! SHOW=n (trials printed). Prints per method: first accurate trial, robot
//! time, violations, and per trial S/max‖e‖/reason/outside; for each trial
//! the largest excursion beyond the box (rad) and per-joint distance info.
use coilc::ilc::{LearningSignal, Method};
use coilc::paper::PaperExperiment;
use coilc::sim::run_ilc;
use coilc::trajectory::Waypoints;

fn vec6(s: &str) -> [f64; 6] {
    let v: Vec<f64> = s.split(',').map(|x| x.trim().parse().unwrap()).collect();
    if v.len() == 1 {
        [v[0]; 6]
    } else {
        v.try_into().unwrap()
    }
}

/// The experiment with the env overrides applied, and whether to use the aggressive law.
pub fn configure() -> (PaperExperiment, bool) {
    let mut exp = PaperExperiment::default();
    let env = |k: &str| std::env::var(k).ok();
    if let Some(wp) = env("WP") {
        let mut times = vec![];
        let mut positions = vec![];
        for seg in wp.split(';').filter(|s| !s.trim().is_empty()) {
            let (t, q) = seg.split_once(':').unwrap();
            times.push(t.trim().parse().unwrap());
            positions.push(vec6(q).to_vec());
        }
        exp.waypoints = Waypoints { times, positions };
    }
    if let Some(p) = env("PL") {
        exp.payload_kg = p.parse().unwrap();
    }
    if let Some(o) = env("OFF") {
        exp.payload_offset[2] = o.parse().unwrap();
    }
    let mut regain = false;
    if let Some(w) = env("WN") {
        exp.omega_n = vec6(&w);
        regain = true;
    }
    if let Some(z) = env("ZETA") {
        exp.zeta = vec6(&z);
        regain = true;
    }
    if let Some(t) = env("TRIALS") {
        exp.trials = t.parse().unwrap();
    }
    let kp: Vec<f64> = exp.omega_n.iter().map(|w| w * w).collect();
    let kd: Vec<f64> = exp
        .omega_n
        .iter()
        .zip(exp.zeta)
        .map(|(w, z)| 2.0 * z * w)
        .collect();
    let law = env("LAW");
    if law.is_some() || regain {
        let spec = law.unwrap_or_else(|| "d:1.5".into());
        let (kind, rest) = spec.split_once(':').unwrap_or((&spec, ""));
        let g: Vec<f64> = rest
            .split(',')
            .filter(|s| !s.is_empty())
            .map(|x| x.parse().unwrap())
            .collect();
        match kind {
            "pd" => {
                exp.law.signal = LearningSignal::Pd {
                    gp: kp.iter().map(|k| g[0] * k).collect(),
                    gd: kd.iter().map(|k| g[1] * k).collect(),
                }
            }
            "d" => {
                exp.law.signal = LearningSignal::D {
                    gd: kd.iter().map(|k| g[0] * k).collect(),
                }
            }
            _ => {}
        }
        if regain {
            {
                let a: f64 = env("AGGR_GD").map(|a| a.parse().unwrap()).unwrap_or(7.5);
                exp.aggressive_law.signal = LearningSignal::D {
                    gd: kd.iter().map(|k| a * k).collect(),
                };
            }
        }
    }
    (exp, env("AGGR").is_some())
}

fn main() {
    let (exp, aggressive) = configure();
    let show: usize = std::env::var("SHOW")
        .ok()
        .map(|s| s.parse().unwrap())
        .unwrap_or(8);
    let reference = exp.reference().unwrap();
    let b = exp.bounds().unwrap();
    let methods: Vec<Method> = match std::env::var("METHODS").ok().as_deref() {
        Some("bc") => vec![Method::Bea, Method::Coilc],
        Some("s") => vec![Method::Standard],
        _ => vec![Method::Standard, Method::Bea, Method::Coilc],
    };
    for method in methods {
        let mut sim = exp.simulator().unwrap();
        let s = exp.settings(method, aggressive).unwrap();
        let t0 = std::time::Instant::now();
        let mut exc: Vec<(f64, usize)> = vec![];
        let out = run_ilc(
            &mut sim,
            &reference,
            &s,
            &exp.u0().unwrap(),
            |_, rec, _, _| {
                let mut worst = (f64::NEG_INFINITY, 0);
                for k in 0..rec.len() {
                    for j in 0..6 {
                        let q = rec.q.get(k, j);
                        let d = (b.q_min[j] - q).max(q - b.q_max[j]);
                        if d > worst.0 {
                            worst = (d, j + 1);
                        }
                    }
                }
                exc.push(worst);
            },
        )
        .unwrap();
        let viol: usize = out.trials.iter().map(|m| m.samples_outside).sum();
        let vviol: usize = out.trials.iter().map(|m| m.velocity_violations).sum();
        let sat: usize = out.trials.iter().map(|m| m.saturated_samples).sum();
        let growth = out
            .trials
            .iter()
            .map(|m| m.max_error_norm)
            .fold(0.0, f64::max)
            / out.trials[0].max_error_norm;
        println!("{:8} first_acc={:?} robot_time={:?} outside_total={} vel_viol={} sat={} maxgrowth={:.1} last_err={:.4} ({:.2}s)",
            method.as_str(), out.summary.first_accurate_trial, out.summary.robot_time_s.map(|t| (t * 100.0).round() / 100.0),
            viol, vviol, sat, growth, out.trials.last().unwrap().max_error_norm, t0.elapsed().as_secs_f64());
        for (l, m) in out.trials.iter().enumerate().take(show) {
            print!(
                "  {l}:{:.2}/{:.3}/{}/{}/exc{:+.3}@{}",
                m.stop_time, m.max_error_norm, m.reason, m.samples_outside, exc[l].0, exc[l].1
            );
        }
        println!();
    }
}
