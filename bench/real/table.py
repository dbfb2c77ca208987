#!/usr/bin/env python3
"""The discretisers' table of one or more run directories (their report.json), as Markdown:
per run, each discretiser's edges, SHD and skeleton precision / recall / F1 (data with a
declared structure) or accuracy and mean ln p(target | evidence) (data with a question), the
held-out density, and the run's time.

Usage: python3 bench/real/table.py RUNDIR [RUNDIR ...]
"""

import json
import os
import sys


def cell(v, fmt):
    return "—" if v is None else fmt.format(v)


def main():
    rows = []
    for d in sys.argv[1:]:
        with open(os.path.join(d, "report.json")) as f:
            r = json.load(f)
        run = os.path.basename(os.path.normpath(d))
        secs = r["seconds"]["total"]
        for x in r.get("discretisers") or []:
            ks = sorted(k for _, k in x["states"])
            rows.append(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3f} | {:.0f} s |".format(
                    run,
                    x["name"],
                    f"{ks[0]}–{ks[-1]}" if ks and ks[0] != ks[-1] else (ks[0] if ks else "—"),
                    x["edges"],
                    cell(x["shd"], "{}"),
                    cell(x["skeleton_precision"], "{:.2f}"),
                    cell(x["skeleton_recall"], "{:.2f}"),
                    cell(x["skeleton_f1"], "{:.2f}"),
                    cell(x["accuracy"] and 100 * x["accuracy"], "{:.1f} %")
                    + " / "
                    + cell(x["target_log_likelihood"], "{:.3f}"),
                    x["test_density"],
                    secs,
                )
            )
    print("| run | discretiser | K | edges | SHD | precision | recall | F1 | accuracy / ln p(target) | density | run time |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
