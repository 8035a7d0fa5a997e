"""Tile tasks and their execution: one dask task per missing tile, a seal task per node.

The graph is a plain dask graph: ``tile-<key>-<i.j>`` tasks write their
chunks and marker themselves (on whatever thread, process or dask worker runs
them); ``seal-<key>`` verifies and writes ``_SEALED``; a node's tiles depend
on the seal tasks of its unsealed inputs. Durability lives in the store:
killing the scheduler at any point loses at most the tiles in flight.

Executors: ``"threads"`` (dask's local threaded scheduler with one thread per
core, the default; ``"threads:N"`` for N threads),
``"sync"`` (one task at a time in this thread, for debugging) or a
dask.distributed address (``tcp://host:8786``; the store must be a path every
worker sees).
"""

from __future__ import annotations

import importlib
import os
import time
from dataclasses import dataclass

import numpy as np

from stages.contract import ExternalFault

from .errors import StageError, UserError
from .events import EventLog
from .store import Node, tile_name
from .views import StoredNode, identity, open_group


@dataclass(frozen=True)
class NodeJob:
    """Everything a worker needs to compute tiles of one node (small and picklable)."""

    label: str          # workflow stage id
    key: str
    node_path: str
    module: str
    params: dict        # resolved, SI
    inputs: dict        # input slot -> upstream node path
    plan: object        # stages.contract.Plan
    events: str         # event log path


_STAGES = {}
_INPUTS = {}
_WRITERS = {}


def _stage_and_params(job: NodeJob):
    hit = _STAGES.get(job.key)
    if hit is None:
        stage = importlib.import_module(job.module).STAGE
        hit = _STAGES[job.key] = (stage, stage.params(**job.params))
    return hit


def _inputs(job: NodeJob) -> dict:
    out = {}
    for slot, path in job.inputs.items():
        ident = identity(path)
        view = _INPUTS.get(ident)
        if view is None:
            view = _INPUTS[ident] = StoredNode(path)
        out[slot] = view
    return out


def _writer(node_path: str, name: str):
    ident = (identity(node_path), name)
    arr = _WRITERS.get(ident)
    if arr is None:
        arr = _WRITERS[ident] = open_group(node_path)[name].with_config({"write_empty_chunks": True})
    return arr


def run_tile(job: NodeJob, name: str, *_deps):
    """Compute tile ``name`` ("i.j") of ``job``, write its chunks, then its marker and event."""
    t0 = time.perf_counter()
    stage, params = _stage_and_params(job)
    index = tuple(int(i) for i in name.split(".")) if job.plan.tiles else ()
    tile = job.plan.tile(index)
    inputs = _inputs(job)
    t1 = time.perf_counter()
    try:
        result = stage.kernel(tile, inputs, params)
    except UserError:
        raise
    except (ValueError, ExternalFault) as exc:
        raise StageError(f"stages.{job.label}: tile {name}: {exc}") from exc
    t2 = time.perf_counter()
    for array, spec in job.plan.arrays.items():
        if array not in result:
            raise RuntimeError(f"stage {stage.name}: kernel returned no array {array!r} for tile {name}")
        block = np.asarray(result[array])
        want = tile.shape(array)
        if block.shape != want:
            raise RuntimeError(f"stage {stage.name}: kernel returned {array!r} of shape {block.shape} "
                               f"for tile {name}, the plan says {want}")
        if block.dtype != spec.dtype:
            if not np.can_cast(block.dtype, spec.dtype, casting="same_kind"):
                raise RuntimeError(f"stage {stage.name}: kernel returned {array!r} as {block.dtype}, "
                                   f"the plan says {spec.dtype}")
            block = block.astype(spec.dtype)
        _writer(job.node_path, array)[tile.regions[array]] = block
    Node(job.node_path).mark(index, t2 - t1)
    t3 = time.perf_counter()
    EventLog(job.events).emit("tile_done", node=job.label, key=job.key, tile=name, pid=os.getpid(),
                              compute_s=round(t2 - t1, 6), total_s=round(t3 - t0, 6))
    return job.label


def seal_node(job: NodeJob, *_tiles):
    """Verify every tile of ``job`` is marked and every chunk written, then seal the node."""
    n = len(job.plan.tile_indices())
    Node(job.node_path).seal(n, job.key)
    EventLog(job.events).emit("node_sealed", node=job.label, key=job.key, tiles=n)
    return job.label


def build_graph(jobs: list, missing: dict) -> tuple[dict, list]:
    """The dask graph of ``jobs`` (in dependency order) and its output keys.

    ``missing[job.key]`` lists the tile names still to compute.
    """
    dsk, seal_of = {}, {}
    by_path = {j.node_path: j for j in jobs}
    for job in jobs:
        deps = [seal_of[by_path[p].key] for p in job.inputs.values() if p in by_path]
        tiles = []
        for name in missing[job.key]:
            k = f"tile-{job.key[:20]}-{name}"
            dsk[k] = (run_tile, job, name, *deps)
            tiles.append(k)
        seal_of[job.key] = f"seal-{job.key[:20]}"
        dsk[seal_of[job.key]] = (seal_node, job, *tiles) if tiles else (seal_node, job, *deps)
    return dsk, list(seal_of.values())


def execute(dsk: dict, outputs: list, *, executor: str, on_tile=None) -> None:
    """Run the graph on ``executor``; ``on_tile(label)`` is called as each tile finishes."""
    if not dsk:
        return
    if executor == "sync" or executor.split(":")[0] == "threads":
        import dask.local
        import dask.threaded
        from dask.callbacks import Callback

        class _Progress(Callback):
            def _posttask(self, key, result, dsk, state, worker_id):
                if on_tile and isinstance(key, str) and key.startswith("tile-"):
                    on_tile(result)

        get = dask.local.get_sync if executor == "sync" else dask.threaded.get
        n = executor.partition(":")[2]
        kwargs = {} if executor == "sync" else {"num_workers": int(n) if n else (os.cpu_count() or 2)}
        with _Progress():
            get(dsk, outputs, **kwargs)
        return
    _execute_distributed(dsk, outputs, executor, on_tile)


def _execute_distributed(dsk, outputs, address, on_tile):
    import dask
    from distributed import Client, as_completed

    tile_keys = [k for k in dsk if k.startswith("tile-")]
    try:
        client = Client(address, timeout=dask.config.get("holoflow.connect-timeout", "10s"), set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise UserError(f"executor {address!r}: cannot reach the dask scheduler ({exc}); start one with "
                        f"`dask scheduler` and workers with `dask worker {address}`, or use --executor threads") from None
    with client:
        futures = client.get(dsk, tile_keys + outputs, sync=False)
        for future in as_completed(futures[:len(tile_keys)], loop=client.loop):
            label = future.result()
            if on_tile:
                on_tile(label)
        client.gather(futures[len(tile_keys):])


def tile_names(plan) -> list[str]:
    return [tile_name(i) for i in plan.tile_indices()]
