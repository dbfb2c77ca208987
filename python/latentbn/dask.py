"""A run's rows past one machine, on Dask (docs/scale.md, *Past one machine*).

The model is fitted on one machine (``latentbn.run`` or ``train`` on a sample: a GP-LVM's
global parameters are a few dozen numbers that 4 000 rows pin down) and sent to the workers
once. Each partition of a dask DataFrame is placed through it (``Model.place``: every stream's
state of every row, the continuous streams' rows placed with their GP-LVMs fixed) and sends
back only its distinct state configurations with their counts — the sufficient statistics
the network's scores read. The partitions' tables are summed in a tree, and the network is
learned again from the sum on one worker (``Model.relearn``: the run's own search, score and
CPT fit). Counts are integers, so the sum is exact in any order: the network learned from the
partitions is the one learned from all the placed rows at once (tested on a
``LocalCluster`` of two worker processes).

A sample fixes a GP-LVM but not the numbers of states: the criterion that chooses them pays
½ ln N per parameter, and over 10⁶ rows it keeps states that a sample of 4 000 cannot pay for.
:func:`restate` chooses them again over every row, as ``latentbn run`` does over all of its
rows: each partition sends its rows' states at every candidate number of states
(``Model.levels``: distinct rows with counts, and the levels' additive emission terms), the
tables are summed in the same tree, and ``Model.restate`` chooses each stream's K from the sum
by the training's own criterion and learns the network at those K.
"""

import numpy as np

from .data import dataset


def partition_counts(model, frame, streams):
    """One partition's distinct state configurations and their counts: a pandas DataFrame's
    rows (the columns ``streams`` declares, as :func:`latentbn.dataset` reads them) placed
    through ``model``. Returns ``(configurations, counts)``: an int64 array (distinct rows ×
    the model's streams, −1 where a row misses a stream) and a float64 array."""
    data = dataset(frame, streams, split={"test": []})
    states = model.place(data)
    if len(states) == 0:
        return np.zeros((0, len(model.streams)), dtype=np.int64), np.zeros(0)
    rows, counts = np.unique(states, axis=0, return_counts=True)
    return rows, counts.astype(np.float64)


def merge_counts(*tables):
    """The sum of several ``(configurations, counts)`` tables: a configuration's counts add."""
    rows = np.concatenate([t[0] for t in tables])
    counts = np.concatenate([t[1] for t in tables])
    if len(rows) == 0:
        return rows, counts
    distinct, inverse = np.unique(rows, axis=0, return_inverse=True)
    summed = np.zeros(len(distinct))
    np.add.at(summed, inverse.ravel(), counts)
    return distinct, summed


def _tree(leaves, merge, split_every):
    """The dask ``Delayed`` of ``leaves`` merged in a tree ``split_every`` wide."""
    from dask import delayed

    level = leaves
    while len(level) > 1:
        level = [delayed(merge)(*level[i:i + split_every])
                 for i in range(0, len(level), split_every)]
    return level[0]


def counts(model, frame, streams, split_every=8):
    """The summed ``(configurations, counts)`` of every partition of the dask DataFrame
    ``frame`` placed through ``model``: one task per partition, then a tree of merges
    ``split_every`` wide. Returns a dask ``Delayed``; ``.compute()`` it (on a
    ``distributed.Client``'s cluster, the model travels to each worker once, pickled)."""
    from dask import delayed

    m = delayed(model, pure=True)
    leaves = [delayed(partition_counts)(m, part, streams) for part in frame.to_delayed()]
    return _tree(leaves, merge_counts, split_every)


def relearn(model, frame, streams, split_every=8):
    """``model`` with its network learned again from every row of the dask DataFrame
    ``frame`` (:func:`counts`, then ``Model.relearn`` of the summed table). Returns the new
    :class:`latentbn.Model` (computed)."""
    configurations, weights = counts(model, frame, streams, split_every).compute()
    return model.relearn(configurations, weights)


def partition_levels(model, frame, streams):
    """One partition's rows at every candidate number of states: a pandas DataFrame's rows
    placed through ``model`` (``Model.levels``), as ``(configurations, counts, sums)`` — the
    distinct rows of level states (int16, −1 where a row misses a stream), their counts
    (float64) and the levels' additive emission terms (float64)."""
    data = dataset(frame, streams, split={"test": []})
    states, sums = model.levels(data)
    if len(states) == 0:
        return states, np.zeros(0), sums
    rows, n = np.unique(states, axis=0, return_counts=True)
    return rows, n.astype(np.float64), sums


def merge_levels(*tables):
    """Several :func:`partition_levels` tables as one: their rows and counts side by side and
    their sums added. Rows are not made distinct again: at every candidate level of ten
    streams nearly every row is its own configuration (698 594 of 700 000 on a generated
    world), and a configuration met twice counts the same as its two rows."""
    return (np.concatenate([t[0] for t in tables]), np.concatenate([t[1] for t in tables]),
            np.sum([t[2] for t in tables], axis=0))


def levels(model, frame, streams, split_every=8):
    """The summed :func:`partition_levels` of every partition of the dask DataFrame ``frame``:
    one task per partition, then a tree of merges. Returns a dask ``Delayed``."""
    from dask import delayed

    m = delayed(model, pure=True)
    leaves = [delayed(partition_levels)(m, part, streams) for part in frame.to_delayed()]
    return _tree(leaves, merge_levels, split_every)


def restate(model, frame, streams, split_every=8):
    """``model`` with each stream's number of states chosen again over every row of the dask
    DataFrame ``frame`` and the network learned at those numbers (:func:`levels`, then
    ``Model.restate`` of the sum). Returns the new :class:`latentbn.Model` (computed)."""
    rows, n, sums = levels(model, frame, streams, split_every).compute()
    return model.restate(rows, n, sums)


def partition_confusion(model, frame, streams):
    """One partition's share of the evaluation: the model's question asked of a pandas
    DataFrame's rows (``Model.confusion``) as ``(counts, log_likelihood)``, or None when the
    model has no question."""
    asked = model.confusion(dataset(frame, streams, split={"test": []}))
    return None if asked is None else (asked[1], asked[2])


def merge_confusion(*tables):
    """The sum of several :func:`partition_confusion` answers."""
    tables = [t for t in tables if t is not None]
    if not tables:
        return None
    return sum(t[0] for t in tables), sum(t[1] for t in tables)


def confusion(model, frame, streams, split_every=8):
    """The model's question asked of every row of the dask DataFrame ``frame`` (a test set's
    partitions, say), summed over partitions: ``(counts, log_likelihood)`` — the confusion
    matrix (true × predicted, in the order of ``model.states(target)``) and Σ ln p(true |
    evidence) — or None without a question. Returns a dask ``Delayed``; the accuracy is
    ``counts.trace() / counts.sum()``."""
    from dask import delayed

    m = delayed(model, pure=True)
    leaves = [delayed(partition_confusion)(m, part, streams) for part in frame.to_delayed()]
    return _tree(leaves, merge_confusion, split_every)


__all__ = ["confusion", "counts", "levels", "merge_confusion", "merge_counts", "merge_levels",
           "partition_confusion", "partition_counts", "partition_levels", "relearn", "restate"]
