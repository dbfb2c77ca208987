"""The Python package over the library: the GP-LVM discretiser as a scikit-learn estimator."""

import pickle
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.utils.estimator_checks import parametrize_with_checks

import latentbn
from latentbn import GPLVMDiscretiser


def clusters(seed=0, n=60):
    """Three well-separated clusters in three columns."""
    rng = np.random.default_rng(seed)
    centres = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 4.0]])
    X = np.vstack([rng.normal(c, 0.3, size=(n, 3)) for c in centres])
    return X, np.repeat(np.arange(3), n)


def quick(**kw):
    return latentbn.GPLVMDiscretiser(n_inducing=6, max_iter=200, **kw)


def test_states_follow_the_clusters_and_soft_evidence_is_a_distribution():
    X, truth = clusters()
    d = quick().fit(X)
    hard = d.transform(X).ravel()
    assert hard.shape == (len(X),) and hard.dtype.kind == "i"
    # Six inducing points over three clusters: a cluster may take more than one state, but a
    # state holds the rows of one cluster (purity), and every cluster has a state of its own.
    used = np.unique(hard)
    majority = {k: np.bincount(truth[hard == k], minlength=3).argmax() for k in used}
    purity = np.mean([truth[i] == majority[hard[i]] for i in range(len(X))])
    assert purity > 0.95, purity
    assert set(majority.values()) == {0, 1, 2}
    p = d.predict_proba(X)
    assert p.shape == (len(X), 6)
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(p.argmax(axis=1), hard)
    # The fitted attributes, as GPy names them.
    assert d.latent_mean_.shape == d.latent_variance_.shape == (len(X), 2)
    assert d.inducing_inputs_.shape == (6, 2)
    assert (d.latent_variance_ > 0).all() and (d.lengthscales_ > 0).all()
    assert np.isfinite(d.elbo_) and d.n_iter_ <= 200
    assert d.n_features_in_ == 3
    # The training rows' own states and the states of the same rows placed afresh agree.
    assert np.mean(d.training_states_ == hard) > 0.95


def test_the_fit_is_repeatable_and_pickles_whole():
    X, _ = clusters()
    a, b = quick(random_state=3).fit(X), quick(random_state=3).fit(X)
    np.testing.assert_array_equal(a.latent_mean_, b.latent_mean_)
    back = pickle.loads(pickle.dumps(a))
    np.testing.assert_array_equal(back.predict_proba(X), a.predict_proba(X))
    np.testing.assert_array_equal(back.inducing_inputs_, a.inducing_inputs_)
    text = a.model_.to_json()
    assert '"checksum":"crc32:' in text
    again = latentbn.GplvmFit.from_json(text)
    np.testing.assert_array_equal(again.inducing_inputs(), a.inducing_inputs_)


def test_parameters_round_trip_and_the_prior_can_be_switched_off():
    d = quick(prior_beta=3.0)
    assert d.get_params()["prior_beta"] == 3.0
    c = clone(d).set_params(separation_prior=False, n_inducing=4)
    assert (c.n_inducing, c.separation_prior, c.prior_beta) == (4, False, 3.0)
    X, _ = clusters()
    assert c.fit(X).inducing_inputs_.shape == (4, 2)


def test_missing_cells_are_missing_and_new_rows_are_placed():
    X, _ = clusters()
    X = X.copy()
    X[::7, 1] = np.nan
    d = quick().fit(X)
    assert np.isfinite(d.latent_mean_).all()
    mean, var = d.place(X[:10])
    assert mean.shape == var.shape == (10, 2) and (var > 0).all()


def test_errors_are_latentbn_errors_with_the_librarys_message():
    X, _ = clusters(n=3)
    with pytest.raises(latentbn.LatentbnError, match="inducing points need at least"):
        latentbn.GPLVMDiscretiser(n_inducing=16).fit(X)
    d = quick().fit(clusters()[0])
    with pytest.raises(ValueError, match="features"):
        d.transform(X[:, :2])
    with pytest.raises(latentbn.LatentbnError, match="checksum"):
        latentbn.GplvmFit.from_json(d.model_.to_json().replace('"x0"', '"y0"'))


def test_the_callback_reports_progress_and_can_stop_the_fit():
    X, _ = clusters()
    seen = []
    quick(callback=lambda it, bound: seen.append((it, bound))).fit(X)
    assert seen and all(it % 10 == 0 for it, _ in seen)

    def stop(it, bound):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        quick(callback=stop).fit(X)


# scikit-learn's own checks (all that apply to a transformer), on a quick configuration; the one
# that cannot hold is named with its reason.
EXPECTED_FAILURES = {
    # One row cannot carry three inducing points: refused with the library's message ("3
    # inducing points need at least 3 data rows, but there are 1"), as the CLI refuses it,
    # where the check wants scikit-learn's wording of a ValueError.
    "check_fit2d_1sample": "one row cannot hold the inducing points",
}


@parametrize_with_checks(
    [latentbn.GPLVMDiscretiser(n_inducing=3, max_iter=20, latent_dim=1)],
    expected_failed_checks=lambda est: EXPECTED_FAILURES,
)
def test_scikit_learn_estimator_checks(estimator, check):
    check(estimator)


MFEAT = Path(__file__).resolve().parents[2] / "tests" / "fixtures" / "real" / "mfeat"


def test_progress_bars_where_tqdm_is_installed(capsys):
    pytest.importorskip("tqdm")
    X = np.random.default_rng(0).normal(size=(40, 3))
    seen = []
    GPLVMDiscretiser(n_inducing=4, max_iter=30, verbose=True,
                     callback=lambda i, b: seen.append(i)).fit(X)
    err = capsys.readouterr().err
    assert "GP-LVM" in err and "bound" in err
    assert seen and seen == sorted(seen)
    stages = []
    latentbn.train(MFEAT, {"gplvm": {"inducing": 4, "iters": 20, "compare_without_prior": False}},
                   callback=stages.append, progress=True)
    err = capsys.readouterr().err
    assert "latentbn" in err and "stage" in err and "network" in stages
