"""A whole run from Python: trained and evaluated as `latentbn run --no-figures`, saved as the
run directory the command line and the explorer open, read back and pickled unchanged."""

import json
import os
import pickle

import pytest

import latentbn

MFEAT = os.path.join(os.path.dirname(__file__), "..", "..", "tests", "fixtures", "real", "mfeat")
SMALL = {"gplvm": {"inducing": 6, "iters": 60, "compare_without_prior": False},
         "evaluate": {"discretisers": False}}


@pytest.fixture(scope="module")
def run():
    return latentbn.run(MFEAT, SMALL)


def test_a_run_reports_table_one(run):
    report = run.report()
    assert 0.0 <= report["accuracy"] <= 1.0
    assert report["test_rows"] == len(run.dataset.test_rows)
    assert set(report["seconds"]) >= {"train", "evaluate", "total"}
    assert "Table I" in run.report_markdown() or "accuracy" in run.report_markdown()
    # The run's model is `train`'s on the same data and configuration.
    assert run.model.to_json() == latentbn.train(MFEAT, SMALL).to_json()


def test_the_question_asked_of_the_test_rows_is_table_one(run):
    report = run.report()
    classes, counts, ll = run.model.confusion(run.dataset, "test")
    assert classes == report["tasks"]
    assert counts.tolist() == report["confusion"]
    assert counts.sum() == report["test_rows"]
    assert abs(ll / counts.sum() - report["mean_log_likelihood"]) < 1e-12


def test_a_saved_run_is_a_run_directory_and_reads_back(run, tmp_path):
    out = tmp_path / "run"
    run.save(out)
    for name in ("model.json", "evaluation.json", "report.json", "report.md", "network.bif",
                 "network.graphml", "states.csv", "data/streams.json", "data/data.csv"):
        assert (out / name).is_file(), name
    assert json.loads((out / "report.json").read_text()) == run.report()
    back = latentbn.load_run(out)
    assert back.model.to_json() == run.model.to_json()
    assert back.report() == run.report()
    assert back.dataset == run.dataset
    # A model of the directory answers as the run's.
    q = ("digit", {"mor": "s0"})
    assert latentbn.load_model(out).query(*q) == run.model.query(*q)


def test_a_run_pickles(run):
    back = pickle.loads(pickle.dumps(run))
    assert back.report() == run.report()
    assert back.model.to_json() == run.model.to_json()
    assert back.dataset == run.dataset


def test_a_directory_without_a_run_is_refused_by_name(tmp_path):
    with pytest.raises(latentbn.LatentbnError, match="model.json"):
        latentbn.load_run(tmp_path)
