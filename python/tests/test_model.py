"""The pipeline from Python: training on a dataset directory, the network's questions against
enumeration over its own CPTs, saving, loading and pickling."""

import csv
import itertools
import json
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


def test_a_model_file_of_another_version_is_refused_by_name(model, tmp_path):
    model.save(tmp_path / "model.json")
    text = (tmp_path / "model.json").read_text()
    head, rest = text.split(',"version":', 1)
    version = int(rest.split(",", 1)[0])
    newer = f'{head},"version":{version + 1},{rest.split(",", 1)[1]}'
    (tmp_path / "model.json").write_text(newer)
    with pytest.raises(latentbn.LatentbnError,
                       match=f"version {version + 1}, but this build reads version {version}"):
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


def test_the_network_as_bif_reads_back_in_pgmpy(model):
    from pgmpy.readwrite import BIFReader

    net = BIFReader(string=model.to_bif()).get_model()
    assert sorted(net.edges()) == sorted(model.edges())
    for s in model.streams:
        cpd = net.get_cpds(s)
        assert cpd.state_names[s] == model.states(s)
        # pgmpy's values: (states × parent configurations), its first parent slowest.
        theirs = cpd.get_values().T
        np.testing.assert_allclose(theirs, model.cpt(s), atol=1e-9)


def test_placing_a_datasets_rows_gives_every_streams_state(model):
    data = latentbn.load_dataset(MFEAT)
    test = model.place(data, "test")
    assert test.shape == (len(data.test_rows), len(model.streams))
    assert test.dtype == np.int64
    for j, name in enumerate(model.streams):
        assert test[:, j].min() >= -1 and test[:, j].max() < len(model.states(name))
    # A discrete stream's state is its cell; a continuous stream's, its placed row's.
    m = json.loads(data.manifest())
    digits = [s for s in m["streams"] if s["name"] == "digit"][0]
    with open(MFEAT / m["csv"]) as f:
        rows = list(csv.DictReader(f))
    want = [digits["states"].index(rows[r]["digit"]) for r in data.test_rows]
    assert list(test[:, model.streams.index("digit")]) == want
    assert (model.place(data, "test") == test).all()
    assert model.place(data).shape == (data.rows, len(model.streams))
    with pytest.raises(latentbn.LatentbnError, match="rows: 'some'"):
        model.place(data, "some")


def test_a_row_missing_a_stream_is_placed_as_missing(model, tmp_path):
    data = latentbn.load_dataset(MFEAT)
    data.save(tmp_path / "d")
    text = (tmp_path / "d" / "data.csv").read_text().splitlines()
    header = text[0].split(",")
    cells = text[1].split(",")
    for j, h in enumerate(header):
        if h.startswith("mor"):
            cells[j] = ""
    text[1] = ",".join(cells)
    (tmp_path / "d" / "data.csv").write_text("\n".join(text) + "\n")
    placed = model.place(latentbn.load_dataset(tmp_path / "d"))
    assert placed[0, model.streams.index("mor")] == -1
    assert placed[1, model.streams.index("mor")] >= 0


def test_decoded_samples_follow_the_evidence(model):
    data = latentbn.load_dataset(MFEAT)
    mean, var, latent = model.sample("mor", {"digit": "0"}, n=300, seed=4)
    assert mean.shape == (300, 6) and var.shape == (300, 6) and latent.shape[0] == 300
    assert (var > 0).all()
    again = model.sample("mor", {"digit": "0"}, n=300, seed=4)[0]
    assert (again == mean).all()
    # Given a digit, the decoded rows sit nearer that digit's own rows than another digit's.
    m = json.loads(data.manifest())
    with open(MFEAT / m["csv"]) as f:
        rows = list(csv.DictReader(f))
    mor = [c for c in rows[0] if c.startswith("mor")]
    by_digit = {d: np.array([[float(r[c]) for c in mor] for r in rows if r["digit"] == d])
                for d in ("0", "1")}
    scale = np.array([[float(r[c]) for c in mor] for r in rows]).std(0)
    for d, other in (("0", "1"), ("1", "0")):
        got = model.sample("mor", {"digit": d}, n=400, seed=1)[0].mean(0)
        near = np.linalg.norm((got - by_digit[d].mean(0)) / scale)
        far = np.linalg.norm((got - by_digit[other].mean(0)) / scale)
        assert near < far, (d, near, far)
    with pytest.raises(latentbn.LatentbnError, match="digit"):
        model.sample("digit", {"mor": "s0"})


def test_relearning_from_bad_states_is_refused_by_name(model):
    data = latentbn.load_dataset(MFEAT)
    states = model.place(data, "train")
    again = model.relearn(states)
    assert sorted(again.edges()) == sorted(model.relearn(states, np.ones(len(states))).edges())
    with pytest.raises(latentbn.LatentbnError, match="columns for the model's"):
        model.relearn(states[:, :1])
    bad = states.copy()
    bad[4, 0] = 99
    with pytest.raises(latentbn.LatentbnError, match=r"row 4, stream '.*': 99 is not one of"):
        model.relearn(bad)
    with pytest.raises(latentbn.LatentbnError, match="counts: 2 values for"):
        model.relearn(states, np.ones(2))
    with pytest.raises(latentbn.LatentbnError, match="counts: -1"):
        model.relearn(states, -np.ones(len(states)))
