"""A stream's discretiser as a scikit-learn estimator: the Bayesian GP-LVM with the separation
prior on its inducing points (Ek, Song & Kragic, eq. 6), each inducing point a state.

``transform`` gives each row's hard state (the inducing point of its largest ψ1, as
``latentbn states`` does), ``predict_proba`` the soft evidence (ψ1 normalised over the
inducing points). New rows are placed with the model fixed, as GPy's ``infer_newX``.
"""

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from . import _latentbn, progress


class GPLVMDiscretiser(TransformerMixin, BaseEstimator):
    """Discrete states of one continuous stream from a sparse variational GP-LVM.

    Parameters
    ----------
    latent_dim : int, default 2
        Q, the latent dimensions (at most the number of columns).
    n_inducing : int, default 16
        M, the inducing points: the most states a row can take.
    max_iter : int, default 1000
        L-BFGS iterations of the fit.
    separation_prior : bool, default True
        The prior that pushes the inducing points apart (β_U, θ_U below).
    prior_beta, prior_width : float, default 10.0 and 0.5
        β_U and θ_U of the separation prior.
    standardise : bool, default True
        Each column to mean 0 and standard deviation 1 before fitting.
    fit_rows : int or None, default None
        Fit on at most this many rows drawn at random, the others placed afterwards.
    random_state : int, default 0
        The seed of the initialisation and of the rows drawn.
    callback : callable or None, default None
        ``callback(iteration, bound)`` every ten optimiser steps (a progress bar, say).
    verbose : bool, default False
        A tqdm bar of the optimiser's steps while fitting, where tqdm is installed.

    Attributes
    ----------
    model_ : latentbn._latentbn.GplvmFit
        The fitted model (it pickles; ``model_.to_json()`` is the CLI's model file).
    latent_mean_, latent_variance_ : ndarray of shape (n_samples, latent_dim)
        q(X) of the training rows (GPy's ``X.mean``, ``X.variance``).
    inducing_inputs_ : ndarray of shape (n_inducing, latent_dim)
        The inducing points (GPy's ``Z``): the states' centres.
    lengthscales_ : ndarray of shape (latent_dim,)
        The ARD lengthscales.
    elbo_ : float
        The variational bound at the end of the fit.
    n_iter_ : int
        Iterations taken.
    training_states_ : ndarray of shape (n_samples,)
        The hard states of the training rows from their fitted q(X) (``transform`` places the
        rows it is given afresh, so it may differ from these on a few rows).
    n_features_in_ : int
    """

    def __init__(
        self,
        latent_dim=2,
        n_inducing=16,
        max_iter=1000,
        separation_prior=True,
        prior_beta=10.0,
        prior_width=0.5,
        standardise=True,
        fit_rows=None,
        random_state=0,
        callback=None,
        verbose=False,
    ):
        self.latent_dim = latent_dim
        self.n_inducing = n_inducing
        self.max_iter = max_iter
        self.separation_prior = separation_prior
        self.prior_beta = prior_beta
        self.prior_width = prior_width
        self.standardise = standardise
        self.fit_rows = fit_rows
        self.random_state = random_state
        self.callback = callback
        self.verbose = verbose

    def fit(self, X, y=None):
        """Fits the GP-LVM to X (n_samples × n_features; NaN cells are missing)."""
        X = validate_data(self, X, dtype=np.float64, ensure_all_finite="allow-nan")
        seed = self.random_state if self.random_state is not None else 0
        if not isinstance(seed, (int, np.integer)):
            raise ValueError(f"random_state must be an integer seed, not {seed!r}")
        each, close = progress.iterations(self.verbose, int(self.max_iter), self.callback)
        try:
            self.model_ = _latentbn.fit_gplvm(
                np.ascontiguousarray(X),
                latent_dim=int(self.latent_dim),
                inducing=int(self.n_inducing),
                max_iters=int(self.max_iter),
                seed=int(seed),
                prior_beta=float(self.prior_beta) if self.separation_prior else None,
                prior_width=float(self.prior_width),
                standardise=bool(self.standardise),
                fit_rows=None if self.fit_rows is None else int(self.fit_rows),
                callback=each,
            )
        finally:
            close()
        self.latent_mean_ = self.model_.latent_mean()
        self.latent_variance_ = self.model_.latent_variance()
        self.inducing_inputs_ = self.model_.inducing_inputs()
        self.lengthscales_ = self.model_.lengthscales()
        self.elbo_ = self.model_.elbo
        self.n_iter_ = self.model_.iterations
        self.training_states_ = self.model_.training_states()[0]
        return self

    def _rows(self, X):
        """New rows checked against the fit: their columns, NaN allowed (missing)."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, ensure_all_finite="allow-nan", reset=False)
        return np.ascontiguousarray(X)

    def _states(self, X):
        rows = self._rows(X)  # before model_ is read: an unfitted estimator says so
        return self.model_.states_of(rows)

    def transform(self, X):
        """Each row's hard state (the index of its inducing point), shape (n_samples, 1)."""
        hard, _ = self._states(X)
        return hard.reshape(-1, 1)

    def predict_proba(self, X):
        """Soft evidence: each row's weights over the inducing points, (n_samples, n_inducing)."""
        _, soft = self._states(X)
        return soft

    def place(self, X):
        """q(x*) of new rows: latent means and variances, each (n_samples, latent_dim)."""
        rows = self._rows(X)
        return self.model_.place(rows)

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        # The states are integers (indices of inducing points), not the input's dtype.
        tags.transformer_tags.preserves_dtype = []
        return tags
