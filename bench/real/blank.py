#!/usr/bin/env python3
"""Copies a latentbn dataset with a share of its stream cells missing (issue 28, item 5).

    python3 bench/real/blank.py IN_DIR OUT_DIR [--share 0.02] [--seed 0]

Every cell of every stream column (continuous and discrete, the target included; not the
object column) is blanked independently with probability `share`, half of them written
empty and half `NA`, the two markers users' files have. streams.json is copied unchanged.
"""
import argparse
import csv
import json
import random
import shutil
from pathlib import Path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--share", type=float, default=0.02)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    src, dst = Path(a.src), Path(a.dst)
    dst.mkdir(parents=True, exist_ok=True)
    manifest = json.loads((src / "streams.json").read_text())
    stream_cols = {c for s in manifest["streams"] for c in s["columns"]}
    shutil.copy(src / "streams.json", dst / "streams.json")
    rng = random.Random(a.seed)
    blanked = total = 0
    with open(src / manifest["csv"], newline="") as f, open(
        dst / manifest["csv"], "w", newline=""
    ) as g:
        rows = csv.reader(f)
        out = csv.writer(g, lineterminator="\n")
        header = next(rows)
        out.writerow(header)
        which = [h in stream_cols for h in header]
        for row in rows:
            for j, is_stream in enumerate(which):
                if not is_stream:
                    continue
                total += 1
                if rng.random() < a.share:
                    row[j] = "" if rng.random() < 0.5 else "NA"
                    blanked += 1
            out.writerow(row)
    for extra in src.iterdir():
        if extra.name not in ("streams.json", manifest["csv"]) and extra.is_file():
            shutil.copy(extra, dst / extra.name)
    print(f"{dst}: {blanked} of {total} stream cells missing ({blanked / total:.2%})")


if __name__ == "__main__":
    main()
