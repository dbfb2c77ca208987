"""Fitted objects reach Dask workers whole: a LocalCluster of two worker processes (so every
object goes through pickle), the models broadcast, partitions placed on the workers, the
answers equal to the same calls in this process."""

from pathlib import Path

import numpy as np
import pytest

import latentbn

pytest.importorskip("distributed")

MFEAT = Path(__file__).resolve().parents[2] / "tests" / "fixtures" / "real" / "mfeat"


def transform(est, part):
    return est.transform(part), est.predict_proba(part)


def ask(model, state):
    return model.query("digit", {"pix": state})


def test_a_broadcast_discretiser_places_partitions_as_here(client):
    rng = np.random.default_rng(1)
    X = np.vstack([rng.normal(c, 0.3, size=(80, 3)) for c in ([0, 0, 0], [4, 0, 0], [0, 4, 4])])
    d = latentbn.GPLVMDiscretiser(n_inducing=6, max_iter=150).fit(X)
    [remote] = client.scatter([d], broadcast=True)
    parts = np.array_split(X, 5)
    got = client.gather(client.map(transform, [remote] * len(parts), parts))
    np.testing.assert_array_equal(np.vstack([h for h, _ in got]), d.transform(X))
    np.testing.assert_array_equal(np.vstack([p for _, p in got]), d.predict_proba(X))


def test_a_broadcast_model_answers_as_here(client):
    config = {"gplvm": {"inducing": 6, "iters": 60, "compare_without_prior": False}}
    m = latentbn.train(MFEAT, config)
    [remote] = client.scatter([m], broadcast=True)
    states = m.states("pix")
    got = client.gather(client.map(ask, [remote] * len(states), states))
    assert got == [ask(m, s) for s in states]
