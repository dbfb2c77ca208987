"""latentbn: Bayesian networks over high-dimensional observation streams, discretised by
sparse variational GP-LVMs (Ek, Song & Kragic). The same library as the `latentbn` command
line, built by maturin from the crate beside this package (docs/python.md).
"""

import json

from ._latentbn import (
    Dataset,
    GplvmFit,
    LatentbnError,
    Model,
    Run,
    load_dataset,
    load_model,
    load_run,
)
from ._latentbn import run as _run
from ._latentbn import train as _train
from . import progress as _progress
from .data import dataset
from .discretiser import GPLVMDiscretiser

# The native module names its exception `_latentbn.LatentbnError`; named by the package it is
# public in, an error raised on a Dask worker unpickles here as this very class.
LatentbnError.__module__ = "latentbn"


def _pipeline(native, data, config, callback, progress):
    """A native pipeline call (`train` or `run`) on a Dataset or a directory, with the
    configuration as JSON and the stage callback under a progress bar when asked."""
    text = None if config is None else json.dumps(config)
    each, close = _progress.stages(progress, callback)
    try:
        return native(data if isinstance(data, Dataset) else str(data), text, each)
    finally:
        close()


def train(data, config=None, callback=None, progress=False):
    """Trains the pipeline on ``data``: a :class:`Dataset` (:func:`dataset` of a DataFrame or
    numpy arrays, :func:`load_dataset`) or a dataset directory (``streams.json`` and its CSV).

    ``config`` holds the TOML configuration file's keys as a dict (``{"gplvm": {"inducing":
    8}}``; missing keys take their defaults, an unknown key is a ``LatentbnError``);
    ``callback(stage)`` is called at each stage; ``progress=True`` shows a tqdm bar of the
    stages where tqdm is installed. Returns a :class:`Model`.
    """
    return _pipeline(_train, data, config, callback, progress)


def run(data, config=None, callback=None, progress=False):
    """Trains and evaluates the pipeline as ``latentbn run --no-figures`` does: a :class:`Run`
    with its ``model``, its report (``report()``: report.json's dict) and its ``dataset``;
    ``run.save(dir)`` writes the run directory the command line and the explorer open
    (``latentbn app DIR``), :func:`load_run` reads one back. Arguments as :func:`train`'s.
    """
    return _pipeline(_run, data, config, callback, progress)


__all__ = [
    "Dataset",
    "GPLVMDiscretiser",
    "GplvmFit",
    "LatentbnError",
    "Model",
    "Run",
    "dataset",
    "load_dataset",
    "load_model",
    "load_run",
    "run",
    "train",
]
