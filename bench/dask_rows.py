#!/usr/bin/env python3
"""The Dask path at scale, beside `latentbn run` on the same machine: a generated world's
training rows (a `latentbn streams generate` directory), the model trained on a sample of them
(`gplvm.fit_rows` rows, one machine), then every training row placed on a LocalCluster of
single-threaded worker processes at every candidate number of states, each stream's K chosen
again over all rows and the network learned at those K from the summed tables
(`latentbn.dask.restate`; `--keep-k` learns the network alone at the sample's K,
`latentbn.dask.relearn`). Prints each step's seconds, each worker's peak resident memory, and
whether the network is the one-machine run's (RUNDIR, `latentbn run --data DIR --no-comparison
--no-figures`); the states are compared on `--check` training rows drawn at random.

With `--parquet DIR` the training rows are first written there as `--partitions` Parquet files
(not timed: that is the user's data), and the workers read them (`dask.dataframe.read_parquet`)
instead of receiving the rows from this process.

Where the dataset has a true structure, the network's SHD to it and to the run's network
(`latentbn bn shd`, the binary `--bin`).

RUNDIR `-`: no one-machine run to compare with (10⁷ rows). With `--parquet DIR` holding Parquet
files already (`bench/to_parquet.py`), the CSV is not read at all: the sample is drawn from the
first file (the generated rows are independent draws) and the workers read every file.

With `--table FILE` (.npz) the summed tables are saved there, and read from there instead of
placing the rows again where the file exists: the choice on this process timed again, with
another build of the package, on the same tables (the sample's model is fitted again, seeded).

Usage: python bench/dask_rows.py DATASET RUNDIR [--workers 2] [--partitions 8] [--sample 4000]
       [--check 20000] [--parquet DIR] [--keep-k] [--bin latentbn] [--table FILE]"""

import argparse
import glob
import json
import os
import subprocess
import tempfile
import time

import dask.dataframe as dd
import numpy as np
import pandas as pd
from distributed import Client, LocalCluster

import latentbn
import latentbn.dask


def peak_mb():
    """This process's peak resident memory (VmHWM), MB."""
    with open("/proc/self/status") as f:
        return int(f.read().split("VmHWM:")[1].split()[0]) // 1024


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("data")
    p.add_argument("run")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--partitions", type=int, default=8)
    p.add_argument("--sample", type=int, default=4000)
    p.add_argument("--check", type=int, default=20000)
    p.add_argument("--parquet")
    p.add_argument("--keep-k", action="store_true")
    p.add_argument("--bin", default="latentbn")
    p.add_argument("--table")
    a = p.parse_args()
    with open(os.path.join(a.data, "streams.json")) as f:
        manifest = json.load(f)
    streams = manifest["streams"]
    files = sorted(glob.glob(os.path.join(a.parquet, "*.parquet"))) if a.parquet else []
    rng = np.random.default_rng(0)
    t = time.perf_counter()
    if files:
        train = pd.read_parquet(files[0])
    else:
        frame = pd.read_csv(os.path.join(a.data, manifest["csv"]),
                            dtype={s["columns"][0]: str for s in streams
                                   if s["kind"] == "discrete"})
        keep = np.ones(len(frame), dtype=bool)
        keep[manifest["split"]["test"]] = False
        train = frame[keep].reset_index(drop=True)
        del frame
    read = time.perf_counter() - t
    t = time.perf_counter()
    sample = train.iloc[np.sort(rng.choice(len(train), size=min(a.sample, len(train)),
                                           replace=False))].reset_index(drop=True)
    config = {"evaluate": {"discretisers": False}, "gplvm": {"compare_without_prior": False}}
    model = latentbn.train(latentbn.dataset(sample, streams, split={"test": []}), config)
    fitted = time.perf_counter() - t
    if a.parquet and not files:
        os.makedirs(a.parquet, exist_ok=True)
        for i, part in enumerate(np.array_split(np.arange(len(train)), a.partitions)):
            train.iloc[part].to_parquet(os.path.join(a.parquet, f"part-{i:04d}.parquet"))
        files = sorted(glob.glob(os.path.join(a.parquet, "*.parquet")))
    with LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        t = time.perf_counter()
        ddf = (dd.read_parquet(files) if files
               else dd.from_pandas(train, npartitions=a.partitions))
        # The two steps of `latentbn.dask.restate` (or `relearn`), timed apart: the partitions
        # placed on the workers and their tables summed, then the choice on this process.
        if a.table and os.path.exists(a.table):
            with np.load(a.table) as z:
                table = tuple(z[k] for k in ("states", "counts", "sums"))
        else:
            table = (latentbn.dask.counts if a.keep_k else latentbn.dask.levels)(
                model, ddf, streams).compute()
            if a.table:
                np.savez(a.table, states=table[0], counts=table[1], sums=table[2])
        mapped = time.perf_counter() - t
        full = model.relearn(*table) if a.keep_k else model.restate(*table)
        placed = time.perf_counter() - t
        peaks = client.run(peak_mb)
        rows = int(ddf.map_partitions(len).compute().sum())
    here_peak = peak_mb()
    mb = ", ".join(f"{v}" for v in sorted(peaks.values()))
    shd = {}
    with tempfile.TemporaryDirectory() as tmp:
        ours = os.path.join(tmp, "ours.bif")
        with open(ours, "w") as f:
            f.write(full.to_bif())
        truth = manifest.get("truth", {}).get("network")
        for name, other in (("truth", truth and os.path.join(a.data, truth)),
                            ("run", a.run != "-" and os.path.join(a.run, "network.bif"))):
            if other and os.path.exists(other):
                out = subprocess.run([a.bin, "bn", "shd", "--bif", ours, "--bif", other,
                                      "--json"], capture_output=True, text=True, check=True)
                shd[name] = json.loads(out.stdout)["shd"]
    print(f"{rows} training rows, {len(streams)} streams: read {read:.1f} s, fit on "
          f"{len(sample)} rows {fitted:.1f} s, placed and learned on {a.workers} workers "
          f"({len(files) or a.partitions} partitions{', from Parquet' if files else ''}, "
          f"{'K kept' if a.keep_k else 'K chosen again'}) {placed:.1f} s (the partitions "
          f"placed and summed {mapped:.1f} s, then {'the network' if a.keep_k else 'K and the network'} "
          f"on this process {placed - mapped:.1f} s); "
          f"total {read + fitted + placed:.1f} s. Peak resident memory: workers {mb} MB, "
          f"this process {here_peak} MB. Network: {len(full.edges())} edges; SHD (CPDAGs) to "
          f"{', '.join(f'{k} {v}' for k, v in shd.items()) or '-'}.")
    if a.run == "-":
        return
    one = latentbn.load_model(a.run)
    same = sorted(full.edges()) == sorted(one.edges())
    # The states: the sample's fitted GP-LVMs against the one-machine run's (fitted on its own
    # 4 000 rows of all), over `--check` of the training rows.
    check = np.sort(rng.choice(len(train), size=min(a.check, len(train)), replace=False))
    data = latentbn.dataset(train.iloc[check].reset_index(drop=True), streams,
                            split={"test": []})
    here, there = full.place(data), one.place(data)
    from sklearn.metrics import adjusted_rand_score

    ari = {n: adjusted_rand_score(here[:, j], there[:, j]) for j, n in enumerate(one.streams)
           if any(s["name"] == n and s["kind"] == "continuous" for s in streams)}
    ks = {n: (len(full.states(n)), len(one.states(n))) for n in ari}
    differ = {}
    for j, n in enumerate(one.streams):
        if n in ari:
            # Each of our states named by the run's state it shares most rows with: the rows
            # whose state is then another than the run's.
            seen = (here[:, j] >= 0) & (there[:, j] >= 0)
            table = np.zeros((ks[n][0], ks[n][1]), dtype=np.int64)
            np.add.at(table, (here[seen, j], there[seen, j]), 1)
            differ[n] = int(seen.sum() - table.max(axis=1).sum())
    print(f"The one-machine run's network: {len(one.edges())} edges, "
          f"{'the same' if same else 'not the same'} edges. The states of {len(check)} "
          f"training rows against the one-machine model's, adjusted Rand index per stream "
          f"(K here / there; rows whose state is another, our states named by the run's they "
          f"share most rows with): "
          f"{', '.join(f'{n} {ari[n]:.3f} ({ks[n][0]}/{ks[n][1]}; {differ[n]})' for n in sorted(ari))}")


if __name__ == "__main__":
    main()
