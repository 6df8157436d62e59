//! Calls one dynamics algorithm many times on varied states, for profilers
//! that count instructions (`valgrind --tool=callgrind`) where wall-clock
//! timing is too noisy. Usage: `profile_dynamics ALGO CALLS` with ALGO one
//! of rnea, crba, aba, gravity, fk.

use coilc::{models, Data};

fn main() {
    let mut args = std::env::args().skip(1);
    let algo = args.next().unwrap_or_else(|| "rnea".into());
    let calls: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let model = models::puma560();
    let mut data = Data::new(&model);
    let mut acc = 0.0;
    let mut q = [0.1, -0.4, 0.7, 0.2, -0.3, 0.5];
    let qd = [0.3, -0.2, 0.5, 1.0, -0.7, 0.4];
    let x = [0.2, 0.1, -0.3, 0.4, 0.5, -0.6];
    for k in 0..calls {
        q[k % 6] += 1e-3;
        acc += match algo.as_str() {
            "rnea" => coilc::rnea(&model, &mut data, &q, &qd, &x).unwrap()[1],
            "crba" => coilc::crba(&model, &mut data, &q).unwrap()[(1, 2)],
            "aba" => coilc::aba(&model, &mut data, &q, &qd, &x).unwrap()[1],
            "gravity" => coilc::gravity(&model, &mut data, &q).unwrap()[1],
            "fk" => coilc::forward_kinematics(&model, &mut data, &q).unwrap()[(0, 3)],
            other => panic!("unknown algorithm {other}"),
        };
    }
    println!("{algo}: {calls} calls, checksum {acc:.6}");
}
