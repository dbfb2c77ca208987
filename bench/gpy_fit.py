"""GPy's full Bayesian GP-LVM fit (the peer of `latentbn gplvm fit`), for BENCHMARKS.md.

    python bench/gpy_fit.py DATA.txt Q M MAX_ITERS [SEED]

The data are standardised per column (mean 0, population sd 1) exactly as `latentbn gplvm fit`
does by default; GPy's own PCA initialisation (NumPy seed SEED, default 0) and `optimize('lbfgsb', max_iters=…)`,
whose budget is MAX_ITERS iterations and MAX_ITERS function evaluations, whichever comes first.
Prints one JSON line: final bound, wall seconds, function evaluations.
"""
import json
import sys
import time

import GPy
import numpy as np

y = np.loadtxt(sys.argv[1])
q, m, iters = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
y = (y - y.mean(0)) / y.std(0)
seed = int(sys.argv[5]) if len(sys.argv) > 5 else 0
np.random.seed(seed)
t = time.perf_counter()
model = GPy.models.BayesianGPLVM(y, q, num_inducing=m)
model.optimize("lbfgsb", max_iters=iters)
seconds = time.perf_counter() - t
opt = model.optimization_runs[-1]
print(json.dumps({"elbo": float(model.log_likelihood()), "seconds": seconds,
                  "evaluations": int(opt.funct_eval), "status": opt.status, "q": q, "m": m, "seed": seed}))
