"""``pipeline.run``: plan a workflow, create node templates, compute missing tiles, export.

A run (1) loads and validates the workflow, (2) keys every stage, (3) for each
stage in order either takes the sealed node as it is or locks it, asks the
stage for its plan (from the inputs' metadata), checks the tile alignment and
the exports, and creates the node template (or sweeps ``*.partial`` files of
an interrupted one and lists its marked tiles), (4) runs one dask task per
missing tile, (5) writes the exports. The run record in ``<store>/runs/`` says
what happened; every step is logged in the run's events file.
"""

from __future__ import annotations

import os
import re
import socket
import sys
import time
import traceback
from pathlib import Path

from . import workflow as wfmod
from .errors import StageError, UserError
from .events import EventLog
from .export import check_export, write_exports
from .fsutil import sweep_partials
from .locks import NodeLock
from .progress import Progress
from .resolve import previous_capture_ids, resolve_keys
from .scheduler import NodeJob, build_graph, execute, tile_names
from .store import Node, Store
from .views import StoredNode

class NodeHandle:
    """A node of a run: ``key``, ``path``, ``attrs``; ``node[name]`` reads a whole array as numpy."""

    def __init__(self, stage_id, path):
        self.stage_id = stage_id
        self.path = path
        self._view = None

    @property
    def view(self) -> StoredNode:
        if self._view is None:
            self._view = StoredNode(self.path)
        return self._view

    @property
    def key(self) -> str:
        return self.path.stem

    @property
    def attrs(self) -> dict:
        return self.view.attrs

    @property
    def arrays(self) -> dict:
        """Array name -> lazy read-only array (slicing returns numpy)."""
        return self.view.arrays

    def __getitem__(self, name):
        return self.view.arrays[name][...]

    def __repr__(self):
        return f"NodeHandle({self.stage_id!r}, key={self.key[:12]}…)"


class Run:
    """The result of :func:`run`: ``run_id``, ``record`` (the run json), ``nodes`` by stage id."""

    def __init__(self, store: Store, record: dict):
        self.store = store
        self.record = record
        self.run_id = record["run_id"]
        self.nodes = {sid: NodeHandle(sid, Node(store.node_path(n["stage"], n["key"])).path)
                      for sid, n in record["stages"].items()}

    def __getitem__(self, stage_id) -> NodeHandle:
        return self.nodes[stage_id]

    @property
    def computed_tiles(self) -> dict:
        """Tiles computed by this run, per stage id."""
        return {sid: n.get("computed", 0) for sid, n in self.record["stages"].items()}

    @property
    def events_path(self):
        return self.store.events_path(self.run_id)


def run(workflow_or_path, store=None, overrides=None, executor=None, *, progress=None, log=None) -> Run:
    """Run a workflow: compute what is missing, reuse what is stored, write the exports.

    Parameters
    ----------
    workflow_or_path : str, Path or dict
        Workflow YAML file or parsed document.
    store : str or Path, optional
        Store folder; default the workflow's ``store:`` (``./.holoflow``).
    overrides : list of "stage.param=value" or dict, optional
        Parameter overrides (as ``--set``).
    executor : str, optional
        ``"threads"`` (default, one per core), ``"threads:N"``, ``"sync"`` or a
        dask.distributed address such as ``"tcp://127.0.0.1:8786"``.
    progress : bool, optional
        Show a bar per stage; default when stderr is a terminal.
    log : callable, optional
        Receives one-line notices (stale locks cleared); default prints to stderr.

    Returns
    -------
    Run
        With ``run.nodes[stage_id]`` handles giving ``.key``, ``.path``, ``.attrs`` and arrays.

    Raises
    ------
    pipeline.errors.UserError
        Bad workflow, inputs, store or lock; the message is one line.
    """
    wf = wfmod.load(workflow_or_path, overrides=overrides)
    executor = executor or wf.executor or "threads"
    if not re.fullmatch(r"threads(:[1-9][0-9]*)?|sync|[a-z][a-z0-9+.-]*://.+", executor):
        raise UserError(f"executor {executor!r}: use threads, threads:N, sync or a dask.distributed address "
                        f"such as tcp://127.0.0.1:8786")
    st = Store(store or wf.store)
    st.ensure_writable()
    log = log or (lambda msg: print(f"holoflow: {msg}", file=sys.stderr))
    run_id = st.new_run_id()
    events = EventLog(st.events_path(run_id))
    reused = previous_capture_ids(st, wf.workflow_id)
    resolved = resolve_keys(wf, st, capture_ids=reused)
    record = {"run_id": run_id, "workflow": wf.source, "workflow_id": wf.workflow_id, "doc": wf.doc,
              "overrides": list(overrides) if isinstance(overrides, (list, tuple)) else overrides,
              "store": str(st.root), "executor": executor, "status": "running", "host": socket.gethostname(),
              "pid": os.getpid(), "started": time.time(),
              "capture_ids": {sid: r.params["capture_id"] for sid, r in resolved.items() if r.spec.stage.hardware},
              "stages": {sid: _stage_record(st, r) for sid, r in resolved.items()}}
    st.write_run(record)
    events.emit("run_start", run_id=run_id, workflow=wf.source, executor=executor)
    locks = []
    try:
        jobs, missing = _plan_all(wf, st, resolved, record, events, locks, log)
        st.write_run(record)
        bars = Progress({j.label: (len(j.plan.tile_indices()), len(missing[j.key])) for j in jobs},
                        enabled=progress)
        computed = {}

        def on_tile(label):
            computed[label] = computed.get(label, 0) + 1
            bars.update(label)

        dsk, outputs = build_graph(jobs, missing)
        try:
            execute(dsk, outputs, executor=executor, on_tile=on_tile)
        finally:
            bars.close()
            for sid, n in computed.items():
                record["stages"][sid]["computed"] = n
        record["exports"] = write_exports(wf, st, resolved, events)
        record["status"] = "done"
    except BaseException as exc:
        record["status"] = "failed"
        record["error"] = f"{type(exc).__name__}: {exc}"
        if not isinstance(exc, KeyboardInterrupt):
            try:  # what did finish still gets its files
                record["exports"] = write_exports(wf, st, resolved, events)
            except Exception as export_exc:  # the first error is the one to report
                events.emit("error", kind=type(export_exc).__name__, message=str(export_exc))
        events.emit("error", kind=type(exc).__name__, message=str(exc),
                    traceback=None if isinstance(exc, UserError) else traceback.format_exc())
        raise
    finally:
        for lock in locks:
            lock.release()
        record["finished"] = time.time()
        st.write_run(record)
        events.emit("run_end", run_id=run_id, status=record["status"])
    return Run(st, record)


def _stage_record(st, r) -> dict:
    return dict(r.provenance, uses=r.spec.uses, module=r.spec.module,
                path=str(st.node_path(r.spec.stage.name, r.key)), state="pending")


def _plan_all(wf, st, resolved, record, events, locks, log):
    jobs, missing = [], {}
    default_store = wfmod.DEFAULT_STORE
    planned = {}
    for sid, r in resolved.items():
        node = Node(st.node_path(r.spec.stage.name, r.key))
        label = f"{r.spec.stage.name}/{r.key[:12]}"
        rec = record["stages"][sid]
        if r.key in planned:  # two stage ids computing the same node: compute it once
            rec["state"] = f"same node as {planned[r.key]}"
            continue
        planned[r.key] = sid
        if node.sealed:
            rec["state"] = "cached"
            if r.spec.exports:
                _check_exports(sid, r, StoredNode(node.path).arrays)
            events.emit("node", node=sid, key=r.key, status="cached")
            continue
        store_arg = "" if st.root == Path(default_store).absolute() else f" --store {st.root}"
        lock = NodeLock(node.path, label, unlock=f"holoflow unlock {label}{store_arg}",
                        on_stale=lambda msg, holder, sid=sid: (log(msg), events.emit(
                            "lock_cleared", node=sid, holder=holder)))
        lock.acquire()
        locks.append(lock)
        inputs = {slot: StoredNode(st.node_path(resolved[up].spec.stage.name, resolved[up].key))
                  for slot, up in r.spec.inputs.items()}
        try:
            plan = r.spec.stage.plan(inputs, r.params_obj)
        except UserError:
            raise
        except ValueError as exc:
            raise StageError(f"stages.{sid}: {exc}") from None
        errors = plan.alignment_errors()
        if errors:
            raise StageError(f"stages.{sid}: the plan of stage {r.spec.stage.name!r} is not one chunk per "
                             f"tile: {errors[0]} (a bug in the stage)")
        _check_exports(sid, r, plan.arrays)
        if node.exists and not node.matches(plan):
            # an unsealed template from a stage that changed its plan without a version bump
            events.emit("node_discarded", node=sid, key=r.key, reason="layout differs from the plan")
            node.discard()
        if node.exists:
            swept = sweep_partials(node.path)
            status = "partial"
        else:
            attrs = dict(plan.attrs)
            attrs["holoflow"] = dict(r.provenance, tiles=list(plan.tiles))
            node.create_template(plan, attrs)
            swept, status = 0, "new"
        done = node.markers()
        todo = [n for n in tile_names(plan) if n not in done]
        rec.update(state=status, tiles=len(plan.tile_indices()), missing=len(todo))
        events.emit("node", node=sid, key=r.key, status=status, tiles=rec["tiles"], missing=len(todo),
                    swept=swept)
        inputs_paths = {slot: str(v.path) for slot, v in inputs.items()}
        job = NodeJob(label=sid, key=r.key, node_path=str(node.path), module=r.spec.module, params=r.params,
                      inputs=inputs_paths, plan=plan, events=str(st.events_path(record["run_id"])))
        jobs.append(job)
        missing[r.key] = todo
    return jobs, missing


def _check_exports(sid, r, arrays):
    for i, exp in enumerate(r.spec.exports):
        check_export(exp, arrays, where=f"stages.{sid}.exports[{i}]")
