"""A sweep on a Dask cluster (`examples/python/dask_sweep.py`): two shards
as Dask tasks on a `distributed.LocalCluster` of two worker processes on
127.0.0.1, merged with `coilc.merge`, give the folder one `coilc sweep`
writes, byte for byte but for `provenance.json` (and the report's header
line, which repeats it).

Needs `dask[distributed]` (crates/coilc-py-test installs it); without it the
test is skipped with that message, and fails under COILC_REQUIRE_PYTHON=1."""

import importlib.util
import os
import subprocess

import pytest

import coilc
from conftest import ROOT
from test_experiment import cli
from test_folders import SMALL, SWEEP, TRIALS, assert_same_folder

try:
    import distributed
except ImportError as e:  # pragma: no cover - depends on the environment
    if os.environ.get("COILC_REQUIRE_PYTHON") == "1":
        raise
    pytest.skip(f"dask[distributed] is not installed ({e}); pip install 'dask[distributed]'",
                allow_module_level=True)


def example():
    spec = importlib.util.spec_from_file_location(
        "dask_sweep", ROOT / "examples" / "python" / "dask_sweep.py")
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


def test_dask_shards_merge_to_the_one_process_sweep(tmp_path):
    f = tmp_path / "sweep.toml"
    f.write_text(SMALL.read_text() + SWEEP)
    one = tmp_path / "cli"
    subprocess.run([str(cli()), "sweep", str(f), "--set", TRIALS, "--out", str(one), "--quiet"],
                   check=True)
    ex = example()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None, processes=True) as cluster:
        with distributed.Client(cluster) as client:
            assert len(client.scheduler_info()["workers"]) == 2
            n = ex.dask_sweep(client, f, 2, tmp_path / "dask", [TRIALS], threads=1)
    assert n == 4
    assert_same_folder(one, tmp_path / "dask")
    # Each shard folder holds its own scenarios only.
    for i in range(2):
        rows = (tmp_path / f"dask.shard{i}" / "scenarios.csv").read_text().splitlines()[1:]
        assert {int(r.split(",")[0]) for r in rows} == {s for s in range(4) if s % 2 == i}
