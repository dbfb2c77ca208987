"""Datasets from a pandas DataFrame or numpy arrays, declared as ``streams.json`` declares them.

A stream is a dict with the manifest's fields (docs/data-format.md): ``name``, ``group``,
``kind`` ("continuous" or "discrete"), ``columns``, and for a discrete stream its
``states``. Two conveniences for data in memory: a stream without ``columns`` takes the
column named as the stream, or — when the data maps the stream's name to a 2-D array — that
array's columns, named ``NAME0``, ``NAME1``, …; a discrete stream without ``states`` takes its
column's distinct values (numbers in increasing order, else text in sorted order). Missing
cells are NaN or None, as a blank cell is in the CSV.
"""

import json
import numbers

import numpy as np

from ._latentbn import Dataset, LatentbnError, dataset_from_columns


def _columns_of(data):
    """The data as a dict of column name -> 1-D sequence (2-D arrays kept whole)."""
    if hasattr(data, "columns") and hasattr(data, "iloc"):  # a pandas DataFrame
        return {str(c): data[c] for c in data.columns}
    if isinstance(data, dict):
        return {str(k): v for k, v in data.items()}
    raise TypeError("data must be a pandas DataFrame or a dict of column name -> array")


def _is_missing(v):
    if v is None:
        return True
    try:
        return bool(v != v)  # NaN, pandas' NA compares unequal or raises
    except TypeError:
        return True


def _cells(values):
    """A discrete column's cells as text, None where missing."""
    out = []
    for v in np.asarray(values, dtype=object).ravel():
        if _is_missing(v):
            out.append(None)
        elif isinstance(v, numbers.Integral) or (isinstance(v, float) and v.is_integer()):
            out.append(str(int(v)))
        else:
            out.append(str(v))
    return out


def _check_labels(column, values):
    """Refuses an infinite number in a discrete column: it names no state (NaN is a missing
    cell), and would otherwise become a state called "inf"."""
    for r, v in enumerate(np.asarray(values, dtype=object).ravel()):
        if isinstance(v, numbers.Real) and not _is_missing(v) and not np.isfinite(v):
            raise LatentbnError(f"the data frame: column '{column}', row {r}: {v} is not a "
                                "state name (NaN is a missing cell)")


def _states(values):
    """A discrete column's distinct values as state names: numbers in increasing order, else
    text in sorted order."""
    seen = [v for v in np.asarray(values, dtype=object).ravel() if not _is_missing(v)]
    if all(isinstance(v, numbers.Number) for v in seen):
        return _cells(sorted(set(seen)))
    return sorted(set(str(v) for v in seen))


def _numbers(values):
    """A continuous column as float64 (NaN missing), or None when it is not numeric."""
    if hasattr(values, "to_numpy"):
        try:
            return values.to_numpy(dtype="float64", na_value=np.nan)
        except (TypeError, ValueError):
            return None
    try:
        return np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        return None


def dataset(data, streams, *, split=None, question=None, structure=None, objects=None,
            object_column=None, notes=""):
    """A :class:`Dataset` from ``data`` (a pandas DataFrame, or a dict of column name -> numpy
    array) and ``streams`` (a list of stream declarations, as in ``streams.json``).

    ``split`` is ``{"seed": S, "test_fraction": F}`` (the test rows drawn from them, as the
    CLI draws them; default seed 0, 30 %) or ``{"test": [rows]}``; ``question``
    ``{"target": T, "evidence_groups": [...]}``; ``structure`` a list of (parent, child) stream
    names when the truth is known. Everything is checked as a dataset directory is: a bad
    column, cell or declaration is a :class:`LatentbnError` naming it.
    """
    columns = _columns_of(data)
    declared = []
    expanded = {}
    for s in streams:
        s = dict(s)
        name = s.get("name")
        if "columns" not in s and name in columns:
            block = columns[name]
            arr = np.asarray(block, dtype=object if s.get("kind") == "discrete" else None)
            if arr.ndim == 2 and s.get("kind") == "continuous":
                s["columns"] = [f"{name}{j}" for j in range(arr.shape[1])]
                for j, c in enumerate(s["columns"]):
                    expanded[c] = np.asarray(block, dtype=np.float64)[:, j]
            else:
                s["columns"] = [name]
        if s.get("kind") == "discrete" and s.get("columns") and s["columns"][0] in columns:
            col = s["columns"][0]
            _check_labels(col, columns[col])
            if "states" not in s:
                s["states"] = _states(columns[col])
        declared.append(s)
    columns.update(expanded)
    used = {c for s in declared for c in s.get("columns", [])}
    if object_column is not None:
        used.add(object_column)
    lengths = {c: len(columns[c]) for c in used if c in columns and np.ndim(columns[c]) == 1}
    rows = max(lengths.values(), default=0)
    kinds = {c: s.get("kind") for s in declared for c in s.get("columns", [])}
    numbers_, texts = {}, {}
    for c in used:
        if c not in columns:
            continue
        values = columns[c]
        if kinds.get(c) == "continuous":
            arr = _numbers(values)
            if arr is not None and arr.ndim == 1:
                numbers_[c] = np.ascontiguousarray(arr, dtype=np.float64)
                continue
        texts[c] = _cells(values)
    manifest = {
        "format": "latentbn-streams",
        "version": 1,
        "csv": "data.csv",
        "streams": declared,
        "split": split if split is not None else {"seed": 0, "test_fraction": 0.3},
    }
    for key, value in (("question", question), ("structure", structure), ("objects", objects),
                       ("object_column", object_column)):
        if value is not None:
            manifest[key] = value
    if notes:
        manifest["notes"] = notes
    return dataset_from_columns(json.dumps(manifest), rows, numbers_, texts)


__all__ = ["Dataset", "dataset"]
