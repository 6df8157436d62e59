//! Prints trial-0 error details of the paper experiment.
use coilc::ilc::{Method, TrialRecord};
use coilc::paper::PaperExperiment;
fn main() {
    let mut args = std::env::args().skip(1);
    let mut exp = PaperExperiment::default();
    if let Some(p) = args.next() {
        exp.payload_kg = p.parse().unwrap();
    }
    if let Some(w) = args.next() {
        let w: f64 = w.parse().unwrap();
        exp.omega_n = [w; 6];
    }
    let r = exp.reference().unwrap();
    let mut sim = exp.simulator().unwrap();
    let s = exp.settings(Method::Standard, false).unwrap();
    let mut rec = TrialRecord::new(r.grid, 6);
    sim.run_trial(0, &r, &exp.u0().unwrap(), &s.rule, &mut rec)
        .unwrap();
    let b = exp.bounds().unwrap();
    for j in 0..6 {
        let e = rec.e.component(j);
        let (mut lo, mut hi) = (f64::INFINITY, -f64::INFINITY);
        let mut dmin = f64::INFINITY;
        let mut kmin = 0;
        for k in 0..rec.len() {
            lo = lo.min(e[k]);
            hi = hi.max(e[k]);
            let q = rec.q.get(k, j);
            let d = (q - b.q_min[j]).min(b.q_max[j] - q);
            if d < dmin {
                dmin = d;
                kmin = k;
            }
        }
        let vmax = (0..rec.len())
            .map(|k| rec.qd.get(k, j).abs())
            .fold(0.0, f64::max);
        let vdmax = (0..rec.len())
            .map(|k| r.qd.get(k, j).abs())
            .fold(0.0, f64::max);
        println!("joint {}: e in [{lo:.3}, {hi:.3}], min dist to bound {dmin:.3} at t={:.3} (q={:.3}, qd={:.3}), |qd|max {vmax:.2} (des {vdmax:.2})", j+1, rec.t[kmin], rec.q.get(kmin,j), r.q.get(kmin.min(r.grid.intervals),j));
    }
    for k in (0..=3000).step_by(100) {
        print!("{:.1}:{:.3} ", rec.t[k], rec.e.get(k, 1));
    }
    println!();
}
