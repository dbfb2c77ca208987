#!/usr/bin/env python3
"""Variant E's three lines (docs/notebook.md, *the question's evidence by the validation fold*,
2026-12-25) from runs that record `question_check` (every run from the commit that added it on): each run's
headline under E is its soft column where the validation fold favours soft evidence, else its
hard one; the defaults' headline is the hard column of the same run (the check changes nothing
else), so the comparison is paired within each run.

Usage: python3 bench/evidence_test.py RUNDIR...   (digits runs: names with "mfeat"; grasp
worlds: names with "grasp")"""

import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from results import pattern  # noqa: E402
from soft_test import interval  # noqa: E402


def main():
    digits, grasp = [], []
    print("| run | hard | soft | fold: hard / soft (rows) | E takes | E − defaults | 5-NN |")
    print("|---|---|---|---|---|---|---|")
    worst = 0.0
    for path in sys.argv[1:]:
        if not os.path.exists(os.path.join(path, "report.json")):
            continue
        with open(os.path.join(path, "report.json")) as f:
            r = json.load(f)
        q = r["question_check"]
        hard, soft = r["accuracy"], r["soft_evidence"]["accuracy"]
        take = q["favoured"]
        e = soft if take == "soft" else hard
        per_task = (r["soft_evidence"] if take == "soft" else r)["accuracy_per_task"]
        worst = min(worst, e - hard)
        name = os.path.basename(path.rstrip("/"))
        row = dict(hard=hard, e=e, knn=r["baseline_accuracy"], pattern=pattern(per_task),
                   pattern_hard=pattern(r["accuracy_per_task"]))
        (grasp if "grasp" in name else digits).append(row)
        print(f"| {name} | {100 * hard:.2f} % | {100 * soft:.2f} % | {q['hard']:.1f} / "
              f"{q['soft']:.1f} ({q['rows']}) | {take} | {100 * (e - hard):+.2f} | "
              f"{100 * r['baseline_accuracy']:.2f} % |")
    ok, lines = True, []
    if digits:
        m, lo, hi = interval([d["e"] - d["hard"] for d in digits])
        one = m > 0 and lo >= -0.0025
        ok &= one
        lines.append(f"(1) digits, {len(digits)} runs: E − defaults {100 * m:+.2f} points "
                     f"({100 * lo:+.2f} … {100 * hi:+.2f}): {'holds' if one else 'fails'}")
    if grasp:
        n = len(grasp)
        me = sum(g["e"] for g in grasp) / n
        mh = sum(g["hard"] for g in grasp) / n
        mk = sum(g["knn"] for g in grasp) / n
        pe = sum(g["pattern"] for g in grasp)
        ph = sum(g["pattern_hard"] for g in grasp)
        two = me >= mh - 0.005 and pe >= math.ceil(n / 3) and me >= mk
        ok &= two
        lines.append(f"(2) grasp, {n} worlds: E {100 * me:.2f} % against the defaults' "
                     f"{100 * mh:.2f} % and the 5-NN's {100 * mk:.2f} %, the pattern on {pe} "
                     f"(defaults {ph}): {'holds' if two else 'fails'}")
    three = worst >= -0.01
    ok &= three
    lines.append(f"(3) the worst run's E − defaults {100 * worst:+.2f} points: "
                 f"{'holds' if three else 'fails'}")
    print()
    for line in lines:
        print("- " + line)
    print(f"\nE {'adopted: every line holds' if ok else 'not adopted'}.")


if __name__ == "__main__":
    main()
