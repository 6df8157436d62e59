//! Searches poses where an unknown payload's gravity pushes the wrist pitch
//! (joint 5) toward a limit.
use coilc::{models, Data};
fn main() {
    let m0 = models::puma560();
    let m1 = m0.with_payload(2.5, [0.0, 0.0, 0.1]).unwrap();
    let (mut d0, mut d1) = (Data::new(&m0), Data::new(&m1));
    for &q2 in &[2.3, 2.885] {
        for &q5 in &[1.4, -1.4] {
            let mut best = Vec::new();
            for i in 0..=10 {
                for k in 0..=8 {
                    let q3 = -0.1 - 0.29 * i as f64;
                    let q4 = 0.0 + 0.2 * k as f64;
                    let q = [0.3, q2, q3, q4, q5, 0.5];
                    let dg = coilc::gravity(&m1, &mut d1, &q).unwrap()[4]
                        - coilc::gravity(&m0, &mut d0, &q).unwrap()[4];
                    let dg2 = coilc::gravity(&m1, &mut d1, &q).unwrap()[2]
                        - coilc::gravity(&m0, &mut d0, &q).unwrap()[2];
                    // gravity pushes toward the limit q5 -> sign(q5): holding torque has the opposite sign
                    let toward = -dg * q5.signum();
                    best.push((toward, q3, q4, dg2));
                }
            }
            best.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
            println!("q2={q2} q5={q5}: {:?}", &best[..4]);
        }
    }
}
