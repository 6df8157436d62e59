"""A coilc sweep on a Dask cluster: every shard is one Dask task running
`coilc.sweep(exp, shard=(i, n), out=DIR_i)` (all the cores of its worker,
the GIL released), then `coilc.merge` writes the folder one unsharded
`coilc sweep` writes — byte for byte, but for `provenance.json`.

    pip install "dask[distributed]" ./crates/coilc-py
    python examples/python/dask_sweep.py crates/coilc/experiments/robustness.toml --shards 4 --out rob

Without --scheduler it starts a local cluster (`distributed.LocalCluster`);
with --scheduler tcp://HOST:8786 it uses a running one (the shard folders
must then be on storage every worker sees). A shard that fails (a lost
worker) is run again by Dask; `resume=True` makes the rerun skip what its
journal already holds.
"""

import argparse
import pathlib

import coilc


def run_shard(path, overrides, i, n, out, threads):
    """One Dask task: shard i of n into out (resumed if it was started)."""
    exp = coilc.Experiment.from_toml(path, set=overrides)
    rows = coilc.sweep(exp, shard=(i, n), out=out, resume=True, threads=threads)
    return len({r["scenario"] for r in rows})


def dask_sweep(client, path, n, out, overrides=(), threads=None):
    """Runs `path`'s sweep as n Dask tasks and merges them into `out`;
    returns the number of scenarios."""
    out = pathlib.Path(out)
    dirs = [str(out.parent / f"{out.name}.shard{i}") for i in range(n)]
    futures = [client.submit(run_shard, str(path), list(overrides), i, n, d, threads, pure=False)
               for i, d in enumerate(dirs)]
    client.gather(futures)
    return coilc.merge(dirs, out=str(out))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("file")
    ap.add_argument("--shards", type=int, default=2)
    ap.add_argument("--out", default="coilc-sweep")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler")
    ap.add_argument("--workers", type=int, default=2, help="local cluster: workers")
    a = ap.parse_args()

    from distributed import Client, LocalCluster

    if a.scheduler:
        client = Client(a.scheduler)
    else:
        # One thread per worker process: coilc.sweep runs its own threads.
        cluster = LocalCluster(n_workers=a.workers, threads_per_worker=1, host="127.0.0.1")
        client = Client(cluster)
    with client:
        n = dask_sweep(client, a.file, a.shards, a.out, a.set)
    print(f"{n} scenarios in {a.out}")


if __name__ == "__main__":
    main()
