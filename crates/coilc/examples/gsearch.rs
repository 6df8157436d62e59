//! Poses where the unknown payload (plus the truth/estimate gravity mismatch)
//! pushes the wrist pitch (joint 5) toward its limit sign(q5)·π/2, with
//! joint 2 at its near-limit value. Args: payload kg, offset m, q2, q5.
use coilc::{models, Data};
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|x| x.parse().unwrap())
        .collect();
    let (mass, off, q2, q5) = (a[0], a[1], a[2], a[3]);
    let m1 = models::puma560()
        .with_payload(mass, [0.0, 0.0, off])
        .unwrap();
    let me = models::puma560_akb_mapped();
    let (mut d1, mut de) = (Data::new(&m1), Data::new(&me));
    let mut best = Vec::new();
    for i in 0..=30 {
        for k in -16..=16 {
            let q3 = -0.1 - 0.098 * i as f64;
            let q4 = 0.1 * k as f64;
            let q = [0.3, q2, q3, q4, q5, 0.5];
            let g1 = coilc::gravity(&m1, &mut d1, &q).unwrap().to_vec();
            let ge = coilc::gravity(&me, &mut de, &q).unwrap().to_vec();
            // holding torque g; gravity pushes toward +q where g < 0
            let toward5 = -(g1[4] - ge[4]) * q5.signum();
            let toward2 = -(g1[1] - ge[1]);
            best.push((toward5, q3, q4, toward2, -(g1[2] - ge[2])));
        }
    }
    best.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    for b in &best[..6] {
        println!(
            "dtau5 out {:.2}  q3={:.2} q4={:.2}  dtau2 up {:.1}  dtau3 up {:.1}",
            b.0, b.1, b.2, b.3, b.4
        );
    }
    // q4 limits (model): -0.07 .. 1.63 (BEA 0.03 .. 1.53)
    println!("within q4 BEA range:");
    for b in best.iter().filter(|b| b.2 >= 0.03 && b.2 <= 1.53).take(6) {
        println!(
            "dtau5 out {:.2}  q3={:.2} q4={:.2}  dtau2 up {:.1}  dtau3 up {:.1}",
            b.0, b.1, b.2, b.3, b.4
        );
    }
}
