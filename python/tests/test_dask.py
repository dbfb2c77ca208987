"""A run's rows past one machine on Dask: partitions placed on a LocalCluster of two worker
processes, their state counts summed in a tree, the network learned again from the sum — the
same as from every placed row at once; a partition retried after a failure counted once; a
worker killed in the middle of a partition's placement changes nothing; a bad cell in a
partition refused by name."""

import json
import os
import signal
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


def test_states_chosen_again_on_workers_are_those_of_all_rows_at_once(client, setup):
    model, streams, frame = setup
    states, sums = model.levels(latentbn.dataset(frame, streams, split={"test": []}))
    assert states.shape[0] == len(frame) and states.shape[1] > len(model.streams)
    assert states.dtype == np.int16
    rows, n = np.unique(states, axis=0, return_counts=True)
    here = model.restate(rows, n.astype(np.float64), sums)
    ddf = dd.from_pandas(frame, npartitions=5)
    table = ldask.levels(model, ddf, streams, split_every=2).compute()
    merged = ldask.merge_counts(table[:2])
    np.testing.assert_array_equal(merged[0], rows)
    np.testing.assert_array_equal(merged[1], n)
    np.testing.assert_allclose(table[2], sums, rtol=1e-12)
    there = ldask.restate(model, ddf, streams)
    assert [there.states(s) for s in there.streams] == [here.states(s) for s in here.streams]
    assert there.edges() == here.edges()
    for s in model.streams:
        np.testing.assert_allclose(there.cpt(s), here.cpt(s), rtol=1e-12)
    with pytest.raises(latentbn.LatentbnError, match="level columns"):
        model.restate(rows[:, 1:], n.astype(np.float64), sums)
    with pytest.raises(latentbn.LatentbnError, match="sums:"):
        model.restate(rows, n.astype(np.float64), sums[1:])


def test_the_question_asked_on_workers_adds_up_to_all_rows_at_once(client, setup):
    model, streams, frame = setup
    classes, counts, ll = model.confusion(latentbn.dataset(frame, streams, split={"test": []}))
    assert counts.sum() == len(frame) and classes == model.states("digit")
    there = ldask.confusion(model, dd.from_pandas(frame, npartitions=5), streams,
                            split_every=2).compute()
    np.testing.assert_array_equal(there[0], counts)
    assert abs(there[1] - ll) <= 1e-9 * abs(ll)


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


def killed_counts(model, part, streams, marker):
    """The first time it runs anywhere, places half the partition and then kills its worker
    process outright (SIGKILL: nothing returned, nothing cleaned up); then counts."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        ldask.partition_counts(model, part.iloc[: len(part) // 2], streams)
        os.kill(os.getpid(), signal.SIGKILL)
    return ldask.partition_counts(model, part, streams)


def test_a_worker_killed_mid_placement_changes_nothing(client, setup, tmp_path):
    from dask import delayed

    model, streams, frame = setup
    m = delayed(model, pure=True)
    marker = str(tmp_path / "killed")
    parts = dd.from_pandas(frame, npartitions=4).to_delayed()
    tables = [delayed(killed_counts)(m, p, streams, marker) for p in parts]
    before = set(client.run(os.getpid).values())
    rows, counts = client.compute(delayed(ldask.merge_counts)(*tables)).result()
    assert os.path.exists(marker)
    client.wait_for_workers(2)
    after = set(client.run(os.getpid).values())
    assert before != after, "a worker process was killed and its nanny started another"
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
