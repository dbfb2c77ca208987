"""Writes GPy's initial Bayesian GP-LVM parameters (PCA recipe, NumPy seed SEED) on the
standardised data as a latentbn parameter file, so both optimisers can start from the same point.

    python bench/gpy_init.py DATA.txt Q M SEED OUT.json
"""
import json
import sys

import GPy
import numpy as np

y = np.loadtxt(sys.argv[1])
q, m, seed = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
y = (y - y.mean(0)) / y.std(0)
np.random.seed(seed)
model = GPy.models.BayesianGPLVM(y, q, num_inducing=m)
with open(sys.argv[5], "w") as f:
    json.dump({
        "x_mean": model.X.mean.values.tolist(),
        "x_var": model.X.variance.values.tolist(),
        "z": model.Z.values.tolist(),
        "kernel_variance": float(model.kern.variance[0]),
        "lengthscales": model.kern.lengthscale.values.tolist(),
        "noise_variance": float(model.likelihood.variance[0]),
        "elbo": float(model.log_likelihood()),
    }, f)
