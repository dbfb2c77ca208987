#!/usr/bin/env python3
"""The model's states against each other discretiser, paired over many runs of one kind of data.

One split of a real data set, or one grasp world, is a noisy measurement: on Sachs the SHD moves
by about ±4 from split to split, on the digits and the grasp world the accuracy by about ±1
point — as much as the differences between discretisers. So the question "are the model's
states better than naive ones under the same search?" is asked here as a paired one over the
runs: per run, the model's row of the report's discretisers table minus another row's (the
difference oriented so that a positive number is in the model's favour: fewer SHD, more F1 or
accuracy), then over the runs the mean difference, a 95 % interval for it (Student's t) and how
many runs the model won, tied and lost. "the better naive" is, per run, the better of the
equal-frequency and k-means rows; "5-NN" is the report's 5-nearest-neighbour baseline on the
raw features (accuracy only).

Usage: python3 bench/paired.py --set NAME RUNDIR... [--set NAME RUNDIR...]
Each RUNDIR holds a `latentbn run`'s report.json. Measures: SHD and skeleton F1 for runs with a
declared structure, accuracy (in points) for runs with a target. Prints Markdown.
"""

import argparse
import json
import math
import os
import statistics

NAIVE = ("equal-frequency bins", "k-means")
OPPONENTS = (
    ("the paper's ψ1", lambda name: name.startswith("the paper's")),
    ("equal-frequency", lambda name: name == NAIVE[0]),
    ("k-means", lambda name: name == NAIVE[1]),
    ("k-means on the latent means", lambda name: name == "k-means on the latent means"),
)
# measure: (report key, sign that makes "better" positive, scale, label)
MEASURES = (
    ("shd", -1.0, 1.0, "SHD"),
    ("skeleton_f1", 1.0, 1.0, "skeleton F1"),
    ("accuracy", 1.0, 100.0, "accuracy (points)"),
)
# Two-sided 95 % quantiles of Student's t for 1–30 degrees of freedom.
T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t975(df):
    """Student's t 97.5 % quantile: the table to 30 degrees of freedom, then the
    Cornish–Fisher expansion about the normal's 1.96 (error below 10⁻³ there)."""
    if df <= len(T975):
        return T975[df - 1]
    z = 1.959964
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def paired(diffs):
    """Mean, 95 % interval (None for one run) and won / tied / lost of paired differences."""
    n = len(diffs)
    mean = statistics.fmean(diffs)
    if n < 2:
        return mean, None, None
    half = t975(n - 1) * statistics.stdev(diffs) / math.sqrt(n)
    return mean, mean - half, mean + half


def counts(diffs, tol=1e-12):
    won = sum(d > tol for d in diffs)
    lost = sum(d < -tol for d in diffs)
    return won, len(diffs) - won - lost, lost


def rows_of(report):
    """The discretisers table of one report: name -> row, the model's first."""
    rows = report.get("discretisers") or []
    if not rows:
        raise SystemExit("a run without a discretisers table (run without --no-comparison)")
    return rows[0], {r["name"]: r for r in rows[1:]}


def opponents(others, report, key):
    """Per opponent label, its value of `key` in this run (None where the run has none)."""
    out = {}
    for label, matches in OPPONENTS:
        row = next((r for name, r in others.items() if matches(name)), None)
        out[label] = None if row is None else row.get(key)
    sign = next(s for k, s, _, _ in MEASURES if k == key)
    naive = [v for v in (out["equal-frequency"], out["k-means"]) if v is not None]
    out["the better naive"] = max(naive, key=lambda v: sign * v) if naive else None
    if key == "accuracy":
        out["5-NN on the raw features"] = report.get("baseline_accuracy")
    return out


def fmt(x, digits):
    return "–" if x is None else f"{x:+.{digits}f}"


HEADER = (
    "| data (runs) | measure | the model's mean | against | their mean | mean difference "
    "(95 % interval) | won / tied / lost |\n|---|---|---|---|---|---|---|"
)


def paired_rows(sets):
    """The table's rows for `sets`, a list of (name, [report.json dicts])."""
    lines = []
    for name, reports in sets:
        for key, sign, scale, label in MEASURES:
            values = []
            for r in reports:
                model, others = rows_of(r)
                if model.get(key) is None:
                    continue
                values.append((model[key], opponents(others, r, key)))
            if not values:
                continue
            digits = 3 if key == "skeleton_f1" else 2
            ours = statistics.fmean(v for v, _ in values) * scale
            for opp in values[0][1]:
                pairs = [(v, o[opp]) for v, o in values if o[opp] is not None]
                if not pairs:
                    continue
                diffs = [sign * (v - w) * scale for v, w in pairs]
                mean, lo, hi = paired(diffs)
                theirs = statistics.fmean(w for _, w in pairs) * scale
                interval = "" if lo is None else f" ({fmt(lo, digits)} … {fmt(hi, digits)})"
                won, tied, lost = counts(diffs)
                lines.append(
                    f"| {name} ({len(pairs)}) | {label} | {ours:.{digits}f} | {opp} | "
                    f"{theirs:.{digits}f} | {fmt(mean, digits)}{interval} | "
                    f"{won} / {tied} / {lost} |"
                )
    return lines


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--set", nargs="+", action="append", required=True, metavar="NAME RUNDIR",
                   help="a name, then the run directories of that kind of data")
    args = p.parse_args()
    sets = []
    for group in args.set:
        if len(group) < 2:
            raise SystemExit(f"--set {group[0]}: no run directories")
        reports = []
        for d in group[1:]:
            with open(os.path.join(d, "report.json")) as f:
                reports.append(json.load(f))
        sets.append((group[0], reports))
    print(HEADER)
    print("\n".join(paired_rows(sets)))


if __name__ == "__main__":
    main()
