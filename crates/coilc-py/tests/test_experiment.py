"""Experiments from Python: round trips, the check messages, runs equal to
the CLI's summary.json, Ctrl-C."""

import json
import os
import pathlib
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import coilc
from conftest import EXPERIMENTS, ROOT

PAPER = EXPERIMENTS / "paper.toml"
SMALL = EXPERIMENTS / "planar-2link.toml"


def cli():
    """The built `coilc` binary: the newer of the release build and the
    workspace's test build (`cargo test --workspace` has just made the
    latter), or a release build made now."""
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    built = [p for p in (target / "release" / "coilc", target / "debug" / "coilc") if p.exists()]
    if built:
        return max(built, key=lambda p: p.stat().st_mtime)
    subprocess.run(["cargo", "build", "--release", "-p", "coilc-cli", "--bin", "coilc"],
                   cwd=ROOT, check=True)
    return target / "release" / "coilc"


@pytest.mark.parametrize("path", sorted(EXPERIMENTS.glob("*.toml")), ids=lambda p: p.name)
def test_to_dict_round_trip(path):
    e = coilc.Experiment.from_toml(str(path))
    d = e.to_dict()
    assert d["name"] == e.name
    e2 = coilc.Experiment.from_dict(d, base_dir=str(path.parent))
    assert e2.to_dict() == d
    assert coilc.Experiment.from_toml_str(e.to_toml(), base_dir=str(path.parent)).to_dict() == d
    e2.check()  # the round-tripped experiment still builds


def test_overrides_apply():
    e = coilc.Experiment.from_toml(str(SMALL), set=["name=renamed"])
    assert e.name == "renamed"


def test_check_summary_and_problems_match_the_cli(tmp_path):
    s = coilc.Experiment.from_toml(str(PAPER)).check()
    assert s["dof"] == 6 and s["parts"][0] == "main" and s["runs"] == 9
    bad = tmp_path / "bad.toml"
    text = PAPER.read_text().replace("mu_rad", "mu_rads", 1)
    assert text != PAPER.read_text()
    bad.write_text(text)
    with pytest.raises(coilc.ExperimentError) as err:
        coilc.Experiment.from_toml(str(bad)).check()
    lines = str(err.value).splitlines()
    assert lines and all(str(bad) in l for l in lines)
    out = subprocess.run([str(cli()), "check", str(bad)], capture_output=True, text=True)
    assert out.returncode != 0
    for line in lines:
        assert line in out.stderr, (line, out.stderr)


def test_from_dict_errors_are_experiment_errors():
    d = coilc.Experiment.from_toml(str(SMALL)).to_dict()
    d["accuracy"]["mu_rad"] = -1.0
    with pytest.raises(coilc.ExperimentError, match="mu_rad"):
        coilc.Experiment.from_dict(d, base_dir=str(EXPERIMENTS)).check()


def method_of(summary, run):
    if run["main"]:
        return summary["methods"][run["method"]]
    part = summary[run["part"]]
    if isinstance(part, list):  # a delta study
        (m,) = [m for m in part if m["method"] == run["method"] and m["eps_rad"] == run["eps_rad"]]
        return m
    return part["methods"][run["method"]]


@pytest.mark.parametrize("path", [PAPER, SMALL], ids=lambda p: p.name)
def test_run_equals_the_cli_summary(path, tmp_path):
    out = tmp_path / "out"
    subprocess.run([str(cli()), "run", str(path), "--out", str(out), "--quiet"], check=True)
    summary = json.loads((out / "summary.json").read_text())
    res = coilc.Experiment.from_toml(str(path)).run(progress=False)
    runs = res.runs()
    assert len(runs) > 0
    for r in runs:
        m = method_of(summary, r)
        assert r["first_accurate_trial"] == m["first_accurate_trial"]
        assert r["robot_time_s"] == m["robot_time_s"]
        assert r["total_time_s"] == m["total_time_s"]
        x = res.metrics(r["method"], part=r["part"], delta=r["delta_rad"])
        assert len(x["stop_time_s"]) == len(m["trials"])
        assert x["stop_time_s"].tolist() == [t["stop_time_s"] for t in m["trials"]]
        assert x["max_error_rad"].tolist() == [t["max_error_rad"] for t in m["trials"]]
        assert x["samples_outside"].tolist() == [t["violations"] for t in m["trials"]]
        assert x["stop_reason"] == [t["stop_reason"] for t in m["trials"]]
        assert x["max_error_joint_rad"].shape == (len(m["trials"]), 6 if path == PAPER else 2)
    # a kept trial's arrays have one row per recorded sample and its error is
    # the one the metrics report
    r = [r for r in runs if r["main"] and r["method"] == "coilc"][0]
    k = r["kept_trials"][0]
    t = res.trial("coilc", k)
    n = len(t["t"])
    for key in ("q", "qd", "tau", "u", "e"):
        assert t[key].shape == (n, t["q"].shape[1])
    np.testing.assert_allclose(np.max(np.linalg.norm(t["e"], axis=1)),
                               res.metrics("coilc")["max_error_rad"][k], rtol=0, atol=1e-15)


def test_trials_frame():
    pd = pytest.importorskip("pandas")
    res = coilc.Experiment.from_toml(str(SMALL)).run(progress=False)
    f = res.trials_frame()
    assert isinstance(f, pd.DataFrame)
    assert len(f) == sum(len(res.metrics(r["method"], part=r["part"], delta=r["delta_rad"])["trial"])
                         for r in res.runs())


def test_ctrl_c_interrupts_a_run():
    # 9 jobs of 200 trials on one thread: a minute or more uninterrupted.
    # Ctrl-C ends the job in flight after its current trial, raising
    # KeyboardInterrupt; nothing is returned half-made.
    e = coilc.Experiment.from_toml(str(PAPER), set=["run.trials=200"])
    t = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    t.start()
    with pytest.raises(KeyboardInterrupt):
        e.run(progress=False, threads=1)
    assert time.monotonic() - start < 20


def test_sweep_rows_equal_single_runs_of_the_same_values():
    path = EXPERIMENTS / "epsilon-sweep.toml"
    rows = coilc.sweep(coilc.Experiment.from_toml(str(path)))
    assert [r["scenario"] for r in rows] == sorted(r["scenario"] for r in rows)
    assert all(r["status"] == "ok" for r in rows)
    for r in (rows[0], rows[-1]):
        v = r["accuracy.delta_rad"]
        res = coilc.Experiment.from_toml(str(path), set=[f"accuracy.delta_rad={v}"]).run(progress=False)
        (one,) = [x for x in res.runs() if x["main"] and x["method"] == r["method"]]
        assert one["first_accurate_trial"] == r["first_accurate_trial"]
        assert one["robot_time_s"] == r["robot_time_s"]
        m = res.metrics(r["method"])
        assert m["max_error_rad"][-1] == r["final_max_error_rad"]


def test_sweep_of_a_file_without_a_sweep_section_is_an_experiment_error():
    with pytest.raises(coilc.ExperimentError):
        coilc.sweep(coilc.Experiment.from_toml(str(SMALL)))


def test_an_example_with_data_files_is_written_and_loaded_from_dir(tmp_path):
    # ur5-table reads ur5.urdf next to its file: without dir it is refused
    # with a message naming the file and the argument, never loaded from
    # whatever the current folder holds.
    with pytest.raises(ValueError, match=r"ur5\.urdf.*dir="):
        coilc.Experiment.example("ur5-table")
    e = coilc.Experiment.example("ur5-table", dir=str(tmp_path))
    assert (tmp_path / "ur5-table.toml").read_text() == (EXPERIMENTS / "ur5-table.toml").read_text()
    assert (tmp_path / "ur5.urdf").read_bytes() == (EXPERIMENTS / "ur5.urdf").read_bytes()
    info = e.check()
    assert info["dof"] == 6 and info["name"] == "ur5-table"
    # Examples without files still load without a folder.
    assert coilc.Experiment.example("planar-2link").name == "planar-2link"
