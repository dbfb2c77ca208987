"""GPy's time for one bound+gradient evaluation of a Bayesian GP-LVM (the peer of
bench/gplvm_eval.rs), for BENCHMARKS.md.

    python bench/gpy_eval.py oil DATA.txt Q M REPS
    python bench/gpy_eval.py synthetic N D Q M REPS

GPy's own initialisation (PCA, seed 0). Prints one JSON line: median seconds per evaluation
(`_objective_grads`, which recomputes the bound and all gradients) and the bound.
"""
import json
import sys
import time

import GPy
import numpy as np

args = sys.argv[1:]
if args[0] == "oil":
    y = np.loadtxt(args[1])
    q, m, reps = int(args[2]), int(args[3]), int(args[4])
else:
    n, d = int(args[1]), int(args[2])
    q, m, reps = int(args[3]), int(args[4]), int(args[5])
    rng = np.random.default_rng(1)
    i = np.arange(n)[:, None]
    y = np.sin(i * 1e-3 * (np.arange(d)[None, :] + 1)) + 0.1 * rng.random((n, d))
np.random.seed(0)
model = GPy.models.BayesianGPLVM(y, q, num_inducing=m)
x = model.optimizer_array.copy()
times = []
for r in range(reps):
    x[0] += 1e-12 * (r % 2 * 2 - 1)  # a new point each time, so nothing is cached
    t = time.perf_counter()
    f, g = model._objective_grads(x)
    times.append(time.perf_counter() - t)
times.sort()
print(json.dumps({"n": y.shape[0], "q": q, "m": m, "median_s": times[len(times) // 2],
                  "min_s": times[0], "elbo": -float(f)}))
