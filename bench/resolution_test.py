#!/usr/bin/env python3
"""Variants R1 and R2's five lines (docs/notebook.md, *Each stream's resolution by a held-out
sweep*, 2026-12-25) from the runs bench/resolution_test.sh made, each variant paired with the
defaults (`base`) run by run, and the record the issue asks for: each stream's Q and M, and the
digits against same-search k-means and the 5-NN.

Usage: python3 bench/resolution_test.py OUT [LABEL...]   (default: base r1 r2)
With numpy and scikit-learn importable, the record has the k = 10 naive-Bayes reference of
bench/real/kmeans_nb.py beside each digits run."""

import glob
import json
import math
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from results import pattern  # noqa: E402
from soft_test import interval  # noqa: E402

REAL_LIMIT_S = 120.0


def reports(out, label):
    runs = {}
    for path in glob.glob(os.path.join(out, "runs", label, "*", "report.json")):
        with open(path) as f:
            runs[os.path.basename(os.path.dirname(path))] = json.load(f)
    return runs


def kind(name):
    for k in ("narrow", "data", "grasp", "gen40"):
        if name.startswith(k):
            return "sachs" if name.endswith("_sachs") else k
    return "other"


def model_row(r):
    return r["discretisers"][0] if r.get("discretisers") else {}


def row_named(r, name):
    return next((d for d in r.get("discretisers", []) if d["name"] == name), {})


def pts(x):
    return f"{100 * x:+.2f}"


def resolution(r):
    """Each continuous stream's Q and M, "name Q/M"."""
    out = []
    for name, s in sorted(r["streams"].items()):
        w = s.get("with_prior") or {}
        if "q" in w:
            out.append(f"{name} {w['q']}/{w['m']}")
    return ", ".join(out)


def judge(base, var, label):
    lines, ok = [], True
    both = sorted(set(base) & set(var))
    acc = {k: [] for k in ("data", "narrow")}
    for name in both:
        if kind(name) in acc:
            acc[kind(name)].append(var[name]["accuracy"] - base[name]["accuracy"])
    d = acc["data"] + acc["narrow"]
    if d:
        m, lo, hi = interval(d)
        per = {k: statistics.mean(v) for k, v in acc.items() if v}
        one = m > 0 and all(v >= -0.0025 for v in per.values())
        ok &= one
        lines.append(
            f"(1) digits and stand-in, {len(d)} runs: {label} − defaults {pts(m)} points "
            f"({pts(lo)} … {pts(hi)}); whole views {pts(per.get('data', 0))}, 16 columns "
            f"{pts(per.get('narrow', 0))}: {'holds' if one else 'fails'}"
        )
    g = [n for n in both if kind(n) == "grasp"]
    if g:
        mb = statistics.mean(base[n]["accuracy"] for n in g)
        mv = statistics.mean(var[n]["accuracy"] for n in g)
        knn = statistics.mean(var[n]["baseline_accuracy"] for n in g)
        pat = sum(pattern(var[n]["accuracy_per_task"]) for n in g)
        pat_b = sum(pattern(base[n]["accuracy_per_task"]) for n in g)
        two = mv >= mb - 0.005 and pat >= math.ceil(len(g) / 3) and mv >= knn
        ok &= two
        lines.append(
            f"(2) grasp, {len(g)} worlds: {100 * mv:.2f} % against the defaults' {100 * mb:.2f} % "
            f"and the 5-NN's {100 * knn:.2f} %, the pattern on {pat} (defaults {pat_b}): "
            f"{'holds' if two else 'fails'}"
        )
    s = [n for n in both if kind(n) == "sachs"]
    if s:
        shd = [statistics.mean(r[n]["shd"] for n in s) for r in (base, var)]
        f1 = [statistics.mean(model_row(r[n])["skeleton_f1"] for n in s) for r in (base, var)]
        three = shd[1] <= shd[0] + 1 and f1[1] >= f1[0] - 0.03
        ok &= three
        lines.append(
            f"(3) Sachs, {len(s)} splits: SHD {shd[1]:.2f} (defaults {shd[0]:.2f}), skeleton F1 "
            f"{f1[1]:.3f} ({f1[0]:.3f}): {'holds' if three else 'fails'}"
        )
    for n in [n for n in both if kind(n) == "gen40"]:
        rec = var[n]["recovery"]
        aris = sorted(x["ari"] for x in rec["streams"].values())
        med = statistics.median(aris)
        four = med >= 0.95 and rec["shd"] <= 5
        ok &= four
        rb = base[n]["recovery"]
        mb = statistics.median(x["ari"] for x in rb["streams"].values())
        lines.append(
            f"(4) {n}: median ARI {med:.3f}, SHD {rec['shd']} (defaults {mb:.3f}, {rb['shd']}), "
            f"{var[n]['seconds']['total']:.0f} s: {'holds' if four else 'fails'}"
        )
    real = [n for n in var if kind(n) in ("data", "narrow", "sachs")]
    if real:
        slow = max(real, key=lambda n: var[n]["seconds"]["total"])
        t = var[slow]["seconds"]["total"]
        five = t <= REAL_LIMIT_S
        ok &= five
        lines.append(f"(5) the slowest real-data run {slow} {t:.0f} s: {'holds' if five else 'fails'}")
    return lines, ok


def naive_bayes(out, name):
    """The k = 10 naive-Bayes reference on a digits run's dataset, None without scikit-learn."""
    try:
        sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "real"))
        from kmeans_nb import accuracy
    except ImportError:
        return None
    return accuracy(os.path.join(out, name.replace("_", "/")), 10)


def record(out, runs_by_label):
    print("| run | configuration | accuracy | soft | same-search k-means | k = 10 naive Bayes | "
          "5-NN | Q/M per stream | run |")
    print("|---|---|---|---|---|---|---|---|---|")
    names = sorted({n for runs in runs_by_label.values() for n in runs})
    nbs = {n: naive_bayes(out, n) for n in names if kind(n) in ("data", "narrow")}
    for name in names:
        nb = nbs.get(name)
        for label, runs in runs_by_label.items():
            r = runs.get(name)
            if r is None or r.get("accuracy") is None:
                continue
            km = row_named(r, "k-means").get("accuracy")
            print(
                f"| {name} | {label} | {100 * r['accuracy']:.2f} % | "
                f"{100 * r['soft_evidence']['accuracy']:.2f} % | "
                f"{'—' if km is None else f'{100 * km:.2f} %'} | "
                f"{'—' if nb is None else f'{100 * nb:.2f} %'} | {100 * r['baseline_accuracy']:.2f} % | "
                f"{resolution(r)} | {r['seconds']['total']:.0f} s |"
            )
    print()
    for label, runs in runs_by_label.items():
        for k in ("data", "narrow"):
            d = [r["accuracy"] - row_named(r, "k-means")["accuracy"]
                 for n, r in runs.items() if kind(n) == k and row_named(r, "k-means")]
            e = [r["accuracy"] - r["baseline_accuracy"] for n, r in runs.items() if kind(n) == k]
            b = [r["accuracy"] - nbs[n] for n, r in runs.items()
                 if kind(n) == k and nbs.get(n) is not None]
            if d:
                m, lo, hi = interval(d)
                me = statistics.mean(e)
                against_nb = ""
                if b:
                    bm, blo, bhi = interval(b)
                    against_nb = f", against k = 10 naive Bayes {pts(bm)} ({pts(blo)} … {pts(bhi)})"
                print(f"- {label}, {k}: against same-search k-means {pts(m)} points ({pts(lo)} … "
                      f"{pts(hi)}){against_nb}, against the 5-NN {pts(me)}")
    print()


def main():
    out = sys.argv[1]
    labels = sys.argv[2:] or ["base", "r1", "r2"]
    runs = {label: reports(out, label) for label in labels}
    record(out, runs)
    for label in labels[1:]:
        lines, ok = judge(runs["base"], runs[label], label)
        verdict = "no runs" if not lines else "every line holds" if ok else "not adopted"
        print(f"**{label}**: {verdict}")
        for line in lines:
            print("- " + line)
        print()


if __name__ == "__main__":
    main()
