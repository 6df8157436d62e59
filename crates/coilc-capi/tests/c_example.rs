//! The C example `examples/c/robot_loop.c`, compiled with the system `cc`
//! against the static library and run against a simulated PUMA 560.
//!
//! The arm is a thread of this test (the "plant"): the paper experiment's
//! simulated robot (consensus PUMA 560 with armature, friction and an
//! unknown 2.5 kg payload) under computed-torque feedback on the AKB
//! estimate, torques saturated at Table 1's limits, RK4 over each 1 ms
//! sample with the torque held. It listens on a loopback TCP port; the C
//! controller connects and exchanges one message per sample in lock-step
//! (protocol in the example's header comment). A separate process for the
//! controller is what lets the test kill it mid-session, as a crash would.
//!
//! What is checked, from the example's output and the plant's own count:
//! - COILC stops trials at the constraint and the controller learns until a
//!   trial completes with `max ‖e‖₂ ≤ μ`;
//! - the plant never receives a step command from a state outside the box
//!   (positions and velocities of Table 1), and the sample that stopped a
//!   trial lies at most a small overshoot beyond it;
//! - a controller killed (SIGKILL) during trial 4 and restarted resumes from
//!   its saved learning state and produces the same trials, line for line,
//!   and the same final state file, as an uninterrupted run.
//!
//! The compiler is `$COILC_CC`, else `$CC`, else `cc`. Without one the test
//! is skipped with a message; with `COILC_REQUIRE_CC=1` (set by `.ci/run`)
//! it fails instead.

use std::fmt::Write as _;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use coilc::ilc::{ConstraintBox, LearningSignal};
use coilc::paper::PaperExperiment;
use coilc::{Data, Model};

const MAX_TRIALS: usize = 40;
/// The trial during which the controller is killed (after trial
/// `KILL_AFTER − 1` was reported, hence saved).
const KILL_AFTER: usize = 4;

/// The C compiler, or `None` (after saying why) when there is none and the
/// environment does not require one.
fn compiler() -> Option<String> {
    // `COILC_CC` picks the compiler for this test alone (setting `CC` would
    // also redirect the build scripts of dependencies); then `CC`, then `cc`.
    let cc = std::env::var("COILC_CC")
        .or_else(|_| std::env::var("CC"))
        .unwrap_or_else(|_| "cc".into());
    let found = Command::new(&cc)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if found {
        return Some(cc);
    }
    let required = std::env::var("COILC_REQUIRE_CC").is_ok_and(|v| v == "1");
    assert!(
        !required,
        "COILC_REQUIRE_CC=1 but no C compiler `{cc}` was found (set COILC_CC or CC, or install cc)"
    );
    eprintln!(
        "SKIPPED c_example: no C compiler `{cc}` found (set COILC_CC or CC; COILC_REQUIRE_CC=1 makes this a failure)"
    );
    None
}

/// The static library cargo built for this test run: next to the test
/// binary's `deps/` folder (`target/<profile>/deps/libcoilc_capi.a`), else
/// the profile folder.
fn static_library() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    let deps = exe.parent().expect("deps folder");
    for p in [
        deps.join("libcoilc_capi.a"),
        deps.parent().unwrap().join("libcoilc_capi.a"),
    ] {
        if p.is_file() {
            return p;
        }
    }
    panic!("libcoilc_capi.a not found next to {}", exe.display());
}

fn build_example(cc: &str, dir: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let exe = dir.join("robot_loop");
    let out = Command::new(cc)
        .args([
            "-std=c99",
            "-D_POSIX_C_SOURCE=200112L",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
        ])
        .arg("-I")
        .arg(root.join("include"))
        .arg(root.join("../../examples/c/robot_loop.c"))
        .arg(static_library())
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe)
        .output()
        .expect("run the C compiler");
    assert!(
        out.status.success(),
        "compiling robot_loop.c failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

fn job_text(exp: &PaperExperiment, bounds: &ConstraintBox) -> String {
    let reference = exp.reference().unwrap();
    let grid = reference.grid();
    let mut s = String::new();
    let vec = |s: &mut String, name: &str, x: &[f64]| {
        write!(s, "{name}").unwrap();
        for v in x {
            write!(s, " {v:e}").unwrap();
        }
        s.push('\n');
    };
    writeln!(
        s,
        "dof 6\nintervals {}\nh {:e}\nmu {:e}",
        grid.intervals(),
        grid.h(),
        exp.mu
    )
    .unwrap();
    vec(&mut s, "q_min", bounds.q_min());
    vec(&mut s, "q_max", bounds.q_max());
    vec(&mut s, "qd_min", bounds.qd_min().unwrap());
    vec(&mut s, "qd_max", bounds.qd_max().unwrap());
    let LearningSignal::D { gd } = &exp.law.signal else {
        panic!("the paper's law is D-type")
    };
    vec(&mut s, "gd", gd);
    vec(
        &mut s,
        "torque_limit",
        exp.law.torque_limit.as_ref().unwrap(),
    );
    s.push_str("model puma560-akb-mapped\ntrajectory\n");
    for k in 0..grid.samples() {
        let row: Vec<f64> = [reference.q(), reference.qd(), reference.qdd()]
            .iter()
            .flat_map(|sig| sig.sample(k).to_vec())
            .collect();
        vec(&mut s, "", &row);
    }
    s
}

/// What the plant saw, over all connections.
#[derive(Default)]
struct PlantStats {
    steps: AtomicUsize,
    resets: AtomicUsize,
    /// Step commands received while the arm was outside the box.
    commanded_outside: AtomicUsize,
}

struct Plant {
    truth: Model,
    estimate: Model,
    kp: Vec<f64>,
    kd: Vec<f64>,
    tau_max: Vec<f64>,
    h: f64,
    bounds: ConstraintBox,
}

impl Plant {
    fn outside(&self, q: &[f64], v: &[f64]) -> bool {
        let b = &self.bounds;
        let (lo, hi) = (b.qd_min().unwrap(), b.qd_max().unwrap());
        (0..q.len()).any(|j| {
            !(q[j] >= b.q_min()[j] && q[j] <= b.q_max()[j] && v[j] >= lo[j] && v[j] <= hi[j])
        })
    }

    /// Serves one controller connection until it closes.
    fn serve(&self, mut conn: TcpStream, stats: &PlantStats) {
        conn.set_nodelay(true).unwrap();
        let n = self.truth.dof();
        let (mut dt, mut de) = (Data::new(&self.truth), Data::new(&self.estimate));
        let mut buf = vec![0u8; (1 + 4 * n) * 8];
        let (mut q, mut v) = (vec![0.0; n], vec![0.0; n]);
        loop {
            if conn.read_exact(&mut buf).is_err() {
                return; // closed or killed: wait for the next controller
            }
            let m: Vec<f64> = buf
                .chunks_exact(8)
                .map(|c| f64::from_ne_bytes(c.try_into().unwrap()))
                .collect();
            let (q_d, v_d, a_d, u) = (
                &m[1..1 + n],
                &m[1 + n..1 + 2 * n],
                &m[1 + 2 * n..1 + 3 * n],
                &m[1 + 3 * n..],
            );
            let mut reply = vec![0.0; 4 * n];
            if m[0] == 0.0 {
                stats.resets.fetch_add(1, Ordering::Relaxed);
                q.copy_from_slice(q_d);
                v.copy_from_slice(v_d);
            } else {
                stats.steps.fetch_add(1, Ordering::Relaxed);
                if self.outside(&q, &v) {
                    stats.commanded_outside.fetch_add(1, Ordering::Relaxed);
                }
                // Computed torque on the estimate plus the feedforward, saturated.
                let acc: Vec<f64> = (0..n)
                    .map(|j| a_d[j] + self.kd[j] * (v_d[j] - v[j]) + self.kp[j] * (q_d[j] - q[j]))
                    .collect();
                let mut tau = coilc::rnea(&self.estimate, &mut de, &q, &v, &acc)
                    .unwrap()
                    .to_vec();
                for j in 0..n {
                    tau[j] = (tau[j] + u[j]).clamp(-self.tau_max[j], self.tau_max[j]);
                }
                // RK4 over one sample with the torque held.
                let mut f = |q: &[f64], v: &[f64]| {
                    coilc::aba(&self.truth, &mut dt, q, v, &tau)
                        .unwrap()
                        .to_vec()
                };
                let h = self.h;
                let a1 = f(&q, &v);
                let step = |x: &[f64], d: &[f64], s: f64| -> Vec<f64> {
                    x.iter().zip(d).map(|(a, b)| a + s * b).collect()
                };
                let (q2, v2) = (step(&q, &v, h / 2.0), step(&v, &a1, h / 2.0));
                let a2 = f(&q2, &v2);
                let (q3, v3) = (step(&q, &v2, h / 2.0), step(&v, &a2, h / 2.0));
                let a3 = f(&q3, &v3);
                let (q4, v4) = (step(&q, &v3, h), step(&v, &a3, h));
                let a4 = f(&q4, &v4);
                for j in 0..n {
                    q[j] += h / 6.0 * (v[j] + 2.0 * v2[j] + 2.0 * v3[j] + v4[j]);
                    v[j] += h / 6.0 * (a1[j] + 2.0 * a2[j] + 2.0 * a3[j] + a4[j]);
                }
                reply[2 * n..3 * n].copy_from_slice(&a1);
                reply[3 * n..].copy_from_slice(&tau);
            }
            reply[..n].copy_from_slice(&q);
            reply[n..2 * n].copy_from_slice(&v);
            let bytes: Vec<u8> = reply.iter().flat_map(|x| x.to_ne_bytes()).collect();
            if conn.write_all(&bytes).is_err() {
                return;
            }
        }
    }
}

/// One parsed `trial …` line.
#[derive(Debug, Clone, PartialEq)]
struct Trial {
    line: String,
    index: usize,
    reason: String,
    max_error: f64,
    overshoot: f64,
}

fn parse_trial(line: &str) -> Option<Trial> {
    let w: Vec<&str> = line.split_whitespace().collect();
    if w.len() != 12 || w[0] != "trial" {
        return None;
    }
    Some(Trial {
        line: line.to_string(),
        index: w[1].parse().ok()?,
        reason: w[5].to_string(),
        max_error: w[9].parse().ok()?,
        overshoot: w[11].parse().ok()?,
    })
}

fn run_to_end(exe: &Path, job: &Path, state: &Path, port: u16) -> Vec<String> {
    let out = Command::new(exe)
        .arg(job)
        .arg(state)
        .arg(port.to_string())
        .arg(MAX_TRIALS.to_string())
        .output()
        .expect("run robot_loop");
    assert!(
        out.status.success(),
        "robot_loop failed: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

#[test]
fn c_controller_learns_stops_at_the_box_and_survives_a_kill() {
    let Some(cc) = compiler() else { return };
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("c_example");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let exe = build_example(&cc, &dir);

    let exp = PaperExperiment::default();
    let bounds = exp.table.full_box().unwrap();
    let job = dir.join("job.txt");
    std::fs::write(&job, job_text(&exp, &bounds)).unwrap();

    let truth = exp.truth().unwrap();
    let ct = exp.controller().unwrap();
    let plant = Plant {
        tau_max: truth.torque_limits().iter().map(|l| l.unwrap()).collect(),
        truth,
        estimate: exp.estimate(),
        kp: ct.kp.clone(),
        kd: ct.kd.clone(),
        h: exp.h,
        bounds: bounds.clone(),
    };
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let stats = Arc::new(PlantStats::default());
    let plant_stats = Arc::clone(&stats);
    std::thread::spawn(move || {
        for conn in listener.incoming().flatten() {
            plant.serve(conn, &plant_stats);
        }
    });

    // A: one uninterrupted session.
    let state_a = dir.join("state_a.json");
    let a = run_to_end(&exe, &job, &state_a, port);
    assert_eq!(a.first().map(String::as_str), Some("fresh start"), "{a:?}");
    let trials_a: Vec<Trial> = a.iter().filter_map(|l| parse_trial(l)).collect();
    let last = trials_a.last().expect("at least one trial");
    assert!(
        a.iter().any(|l| *l == format!("accurate {}", last.index)),
        "the controller did not reach mu = {} within {MAX_TRIALS} trials:\n{}",
        exp.mu,
        a.join("\n")
    );
    assert_eq!(last.reason, "completed");
    assert!(last.max_error <= exp.mu);
    for (l, t) in trials_a.iter().enumerate() {
        assert_eq!(t.index, l, "trials are reported in order");
    }
    let constrained: Vec<&Trial> = trials_a
        .iter()
        .filter(|t| t.reason.starts_with("position_") || t.reason.starts_with("velocity_"))
        .collect();
    assert!(
        constrained.len() >= 2,
        "COILC should stop some early trials at the box:\n{}",
        a.join("\n")
    );
    // The stopping sample is the first one found at or past the bound: at
    // 1 kHz it overshoots by one sample's motion at most.
    let worst = trials_a.iter().map(|t| t.overshoot).fold(0.0, f64::max);
    assert!(worst < 5e-3, "stop overshoot {worst}");
    assert!(trials_a
        .iter()
        .filter(|t| t.reason == "completed")
        .all(|t| t.overshoot == 0.0));
    assert_eq!(
        stats.commanded_outside.load(Ordering::Relaxed),
        0,
        "the controller drove the arm from a state outside the box"
    );
    assert_eq!(stats.resets.load(Ordering::Relaxed), trials_a.len());
    assert!(
        last.index > KILL_AFTER,
        "the session is too short to kill it mid-way"
    );

    // B: the same session, killed during trial KILL_AFTER, then restarted.
    let state_b = dir.join("state_b.json");
    let mut child = Command::new(&exe)
        .arg(&job)
        .arg(&state_b)
        .arg(port.to_string())
        .arg(MAX_TRIALS.to_string())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut before = Vec::new();
    for line in BufReader::new(child.stdout.take().unwrap()).lines() {
        let line = line.unwrap();
        let done = parse_trial(&line).is_some_and(|t| t.index + 1 == KILL_AFTER);
        before.push(line);
        if done {
            child.kill().unwrap(); // SIGKILL: no clean-up runs
            break;
        }
    }
    let status = child.wait().unwrap();
    assert!(!status.success(), "the controller was killed, not finished");
    let after = run_to_end(&exe, &job, &state_b, port);
    let resumed: usize = after[0]
        .strip_prefix("resumed at trial ")
        .unwrap_or_else(|| panic!("restart did not resume: {after:?}"))
        .parse()
        .unwrap();
    // The state saved last is trial KILL_AFTER's input (or, had the kill
    // come after the next save, the one after).
    assert!(
        resumed == KILL_AFTER || resumed == KILL_AFTER + 1,
        "resumed at {resumed}"
    );
    let trials_b: Vec<Trial> = before
        .iter()
        .chain(&after)
        .filter_map(|l| parse_trial(l))
        .collect();
    assert_eq!(trials_b.first().map(|t| t.index), Some(0));
    assert_eq!(
        after
            .iter()
            .filter_map(|l| parse_trial(l))
            .next()
            .map(|t| t.index),
        Some(resumed)
    );
    for t in &trials_b {
        assert_eq!(
            t, &trials_a[t.index],
            "trial {} differs after the restart",
            t.index
        );
    }
    assert_eq!(trials_b.last(), trials_a.last());
    assert_eq!(
        std::fs::read(&state_a).unwrap(),
        std::fs::read(&state_b).unwrap(),
        "the final learning state differs from the uninterrupted run's"
    );
    eprintln!(
        "c_example: accurate at trial {}, {} constraint stops, worst stop overshoot {worst:.2e}, \
         resumed at trial {resumed}",
        last.index,
        constrained.len()
    );
    for t in &trials_a {
        eprintln!("{}", t.line);
    }
}
