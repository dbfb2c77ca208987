"""Datasets from a pandas DataFrame or numpy arrays: the dataset a directory holds, trained on
alike, pickled, and every bad column refused with the library's message."""

import json
import os
import pickle

import numpy as np
import pandas as pd
import pytest

import latentbn

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
MFEAT = os.path.join(ROOT, "tests", "fixtures", "real", "mfeat")
SMALL = {"gplvm": {"inducing": 6, "iters": 60, "compare_without_prior": False},
         "evaluate": {"discretisers": False}}


def manifest():
    with open(os.path.join(MFEAT, "streams.json")) as f:
        return json.load(f)


def frame():
    return pd.read_csv(os.path.join(MFEAT, manifest()["csv"]), dtype={"digit": str})


def test_a_frame_is_the_dataset_its_directory_holds():
    m = manifest()
    made = latentbn.dataset(frame(), m["streams"], split=m["split"], question=m.get("question"),
                            notes=m.get("notes", ""))
    loaded = latentbn.load_dataset(MFEAT)
    assert made == loaded
    assert made.rows == 300 and made.streams == ["pix", "mor", "digit"]
    # Trained on alike: the same model, to the byte of its file.
    a = latentbn.train(made, SMALL)
    b = latentbn.train(MFEAT, SMALL)
    assert a.to_json() == b.to_json()


def test_numpy_blocks_and_undeclared_states():
    df = frame()
    pix = df[[c for c in df.columns if c.startswith("pix")]].to_numpy()
    digits = df["digit"].astype(int).to_numpy()
    data = latentbn.dataset(
        {"pix": pix, "digit": digits},
        [{"name": "pix", "group": "V", "kind": "continuous"},
         {"name": "digit", "group": "T", "kind": "discrete"}],
        split={"seed": 3, "test_fraction": 0.25},
        question={"target": "digit", "evidence_groups": ["V"]},
    )
    m = json.loads(data.manifest())
    assert m["streams"][0]["columns"] == [f"pix{j}" for j in range(pix.shape[1])]
    assert m["streams"][1]["states"] == [str(d) for d in sorted(set(digits))]
    assert len(data.test_rows) == 75 and data.test_rows == sorted(data.test_rows)
    model = latentbn.train(data, SMALL)
    answer = model.query("digit", {"pix": list(pix[0])})
    assert abs(sum(answer.values()) - 1) < 1e-9


def test_missing_cells_pickling_and_saving(tmp_path):
    x = np.array([0.5, np.nan, 1.5, 2.0])
    labels = ["a", None, "b", "a"]
    streams = [{"name": "x", "group": "A", "kind": "continuous"},
               {"name": "t", "group": "T", "kind": "discrete"}]
    data = latentbn.dataset({"x": x, "t": labels}, streams, split={"test": [3]})
    assert json.loads(data.manifest())["streams"][1]["states"] == ["a", "b"]
    assert pickle.loads(pickle.dumps(data)) == data
    data.save(tmp_path / "d")
    text = (tmp_path / "d" / "data.csv").read_text().splitlines()
    assert text == ["x,t", "0.5,a", ",", "1.5,b", "2,a"]
    back = latentbn.load_dataset(tmp_path / "d")
    assert back.rows == 4 and back.test_rows == [3]


@pytest.mark.parametrize(
    "columns, streams, message",
    [
        ({"x": [0.0, np.inf]}, [{"name": "x", "group": "A", "kind": "continuous"}],
         "the data frame: column 'x', row 1: inf is not a finite number"),
        ({"x": ["p", "q"]}, [{"name": "x", "group": "A", "kind": "continuous"}],
         "the data frame: column 'x' of continuous stream 'x' holds text, not numbers"),
        ({"t": ["a", "c"]}, [{"name": "t", "group": "T", "kind": "discrete", "states": ["a", "b"]}],
         "the data frame: column 't', row 1: 'c' is not a state of stream 't' (a, b)"),
        ({"x": [0.0, 1.0]}, [{"name": "x", "group": "A", "kind": "continuous", "columns": ["y"]}],
         "the data frame: column 'y' is missing"),
        ({"x": [0.0, 1.0], "y": [1.0]},
         [{"name": "x", "group": "A", "kind": "continuous", "columns": ["x", "y"]}],
         "the data frame: column 'y' has 1 values for 2 rows"),
        ({"t": [1.0, np.inf]}, [{"name": "t", "group": "T", "kind": "discrete"}],
         "the data frame: column 't', row 1: inf is not a state name (NaN is a missing cell)"),
    ],
)
def test_bad_columns_are_refused_by_name(columns, streams, message):
    with pytest.raises(latentbn.LatentbnError) as e:
        latentbn.dataset(columns, streams)
    assert str(e.value) == message


def test_a_bad_declaration_is_refused_by_name():
    with pytest.raises(latentbn.LatentbnError, match="the data frame"):
        latentbn.dataset({"x": [0.0, 1.0]}, [{"name": "x", "group": "A", "kind": "sideways"}])
    with pytest.raises(TypeError, match="DataFrame or a dict"):
        latentbn.dataset([1, 2], [])
