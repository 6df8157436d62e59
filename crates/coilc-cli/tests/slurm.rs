//! A sharded study on a real Slurm: the README's job-array script, one task
//! killed mid-way and requeued, the shards merged — and the merged folder
//! equals one single-process run of the same study, file for file, byte for
//! byte.
//!
//! The test brings up a throw-away single-node cluster on localhost, with no
//! systemd and nothing under `/etc` touched: `munged` on its own socket and
//! key, `slurmctld` and `slurmd` in the foreground on two free ports with a
//! generated `slurm.conf` (this machine's host name, its CPU count, the
//! cgroup-free `proctrack/linuxproc` and `task/none` plugins, state, spool,
//! logs and PID files in a temp folder). Every daemon is a child of the test
//! and is stopped by its PID when the test ends, also when it fails (the
//! `Cluster` guard's `Drop`).
//!
//! What runs is the `sh` block that follows "Slurm job array" in the README,
//! verbatim, as `sweep.sh`, submitted as
//! `sbatch --array=0-1 --cpus-per-task=1 --open-mode=append sweep.sh --set …`
//! (the command-line options override the script's `#SBATCH` lines; the
//! arguments after the script shorten the shipped `robustness` study to
//! `DRAWS` scenarios of `TRIALS` trials). Task 1 is cancelled (`scancel`)
//! once its journal holds a finished scenario and before it finishes, then
//! requeued (`scontrol requeue`, with the requeue delay lifted by
//! `scontrol update … StartTime=now`); with `--resume` it runs only the
//! scenarios its journal lacks. `coilc merge shards/* --out …` must then
//! write exactly the files of `coilc sweep … --out …` without shards.
//!
//! The comparison excludes only the files named in `NOT_COMPARED`:
//! `provenance.json` (version, command line, date, wall time — the only
//! place a results folder may hold what differs between two runs). Today a
//! sweep folder has no such field at all: `sweep.json`, `resolved.toml`,
//! `scenarios.csv`, `summary.json`, the figures, `report.html` and the kept
//! scenarios' `scenario_NNNNNN/*.npy|csv` are all compared.
//!
//! Where Slurm or munge is missing, the test installs Debian's `slurmctld
//! slurmd slurm-client munge` with `apt-get` (as root). Where they cannot be
//! installed or the cluster does not come up, it is skipped with a message
//! saying why; `COILC_REQUIRE_SLURM=1` (set by `.ci/run`) makes that a
//! failure.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The shortened study: scenarios, and trials per method.
const DRAWS: usize = 8;
const TRIALS: usize = 15;
/// Methods of the robustness study: rows per scenario in the journal.
const METHODS: usize = 3;
/// Files that may differ between two runs of one study (by name, anywhere).
const NOT_COMPARED: &[&str] = &["provenance.json"];
/// The README's Slurm script: the `sh` block after this text.
const README_MARK: &str = "Slurm job array";
/// Deadline for each wait on the cluster: generous, the whole test takes
/// ~35 s on this 2-core machine and ~60 s at a load average of 28.
const WAIT: Duration = Duration::from_secs(300);

/// Ends the test: a skip with a message, or a failure under
/// `COILC_REQUIRE_SLURM=1`.
fn skip(why: &str) {
    let required = std::env::var("COILC_REQUIRE_SLURM").is_ok_and(|v| v == "1");
    assert!(!required, "COILC_REQUIRE_SLURM=1 but {why}");
    eprintln!("SKIPPED slurm: {why} (COILC_REQUIRE_SLURM=1 makes this a failure)");
}

fn have(program: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {program}")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status").is_ok_and(|s| {
        s.lines()
            .find_map(|l| l.strip_prefix("Uid:"))
            .and_then(|l| l.split_whitespace().next().map(|u| u == "0"))
            .unwrap_or(false)
    })
}

const PROGRAMS: &[&str] = &[
    "munged",
    "slurmctld",
    "slurmd",
    "sbatch",
    "squeue",
    "scancel",
    "scontrol",
    "sinfo",
];

/// Makes sure the programs exist, installing Debian's packages where they
/// do not; `Err(why)` when that is not possible.
fn install() -> Result<(), String> {
    let missing: Vec<&str> = PROGRAMS.iter().copied().filter(|p| !have(p)).collect();
    if missing.is_empty() {
        return Ok(());
    }
    if !is_root() || !have("apt-get") {
        return Err(format!(
            "{} not found and apt-get as root is not available to install them",
            missing.join(", ")
        ));
    }
    eprintln!("slurm: installing slurmctld slurmd slurm-client munge with apt-get");
    let apt = |args: &[&str]| {
        Command::new("apt-get")
            .args(["-q", "-o", "DPkg::Lock::Timeout=300"])
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .output()
            .map_err(|e| format!("apt-get: {e}"))
            .and_then(|o| {
                if o.status.success() {
                    Ok(())
                } else {
                    Err(format!(
                        "apt-get {} failed: {}",
                        args.join(" "),
                        tail(&String::from_utf8_lossy(&o.stderr), 5)
                    ))
                }
            })
    };
    apt(&["update"])?;
    apt(&[
        "install",
        "-y",
        "--no-install-recommends",
        "slurmctld",
        "slurmd",
        "slurm-client",
        "munge",
    ])?;
    match PROGRAMS.iter().find(|p| !have(p)) {
        Some(p) => Err(format!("`{p}` still missing after apt-get install")),
        None => Ok(()),
    }
}

fn tail(s: &str, n: usize) -> String {
    let lines: Vec<&str> = s.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free local port")
}

/// The daemons (children of this process) and the job; `Drop` cancels the
/// job and stops the daemons by PID, last started first.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
    job: Option<String>,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if let Some(job) = &self.job {
            let _ = self.cmd("scancel").arg(job).output();
        }
        while let Some((name, mut child)) = self.daemons.pop() {
            let pid = child.id().to_string();
            let _ = Command::new("kill").args(["-TERM", &pid]).status();
            let t0 = Instant::now();
            while child.try_wait().ok().flatten().is_none() {
                if t0.elapsed() > Duration::from_secs(10) {
                    eprintln!("slurm: {name} (pid {pid}) ignored SIGTERM; killing it");
                    let _ = child.kill();
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.wait();
        }
    }
}

impl Cluster {
    /// A Slurm client command talking to this cluster.
    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// Runs a client command; its stdout, or a panic with its output.
    fn run(&self, program: &str, args: &[&str]) -> String {
        let o = self.cmd(program).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{program} {args:?}: {}\n{}{}",
            o.status,
            String::from_utf8_lossy(&o.stderr),
            self.logs()
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    fn spawn(&mut self, name: &'static str, program: &str, args: &[&str]) -> Result<(), String> {
        let log = std::fs::File::create(self.dir.join(format!("{name}.out"))).unwrap();
        let child = self
            .cmd(program)
            .args(args)
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .map_err(|e| format!("starting {program}: {e}"))?;
        self.daemons.push((name, child));
        Ok(())
    }

    /// The last lines of every daemon's log, for a failure message.
    fn logs(&self) -> String {
        let mut s = String::new();
        for f in [
            "munged.out",
            "slurmctld.out",
            "slurmctld.log",
            "slurmd.out",
            "slurmd.log",
        ] {
            if let Ok(t) = std::fs::read_to_string(self.dir.join(f)) {
                s += &format!("\n--- {f}\n{}", tail(&t, 15));
            }
        }
        s
    }

    /// Waits for `done` (polled every 100 ms) or fails after `WAIT`.
    fn wait_for(&self, what: &str, mut done: impl FnMut() -> bool) -> Result<(), String> {
        let t0 = Instant::now();
        while !done() {
            if t0.elapsed() > WAIT {
                return Err(format!("timed out waiting for {what}{}", self.logs()));
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        Ok(())
    }

    /// Starts munged, slurmctld and slurmd in `dir` and waits for the node
    /// to be idle.
    fn start(dir: &Path) -> Result<Cluster, String> {
        let _ = std::fs::remove_dir_all(dir);
        for d in ["munge", "state", "spool"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
        }
        let d = dir.display().to_string();
        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map_err(|e| format!("reading the host name: {e}"))?;
        let host = host.trim().split('.').next().unwrap_or("").to_string();
        if host.is_empty() {
            return Err("the machine has no host name".into());
        }
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let conf = dir.join("slurm.conf");
        std::fs::write(&conf, slurm_conf(&d, &host, cpus)).unwrap();
        let mut c = Cluster {
            dir: dir.to_path_buf(),
            conf,
            daemons: Vec::new(),
            job: None,
        };
        // munge: its own key (0600) and socket; the socket's folder must be
        // searchable by all (munged checks).
        let key = format!("{d}/munge/munge.key");
        write_key(Path::new(&key)).map_err(|e| format!("writing the munge key {key}: {e}"))?;
        let sock = format!("{d}/munge/munge.sock");
        c.spawn(
            "munged",
            "munged",
            &[
                "-F",
                &format!("--socket={sock}"),
                &format!("--key-file={key}"),
                &format!("--log-file={d}/munge/munged.log"),
                &format!("--pid-file={d}/munge/munged.pid"),
                &format!("--seed-file={d}/munge/munged.seed"),
                "--num-threads=1",
            ],
        )?;
        c.wait_for("munged's socket", || Path::new(&sock).exists())?;
        let conf = c.conf.display().to_string();
        c.spawn("slurmctld", "slurmctld", &["-D", "-i", "-f", &conf])?;
        c.spawn("slurmd", "slurmd", &["-D", "-N", &host, "-f", &conf])?;
        c.wait_for("the node to be idle", || {
            c.cmd("sinfo")
                .args(["-h", "-N", "-o", "%t"])
                .output()
                .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        })?;
        Ok(c)
    }

    /// `scontrol show job ID`'s `Key=Value` fields.
    fn job_fields(&self, id: &str) -> BTreeMap<String, String> {
        self.run("scontrol", &["show", "job", "-o", id])
            .split_whitespace()
            .filter_map(|kv| kv.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    fn job_state(&self, id: &str) -> String {
        self.job_fields(id)
            .get("JobState")
            .cloned()
            .unwrap_or_default()
    }
}

/// A fresh 128-byte munge key, readable by its owner only (munged checks).
fn write_key(path: &Path) -> std::io::Result<()> {
    use std::io::{Read, Write};
    use std::os::unix::fs::OpenOptionsExt;
    let mut key = [0u8; 128];
    std::fs::File::open("/dev/urandom")?.read_exact(&mut key)?;
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(0o600)
        .open(path)?
        .write_all(&key)
}

fn slurm_conf(d: &str, host: &str, cpus: usize) -> String {
    let (ctld, slurmd) = (free_port(), free_port());
    format!(
        "# Generated by crates/coilc-cli/tests/slurm.rs: a single-node cluster on localhost.
ClusterName=coilctest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld}
SlurmdPort={slurmd}
AuthType=auth/munge
AuthInfo=socket={d}/munge/munge.sock
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
# No cgroups: processes tracked by their parent PIDs, no task binding.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
# SIGKILL 2 s after scancel's SIGTERM (default 30 s).
KillWait=2
SlurmdParameters=config_overrides
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory=1000 State=UNKNOWN
PartitionName=main Nodes={host} Default=YES MaxTime=INFINITE State=UP
"
    )
}

/// The README's Slurm script.
fn readme_script() -> String {
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .expect("README.md");
    let at = readme
        .find(README_MARK)
        .expect("the README has a Slurm job array section");
    let rest = &readme[at..];
    let start = rest.find("```sh\n").expect("an sh block") + "```sh\n".len();
    let end = rest[start..].find("```").expect("the sh block closes") + start;
    let script = rest[start..end].to_string();
    assert!(script.starts_with("#!/bin/sh\n"), "{script}");
    for needed in [
        "coilc sweep",
        "--shard \"auto/$SLURM_ARRAY_TASK_COUNT\"",
        "--resume",
        "\"$@\"",
    ] {
        assert!(
            script.contains(needed),
            "the README's Slurm script lacks {needed}:\n{script}"
        );
    }
    script
}

/// Every file under `dir` (relative path → bytes), without `NOT_COMPARED`.
fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else if !NOT_COMPARED.iter().any(|n| p.file_name().unwrap() == *n) {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn ok(o: &Output, what: &str) -> String {
    assert!(
        o.status.success(),
        "{what}: {}\n{}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn journal_rows(shard: &Path) -> usize {
    // Whole lines only: a line cut by the kill has no line break.
    std::fs::read_to_string(shard.join("scenarios.csv"))
        .map_or(0, |t| {
            t.split_inclusive('\n')
                .filter(|l| l.ends_with('\n'))
                .count()
        })
        .saturating_sub(1)
}

#[test]
fn a_slurm_array_killed_requeued_and_merged_equals_one_run() {
    let t0 = Instant::now();
    if let Err(why) = install() {
        return skip(&why);
    }
    if !is_root() {
        return skip("slurmd runs jobs as root; this test is not root");
    }
    let dir = std::env::temp_dir().join(format!("coilc-slurm-{}", std::process::id()));
    let mut cluster = match Cluster::start(&dir.join("cluster")) {
        Ok(c) => c,
        Err(why) => return skip(&format!("the local Slurm cluster did not start: {why}")),
    };
    eprintln!(
        "slurm: cluster up after {:.1} s",
        t0.elapsed().as_secs_f64()
    );

    let coilc = Path::new(env!("CARGO_BIN_EXE_coilc"));
    let study = dir.join("study");
    ok(
        &Command::new(coilc)
            .args(["example", "robustness", "--out"])
            .arg(&study)
            .output()
            .unwrap(),
        "coilc example robustness",
    );
    let set = [
        "--set".to_string(),
        format!("sweep.draws={DRAWS}"),
        "--set".to_string(),
        format!("run.trials={TRIALS}"),
    ];

    // The reference: one process, no shards.
    let single = dir.join("single");
    ok(
        &Command::new(coilc)
            .arg("sweep")
            .arg(study.join("robustness.toml"))
            .arg("--out")
            .arg(&single)
            .args(["--quiet", "--threads", "2"])
            .args(&set)
            .output()
            .unwrap(),
        "the single-process sweep",
    );

    // The README's script, submitted as a 2-task array.
    std::fs::write(study.join("sweep.sh"), readme_script()).unwrap();
    let path = format!(
        "{}:{}",
        coilc.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = cluster
        .cmd("sbatch")
        .current_dir(&study)
        .env("PATH", &path)
        .args([
            "--parsable",
            "--array=0-1",
            "--cpus-per-task=1",
            "--open-mode=append",
            "sweep.sh",
        ])
        .args(&set)
        .output()
        .unwrap();
    let job = ok(&o, "sbatch").trim().to_string();
    cluster.job = Some(job.clone());
    let task1 = format!("{job}_1");
    let shard1 = study.join("shards/1");
    // Shard 1 holds scenarios 1, 3, 5, …: DRAWS / 2 of them.
    let shard_rows = DRAWS / 2 * METHODS;

    // Cancel task 1 once one of its scenarios is in the journal.
    cluster
        .wait_for("task 1's first scenario", || {
            journal_rows(&shard1) >= METHODS
        })
        .unwrap();
    cluster.run("scancel", &[&task1]);
    cluster
        .wait_for("task 1 to be cancelled and cleaned up", || {
            // Gone from squeue, i.e. no longer COMPLETING on the node: a
            // requeue while the old step is still torn down fails at launch.
            cluster.job_state(&task1) == "CANCELLED"
                && cluster
                    .cmd("squeue")
                    .args(["-h", "-j", &task1])
                    .output()
                    .is_ok_and(|o| o.status.success() && o.stdout.is_empty())
        })
        .unwrap();
    let before = journal_rows(&shard1);
    assert!(
        before >= METHODS && before < shard_rows,
        "task 1 was not cancelled mid-way: {before} of {shard_rows} journal rows"
    );
    eprintln!(
        "slurm: task 1 cancelled with {before} of {shard_rows} rows, after {:.1} s",
        t0.elapsed().as_secs_f64()
    );

    // Requeue it, now (a requeued job otherwise waits ~2 minutes).
    cluster.run("scontrol", &["requeue", &task1]);
    cluster.run(
        "scontrol",
        &["update", &format!("jobid={task1}"), "StartTime=now"],
    );
    cluster
        .wait_for("the array to finish", || {
            cluster
                .cmd("squeue")
                .args(["-h", "-j", &job])
                .output()
                .is_ok_and(|o| o.status.success() && o.stdout.is_empty())
        })
        .unwrap();
    for (task, restarts) in [(format!("{job}_0"), "0"), (task1.clone(), "1")] {
        let f = cluster.job_fields(&task);
        let log = std::fs::read_to_string(study.join(format!("slurm-{task}.out")));
        assert_eq!(
            f["JobState"],
            "COMPLETED",
            "{task}: {f:?}\n--- its output\n{}{}",
            log.unwrap_or_default(),
            cluster.logs()
        );
        assert_eq!(f["ExitCode"], "0:0", "{task}: {f:?}");
        assert_eq!(f["Restarts"], restarts, "{task}: {f:?}");
    }
    // The requeued task resumed: its second run ran only what was missing.
    let log1 = std::fs::read_to_string(study.join(format!("slurm-{job}_1.out"))).unwrap();
    let remaining = (shard_rows - before) / METHODS;
    assert!(
        log1.contains(&format!("{remaining} scenario(s) in"))
            && log1.contains(&format!("{} of {} finished", DRAWS / 2, DRAWS / 2)),
        "task 1's log:\n{log1}"
    );

    // Merge, as the README says, and compare with the single run.
    let merged = dir.join("merged");
    ok(
        &Command::new("sh")
            .current_dir(&study)
            .env("PATH", &path)
            .arg("-c")
            .arg(format!("coilc merge shards/* --out {}", merged.display()))
            .output()
            .unwrap(),
        "coilc merge",
    );
    let (a, b) = (files(&single), files(&merged));
    assert!(
        a.contains_key(Path::new("summary.json"))
            && a.contains_key(Path::new("scenarios.csv"))
            && a.keys().any(|k| k.starts_with("scenario_000000")),
        "the single run wrote {:?}",
        a.keys()
    );
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "single run (left) and merged shards (right) hold different files"
    );
    for (name, bytes) in &a {
        // The report's header line repeats the provenance (version, date,
        // command line): it is the one part excluded besides provenance.json.
        let (x, y) = if name == Path::new("report.html") {
            (without_header(bytes), without_header(&b[name]))
        } else {
            (bytes.clone(), b[name].clone())
        };
        assert!(
            x == y,
            "{} differs between the single run and the merged shards",
            name.display()
        );
    }
    let journal = String::from_utf8_lossy(&a[Path::new("scenarios.csv")]).into_owned();
    assert_eq!(journal.lines().count(), 1 + DRAWS * METHODS, "{journal}");
    drop(cluster);
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "slurm: {} files identical; whole test {:.1} s",
        a.len(),
        t0.elapsed().as_secs_f64()
    );
}

/// A report page without its header line (`<p class="subtitle">…`).
fn without_header(bytes: &[u8]) -> Vec<u8> {
    String::from_utf8_lossy(bytes)
        .lines()
        .filter(|l| !l.starts_with("<p class=\"subtitle\">"))
        .collect::<Vec<_>>()
        .join("\n")
        .into_bytes()
}
