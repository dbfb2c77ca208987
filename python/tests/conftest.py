"""Fixtures shared by the suites that run on Dask workers."""

import pytest


@pytest.fixture(scope="module")
def client():
    """A LocalCluster of two single-threaded worker processes (so every object sent to them
    goes through pickle) and its client."""
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    with cluster, distributed.Client(cluster) as c:
        yield c
