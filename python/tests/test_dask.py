"""A run's rows past one machine on Dask: partitions placed on a LocalCluster of two worker
processes, their state counts summed in a tree, the network learned again from the sum — the
same as from every placed row at once; a partition retried after a failure counted once; a
bad cell in a partition refused by name."""

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import latentbn
import latentbn.dask as ldask

pytest.importorskip("distributed")
dd = pytest.importorskip("dask.dataframe")

MFEAT = Path(__file__).resolve().parents[2] / "tests" / "fixtures" / "real" / "mfeat"
QUICK = {"gplvm": {"inducing": 6, "iters": 60, "compare_without_prior": False},
         "states": {"candidates": [2, 3, 4]}, "evaluate": {"discretisers": False}}


@pytest.fixture(scope="module")
def setup():
    streams = json.loads((MFEAT / "streams.json").read_text())["streams"]
    frame = pd.read_csv(MFEAT / "data.csv", dtype={"digit": str})
    model = latentbn.train(MFEAT, QUICK)
    return model, streams, frame


def test_partitions_counted_on_workers_are_all_rows_at_once(client, setup):
    model, streams, frame = setup
    whole = ldask.partition_counts(model, frame, streams)
    assert whole[1].sum() == len(frame) and len(whole[0]) < len(frame)
    ddf = dd.from_pandas(frame, npartitions=5)
    rows, counts = ldask.counts(model, ddf, streams, split_every=2).compute()
    np.testing.assert_array_equal(rows, whole[0])
    np.testing.assert_array_equal(counts, whole[1])
    # The network learned from the workers' sum is the one learned from every row here.
    here = model.relearn(model.place(latentbn.dataset(frame, streams, split={"test": []})))
    there = ldask.relearn(model, ddf, streams)
    assert there.edges() == here.edges()
    for s in model.streams:
        np.testing.assert_array_equal(there.cpt(s), here.cpt(s))


def flaky_counts(model, part, streams, marker):
    """Fails the first time it runs anywhere (a worker lost mid-placement), then counts."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        raise RuntimeError("the worker went away")
    return ldask.partition_counts(model, part, streams)


def test_a_retried_partition_is_counted_once(client, setup, tmp_path):
    from dask import delayed

    model, streams, frame = setup
    parts = dd.from_pandas(frame, npartitions=3).to_delayed()
    m = delayed(model, pure=True)
    tables = [delayed(ldask.partition_counts)(m, p, streams) for p in parts[1:]]
    tables.insert(0, delayed(flaky_counts)(m, parts[0], streams, str(tmp_path / "failed")))
    rows, counts = client.compute(delayed(ldask.merge_counts)(*tables), retries=2).result()
    assert (tmp_path / "failed").exists()
    whole = ldask.partition_counts(model, frame, streams)
    np.testing.assert_array_equal(rows, whole[0])
    np.testing.assert_array_equal(counts, whole[1])


def test_a_bad_cell_in_a_partition_is_refused_by_name(client, setup):
    model, streams, frame = setup
    bad = frame.copy()
    column = next(c for c in bad.columns if c.startswith("mor"))
    bad[column] = bad[column].astype(float)
    bad.loc[bad.index[-1], column] = np.inf
    ddf = dd.from_pandas(bad, npartitions=3)
    with pytest.raises(latentbn.LatentbnError, match=f"column '{column}', row .*: inf"):
        ldask.counts(model, ddf, streams).compute()
