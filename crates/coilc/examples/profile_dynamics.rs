//! Calls one dynamics algorithm many times on varied states, for profilers
//! that count instructions (`valgrind --tool=callgrind`) where wall-clock
//! timing is too noisy. Usage: `profile_dynamics ALGO CALLS [MODEL]` with
//! ALGO one of rnea, crba, aba, gravity, fk and MODEL one of puma560
//! (default), ur5, panda7 (the URDF fixtures of `tests/fixtures/`).

use coilc::urdf::{load_str, UrdfOptions};
use coilc::{models, Data, Model};

fn model(name: &str) -> Model {
    let (text, tip) = match name {
        "puma560" => return models::puma560(),
        "ur5" => (include_str!("../tests/fixtures/ur5.urdf"), None),
        "panda7" => (
            include_str!("../tests/fixtures/panda_like.urdf"),
            Some("panda_hand".to_string()),
        ),
        other => panic!("unknown model {other}"),
    };
    load_str(text, name, &UrdfOptions { tip, rigid: false }).expect("fixture loads")
}

fn main() {
    let mut args = std::env::args().skip(1);
    let algo = args.next().unwrap_or_else(|| "rnea".into());
    let calls: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let model = model(&args.next().unwrap_or_else(|| "puma560".into()));
    let n = model.dof();
    let mut data = Data::new(&model);
    let mut acc = 0.0;
    let mut q = [0.1, -0.4, 0.7, 0.2, -0.3, 0.5, 0.3][..n].to_vec();
    let qd = [0.3, -0.2, 0.5, 1.0, -0.7, 0.4, -0.1][..n].to_vec();
    let x = [0.2, 0.1, -0.3, 0.4, 0.5, -0.6, 0.2][..n].to_vec();
    for k in 0..calls {
        q[k % n] += 1e-3;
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
