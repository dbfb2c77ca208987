#!/usr/bin/env python3
"""How far a run past one machine is from the run itself: a run's training rows placed through
its model as a partition is (`Model.place`) against the states the run learned from (its
states.csv: each row's state by its fitted q(x)), per stream the rows whose state differs, and
the network learned again from the placed rows (`Model.relearn`) against the run's own.

Usage: python bench/placed_vs_fitted.py RUNDIR   (a run directory with its data in data/)"""

import csv
import os
import sys

import numpy as np

import latentbn


def main():
    run = sys.argv[1]
    model = latentbn.load_model(run)
    data = latentbn.load_dataset(os.path.join(run, "data"))
    placed = model.place(data, "train")
    with open(os.path.join(run, "states.csv")) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    fitted = np.array([[model.states(h).index(r[j]) if r[j] else -1 for j, h in enumerate(header)]
                       for r in body])
    order = [header.index(s) for s in model.streams]
    fitted = fitted[:, order]
    print(f"{len(body)} training rows; rows whose placed state is not their fitted one:")
    for j, s in enumerate(model.streams):
        d = int((placed[:, j] != fitted[:, j]).sum())
        if d:
            print(f"- {s}: {d} ({100 * d / len(body):.2f} %)")
    any_row = int((placed != fitted).any(axis=1).sum())
    print(f"- any stream: {any_row} rows ({100 * any_row / len(body):.2f} %)")
    again = model.relearn(placed)
    same = sorted(again.edges()) == sorted(model.edges())
    print(f"network from the placed rows: {len(again.edges())} edges, "
          f"{'the same' if same else 'not the same'} as the run's {len(model.edges())}")
    if not same:
        print("  added:", sorted(set(again.edges()) - set(model.edges())))
        print("  missing:", sorted(set(model.edges()) - set(again.edges())))


if __name__ == "__main__":
    main()
