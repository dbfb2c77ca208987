#!/usr/bin/env python3
"""The discretisers' table of one or more run directories (their report.json), as Markdown:
per run, each discretiser's K, edges, SHD and skeleton precision / recall / F1 (data with a
declared structure) or accuracy and mean ln p(target | evidence) (data with a question), and
the held-out density — the rows docs/results.md has (bench/results.py), for any runs.

Usage: python3 bench/real/table.py RUNDIR [RUNDIR ...]
"""

import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from results import DISCRETISER_HEADER, discretiser_rows  # noqa: E402


def main():
    print(DISCRETISER_HEADER)
    for d in sys.argv[1:]:
        with open(os.path.join(d, "report.json")) as f:
            r = json.load(f)
        run = os.path.basename(os.path.normpath(d))
        print("\n".join(discretiser_rows(r, f"{run} ({r['seconds']['total']:.0f} s)")))


if __name__ == "__main__":
    main()
