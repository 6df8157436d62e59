"""The CLI and Python write the same results folders, byte for byte: a run
(`coilc run` against `Result.write`), a sweep (`coilc sweep` against
`coilc.sweep(out=...)`), and a sharded sweep merged from Python
(`coilc.sweep(shard=...)` + `coilc.merge`) against one CLI sweep.

Every file is compared except `provenance.json` (version, command line,
date, wall time: the only things that differ between two runs) and the
report's header line, which repeats them."""

import json
import subprocess

import coilc
from conftest import EXPERIMENTS
from test_experiment import cli

SMALL = EXPERIMENTS / "planar-2link.toml"

# A short study of the two-link arm: 4 scenarios, one kept whole (its
# per-sample CSV and .npy files are compared too).
SWEEP = """
[sweep]
seed = 5
draws = 2
keep_scenarios = [1]

[[sweep.grid]]
key = "law.gd_over_kd"
values = [1.0, 1.5]

[[sweep.random]]
key = "arm.payload.mass_kg"
distribution = "uniform"
min = 0.5
max = 2.0
"""
TRIALS = "run.trials=3"


def folder(d):
    """Every file under `d` (relative path → bytes), provenance left out."""
    out = {}
    for p in sorted(d.rglob("*")):
        if not p.is_file() or p.name == "provenance.json":
            continue
        b = p.read_bytes()
        if p.name == "report.html":
            b = b"\n".join(l for l in b.split(b"\n") if b'class="subtitle"' not in l)
        out[str(p.relative_to(d))] = b
    return out


def assert_same_folder(a, b):
    fa, fb = folder(a), folder(b)
    assert sorted(fa) == sorted(fb)
    differ = [k for k in fa if fa[k] != fb[k]]
    assert not differ, f"files that differ: {differ}"


def provenance(d):
    p = json.loads((d / "provenance.json").read_text())
    assert sorted(p) == ["coilc_version", "command", "date", "wall_time_s"]
    assert p["coilc_version"] == coilc.__version__
    assert p["wall_time_s"] >= 0
    return p


def test_result_write_is_the_cli_run_folder(tmp_path):
    a, b = tmp_path / "cli", tmp_path / "py"
    subprocess.run([str(cli()), "run", str(SMALL), "--set", TRIALS, "--out", str(a), "--quiet"],
                   check=True)
    res = coilc.Experiment.from_toml(str(SMALL), set=[TRIALS]).run(progress=False)
    res.write(str(b))
    assert (b / "summary.json").exists() and (b / "coilc" / "trials.csv").exists()
    assert_same_folder(a, b)
    assert provenance(a)["command"].split()[1:3] == ["run", str(SMALL)]
    assert provenance(b)["command"].startswith("python")
    # The summary itself carries no provenance: it is a function of the inputs.
    s = json.loads((b / "summary.json").read_text())
    assert not {"date", "command", "wall_time_s", "coilc_version"} & set(s)
    # Written again (a coilc folder is replaced), the same bytes.
    res.write(str(b))
    assert_same_folder(a, b)


def test_sweep_out_is_the_cli_sweep_folder_and_shards_merge_to_it(tmp_path):
    f = tmp_path / "sweep.toml"
    f.write_text(SMALL.read_text() + SWEEP)
    a = tmp_path / "cli"
    subprocess.run([str(cli()), "sweep", str(f), "--set", TRIALS, "--out", str(a), "--quiet"],
                   check=True)
    exp = coilc.Experiment.from_toml(str(f), set=[TRIALS])
    b = tmp_path / "py"
    rows = coilc.sweep(exp, out=str(b))
    assert_same_folder(a, b)
    assert (b / "scenario_000001").is_dir()
    # The rows are the journal's, typed.
    assert [(r["scenario"], r["method"]) for r in rows] == [
        (s, m) for s in range(4) for m in ("standard", "bea", "coilc")]
    assert all(isinstance(r["violations"], int) and r["status"] == "ok" for r in rows)
    # Without out=, the same rows and nothing written.
    assert coilc.sweep(exp, threads=1) == rows
    # Two shards from Python, merged from Python: the one-process folder.
    shards = [tmp_path / f"shard{i}" for i in range(2)]
    for i, d in enumerate(shards):
        part = coilc.sweep(exp, shard=(i, 2), out=str(d), threads=1)
        assert {r["scenario"] for r in part} == {s for s in range(4) if s % 2 == i}
    m = tmp_path / "merged"
    assert coilc.merge([str(d) for d in shards], out=str(m)) == 4
    assert_same_folder(a, m)
    # resume=True on a finished folder runs nothing and rewrites the same files.
    coilc.sweep(exp, out=str(b), resume=True)
    assert_same_folder(a, b)
    provenance(a), provenance(b), provenance(m)
