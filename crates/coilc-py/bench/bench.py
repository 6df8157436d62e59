"""Side-by-side timings (a benchmark script, not a test): run it on a quiet
machine and report the medians with the load average it prints.

  1. one `rnea` call on the PUMA 560 from Python: coilc vs Pinocchio's
     Python binding (`pin`, when importable; its model is the same arm
     from coilc's own URDF, crates/coilc/data/arms/puma560.urdf);
  2. 100 000 `rnea` states: `Model.rnea` on (n, 6) arrays vs the bare Rust
     loop over the same states;
  3. the paper experiment: `Experiment.run()` vs the CLI's wall time
     (`coilc run`, process start and writing the results included),
     alternating, median of --runs.

Usage: python bench.py [--coilc-bin target/release/coilc] [--runs 5]
       [--pin-python /path/to/venv/bin/python]
Pinocchio is measured in a separate interpreter when --pin-python is given
(a scratch venv with `pip install pin`; not a project dependency).
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time
import timeit

import numpy as np

import coilc
from coilc import _coilc

ROOT = pathlib.Path(__file__).resolve().parents[3]
PAPER = ROOT / "crates" / "coilc" / "experiments" / "paper.toml"
URDF = ROOT / "crates" / "coilc" / "data" / "arms" / "puma560.urdf"

PIN_SNIPPET = r"""
import json, sys, timeit, statistics
import numpy as np
import pinocchio as pin
m = pin.buildModelFromUrdf(sys.argv[1]); d = m.createData()
rng = np.random.default_rng(0)
q, v, a = (rng.uniform(-1, 1, m.nq) for _ in range(3))
n = 200000
t = [min(timeit.repeat(lambda: pin.rnea(m, d, q, v, a), number=n, repeat=1)) / n for _ in range(7)]
print(json.dumps({"rnea_s": statistics.median(t), "version": pin.__version__, "nq": m.nq}))
"""


def per_call(f, n=200000, reps=7):
    return statistics.median(min(timeit.repeat(f, number=n, repeat=1)) / n for _ in range(reps))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--coilc-bin", default=str(ROOT / "target" / "release" / "coilc"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--pin-python", default=None)
    a = ap.parse_args()
    load0 = os.getloadavg()
    rows = []
    arm = coilc.Model.builtin("puma560")
    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.uniform(-1, 1, 6) for _ in range(3))
    out = np.empty(6)
    rows.append(("rnea, one call (coilc, new array)", per_call(lambda: arm.rnea(q, qd, qdd)) * 1e6, "µs"))
    rows.append(("rnea, one call (coilc, out=)", per_call(lambda: arm.rnea(q, qd, qdd, out=out)) * 1e6, "µs"))
    if a.pin_python:
        r = subprocess.run([a.pin_python, "-c", PIN_SNIPPET, str(URDF)], capture_output=True, text=True)
        if r.returncode == 0:
            p = json.loads(r.stdout)
            rows.append((f"rnea, one call (Pinocchio {p['version']}, nq={p['nq']})", p["rnea_s"] * 1e6, "µs"))
        else:
            rows.append(("rnea, one call (Pinocchio)", float("nan"), "failed: " + r.stderr.strip()[-200:]))
    n = 100_000
    Q, QD, QDD = (rng.uniform(-1, 1, (n, 6)) for _ in range(3))
    OUT = np.empty((n, 6))
    batch = statistics.median(min(timeit.repeat(lambda: arm.rnea(Q, QD, QDD, out=OUT), number=1, repeat=1)) for _ in range(11))
    rust = _coilc._bench_rnea_loop(arm, Q, QD, QDD, 11)
    rows.append((f"rnea, {n} states (coilc Python batch)", batch * 1e3, "ms"))
    rows.append((f"rnea, {n} states (bare Rust loop)", rust * 1e3, "ms"))
    rows.append(("  batch / Rust loop", batch / rust, "×"))
    exp = coilc.Experiment.from_toml(str(PAPER))
    py_t, cli_t = [], []
    with tempfile.TemporaryDirectory() as d:
        for i in range(a.runs):
            s = time.perf_counter()
            exp.run(progress=False)
            py_t.append(time.perf_counter() - s)
            s = time.perf_counter()
            subprocess.run([a.coilc_bin, "run", str(PAPER), "--out", os.path.join(d, f"r{i}"), "--quiet"], check=True,
                           stdout=subprocess.DEVNULL)
            cli_t.append(time.perf_counter() - s)
    rows.append((f"paper experiment, Experiment.run() (median of {a.runs})", statistics.median(py_t), "s"))
    rows.append((f"paper experiment, coilc run CLI (median of {a.runs})", statistics.median(cli_t), "s"))
    rows.append(("  Python / CLI", statistics.median(py_t) / statistics.median(cli_t), "×"))
    load1 = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores; load average before {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, "
          f"after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}; Python {sys.version.split()[0]}, numpy {np.__version__}, coilc {coilc.__version__}")
    print("| what | median | unit |\n|---|---|---|")
    for w, v, u in rows:
        print(f"| {w} | {v:.3g} | {u} |")


if __name__ == "__main__":
    main()
