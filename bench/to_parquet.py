#!/usr/bin/env python3
"""A dataset directory's training rows as Parquet files, read in chunks (the CSV is never held
whole): what `bench/dask_rows.py --parquet` reads at 10⁷ rows.

Usage: python bench/to_parquet.py DATASET OUT [--rows-per-file 500000]"""

import argparse
import json
import os

import numpy as np
import pandas as pd


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("data")
    p.add_argument("out")
    p.add_argument("--rows-per-file", type=int, default=500000)
    a = p.parse_args()
    with open(os.path.join(a.data, "streams.json")) as f:
        manifest = json.load(f)
    discrete = {s["columns"][0]: str for s in manifest["streams"] if s["kind"] == "discrete"}
    test = np.asarray(manifest["split"]["test"], dtype=np.int64)
    os.makedirs(a.out, exist_ok=True)
    start = 0
    chunks = pd.read_csv(os.path.join(a.data, manifest["csv"]), dtype=discrete,
                         chunksize=a.rows_per_file)
    for i, chunk in enumerate(chunks):
        keep = np.ones(len(chunk), dtype=bool)
        inside = test[(test >= start) & (test < start + len(chunk))] - start
        keep[inside] = False
        chunk[keep].reset_index(drop=True).to_parquet(
            os.path.join(a.out, f"part-{i:04d}.parquet"))
        start += len(chunk)
    print(f"{start} rows, {start - len(test)} training rows in {i + 1} files under {a.out}")


if __name__ == "__main__":
    main()
