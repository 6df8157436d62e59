//! Trial-0 (standard ILC) per-joint error details under explore's env overrides.
#[path = "explore.rs"]
#[allow(dead_code)]
mod explore;
use coilc::ilc::{Method, TrialRecord};
fn main() {
    let (exp, _) = explore::configure();
    let r = exp.reference().unwrap();
    let mut sim = exp.simulator().unwrap();
    let s = exp.settings(Method::Standard, false).unwrap();
    let mut rec = TrialRecord::new(r.grid, 6);
    sim.run_trial(0, &r, &exp.u0().unwrap(), &s.rule, &mut rec)
        .unwrap();
    let b = exp.bounds().unwrap();
    let vl = exp.table.velocity;
    let (bmin, bmax) = exp.table.bea_limits();
    for j in 0..6 {
        let e = rec.e.component(j);
        let (mut lo, mut hi) = (f64::INFINITY, -f64::INFINITY);
        let mut dmin = f64::INFINITY;
        let mut kmin = 0;
        let mut ddmin = f64::INFINITY;
        for k in 0..rec.len() {
            lo = lo.min(e[k]);
            hi = hi.max(e[k]);
            let q = rec.q.get(k, j);
            let d = (q - b.q_min[j]).min(b.q_max[j] - q);
            if d < dmin {
                dmin = d;
                kmin = k;
            }
            let qd = r.q.get(k.min(r.grid.intervals), j);
            ddmin = ddmin.min((qd - bmin[j]).min(bmax[j] - qd));
        }
        let vdmax = (0..=r.grid.intervals)
            .map(|k| r.qd.get(k, j).abs())
            .fold(0.0, f64::max);
        let umax = (0..rec.len())
            .map(|k| rec.tau.get(k, j).abs())
            .fold(0.0, f64::max);
        println!("joint {}: e in [{lo:+.3}, {hi:+.3}], min dist to box {dmin:+.3} at t={:.2}; y_d margin to BEA lim {ddmin:+.3}; |qd_d|max {:.0}% ; |tau|max {umax:.1}", j+1, rec.t[kmin], 100.0 * vdmax / vl[j]);
    }
    for k in 0..rec.len() {
        let n: f64 = (0..6).map(|j| rec.e.get(k, j).powi(2)).sum::<f64>().sqrt();
        if n >= 0.1 {
            println!(
                "|e| = 0.1 at t={:.3}: e = {:?}",
                rec.t[k],
                (0..6)
                    .map(|j| (rec.e.get(k, j) * 1000.0).round() / 1000.0)
                    .collect::<Vec<_>>()
            );
            break;
        }
    }
    let fb = exp.table.full_box().unwrap();
    println!(
        "BEA admissible: {:?}",
        coilc::ilc::admissibility::check_bea(&r, &b, exp.eps()).map(|m| format!("{m:?}"))
    );
    println!(
        "COILC admissible: {:?}",
        coilc::ilc::admissibility::check_coilc(&r, &b, exp.mu).map(|m| format!("{m:?}"))
    );
    println!(
        "velocity margin: {:?}",
        coilc::ilc::admissibility::velocity_margin(&r, &fb).map(|m| format!("{m:?}"))
    );
    let (truth, est) = (exp.truth().unwrap(), exp.estimate());
    let (mut dt, mut de) = (coilc::Data::new(&truth), coilc::Data::new(&est));
    for (t, q) in exp.waypoints.times.iter().zip(&exp.waypoints.positions) {
        let gt = coilc::gravity(&truth, &mut dt, q).unwrap().to_vec();
        let ge = coilc::gravity(&est, &mut de, q).unwrap().to_vec();
        println!(
            "t={t}: gravity truth-est (push = -that) {:?}",
            (0..6)
                .map(|j| ((ge[j] - gt[j]) * 100.0).round() / 100.0)
                .collect::<Vec<_>>()
        );
    }
    let j: usize = std::env::var("J")
        .ok()
        .map(|s| s.parse().unwrap())
        .unwrap_or(2)
        - 1;
    for k in (0..rec.len()).step_by(200) {
        print!("{:.1}:{:+.3} ", rec.t[k], rec.e.get(k, j));
    }
    println!();
}
