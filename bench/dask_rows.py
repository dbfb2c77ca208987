#!/usr/bin/env python3
"""The Dask path at scale, beside `latentbn run` on the same machine: a generated world's
training rows (a `latentbn streams generate` directory), the model trained on a sample of them
(`gplvm.fit_rows` rows, one machine), then every training row placed on a LocalCluster of
single-threaded worker processes and the network learned again from the summed counts
(`latentbn.dask.relearn`). Prints each step's seconds and whether the network is the one-machine
run's (RUNDIR, `latentbn run --data DIR --no-comparison --no-figures`).

Usage: python bench/dask_rows.py DATASET RUNDIR [--workers 2] [--partitions 8] [--sample 4000]"""

import argparse
import json
import os
import time

import dask.dataframe as dd
import numpy as np
import pandas as pd
from distributed import Client, LocalCluster

import latentbn
import latentbn.dask


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("data")
    p.add_argument("run")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--partitions", type=int, default=8)
    p.add_argument("--sample", type=int, default=4000)
    a = p.parse_args()
    with open(os.path.join(a.data, "streams.json")) as f:
        manifest = json.load(f)
    streams = manifest["streams"]
    t = time.perf_counter()
    frame = pd.read_csv(os.path.join(a.data, manifest["csv"]),
                        dtype={s["columns"][0]: str for s in streams if s["kind"] == "discrete"})
    test = set(manifest["split"]["test"])
    train = frame.iloc[[i for i in range(len(frame)) if i not in test]].reset_index(drop=True)
    read = time.perf_counter() - t
    t = time.perf_counter()
    rng = np.random.default_rng(0)
    sample = train.iloc[np.sort(rng.choice(len(train), size=min(a.sample, len(train)),
                                           replace=False))].reset_index(drop=True)
    config = {"evaluate": {"discretisers": False}, "gplvm": {"compare_without_prior": False}}
    model = latentbn.train(latentbn.dataset(sample, streams, split={"test": []}), config)
    fitted = time.perf_counter() - t
    with LocalCluster(n_workers=a.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster):
        ddf = dd.from_pandas(train, npartitions=a.partitions)
        t = time.perf_counter()
        full = latentbn.dask.relearn(model, ddf, streams)
        placed = time.perf_counter() - t
    one = latentbn.load_model(a.run)
    same = sorted(full.edges()) == sorted(one.edges())
    skeleton = {frozenset(e) for e in full.edges()} == {frozenset(e) for e in one.edges()}
    # The states: the sample's fitted GP-LVMs against the one-machine run's (fitted on its own
    # 4 000 rows of all), over the training rows.
    data = latentbn.dataset(train, streams, split={"test": []})
    here, there = full.place(data), one.place(data)
    from sklearn.metrics import adjusted_rand_score

    ari = {n: adjusted_rand_score(here[:, j], there[:, j]) for j, n in enumerate(one.streams)
           if any(s["name"] == n and s["kind"] == "continuous" for s in streams)}
    print(f"{len(train)} training rows, {len(streams)} streams: read {read:.1f} s, fit on "
          f"{len(sample)} rows {fitted:.1f} s, placed and relearned on {a.workers} workers "
          f"({a.partitions} partitions) {placed:.1f} s; total {read + fitted + placed:.1f} s. "
          f"Network: {len(full.edges())} edges, {'the same as' if same else 'not'} the "
          f"one-machine run's {len(one.edges())}; the same skeleton: {skeleton}. The states "
          f"against the one-machine model's, adjusted Rand index per stream (state numbers "
          f"are each fit's own): {', '.join(f'{n} {ari[n]:.3f}' for n in sorted(ari))}")


if __name__ == "__main__":
    main()
