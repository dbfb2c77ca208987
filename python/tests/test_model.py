"""The pipeline from Python: training on a dataset directory, the network's questions against
enumeration over its own CPTs, saving, loading and pickling."""

import itertools
import pickle
from pathlib import Path

import numpy as np
import pytest

import latentbn

MFEAT = Path(__file__).resolve().parents[2] / "tests" / "fixtures" / "real" / "mfeat"
QUICK = {
    "gplvm": {"inducing": 6, "iters": 60, "compare_without_prior": False},
    "states": {"candidates": [2, 3, 4]},
}


@pytest.fixture(scope="module")
def model():
    stages = []
    m = latentbn.train(MFEAT, QUICK, callback=stages.append)
    assert "network" in stages and any(s.endswith("fitted") for s in stages)
    return m


def enumerate_posterior(m, target, hard):
    """p(target | hard evidence) summed over the joint that the CPTs define."""
    names = m.streams
    cards = [len(m.states(n)) for n in names]
    parents = {n: m.parents(n) for n in names}
    cpts = {n: m.cpt(n) for n in names}
    t = names.index(target)
    p = np.zeros(cards[t])
    for x in itertools.product(*[range(c) for c in cards]):
        if any(x[names.index(v)] != m.states(v).index(s) for v, s in hard.items()):
            continue
        joint = 1.0
        for i, n in enumerate(names):
            j = 0
            for q in parents[n]:
                j = j * cards[names.index(q)] + x[names.index(q)]
            joint *= cpts[n][j, x[i]]
        p[x[t]] += joint
    return p / p.sum()


def test_the_network_answers_as_enumeration_over_its_cpts(model):
    assert model.streams == ["pix", "mor", "digit"]
    for n in model.streams:
        np.testing.assert_allclose(model.cpt(n).sum(axis=1), 1.0, atol=1e-9)
    for parent, child in model.edges():
        assert parent in model.parents(child)
    digits = model.states("digit")
    assert len(digits) == 10
    for pix in model.states("pix"):
        got = model.query("digit", {"pix": pix})
        want = enumerate_posterior(model, "digit", {"pix": pix})
        np.testing.assert_allclose([got[d] for d in digits], want, rtol=0, atol=1e-9)
    got = model.query("pix", {"digit": digits[3], "mor": model.states("mor")[0]})
    want = enumerate_posterior(model, "pix", {"digit": digits[3], "mor": model.states("mor")[0]})
    np.testing.assert_allclose(list(got.values()), want, atol=1e-9)


def test_soft_and_observed_vector_evidence(model):
    k = len(model.states("pix"))
    # A flat likelihood tells nothing: the prior marginal.
    flat = model.query("digit", soft={"pix": [1.0] * k})
    prior = model.query("digit")
    np.testing.assert_allclose(list(flat.values()), list(prior.values()), atol=1e-12)
    # A likelihood that is one state's indicator is that state as hard evidence.
    one = [0.0] * k
    one[1] = 1.0
    hard = model.query("digit", {"pix": model.states("pix")[1]})
    np.testing.assert_allclose(
        list(model.query("digit", soft={"pix": one}).values()), list(hard.values()), atol=1e-12
    )
    # An observed vector in the stream's units: a distribution over the digits.
    row = np.loadtxt(MFEAT / "data.csv", delimiter=",", skiprows=1, max_rows=1)
    columns = (MFEAT / "data.csv").read_text().splitlines()[0].split(",")
    mor = [row[i] for i, c in enumerate(columns) if c.startswith("mor")]
    p = model.query("digit", {"mor": mor})
    assert abs(sum(p.values()) - 1.0) < 1e-9
    # NaN is a missing cell, as in the CLI's "NA"; an infinite value or nothing observed is not.
    p = model.query("digit", {"mor": [np.nan] + mor[1:]})
    assert abs(sum(p.values()) - 1.0) < 1e-9
    for bad in ([np.inf] + mor[1:], [np.nan] * len(mor)):
        with pytest.raises(latentbn.LatentbnError, match="finite values"):
            model.query("digit", {"mor": bad})


def test_a_model_saves_loads_and_pickles_to_the_same_answers(model, tmp_path):
    model.save(tmp_path / "model.json")
    for again in (latentbn.load_model(tmp_path), pickle.loads(pickle.dumps(model))):
        assert again.edges() == model.edges()
        assert again.query("digit", {"pix": "s0"}) == model.query("digit", {"pix": "s0"})


def test_errors_name_what_is_wrong(model, tmp_path):
    with pytest.raises(latentbn.LatentbnError, match="nope"):
        model.query("nope")
    with pytest.raises(latentbn.LatentbnError, match="both the target and observed"):
        model.query("digit", {"digit": model.states("digit")[0]})
    with pytest.raises(latentbn.LatentbnError, match="unknown field"):
        latentbn.train(MFEAT, {"gplvm": {"inducingg": 3}})
    with pytest.raises(latentbn.LatentbnError, match="streams.json"):
        latentbn.train(tmp_path)
    with pytest.raises(latentbn.LatentbnError, match="model.json"):
        latentbn.load_model(tmp_path)


def test_pgmpy_answers_as_we_do(model):
    from pgmpy.inference import VariableElimination

    net = model.to_pgmpy()
    assert sorted(net.edges()) == sorted(model.edges())
    ve = VariableElimination(net)
    rng = np.random.default_rng(7)
    names = model.streams
    for _ in range(100):
        target = names[rng.integers(len(names))]
        others = [n for n in names if n != target]
        observed = rng.choice(others, size=rng.integers(0, len(others) + 1), replace=False)
        evidence = {v: model.states(v)[rng.integers(len(model.states(v)))] for v in observed}
        ours = model.query(target, evidence)
        theirs = ve.query([target], evidence=evidence, show_progress=False)
        want = [theirs.get_value(**{target: s}) for s in model.states(target)]
        np.testing.assert_allclose([ours[s] for s in model.states(target)], want, atol=1e-9)
