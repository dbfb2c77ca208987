#!/usr/bin/env python3
"""Variant S2's four lines (docs/notebook.md, 2026-12-25) from the runs bench/soft_test.sh made:
each run's Table I with hard evidence (the headline) and soft (the report's `soft_evidence`),
paired. Usage: python3 bench/soft_test.py OUT"""

import glob
import math
import os
import sys

from results import load, pattern


def interval(d):
    """Mean and a 95 % t-interval of paired differences."""
    n = len(d)
    m = sum(d) / n
    if n < 2:
        return m, m, m
    sd = math.sqrt(sum((x - m) ** 2 for x in d) / (n - 1))
    t = {2: 12.71, 3: 4.30, 4: 3.18, 5: 2.78, 6: 2.57, 7: 2.45, 8: 2.36, 9: 2.31, 10: 2.26}.get(n, 2.0)
    h = t * sd / math.sqrt(n)
    return m, m - h, m + h


def main():
    out = sys.argv[1]
    lines = []
    worst = 0.0
    print("| run | hard | soft | soft − hard | 5-NN | pattern hard / soft |")
    print("|---|---|---|---|---|---|")
    grasp = {"hard": [], "soft": [], "knn": [], "ph": 0, "ps": 0}
    digits = []
    for path in sorted(glob.glob(os.path.join(out, "*-*/"))):
        name = os.path.basename(path.rstrip("/"))
        r = load(out, name)
        if r is None:
            continue
        hard, soft = r["accuracy"], r["soft_evidence"]["accuracy"]
        worst = min(worst, soft - hard)
        pat = ""
        if name.startswith("grasp-"):
            ph = pattern(r["accuracy_per_task"])
            ps = pattern(r["soft_evidence"]["accuracy_per_task"])
            grasp["hard"].append(hard)
            grasp["soft"].append(soft)
            grasp["knn"].append(r["baseline_accuracy"])
            grasp["ph"] += ph
            grasp["ps"] += ps
            pat = f"{'yes' if ph else 'no'} / {'yes' if ps else 'no'}"
        else:
            digits.append(soft - hard)
        print(f"| {name} | {100 * hard:.2f} % | {100 * soft:.2f} % | {100 * (soft - hard):+.2f} | "
              f"{100 * r['baseline_accuracy']:.2f} % | {pat} |")
    ok = True
    if digits:
        m, lo, hi = interval(digits)
        one = m > 0
        ok &= one
        lines.append(f"(1) digits: soft − hard {100 * m:+.2f} points ({100 * lo:+.2f} … {100 * hi:+.2f}), "
                     f"{len(digits)} splits: {'holds' if one else 'fails'}")
    n = len(grasp["hard"])
    if n:
        mh, ms, mk = (sum(grasp[k]) / n for k in ("hard", "soft", "knn"))
        two = ms >= mh
        three = grasp["ps"] >= math.ceil(n / 3) and ms >= mk
        ok &= two and three
        d = [s - h for s, h in zip(grasp["soft"], grasp["hard"])]
        m, lo, hi = interval(d)
        lines.append(f"(2) grasp: soft {100 * ms:.2f} % against hard {100 * mh:.2f} % "
                     f"({100 * m:+.2f}, {100 * lo:+.2f} … {100 * hi:+.2f}): {'holds' if two else 'fails'}")
        lines.append(f"(3) grasp: pattern with soft on {grasp['ps']} of {n} (hard {grasp['ph']}), "
                     f"soft {100 * ms:.2f} % against the 5-NN's {100 * mk:.2f} %: "
                     f"{'holds' if three else 'fails'}")
    four = worst >= -0.01
    ok &= four
    lines.append(f"(4) the worst run's soft − hard {100 * worst:+.2f} points: {'holds' if four else 'fails'}")
    print()
    for line in lines:
        print("- " + line)
    print(f"\nS2 {'adopted: every line holds' if ok else 'not adopted'}.")


if __name__ == "__main__":
    main()
