#!/usr/bin/env python3
"""A run's network through `Model.to_pgmpy()` against our own answers: random queries (a
random target, a random subset of the other streams observed at random states), pgmpy's
VariableElimination beside `Model.query`, the largest absolute difference over every state of
every answer. A query whose evidence has probability 0 is counted and left out (we refuse it;
pgmpy divides by zero).

Usage: python bench/pgmpy_queries.py RUNDIR [--queries 1000] [--seed 7]
Needs the package (pip install ./python) and pgmpy."""

import argparse
import time

import numpy as np
from pgmpy.inference import VariableElimination

import latentbn


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run")
    p.add_argument("--queries", type=int, default=1000)
    p.add_argument("--seed", type=int, default=7)
    a = p.parse_args()
    model = latentbn.load_model(a.run)
    ve = VariableElimination(model.to_pgmpy())
    rng = np.random.default_rng(a.seed)
    names = model.streams
    worst, asked, impossible = 0.0, 0, 0
    start = time.perf_counter()
    while asked < a.queries:
        target = names[rng.integers(len(names))]
        others = [n for n in names if n != target]
        observed = rng.choice(others, size=rng.integers(0, len(others) + 1), replace=False)
        evidence = {v: model.states(v)[rng.integers(len(model.states(v)))] for v in observed}
        try:
            ours = model.query(target, evidence)
        except latentbn.LatentbnError:
            impossible += 1
            continue
        theirs = ve.query([target], evidence=evidence, show_progress=False)
        want = np.array([theirs.get_value(**{target: s}) for s in model.states(target)])
        got = np.array([ours[s] for s in model.states(target)])
        worst = max(worst, float(np.abs(got - want).max()))
        asked += 1
    seconds = time.perf_counter() - start
    print(f"{asked} queries ({impossible} with impossible evidence left out) on {len(names)} "
          f"streams: largest |ours − pgmpy| {worst:.2e} in {seconds:.1f} s")
    if worst > 1e-9:
        raise SystemExit("differs by more than 1e-9")


if __name__ == "__main__":
    main()
