"""The same workflow on a dask.distributed LocalCluster (2 workers) gives identical nodes."""

import os

import pytest

import pipeline
from pipeline.events import read_events

from .conftest import two_stage

distributed = pytest.importorskip("distributed")


def test_local_cluster_matches_threaded(workdir, write_workflow):
    wf = write_workflow(two_stage(shape=[32, 32]))
    threaded = pipeline.run(wf, store=workdir / "threaded")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        clustered = pipeline.run(wf, store=workdir / "cluster", executor=cluster.scheduler_address)
        assert clustered.computed_tiles == {"ramp": 16, "twice": 16}
        again = pipeline.run(wf, store=workdir / "cluster", executor=cluster.scheduler_address)
        assert again.computed_tiles == {"ramp": 0, "twice": 0}
    pids = {e["pid"] for e in read_events(clustered.events_path) if e["event"] == "tile_done"}
    assert pids and os.getpid() not in pids  # worker processes wrote the tiles themselves
    for sid in ("ramp", "twice"):
        assert clustered[sid].key == threaded[sid].key
        a, b = clustered[sid]["values"], threaded[sid]["values"]
        assert a.tobytes() == b.tobytes()


def test_unreachable_scheduler_is_a_user_error(workdir, write_workflow, cli):
    import dask

    with dask.config.set({"holoflow.connect-timeout": "1s"}):
        code, out, err = cli("run", write_workflow(two_stage()), "--executor", "tcp://127.0.0.1:1", "--no-progress")
    assert code == 2 and "cannot reach the dask scheduler" in err and len(err.strip().splitlines()) == 1
