#!/usr/bin/env python3
"""The issue's own baseline for a dataset with a question: k-means states per continuous
stream (k = 10 by default, on the columns standardised over the training rows, a column
constant there set aside) and a naive-Bayes network over them (scikit-learn's CategoricalNB,
Laplace smoothing), trained on the dataset's training rows and scored on its test rows —
"k-means states per view (k = 10) with a naive-Bayes network" of issue 28. Unlike the report's
k-means row, neither K nor the structure is chosen: the reference point a user would build
first. With RUNDIRS it prints, per split, the runs' accuracy beside it and the paired mean
difference with a 95 % interval (bench/paired.py's).

Usage: python3 bench/real/kmeans_nb.py DATASET... [--k 10] [--runs RUNDIR...]
       (DATASET: a directory with streams.json; complete rows only — blanks are not handled)
Needs numpy and scikit-learn.
"""

import argparse
import csv
import json
import os
import sys

import numpy as np
from sklearn.cluster import KMeans
from sklearn.naive_bayes import CategoricalNB

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from paired import counts, paired  # noqa: E402


def accuracy(dataset, k):
    """The baseline's test accuracy on one dataset directory."""
    with open(os.path.join(dataset, "streams.json")) as f:
        manifest = json.load(f)
    question = manifest.get("question")
    if not question:
        raise SystemExit(f"{dataset}: streams.json declares no question")
    with open(os.path.join(dataset, manifest["csv"]), newline="") as f:
        rows = list(csv.reader(f))
    col = {h: i for i, h in enumerate(rows[0])}
    body = np.array(rows[1:], dtype=object)
    test = np.array(manifest["split"]["test"])
    train = np.setdiff1d(np.arange(len(body)), test)
    streams = {s["name"]: s for s in manifest["streams"]}
    target = streams[question["target"]]
    labels = {v: i for i, v in enumerate(target["states"])}
    y = np.array([labels[v] for v in body[:, col[target["columns"][0]]]])
    evidence = [s for s in manifest["streams"]
                if s["group"] in question["evidence_groups"] and s["kind"] == "continuous"]
    fit, judge = [], []
    for s in evidence:
        x = body[:, [col[c] for c in s["columns"]]].astype(float)
        mean, sd = x[train].mean(0), x[train].std(0)
        keep = sd > 0
        z = (x[:, keep] - mean[keep]) / sd[keep]
        km = KMeans(k, n_init=10, random_state=0).fit(z[train])
        fit.append(km.labels_)
        judge.append(km.predict(z[test]))
    nb = CategoricalNB(alpha=1.0, min_categories=k).fit(np.array(fit).T, y[train])
    return float((nb.predict(np.array(judge).T) == y[test]).mean())


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("datasets", nargs="+")
    p.add_argument("--k", type=int, default=10)
    p.add_argument("--runs", nargs="*", default=[], help="the runs of the same datasets, in order")
    args = p.parse_args()
    if args.runs and len(args.runs) != len(args.datasets):
        raise SystemExit("--runs: one run directory per dataset")
    ours = []
    for d in args.runs:
        with open(os.path.join(d, "report.json")) as f:
            ours.append(json.load(f)["accuracy"])
    print(f"| dataset | k-means (k = {args.k}) + naive Bayes |" + (" run | difference |" if ours else ""))
    print("|---|---|" + ("---|---|" if ours else ""))
    diffs = []
    for i, d in enumerate(args.datasets):
        a = accuracy(d, args.k)
        line = f"| {d} | {100 * a:.2f} % |"
        if ours:
            diffs.append(100 * (ours[i] - a))
            line += f" {100 * ours[i]:.2f} % | {diffs[-1]:+.2f} |"
        print(line)
    if len(diffs) > 1:
        mean, lo, hi = paired(diffs)
        won, tied, lost = counts(diffs)
        print(f"\nThe runs minus the baseline: {mean:+.2f} points ({lo:+.2f} … {hi:+.2f}), "
              f"won / tied / lost {won} / {tied} / {lost}.")


if __name__ == "__main__":
    main()
